"""A (2,3) torus knot tube as OBJ: SEGMENTS x SIDES x 2 triangles, closed (wound inward; the
loader turns it).  python3 scripts/knot_obj.py SEGMENTS SIDES OUT.obj

For timing `gpgpu sdf` on meshes of a known size where only NumPy is at hand (the device's
`sdf-cube` job): 1000 x 50 gives 100k triangles, 5000 x 100 one million."""
import sys, numpy as np
seg, sides, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
t = np.linspace(0, 2*np.pi, seg, endpoint=False)
p, q, R, r = 2, 3, 1.0, 0.2
def c(t):
    return np.stack([(R + 0.5*np.cos(q*t))*np.cos(p*t), (R + 0.5*np.cos(q*t))*np.sin(p*t), 0.5*np.sin(q*t)], -1)
C = c(t); T = c(t + 1e-4) - C; T /= np.linalg.norm(T, axis=1, keepdims=True)
N = np.cross(T, [0, 0, 1.0]); N /= np.linalg.norm(N, axis=1, keepdims=True); B = np.cross(T, N)
a = np.linspace(0, 2*np.pi, sides, endpoint=False)
V = C[:, None, :] + r*(np.cos(a)[None, :, None]*N[:, None, :] + np.sin(a)[None, :, None]*B[:, None, :])
i = np.arange(seg)[:, None]; j = np.arange(sides)[None, :]
v00 = i*sides + j; v10 = ((i+1) % seg)*sides + j; v01 = i*sides + (j+1) % sides; v11 = ((i+1) % seg)*sides + (j+1) % sides
F = np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]) + 1
with open(out, 'w') as f:
    f.write(''.join('v %.6f %.6f %.6f\n' % tuple(v) for v in V.reshape(-1, 3)))
    f.write(''.join('f %d %d %d\n' % tuple(x) for x in F))
