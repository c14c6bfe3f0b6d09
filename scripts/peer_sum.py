#!/usr/bin/env python3
"""CuPy's and PyTorch's f32 sums at the primitives issue's small size (2^20) and at 2^24, timed
the way anchors.py times its 2^28 sum (CUDA events around each call, one call at a time), for
the "sum of 2^20 f32 within 2x of CuPy" goal; anchors.py times only 2^28. Run on the GPU
machine in the same call as `gpgpu bench --only reduce`.

    peer_sum.py
"""
import numpy as np


def gpu_time(fn, reps=200):
    import cupy as cp

    for _ in range(20):
        fn()
    cp.cuda.Device().synchronize()
    s, e = cp.cuda.Event(), cp.cuda.Event()
    ts = []
    for _ in range(reps):
        s.record()
        fn()
        e.record()
        e.synchronize()
        ts.append(cp.cuda.get_elapsed_time(s, e) / 1e3)
    return float(np.median(ts)), float(np.min(ts))


import cupy as cp  # noqa: E402
import torch  # noqa: E402

for k in (20, 24):
    n = 1 << k
    x = cp.random.random(n, dtype=cp.float32)
    med, lo = gpu_time(lambda: x.sum())
    print(f"cupy sum 2^{k} f32: {med * 1e6:.1f} us (min {lo * 1e6:.1f} us)")
    tx = torch.rand(n, device="cuda")
    med, lo = gpu_time(lambda: tx.sum())
    print(f"torch sum 2^{k} f32: {med * 1e6:.1f} us (min {lo * 1e6:.1f} us)")
