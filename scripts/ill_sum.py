#!/usr/bin/env python3
"""Does the Accurate sum's compensation survive this driver's shader compiler? Writes the
primitives issue's ill-conditioned input (N values from U[0,1) and N/2 cancelling pairs of
+-1e8, shuffled: condition number about 2e8), sums it with `gpgpu reduce` in both modes, and
prints each mode's relative error against the exact sum (math.fsum). No NumPy needed.

    ill_sum.py GPGPU_BINARY WORKDIR [LOG2_N ...]      e.g. ill_sum.py .bin/gpgpu /tmp 20 24
"""
import json
import math
import os
import random
import struct
import subprocess
import sys

binary, work = sys.argv[1], sys.argv[2]
sizes = [int(s) for s in sys.argv[3:]] or [20]
for k in sizes:
    n = 1 << k
    rng = random.Random(k)
    # Rounded to f32 before anything sums them, so the exact sum is the sum of what the GPU reads.
    small = [struct.unpack("<f", struct.pack("<f", rng.random()))[0] for _ in range(n)]
    vals = small + [1e8, -1e8] * (n // 2)
    rng.shuffle(vals)
    path = os.path.join(work, f"ill_{k}.npy")
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d,), }" % len(vals)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode())
        f.write(struct.pack(f"<{len(vals)}f", *vals))
    exact = math.fsum(vals)
    cond = math.fsum(abs(v) for v in vals) / abs(exact)
    line = f"2^{k} small values + 2^{k - 1} pairs of +-1e8: condition number {cond:.2e}"
    for mode in ("fast", "accurate"):
        out = subprocess.run(
            [binary, "reduce", "--op", "sum", "--mode", mode, "--json", path],
            capture_output=True, text=True, check=True,
        )
        got = json.loads(out.stdout)["value"]
        line += f"; {mode} {got!r}, relative error {abs(got - exact) / abs(exact):.2e}"
    print(line + f"; exact {exact!r}", flush=True)
    os.remove(path)
