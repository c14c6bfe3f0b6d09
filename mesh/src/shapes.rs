//! Meshes made by code, for scenes and tests: nothing large is committed.
//!
//! Every shape is closed and outward-wound unless its doc says otherwise.

use glam::Vec3;

use crate::Mesh;

/// A sphere of `radius` about the origin: an icosahedron subdivided `level` times (20 * 4^level
/// triangles), its vertices pushed onto the sphere.
pub fn icosphere(radius: f32, level: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&v| Vec3::from(v).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut split = |a: u32, b: u32, p: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) * 0.5).normalize());
                p.len() as u32 - 1
            })
        };
        let mut g = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let (ab, bc, ca) = (
                split(a, b, &mut p),
                split(b, c, &mut p),
                split(c, a, &mut p),
            );
            g.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = g;
    }
    Mesh {
        name: "icosphere".into(),
        positions: p.iter().map(|v| (*v * radius).to_array()).collect(),
        triangles: f,
        uvs: None,
    }
}

/// An axis-aligned box about the origin with the given half extents: 8 vertices, 12 triangles.
pub fn cuboid(half: [f32; 3]) -> Mesh {
    let positions = (0..8)
        .map(|i| [0, 1, 2].map(|k| if i >> k & 1 == 1 { half[k] } else { -half[k] }))
        .collect();
    // Faces as quads of corner indices (bit k set = +half on axis k), wound outward.
    let quads = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        name: "cuboid".into(),
        positions,
        triangles,
        uvs: None,
    }
}

/// A (p, q) torus knot: a tube of `tube` radius swept along the knot on a torus of radii
/// `radius` and `radius / 2`, `segments` rings of `sides` vertices (2 * segments * sides
/// triangles). A shape no primitive collider stands for.
pub fn torus_knot(p: u32, q: u32, radius: f32, tube: f32, segments: u32, sides: u32) -> Mesh {
    let (segments, sides) = (segments.max(3), sides.max(3));
    let curve = |s: f32| {
        let (pt, qt) = (p as f32 * s, q as f32 * s);
        let r = radius * (1.0 + 0.5 * qt.cos()) / 1.5;
        Vec3::new(r * pt.cos(), r * pt.sin(), radius * 0.5 * qt.sin() / 1.5)
    };
    let mut positions = Vec::with_capacity((segments * sides) as usize);
    let tau = std::f32::consts::TAU;
    for i in 0..segments {
        let s = tau * i as f32 / segments as f32;
        let c = curve(s);
        let d = (curve(s + 1e-3) - curve(s - 1e-3)).normalize();
        let n = (curve(s + 1e-3) + curve(s - 1e-3) - 2.0 * c).normalize_or(Vec3::Z);
        let n = (n - d * n.dot(d)).normalize_or(d.any_orthonormal_vector());
        let b = d.cross(n);
        for j in 0..sides {
            let a = tau * j as f32 / sides as f32;
            positions.push((c + tube * (a.cos() * n + a.sin() * b)).to_array());
        }
    }
    let mut triangles = Vec::with_capacity(2 * positions.len());
    for i in 0..segments {
        for j in 0..sides {
            let v = |i: u32, j: u32| (i % segments) * sides + j % sides;
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            triangles.extend([[a, c, b], [a, d, c]]);
        }
    }
    Mesh {
        name: "torus-knot".into(),
        positions,
        triangles,
        uvs: None,
    }
}

/// A sphere of `radius` with its surface pushed out and in by `amplitude` times a smooth
/// pattern of `waves` bumps around it: an icosphere of `level` (about 100k triangles at 6).
pub fn displaced_sphere(radius: f32, amplitude: f32, waves: f32, level: u32) -> Mesh {
    let mut m = icosphere(1.0, level);
    for p in &mut m.positions {
        let v = Vec3::from(*p);
        let h = (waves * v.x).sin() * (waves * v.y).sin() * (waves * v.z).cos();
        *p = (v * (radius + amplitude * h)).to_array();
    }
    m.name = "displaced-sphere".into();
    m
}

/// A flat W x H grid of `nx` by `ny` vertices in the xy plane from the origin, two triangles a
/// cell (open: its border is the boundary), UVs from 0 to 1.
pub fn grid(nx: u32, ny: u32, width: f32, height: f32) -> Mesh {
    let (nx, ny) = (nx.max(2), ny.max(2));
    let mut positions = Vec::with_capacity((nx * ny) as usize);
    let mut uvs = Vec::with_capacity(positions.capacity());
    for y in 0..ny {
        for x in 0..nx {
            let (u, v) = (x as f32 / (nx - 1) as f32, y as f32 / (ny - 1) as f32);
            positions.push([u * width, v * height, 0.0]);
            uvs.push([u, v]);
        }
    }
    let mut triangles = Vec::with_capacity((2 * (nx - 1) * (ny - 1)) as usize);
    for y in 0..ny - 1 {
        for x in 0..nx - 1 {
            let i = y * nx + x;
            triangles.extend([[i, i + 1, i + nx + 1], [i, i + nx + 1, i + nx]]);
        }
    }
    Mesh {
        name: "grid".into(),
        positions,
        triangles,
        uvs: Some(uvs),
    }
}

/// A deterministic stream of numbers in `[0, 1)` (SplitMix64), so generated meshes are the same
/// on every machine without a dependency.
struct Jitter(u64);

impl Jitter {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The Delaunay triangulation of points in the xy plane, counter-clockwise seen from +z.
fn delaunay(name: &str, points: Vec<[f32; 2]>, uv: impl Fn([f32; 2]) -> [f32; 2]) -> Mesh {
    let pts: Vec<delaunator::Point> = points
        .iter()
        .map(|p| delaunator::Point {
            x: p[0] as f64,
            y: p[1] as f64,
        })
        .collect();
    let t = delaunator::triangulate(&pts);
    let triangles = t
        .triangles
        .chunks_exact(3)
        .map(|c| {
            let [a, b, c] = [c[0], c[1], c[2]].map(|i| i as u32);
            let [pa, pb, pc] = [a, b, c].map(|i| points[i as usize]);
            let cross = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
            if cross >= 0.0 { [a, b, c] } else { [a, c, b] }
        })
        .collect();
    Mesh {
        name: name.into(),
        positions: points.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        uvs: Some(points.iter().map(|&p| uv(p)).collect()),
        triangles,
    }
}

/// An irregular triangulation of the square `[0, side]^2` in the xy plane (open, normal +z):
/// the Delaunay triangulation of `n` points a side on the border and a jittered `n` x `n` grid
/// inside, warped so that the spacing grows by `grading` from the x = 0 and y = 0 sides to the
/// far ones (triangle areas then vary by about `grading^2`; 1 keeps them even). `seed` picks the
/// jitter. UVs from 0 to 1.
pub fn delaunay_square(side: f32, n: u32, grading: f32, seed: u64) -> Mesh {
    let n = n.max(2);
    let g = grading.max(1.0);
    // Warp of [0, 1] onto itself whose slope grows by g from 0 to 1.
    let warp = |s: f32| {
        if g <= 1.0 + 1e-6 {
            s
        } else {
            (g.powf(s) - 1.0) / (g - 1.0)
        }
    };
    let mut rng = Jitter(seed);
    let mut pts = Vec::new();
    let last = (n - 1) as f32;
    for y in 0..n {
        for x in 0..n {
            let border = x == 0 || y == 0 || x == n - 1 || y == n - 1;
            let (mut u, mut v) = (x as f32 / last, y as f32 / last);
            if !border {
                u += (rng.next() - 0.5) * 0.7 / last;
                v += (rng.next() - 0.5) * 0.7 / last;
            }
            pts.push([warp(u) * side, warp(v) * side]);
        }
    }
    delaunay("delaunay-square", pts, |p| [p[0] / side, p[1] / side])
}

/// An irregular triangulation of the disc of `radius` about the origin in the xy plane (open,
/// normal +z): `rings` rings of points, ring k of about `6 k` jittered points, the outer ring on
/// the circle, Delaunay-triangulated. UVs map the disc's square of bounds onto `[0, 1]^2`.
pub fn delaunay_disc(radius: f32, rings: u32, seed: u64) -> Mesh {
    let rings = rings.max(1);
    let mut rng = Jitter(seed);
    let mut pts = vec![[0.0, 0.0]];
    let tau = std::f32::consts::TAU;
    for k in 1..=rings {
        let count = 6 * k;
        let outer = k == rings;
        let phase = rng.next() * tau;
        for j in 0..count {
            let (mut r, mut a) = (
                k as f32 / rings as f32,
                phase + tau * j as f32 / count as f32,
            );
            if !outer {
                r += (rng.next() - 0.5) * 0.6 / rings as f32;
                a += (rng.next() - 0.5) * 0.6 * tau / count as f32;
            }
            pts.push([radius * r * a.cos(), radius * r * a.sin()]);
        }
    }
    delaunay("delaunay-disc", pts, |p| {
        [0.5 + 0.5 * p[0] / radius, 0.5 + 0.5 * p[1] / radius]
    })
}

/// An open tube (no caps) of `radius` about the y axis from y = 0 up to `height`: `rows` rings
/// of `around` vertices, ring 0 at the bottom, wound outward. UVs: u around (the seam is shared,
/// so u jumps from (around-1)/around back to 0), v up.
pub fn cylinder(radius: f32, height: f32, around: u32, rows: u32) -> Mesh {
    let (around, rows) = (around.max(3), rows.max(2));
    let tau = std::f32::consts::TAU;
    let mut positions = Vec::with_capacity((around * rows) as usize);
    let mut uvs = Vec::with_capacity(positions.capacity());
    for r in 0..rows {
        let v = r as f32 / (rows - 1) as f32;
        for j in 0..around {
            let u = j as f32 / around as f32;
            let a = tau * u;
            positions.push([radius * a.cos(), v * height, -radius * a.sin()]);
            uvs.push([u, v]);
        }
    }
    let mut triangles = Vec::with_capacity((2 * around * (rows - 1)) as usize);
    for r in 0..rows - 1 {
        for j in 0..around {
            let v = |r: u32, j: u32| r * around + j % around;
            let (a, b, c, d) = (v(r, j), v(r, j + 1), v(r + 1, j + 1), v(r + 1, j));
            triangles.extend([[a, b, c], [a, c, d]]);
        }
    }
    Mesh {
        name: "cylinder".into(),
        positions,
        triangles,
        uvs: Some(uvs),
    }
}
