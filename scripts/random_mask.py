#!/usr/bin/env python3
"""Writes a random uint8 NPY mask for `gpgpu edt` with no NumPy: zero elements (the seeds) with
probability P, one elsewhere.

    random_mask.py OUT.npy SHAPE P [SEED]     e.g. random_mask.py m.npy 4096,4096 0.001
"""
import random
import sys

out, shape, p = sys.argv[1], tuple(int(s) for s in sys.argv[2].split(",")), float(sys.argv[3])
rng = random.Random(int(sys.argv[4]) if len(sys.argv) > 4 else 1)
n = 1
for s in shape:
    n *= s
header = "{'descr': '|u1', 'fortran_order': False, 'shape': (%s), }" % (
    "".join(f"{s}, " for s in shape).rstrip(" ") if len(shape) > 1 else f"{shape[0]},"
)
header += " " * (63 - (10 + len(header)) % 64) + "\n"
data = bytearray(b"\x01") * n
# Geometric gaps between seeds: about n * p draws instead of n.
i = -1
while p > 0:
    i += 1 + int(rng.expovariate(p)) if p < 1 else 1
    if i >= n:
        break
    data[i] = 0
with open(out, "wb") as f:
    f.write(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + data)
