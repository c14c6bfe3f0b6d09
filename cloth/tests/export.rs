//! Mesh and stats export: content, world coordinates, torn triangles, atomic writes.

use std::path::PathBuf;

use cloth::model::{GpuCollider, SimParams};
use cloth::scene::{Plane, Scene};
use cloth::{CpuSolver, FrameMetrics, Mesh, MeshFormat, Overwrite, StatsWriter, write_stats_csv};

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloth-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn leftovers(dir: &PathBuf) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect()
}

#[test]
fn gpu_structs_have_the_documented_sizes() {
    assert_eq!(std::mem::size_of::<SimParams>(), 208);
    assert_eq!(std::mem::size_of::<GpuCollider>(), 192);
    assert_eq!(std::mem::size_of::<SimParams>() % 16, 0);
}

#[test]
fn obj_has_world_positions_normals_uvs_and_grid_triangles() {
    let mut scene = Scene::minimal(4, 3);
    scene.cloth.spacing = 0.5;
    scene.cloth.plane = Plane::Horizontal;
    scene.cloth.origin = [10000.25, -3.5, 10000.125];
    let solver = CpuSolver::new(&scene).unwrap();
    let mesh = Mesh::from_cloth(solver.cloth());
    assert_eq!(mesh.positions.len(), 12);
    assert_eq!(mesh.triangles.len(), 2 * 3 * 2);
    // World = origin + local, in f64: the first particle is at origin - (0.75, 0, 0.5) exactly.
    assert_eq!(mesh.positions[0], [10000.25 - 0.75, -3.5, 10000.125 - 0.5]);
    assert_eq!(mesh.uvs[0], [0.0, 0.0]);
    assert_eq!(mesh.uvs[11], [1.0, 1.0]);
    // Triangles (00, 10, 11) wind so the normal of a horizontal sheet is -y.
    for n in &mesh.normals {
        assert!((n[1] + 1.0).abs() < 1e-6, "{n:?}");
    }

    let dir = tmp_dir("obj");
    let path = dir.join("frame.obj");
    mesh.write(&path, MeshFormat::Obj, Overwrite::Replace)
        .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let count = |p: &str| text.lines().filter(|l| l.starts_with(p)).count();
    assert_eq!(
        (count("v "), count("vt "), count("vn "), count("f ")),
        (12, 12, 12, 12)
    );
    let first: Vec<f64> = text
        .lines()
        .find(|l| l.starts_with("v "))
        .unwrap()
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first, vec![9999.5, -3.5, 9999.625]);
    assert!(text.contains("f 1/1/1 2/2/2 6/6/6"));
    assert!(leftovers(&dir).is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ply_is_binary_with_the_declared_sizes() {
    let scene = Scene::minimal(5, 4);
    let solver = CpuSolver::new(&scene).unwrap();
    let mesh = Mesh::from_cloth(solver.cloth());
    let dir = tmp_dir("ply");
    let path = dir.join("frame.ply");
    mesh.write_ply(&path, Overwrite::Replace).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let end = b"end_header\n";
    let at = bytes
        .windows(end.len())
        .position(|w| w == end)
        .expect("header")
        + end.len();
    let header = std::str::from_utf8(&bytes[..at]).unwrap();
    assert!(header.contains("format binary_little_endian 1.0"));
    assert!(header.contains("element vertex 20"));
    assert!(header.contains("element face 24"));
    // Body: 20 vertices of 3 doubles + 5 floats, 24 faces of 1 + 3 * 4 bytes.
    assert_eq!(bytes.len() - at, 20 * (24 + 20) + 24 * 13);
    let x0 = f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
    assert_eq!(x0, mesh.positions[0][0]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_torn_edge_splits_the_mesh_and_keeps_its_triangles() {
    // 3x3 grid with no stiffness; pull the centre left so only its link to (2, 1) is past the
    // 30% threshold, and let one substep tear it.
    let mut scene = Scene::minimal(3, 3);
    scene.cloth.spacing = 1.0;
    scene.physics.gravity = [0.0; 3];
    scene.physics.damping = 0.0;
    scene.tearing = Some(cloth::scene::TearingSpec { threshold: 0.3 });
    scene.solver.substeps = 1;
    for t in [
        &mut scene.constraints.structural,
        &mut scene.constraints.shear,
        &mut scene.constraints.bending,
    ] {
        t.stiffness = 0.0;
    }
    let mut cloth = cloth::Cloth::build(&scene).unwrap();
    let (a, b) = (cloth.index(1, 1), cloth.index(2, 1));
    cloth.pos[a][0] -= 0.45;
    cloth.prev[a] = cloth.pos[a];
    let mut solver = CpuSolver::from_cloth(cloth).unwrap();
    solver.step_frame().unwrap();
    let mesh = Mesh::from_cloth(solver.cloth());
    // The crack runs up and down through (1, 1), across the torn link, to both borders: the
    // three nodes on it are two particles each, and every cell keeps its two triangles.
    assert_eq!(mesh.positions.len(), 9 + 3);
    assert_eq!(mesh.triangles.len(), 8);
    // The cells beside the torn link hold (1, 1)'s right-hand copy; (1, 1) itself, on the
    // left, shares no triangle with (2, 1) any more.
    for t in &mesh.triangles {
        let has = |i: usize| t.contains(&(i as u32));
        assert!(!(has(a) && has(b)), "triangle {t:?} spans the crack");
    }
    let copy = 9 + (0..3).find(|&k| mesh.uvs[9 + k] == mesh.uvs[a]).unwrap();
    assert_eq!(
        mesh.triangles
            .iter()
            .filter(|t| t.contains(&(copy as u32)))
            .count(),
        3,
        "the right-hand copy of (1, 1) is a corner of its cells' triangles"
    );
}

#[test]
fn an_edited_mask_of_a_tearing_cloth_splits_when_stepped() {
    let mut scene = Scene::minimal(3, 3);
    scene.tearing = Some(cloth::scene::TearingSpec { threshold: 0.5 });
    let mut cloth = cloth::Cloth::build(&scene).unwrap();
    // Break the structural link (1,1)-(2,1) on both ends: bit 0 of (1,1), bit 1 of (2,1).
    let (a, b) = (cloth.index(1, 1), cloth.index(2, 1));
    cloth.alive[a] &= !1;
    cloth.alive[b] &= !(1 << 1);
    let solver = CpuSolver::from_cloth(cloth).unwrap();
    let c = solver.cloth();
    let mesh = Mesh::from_cloth(c);
    assert_eq!(mesh.triangles.len(), 8);
    assert_eq!(mesh.positions.len(), 9 + 3);
    // The new particles start where their node is, sharing its mass.
    for v in 9..12 {
        let node = (0..9).find(|&n| mesh.uvs[n] == mesh.uvs[v]).unwrap();
        assert_eq!(mesh.positions[v], mesh.positions[node]);
    }
    let mass: f64 = c
        .rest
        .iter()
        .filter(|r| r[3] > 0.0)
        .map(|r| 1.0 / r[3] as f64)
        .sum();
    assert!((mass - scene.cloth.mass as f64).abs() < 1e-6, "{mass}");
}

#[test]
fn ropes_export_as_lines() {
    let mut scene = Scene::minimal(1, 5);
    scene.cloth.plane = Plane::Vertical;
    let solver = CpuSolver::new(&scene).unwrap();
    let mesh = Mesh::from_cloth(solver.cloth());
    assert!(mesh.triangles.is_empty());
    assert_eq!(mesh.lines, vec![[0, 1], [1, 2], [2, 3], [3, 4]]);
    let dir = tmp_dir("rope");
    mesh.write_obj(dir.join("rope.obj"), Overwrite::Replace)
        .unwrap();
    mesh.write_ply(dir.join("rope.ply"), Overwrite::Replace)
        .unwrap();
    let text = std::fs::read_to_string(dir.join("rope.obj")).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("l ")).count(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stats_csv_has_a_header_and_a_row_per_frame_and_appears_only_when_finished() {
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(6, 6);
    let mut solver = CpuSolver::new(&scene).unwrap();
    let dir = tmp_dir("stats");
    let path = dir.join("stats.csv");
    let mut w = StatsWriter::create(&path, Overwrite::Replace).unwrap();
    let mut rows = Vec::new();
    for _ in 0..5 {
        let m = solver.step_frame().unwrap();
        w.push(&m).unwrap();
        rows.push(m);
    }
    assert!(!path.exists(), "stats.csv must not appear before finish()");
    w.finish().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[0], FrameMetrics::CSV_HEADER);
    let cols = FrameMetrics::CSV_HEADER.split(',').count();
    for (k, l) in lines[1..].iter().enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), cols);
        assert_eq!(f[0], (k + 1).to_string());
        let t: f64 = f[1].parse().unwrap();
        assert!((t - (k + 1) as f64 / 60.0).abs() < 1e-6);
        let ke: f64 = f[8].parse().unwrap();
        assert!((ke - rows[k].kinetic_energy).abs() <= 1e-6 * rows[k].kinetic_energy.max(1e-12));
    }
    assert!(leftovers(&dir).is_empty());

    // Dropped without finish: the old file stays as it was, no temporary is left.
    let mut w = StatsWriter::create(&path, Overwrite::Replace).unwrap();
    w.push(&rows[0]).unwrap();
    drop(w);
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    assert!(leftovers(&dir).is_empty());

    write_stats_csv(dir.join("all.csv"), &rows, Overwrite::Replace).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("all.csv")).unwrap(),
        text,
        "one-shot and streaming writers agree"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn failed_write_leaves_no_file() {
    let dir = tmp_dir("fail");
    let mesh = Mesh::from_cloth(CpuSolver::new(&Scene::minimal(2, 2)).unwrap().cloth());
    // A missing folder: the error names the path and nothing is created.
    let bad = dir.join("missing").join("x.obj");
    let e = mesh
        .write_obj(&bad, Overwrite::Replace)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing"), "{e}");
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
