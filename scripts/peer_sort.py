"""Peers' figures on a CUDA GPU for sorting, histograms and a spatial hash build (CuPy and PyTorch).
Run it in the same call as the project's own sort bench and compare ratios.
Usage: python3 scripts/peer_sort.py [LOG2_SIZES]   e.g. 20,24,28 (default)"""
import sys
import numpy as np
import cupy as cp
import torch


def gpu_time(fn, reps=10):
    fn(); cp.cuda.Device().synchronize()
    s, e = cp.cuda.Event(), cp.cuda.Event(); ts = []
    for _ in range(reps):
        s.record(); fn(); e.record(); e.synchronize(); ts.append(cp.cuda.get_elapsed_time(s, e) / 1e3)
    return float(np.median(ts))


sizes = [int(k) for k in (sys.argv[1].split(",") if len(sys.argv) > 1 else ["20", "24", "28"])]
for k in sizes:
    n = 1 << k
    keys = cp.random.randint(0, 2**32, n, dtype=cp.int64).astype(cp.uint32)
    t = gpu_time(lambda: cp.sort(keys)); print(f"cupy.sort u32 2^{k}: {t*1e3:.3f} ms, {n/t/1e9:.2f} Gkeys/s")
    t = gpu_time(lambda: cp.argsort(keys)); print(f"cupy.argsort u32 2^{k}: {t*1e3:.3f} ms")
    f = cp.random.standard_normal(n, dtype=cp.float32)
    t = gpu_time(lambda: cp.sort(f)); print(f"cupy.sort f32 2^{k}: {t*1e3:.3f} ms")
    tk = torch.as_tensor(keys.astype(cp.int64)).to(torch.int32)
    t = gpu_time(lambda: torch.sort(tk)); print(f"torch.sort i32 (keys + indices) 2^{k}: {t*1e3:.3f} ms, {n/t/1e9:.2f} Gpairs/s")
    t = gpu_time(lambda: torch.sort(tk, stable=True)); print(f"torch.sort stable i32 2^{k}: {t*1e3:.3f} ms")
    b = keys & 255
    t = gpu_time(lambda: cp.bincount(b, minlength=256)); print(f"cupy.bincount 256 bins 2^{k}: {t*1e3:.3f} ms, {4*n/t/1e9:.0f} GB/s")
    t = gpu_time(lambda: cp.histogram(f, bins=256, range=(-4, 4))); print(f"cupy.histogram f32 256 bins 2^{k}: {t*1e3:.3f} ms")
    few = keys & 3
    t = gpu_time(lambda: cp.sort(few)); print(f"cupy.sort u32 4 distinct values 2^{k}: {t*1e3:.3f} ms")
    s = torch.sort(torch.as_tensor((keys >> 12).astype(cp.int64)))[0]
    t = gpu_time(lambda: torch.unique_consecutive(s, return_counts=True)); print(f"torch.unique_consecutive (run-length) 2^{k}: {t*1e3:.3f} ms")
    del keys, f, tk, b, few, s
for npts in (1 << 20, 1 << 22):
    p = torch.rand(npts, 3, device="cuda")
    cells = 128

    def hashbuild():
        c = (p * cells).int()
        key = (c[:, 2] * cells + c[:, 1]) * cells + c[:, 0]
        s, order = torch.sort(key)
        starts = torch.searchsorted(s, torch.arange(cells ** 3, device="cuda", dtype=s.dtype))
        return order, starts
    t = gpu_time(hashbuild); print(f"torch dense-grid hash build {npts} points, 128^3 cells: {t*1e3:.3f} ms")
