//! Welding and repair: counts of what was done, the map back to the input's vertices, and the
//! generated shapes' topology.

use mesh::clean::{RepairOptions, Weld};
use mesh::{Mesh, repair, shapes};

fn euler(m: &Mesh) -> i64 {
    let mut edges: Vec<(u32, u32)> = m
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    m.positions.len() as i64 - edges.len() as i64 + m.triangles.len() as i64
}

/// The signed volume (positive for an outward-wound closed mesh).
fn volume(m: &Mesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = m.corners(t).map(|v| v.as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[test]
fn a_triangle_soup_welds_to_a_closed_cube() {
    // A cube's 12 triangles, each with its own three corners, jittered below the tolerance.
    let c = shapes::cuboid([0.5, 0.5, 0.5]);
    let mut soup = Mesh {
        name: "soup".into(),
        ..Mesh::default()
    };
    for (k, t) in c.triangles.iter().enumerate() {
        let base = soup.positions.len() as u32;
        for (j, &v) in t.iter().enumerate() {
            let e = 1e-8 * ((k * 3 + j) % 5) as f32;
            let p = c.positions[v as usize];
            soup.positions.push([p[0] + e, p[1] - e, p[2]]);
        }
        soup.triangles.push([base, base + 1, base + 2]);
    }
    let r = repair(&soup, &RepairOptions::default()).unwrap();
    assert_eq!(r.mesh.positions.len(), 8);
    assert_eq!(r.welded, 36 - 8);
    assert_eq!((r.boundary_edges, r.non_manifold_edges), (0, 0));
    assert_eq!(euler(&r.mesh), 2);
    for (i, &s) in r.source.iter().enumerate() {
        let (a, b) = (soup.positions[i], r.mesh.positions[s as usize]);
        let d: f32 = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>().sqrt();
        assert!(d <= r.weld_tolerance, "vertex {i} moved {d}");
    }
    // Without welding the soup stays 12 separate triangles.
    let r = repair(&soup, &RepairOptions { weld: Weld::Off }).unwrap();
    assert_eq!(
        (r.mesh.positions.len(), r.boundary_edges, r.welded),
        (36, 36, 0)
    );
}

#[test]
fn degenerate_duplicate_isolated_and_non_manifold_are_counted() {
    let m = Mesh {
        name: "bad".into(),
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0], // collinear with 0 and 1
            [9.0, 9.0, 9.0], // unused
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ],
        triangles: vec![
            [0, 1, 2],
            [2, 1, 0], // the same vertices, other winding
            [0, 1, 3], // no area
            [0, 0, 2], // a repeated corner
            [0, 1, 5], // edge 0-1 now has three triangles
            [0, 1, 6], // and four
        ],
        uvs: None,
    };
    let r = repair(&m, &RepairOptions { weld: Weld::Off }).unwrap();
    assert_eq!(r.degenerate, 2);
    assert_eq!(r.duplicate, 1);
    assert_eq!(
        r.isolated, 2,
        "vertex 3 (only in a dropped triangle) and vertex 4"
    );
    assert_eq!(r.non_manifold_edges, 1);
    assert_eq!(r.mesh.triangles.len(), 3);
    assert_eq!(r.source[4], u32::MAX);
    assert_eq!(r.source_triangles, vec![0, 4, 5]);
    assert!(r.summary().contains("2 degenerate"));
}

#[test]
fn nothing_left_is_an_error_and_nan_is_named() {
    let flat = Mesh {
        name: "line".into(),
        positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        triangles: vec![[0, 1, 2]],
        uvs: None,
    };
    let e = repair(&flat, &RepairOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no triangles"), "{e}");
    let mut nan = flat.clone();
    nan.positions[1][2] = f32::NAN;
    let e = repair(&nan, &RepairOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 1") && e.contains("finite"), "{e}");
    let mut out_of_range = flat;
    out_of_range.triangles[0][2] = 3;
    let e = out_of_range.validate().unwrap_err().to_string();
    assert!(e.contains("triangle 0") && e.contains("3 vertices"), "{e}");
}

#[test]
fn uv_seams_weld_positions_and_keep_the_map() {
    // Two triangles sharing an edge whose vertices carry different UVs on each side.
    let m = Mesh {
        name: "seam".into(),
        positions: vec![
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [3, 5, 4]],
        uvs: Some(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [0.0, 0.5],
            [1.0, 1.0],
        ]),
    };
    let r = repair(&m, &RepairOptions::default()).unwrap();
    assert_eq!(r.welded, 2);
    assert_eq!(r.mesh.positions.len(), 4);
    assert_eq!(r.boundary_edges, 4);
    assert!(
        r.mesh.uvs.is_none(),
        "a weld across a UV seam keeps the UVs with the input"
    );
    assert_eq!(r.source[3], r.source[1]);
}

#[test]
fn generated_shapes_are_closed_and_outward() {
    for (m, chi) in [
        (shapes::icosphere(1.0, 3), 2),
        (shapes::cuboid([1.0, 2.0, 3.0]), 2),
        (shapes::displaced_sphere(1.0, 0.1, 7.0, 3), 2),
        (shapes::torus_knot(2, 3, 1.0, 0.2, 96, 12), 0),
    ] {
        let r = repair(&m, &RepairOptions { weld: Weld::Off }).unwrap();
        assert_eq!(
            (
                r.boundary_edges,
                r.non_manifold_edges,
                r.degenerate,
                r.duplicate
            ),
            (0, 0, 0, 0),
            "{}",
            m.name
        );
        assert_eq!(euler(&m), chi, "{}", m.name);
        assert!(volume(&m) > 0.0, "{} is wound inward", m.name);
    }
    let s = shapes::icosphere(2.0, 4);
    let v = volume(&s);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    assert!((v - exact).abs() / exact < 0.01, "{v} against {exact}");
    let g = shapes::grid(5, 4, 2.0, 1.0);
    assert_eq!(g.triangles.len(), 24);
    assert_eq!(euler(&g), 1);
}

#[test]
fn a_million_vertex_weld_is_linear() {
    // 2^20 vertices of a 1024^2 grid, each repeated once with a small offset: half weld away.
    let n = 1024u32;
    let g = shapes::grid(n, n, 1.0, 1.0);
    let mut m = g.clone();
    let off = g.positions.len() as u32;
    m.positions
        .extend(g.positions.iter().map(|p| [p[0] + 1e-9, p[1], p[2]]));
    m.triangles
        .extend(g.triangles.iter().map(|t| t.map(|v| v + off)));
    m.uvs = None;
    let r = repair(&m, &RepairOptions::default()).unwrap();
    assert_eq!(r.mesh.positions.len(), g.positions.len());
    assert_eq!(r.duplicate, g.triangles.len());
}

/// The generated cloth meshes are clean open surfaces: valid, nothing for repair to weld or
/// drop, no non-manifold edge, the expected border, and wound the way their docs say.
#[test]
fn generated_cloth_meshes_are_clean_and_wound_as_documented() {
    use mesh::shapes::{cylinder, delaunay_disc, delaunay_square};
    let normal = |m: &mesh::Mesh, t: &[u32; 3]| {
        let [a, b, c] = m.corners(t);
        (b - a).cross(c - a)
    };
    for (m, border) in [
        (delaunay_square(1.0, 9, 1.0, 1), 4 * 8),
        (delaunay_square(1.0, 12, 10.0, 5), 4 * 11),
        (delaunay_disc(0.5, 6, 3), 6 * 6),
        (cylinder(0.3, 1.0, 16, 5), 2 * 16),
    ] {
        let r = mesh::repair(&m, &mesh::RepairOptions::default()).unwrap();
        assert_eq!(
            (
                r.welded,
                r.degenerate,
                r.duplicate,
                r.isolated,
                r.non_manifold_edges
            ),
            (0, 0, 0, 0, 0),
            "{}",
            m.name
        );
        assert_eq!(r.boundary_edges, border, "{}", m.name);
        assert_eq!(m.uvs.as_ref().map(|u| u.len()), Some(m.positions.len()));
        for t in &m.triangles {
            let n = normal(&m, t);
            if m.name == "cylinder" {
                let c = m.corners(t).iter().fold(glam::Vec3::ZERO, |s, &p| s + p) / 3.0;
                assert!(n.dot(glam::Vec3::new(c.x, 0.0, c.z)) > 0.0, "inward");
            } else {
                assert!(n.z > 0.0, "{}: a triangle faces -z", m.name);
            }
        }
    }
    // The disc is round and the square's grading spreads its areas.
    let d = delaunay_disc(0.5, 6, 3);
    assert!((d.area() - std::f64::consts::PI * 0.25).abs() < 0.02);
    let s = delaunay_square(1.0, 12, 10.0, 5);
    let a: Vec<f32> = s
        .triangles
        .iter()
        .map(|t| mesh::triangle_area(s.corners(t)))
        .collect();
    let (lo, hi) = a
        .iter()
        .fold((f32::MAX, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(
        hi / lo > 100.0 && (s.area() - 1.0).abs() < 1e-4,
        "{lo} {hi}"
    );
}
