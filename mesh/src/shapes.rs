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
