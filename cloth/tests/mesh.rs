//! The mesh cloth on the CPU twin: free fall, pins, the grid path against the mesh path, long
//! runs, irregular meshes, resolution independence of a material, and bad meshes.

use cloth::mesh::model::{Constraints, Edge};
use cloth::mesh::{MeshCloth, MeshCpuSolver, MeshScene, MeshSolver, frame_mesh};
use cloth::{CpuSolver, Scene, Solver};

fn scene(src: &str) -> MeshScene {
    MeshScene::from_toml_named(src, "<test>", None).unwrap()
}

fn run(s: &MeshScene, frames: u32) -> MeshCpuSolver {
    let mut solver = MeshCpuSolver::new(s).unwrap();
    for _ in 0..frames {
        solver.step_frame().unwrap();
    }
    solver
}

/// A free cloth falls by g t^2 / 2 exactly (the second-order start) and keeps its shape, with
/// either solver and with bending on.
#[test]
fn free_fall_by_g_t2_over_2_keeps_the_shape() {
    for method in ["colored", "jacobi"] {
        let s = scene(&format!(
            r#"
            [cloth]
            builtin = {{ shape = "disc", size = 0.5, resolution = 6 }}
            rotate = [-90, 0, 0]
            translate = [0, 10, 0]
            [physics]
            damping = 0.0
            [solver]
            method = "{method}"
            substeps = 4
            "#
        ));
        let frames = 30;
        let solver = run(&s, frames);
        let c = solver.cloth();
        let t = frames as f64 * s.solver.dt;
        let drop = 0.5 * 9.81 * t * t;
        let r0 = MeshCloth::build(&s).unwrap();
        for i in 0..c.len() {
            let (a, b) = (c.world(i), r0.world(i));
            assert!(
                (b[1] - a[1] - drop).abs() < 2e-4,
                "{method}: {} vs {drop}",
                b[1] - a[1]
            );
            assert!((a[0] - b[0]).abs() < 1e-5 && (a[2] - b[2]).abs() < 1e-5);
        }
        let m = cloth::mesh::metrics::measure(c, frames as u64, t);
        assert!(m.max_strain < 1e-4 && m.max_bend < 1e-3, "{method}: {m:?}");
    }
}

fn hanging_sheet(method: &str, extra: &str) -> MeshScene {
    scene(&format!(
        r#"
        [cloth]
        builtin = {{ shape = "square", size = 0.6, resolution = 9, seed = 3 }}
        [material]
        density = 0.2
        stretch_stiffness = 500.0
        bending_stiffness = 1e-5
        [solver]
        method = "{method}"
        substeps = 8
        iterations = 2
        [[pins]]
        box = {{ min = [-1, 0.599, -1], max = [1, 1, 1] }}
        {extra}
        "#
    ))
}

/// Pinned vertices stay exactly where the pin puts them: at rest, and on a moving path.
#[test]
fn pins_hold_their_vertices_at_rest_and_on_their_path() {
    for method in ["colored", "jacobi"] {
        let s = hanging_sheet(
            method,
            r#"
            [[pins]]
            vertices = [0]
            path = [{ t = 0.0, offset = [0, 0, 0] }, { t = 1.0, offset = [0.2, 0.1, 0] }]
            "#,
        );
        let solver = run(&s, 30);
        let c = solver.cloth();
        let rest = MeshCloth::build(&s).unwrap();
        let top: Vec<usize> = (0..c.len()).filter(|&i| c.pin_group[i] == 0).collect();
        assert!(top.len() >= 9, "{}", top.len());
        for &i in &top {
            assert_eq!(c.pos[i][..3], rest.pos[i][..3], "{method}: vertex {i}");
        }
        let v0 = c.topology.source[0] as usize;
        assert_eq!(c.pin_group[v0], 1);
        let t = 0.5f32;
        for k in 0..3 {
            let want = rest.pos[v0][k] + [0.2 * t, 0.1 * t, 0.0][k];
            assert!(
                (c.pos[v0][k] - want).abs() < 1e-6,
                "{method}: {:?}",
                c.pos[v0]
            );
        }
        let m = cloth::mesh::metrics::measure(c, 30, 0.5);
        assert!(m.max_strain < 0.2, "{m:?}");
    }
}

/// The triangulated grid through the mesh path is the grid cloth: with the constraints both
/// have (the structural edges, XPBD, Jacobi), the same masses and pins, they agree to rounding.
#[test]
fn mesh_path_and_grid_path_agree_on_the_grid() {
    let (w, h, dx) = (7u32, 5u32, 0.05f32);
    let compliance = 1e-4f32;
    let mut g = Scene::minimal(w, h);
    g.cloth.plane = cloth::scene::Plane::Vertical;
    g.cloth.spacing = dx;
    g.constraints.structural.compliance = Some(compliance);
    g.constraints.shear.stiffness = 0.0;
    g.constraints.bending.stiffness = 0.0;
    g.solver.method = cloth::SolverMethod::Jacobi;
    g.solver.substeps = 4;
    g.solver.iterations = 3;
    g.pins = vec![cloth::scene::PinSpec {
        select: cloth::scene::PinSelect::TopCorners,
        particles: vec![],
        span: None,
        release_time: None,
        path: vec![],
    }];
    let (gw, gh) = ((w - 1) as f32 * dx, (h - 1) as f32 * dx);
    let s = scene(&format!(
        r#"
        [cloth]
        builtin = {{ shape = "grid", size = {gw}, height = {gh}, resolution = {w} }}
        rotate = [180, 0, 0]
        translate = [{}, {}, 0]
        [material]
        bending = "none"
        [solver]
        method = "jacobi"
        substeps = 4
        iterations = 3
        [[pins]]
        vertices = [0, {}]
        "#,
        -gw / 2.0,
        gh / 2.0,
        w - 1
    ));
    let mut m = MeshCloth::build(&s).unwrap();
    assert_eq!(m.len(), (w * h) as usize);
    // The grid cloth's constraints: the axis-aligned edges (the mesh also has one diagonal a
    // cell), its compliance, and its equal masses.
    let edges: Vec<Edge> = m
        .constraints
        .edges
        .iter()
        .filter(|e| {
            let (a, b) = (m.rest[e.i as usize], m.rest[e.j as usize]);
            (a[0] - b[0]).abs() < 1e-6 || (a[1] - b[1]).abs() < 1e-6
        })
        .map(|e| Edge { compliance, ..*e })
        .collect();
    assert_eq!(edges.len() as u32, (w - 1) * h + w * (h - 1));
    m.constraints = Constraints::new(m.len(), edges, vec![]);
    let inv_mass = (w * h) as f32 / g.cloth.mass;
    for k in 0..m.len() {
        m.rest[k][3] = inv_mass;
        m.pos[k][3] = inv_mass;
    }
    let mut grid = CpuSolver::new(&g).unwrap();
    let mut mesh = MeshCpuSolver::from_cloth(m);
    let mut out = Vec::new();
    let frames = 30;
    grid.step_frames(frames, &mut out).unwrap();
    for _ in 0..frames {
        mesh.step_frame().unwrap();
    }
    let a = grid.positions_world();
    let c = mesh.cloth();
    // Grid particle y * W + x is file vertex y * W + x of the grid mesh.
    let particle = |i: usize| c.topology.source[i] as usize;
    let mut max = 0.0f64;
    for (i, p) in a.iter().enumerate() {
        let q = c.world(particle(i));
        max = max.max((0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max));
    }
    // It sagged between the pins: a real comparison, not of two resting sheets.
    let rest = MeshCloth::build(&s).unwrap();
    let moved = (0..a.len())
        .map(|i| (a[i][1] - rest.world(particle(i))[1]).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.01, "moved {moved}");
    assert!(max < 1e-5, "grid and mesh differ by {max} m");
}

/// No NaN over a long run with collisions and pins (2,000 steps; 100,000 with
/// MESH_CLOTH_LONG=1).
#[test]
fn long_run_stays_finite() {
    let steps: u64 = if std::env::var_os("MESH_CLOTH_LONG").is_some() {
        100_000
    } else {
        2_000
    };
    let s = scene(
        r#"
        [cloth]
        builtin = { shape = "disc", size = 0.4, resolution = 5, seed = 9 }
        rotate = [-90, 0, 0]
        translate = [0, 0.6, 0]
        [solver]
        substeps = 10
        [[colliders]]
        shape = "sphere"
        center = [0, 0.3, 0]
        radius = 0.2
        [[colliders]]
        shape = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        [[pins]]
        vertices = [0]
        release_time = 0.5
        "#,
    );
    let frames = steps / s.solver.substeps as u64;
    let mut solver = MeshCpuSolver::new(&s).unwrap();
    let mut last = None;
    for _ in 0..frames {
        last = Some(solver.step_frame().unwrap());
    }
    let m = last.unwrap();
    assert!(m.kinetic_energy.is_finite() && m.min_y > -1e-3, "{m:?}");
}

/// An irregular Delaunay mesh (interior valence 3 to 9) with triangle areas varying 100x swings
/// stably.
#[test]
fn irregular_mesh_with_graded_areas_hangs_stably() {
    let m = mesh::shapes::delaunay_square(0.6, 12, 10.0, 5);
    let areas: Vec<f32> = m
        .triangles
        .iter()
        .map(|t| mesh::triangle_area(m.corners(t)))
        .collect();
    let ratio =
        areas.iter().cloned().fold(0.0, f32::max) / areas.iter().cloned().fold(f32::MAX, f32::min);
    let mut valence = vec![std::collections::BTreeSet::new(); m.positions.len()];
    for t in &m.triangles {
        for k in 0..3 {
            valence[t[k] as usize].insert(t[(k + 1) % 3]);
            valence[t[k] as usize].insert(t[(k + 2) % 3]);
        }
    }
    let (vmin, vmax) = (
        valence.iter().map(|v| v.len()).min().unwrap(),
        valence.iter().map(|v| v.len()).max().unwrap(),
    );
    assert!(ratio >= 100.0, "areas vary {ratio}x");
    assert!(
        vmin >= 2 && (7..=12).contains(&vmax),
        "valence {vmin}..{vmax}"
    );
    // The interior vertices (off the border) have 3 or more neighbours.
    let mut border = vec![false; m.positions.len()];
    for (i, p) in m.positions.iter().enumerate() {
        border[i] = p
            .iter()
            .take(2)
            .any(|&c| c.abs() < 1e-6 || (c - 0.6).abs() < 1e-6);
    }
    let inner = (0..valence.len())
        .filter(|&i| !border[i])
        .map(|i| valence[i].len());
    assert!(inner.clone().min().unwrap() >= 3);
    let s = scene(
        r#"
        [cloth]
        builtin = { shape = "square", size = 0.6, resolution = 12, grading = 10.0, seed = 5 }
        rotate = [-90, 0, 0]
        [material]
        stretch_stiffness = 500.0
        [solver]
        method = "colored"
        substeps = 10
        iterations = 2
        [[pins]]
        box = { min = [-1, -1, -0.001], max = [1, 1, 0.001] }
        "#,
    );
    // Held along one side of a horizontal sheet, it swings down and folds at the hinges.
    let solver = run(&s, 90);
    let m = cloth::mesh::metrics::measure(solver.cloth(), 90, 1.5);
    assert!(
        m.max_strain < 0.15 && m.min_y < -0.2 && m.max_bend > 0.05,
        "{m:?}"
    );
}

/// The same material sags alike at two resolutions: a 1 m square hammock held along two
/// opposite sides, 8 and 32 cells across (16x the triangles), comes to rest with its centre
/// lower by amounts within 2% of each other, and within 10% of a cable's sag
/// `(3 q / (64 Yx))^(1/3) L` (q = density g; Yx = 5 Y / 12, the stiffness of the grid
/// triangulation's edge network under a stretch along x, Y the stretch stiffness).
#[test]
fn sag_of_a_hanging_sheet_does_not_depend_on_the_resolution() {
    let sag = |res: u32| {
        let s = scene(&format!(
            r#"
            [cloth]
            builtin = {{ shape = "grid", size = 1.0, resolution = {res} }}
            rotate = [-90, 0, 0]
            [material]
            density = 0.2
            stretch_stiffness = 20.0
            bending_stiffness = 1e-7
            [solver]
            method = "colored"
            substeps = 20
            [physics]
            damping = 3.0
            [[pins]]
            box = {{ min = [-0.001, -1, -2], max = [0.001, 1, 2] }}
            [[pins]]
            box = {{ min = [0.999, -1, -2], max = [1.001, 1, 2] }}
            "#
        ));
        let solver = run(&s, 240);
        let c = solver.cloth();
        let m = cloth::mesh::metrics::measure(c, 240, 4.0);
        assert!(m.max_speed < 0.02, "not at rest: {m:?}");
        let centre = c.world(c.topology.source[(res * res / 2) as usize] as usize);
        -centre[1]
    };
    let (coarse, fine) = (sag(9), sag(33));
    let estimate = (3.0 * 0.2 * 9.81 / (64.0 * 20.0 * 5.0 / 12.0f64)).cbrt();
    assert!(
        (coarse - fine).abs() < 0.02 * fine,
        "coarse {coarse} m, fine {fine} m"
    );
    assert!(
        (fine - estimate).abs() < 0.1 * estimate,
        "fine {fine} m, estimate {estimate} m"
    );
}

/// A wheel of 12 spokes (a vertex of valence 12) whose rings grow 1.5x apart (triangle areas
/// varying over 100x), from a file, held at one rim point: it swings stably on both solvers.
#[test]
fn a_vertex_of_valence_12_and_areas_varying_100x_swing_stably() {
    let d = tmp("wheel");
    let (spokes, rings) = (12usize, 8usize);
    let mut obj = String::from("v 0 0 0\n");
    for k in 1..=rings {
        let r = 0.02 * 1.5f64.powi(k as i32 - 1);
        for j in 0..spokes {
            let a = std::f64::consts::TAU * (j as f64 + 0.5 * (k % 2) as f64) / spokes as f64;
            obj.push_str(&format!("v {} 0 {}\n", r * a.cos(), -r * a.sin()));
        }
    }
    let v = |k: usize, j: usize| 2 + (k - 1) * spokes + j % spokes;
    for j in 0..spokes {
        obj.push_str(&format!("f 1 {} {}\n", v(1, j), v(1, j + 1)));
    }
    for k in 1..rings {
        for j in 0..spokes {
            let (a, b) = (v(k, j), v(k, j + 1));
            let (c, e) = (v(k + 1, j), v(k + 1, j + 1));
            obj.push_str(&format!("f {a} {c} {e}\nf {a} {e} {b}\n"));
        }
    }
    write(&d, "wheel.obj", &obj);
    for method in ["colored", "jacobi"] {
        let s = MeshScene::from_toml_named(
            &format!(
                "[cloth]\nmesh = \"wheel.obj\"\ntranslate = [0, 1, 0]\n[solver]\nmethod = \"{method}\"\n\
                 substeps = 10\niterations = 2\n[[pins]]\nvertices = [{}]\n",
                v(rings, 0) - 1
            ),
            "<test>",
            Some(d.clone()),
        )
        .unwrap();
        let c = MeshCloth::build(&s).unwrap();
        let centre = c.topology.source[0] as usize;
        assert_eq!(
            c.constraints.edge_adj_start[centre + 1] - c.constraints.edge_adj_start[centre],
            12
        );
        let areas: Vec<f64> = c
            .triangles
            .iter()
            .map(|t| {
                let [a, b, e] = t.map(|i| glam::Vec3::from_slice(&c.rest[i as usize][..3]));
                0.5 * (b - a).cross(e - a).length() as f64
            })
            .collect();
        let ratio = areas.iter().cloned().fold(0.0, f64::max)
            / areas.iter().cloned().fold(f64::MAX, f64::min);
        assert!(ratio > 100.0, "{ratio}");
        let solver = run(&s, 60);
        let m = cloth::mesh::metrics::measure(solver.cloth(), 60, 1.0);
        // Stable: no more kinetic energy than the fall released (all the mass dropped as far
        // as the lowest particle), and stretched by less than half even at the one-point pin.
        let mass: f64 = c.mass.iter().map(|&m| m as f64).sum();
        assert!(
            m.kinetic_energy < mass * 9.81 * (1.0 - m.min_y),
            "{method}: {m:?}"
        );
        assert!(m.max_strain < 0.5 && m.min_y < 0.8, "{method}: {m:?}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// Every colour is a set of constraints no two of which share a particle, and the Jacobi
/// adjacency lists every constraint at each of its particles.
#[test]
fn colours_are_independent_and_adjacency_is_complete() {
    let s = scene(
        r#"
        [cloth]
        builtin = { shape = "disc", size = 0.5, resolution = 8 }
        "#,
    );
    let c = MeshCloth::build(&s).unwrap().constraints;
    assert!(
        c.edge_colours.len() >= 6 && c.bend_colours.len() >= 6,
        "{} {}",
        c.edge_colours.len(),
        c.bend_colours.len()
    );
    for r in &c.edge_colours {
        let mut seen = std::collections::HashSet::new();
        for e in &c.edges[r[0] as usize..(r[0] + r[1]) as usize] {
            assert!(seen.insert(e.i) && seen.insert(e.j));
        }
    }
    for r in &c.bend_colours {
        let mut seen = std::collections::HashSet::new();
        for b in &c.bends[r[0] as usize..(r[0] + r[1]) as usize] {
            for v in b.v {
                assert!(seen.insert(v));
            }
        }
    }
    assert_eq!(c.edge_adj.len(), 2 * c.edges.len());
    assert_eq!(c.bend_adj.len(), 4 * c.bends.len());
    // Every interior edge of the disc is a hinge: E = interior + boundary, interior = bends.
    let boundary = 6 * 8;
    assert_eq!(c.bends.len(), c.edges.len() - boundary);
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mesh-cloth-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A file's seams are welded for the simulation and split again on output: the written frame
/// has the file's vertices, faces and UVs, both sides of the seam at one place.
#[test]
fn output_keeps_the_file_topology_across_a_welded_seam() {
    let d = tmp("seam");
    // Two quads side by side; the middle column is written twice with different UVs.
    write(
        &d,
        "seam.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         f 1/1 2/2 3/3 4/4\nf 5/5 6/6 7/7 8/8\n",
    );
    let s = MeshScene::from_toml_named(
        "[cloth]\nmesh = \"seam.obj\"\n[[pins]]\nvertices = [3, 6]\n",
        "<test>",
        Some(d.clone()),
    )
    .unwrap();
    let mut solver = MeshCpuSolver::new(&s).unwrap();
    assert_eq!(solver.cloth().len(), 6);
    assert_eq!(solver.cloth().repair.welded, 2);
    for _ in 0..10 {
        solver.step_frame().unwrap();
    }
    let out = frame_mesh(solver.sync().unwrap());
    assert_eq!(out.positions.len(), 8);
    assert_eq!(out.triangles.len(), 4);
    assert_eq!(out.uvs.len(), 8);
    assert_eq!(out.positions[1], out.positions[4]);
    assert_eq!(out.positions[2], out.positions[7]);
    assert!(
        out.positions[1][1] < -1e-3,
        "the free corner fell: {:?}",
        out.positions[1]
    );
    let path = d.join("frame.obj");
    out.write_obj(&path, cloth::Overwrite::Replace).unwrap();
    let back = mesh::load(&path).unwrap();
    assert_eq!(back.meshes[0].positions.len(), 8);
    assert_eq!(back.meshes[0].triangles.len(), 4);
    std::fs::remove_dir_all(&d).ok();
}

/// Bad meshes and bad pins are clear errors, never a panic.
#[test]
fn bad_meshes_and_pins_are_clear_errors() {
    let d = tmp("bad");
    let build = |toml: &str| {
        MeshScene::from_toml_named(toml, "<test>", Some(d.clone()))
            .and_then(|s| MeshCloth::build(&s))
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    // Three triangles on one edge.
    write(
        &d,
        "fin.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    );
    let e = build("[cloth]\nmesh = \"fin.obj\"\n");
    assert!(
        e.contains("non-manifold") && e.contains("file vertices 0 and 1"),
        "{e}"
    );
    write(&d, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    let e = build("[cloth]\nmesh = \"nan.obj\"\n");
    assert!(e.contains("finite"), "{e}");
    write(&d, "empty.obj", "\n");
    assert!(build("[cloth]\nmesh = \"empty.obj\"\n").contains("empty"));
    assert!(build("[cloth]\nmesh = \"missing.obj\"\n").contains("missing.obj"));
    write(&d, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write(
        &d,
        "lone.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n5 5 5\n3 0 1 2\n",
    );
    let e = build("[cloth]\nmesh = \"tri.obj\"\n[[pins]]\nvertices = [7]\n");
    assert!(e.contains("vertex 7"), "{e}");
    let e = build("[cloth]\nmesh = \"lone.ply\"\n[[pins]]\nvertices = [3]\n");
    assert!(e.contains("no particle"), "{e}");
    let e = build(
        "[cloth]\nmesh = \"tri.obj\"\n[[pins]]\nsphere = { center = [9, 9, 9], radius = 0.1 }\n",
    );
    assert!(e.contains("holds no vertex"), "{e}");
    let e = build("[cloth]\nmesh = \"tri.obj\"\n[material]\ndensity = -1\n");
    assert!(e.contains("material.density"), "{e}");
    let e = build("[cloth]\nmesh = \"tri.obj\"\nwidth = 3\n");
    assert!(e.contains("line 3"), "{e}");
    let e = build(
        "[cloth]\nmesh = \"tri.obj\"\nbuiltin = { shape = \"disc\", size = 1, resolution = 3 }\n",
    );
    assert!(e.contains("exactly one"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

/// The built-in scenes build, and the tablecloth lands on its table.
#[test]
fn builtin_tablecloth_drapes_over_the_table() {
    assert!(MeshScene::builtin("nope").is_none());
    let mut s = MeshScene::builtin("tablecloth").unwrap().unwrap();
    s.cloth.builtin.as_mut().unwrap().resolution = 8;
    let solver = run(&s, 60);
    let c = solver.cloth();
    // The middle rests on the table top (0.75 m), the rim hangs lower.
    let centre = c.world(c.topology.source[0] as usize);
    assert!((centre[1] - 0.755).abs() < 0.01, "{centre:?}");
    let m = cloth::mesh::metrics::measure(c, 60, 1.0);
    assert!(m.min_y < 0.6 && m.max_penetration < 0.01, "{m:?}");
}
