//! Mesh colliders (baked signed distance fields): what the cloth does on them against the
//! analytic shapes they stand for, the GPU against the CPU twin, turning meshes, fields read
//! from files, and the pictures drawing the mesh where the cloth meets it.

use std::path::PathBuf;

use cloth::geometry::collider_sdf;
use cloth::model::collider_kind;
use cloth::{Cloth, CpuSolver, GpuSolver, Scene, Solver};
use glam::Vec3;
use gpgpu_core::testing::gpu;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpgpu-mesh-collider-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `w` x `h` cloth of `spacing` lying at height `y` over `collider` (a TOML table body)
/// and a floor, with friction.
fn scene(w: u32, h: u32, spacing: f32, y: f64, collider: &str) -> Scene {
    Scene::from_toml_str(&format!(
        r#"
[cloth]
width = {w}
height = {h}
spacing = {spacing}
mass = 0.2
origin = [0.0, {y}, 0.0]
[solver]
substeps = 10
[[colliders]]
{collider}
[[colliders]]
shape = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
"#
    ))
    .unwrap()
}

const MESH_SPHERE: &str = r#"shape = "mesh"
mesh = "builtin:sphere"
center = [0.0, 0.6, 0.0]
resolution = 32
sign = "pseudonormal"
friction = 0.4"#;

const SPHERE: &str = r#"shape = "sphere"
center = [0.0, 0.6, 0.0]
radius = 0.5
friction = 0.4"#;

#[test]
fn a_cloth_rests_on_a_mesh_sphere_as_on_the_sphere() {
    let run = |collider: &str| {
        let mut s = CpuSolver::new(&scene(16, 16, 0.06, 1.2, collider)).unwrap();
        let mut m = Vec::new();
        s.step_frames(50, &mut m).unwrap();
        (s.positions_world(), m)
    };
    let (mesh, mm) = run(MESH_SPHERE);
    let (exact, _) = run(SPHERE);
    // Every particle stays outside the exact sphere but for what the facets (level 3: up to
    // 1.6 mm inside) and the voxels (32 over 1 m: interpolation within h^2 / r) give away.
    let h = 1.0 / 32.0;
    let slack = 0.0016 + h * h / 0.5 + 1e-3;
    let centre = Vec3::new(0.0, 0.6, 0.0);
    let mut top = (f64::MIN, f64::MIN);
    for (p, q) in mesh.iter().zip(&exact) {
        let d = (Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) - centre).length() - 0.5;
        assert!(d > -slack, "a particle {d} m inside the sphere");
        top = (top.0.max(p[1]), top.1.max(q[1]));
    }
    // The cloth's top rests on the sphere's top on both.
    assert!((top.0 - top.1).abs() < 0.01, "tops {top:?}");
    assert!(mm.iter().all(|f| f.max_penetration < 1e-3), "penetration");
}

#[test]
fn the_gpu_matches_the_cpu_twin_on_a_turning_mesh() {
    // The cloth starts touching a bumpy sphere that turns at 90 degrees a second: contact,
    // friction against a surface whose motion differs from point to point.
    let turning = r#"shape = "mesh"
mesh = "builtin:displaced_sphere"
center = [0.0, 0.0, 0.0]
axis = [0.2, 1.0, 0.1]
resolution = 24
sign = "pseudonormal"
friction = 0.8
path = [{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 0.0 }, { t = 4.0, offset = [0.0, 0.0, 0.0], angle = 360.0 }]"#;
    let s = scene(13, 11, 0.05, 0.55, turning);
    let frames = 10;
    let mut c = CpuSolver::new(&s).unwrap();
    let mut g = GpuSolver::new(gpu(), &s).unwrap();
    let (mut cm, mut gm) = (Vec::new(), Vec::new());
    c.step_frames(frames, &mut cm).unwrap();
    g.step_frames(frames, &mut gm).unwrap();
    let a = c.positions_world();
    let b = g.sync().unwrap().positions_world();
    let diff = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    eprintln!("turning mesh: max |gpu - cpu| = {diff:.3e} m");
    // As cloth/tests/gpu.rs: f32 rounding over 100 substeps.
    assert!(diff < 1e-4, "{diff}");
    assert!(
        cm.iter()
            .any(|f| f.max_penetration > 0.0 || f.max_speed > 0.0)
    );
    for (x, y) in cm.iter().zip(&gm) {
        assert!((x.max_penetration - y.max_penetration).abs() < 1e-4);
    }
}

#[test]
fn friction_carries_a_cloth_around_with_a_turning_mesh() {
    let turning = |rate: f64| {
        format!(
            r#"shape = "mesh"
mesh = "builtin:displaced_sphere"
center = [0.0, 0.6, 0.0]
resolution = 24
sign = "pseudonormal"
friction = 1.0
path = [{{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 0.0 }}, {{ t = 10.0, offset = [0.0, 0.0, 0.0], angle = {} }}]"#,
            rate * 10.0
        )
    };
    // The cloth's turn about the vertical axis through the sphere, degrees: the mean angle of
    // its particles' horizontal positions from where they started.
    let turn_of = |rate: f64| {
        let mut s = CpuSolver::new(&scene(12, 12, 0.04, 1.14, &turning(rate))).unwrap();
        let start = s.positions_world();
        let mut m = Vec::new();
        s.step_frames(60, &mut m).unwrap();
        let end = s.positions_world();
        let mut sum = 0.0;
        for (a, b) in start.iter().zip(&end) {
            let (a0, a1) = (a[2].atan2(a[0]), b[2].atan2(b[0]));
            let mut d = a0 - a1;
            d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            sum += d.to_degrees();
        }
        sum / start.len() as f64
    };
    let still = turn_of(0.0);
    let turned = turn_of(60.0);
    eprintln!("turn: still {still:.2}, turning {turned:.2} degrees");
    // One second at 60 degrees a second: the cloth riding on it turns most of that way; still,
    // it does not turn.
    assert!(still.abs() < 2.0, "still: {still}");
    assert!(
        turned > 30.0 && turned < 65.0,
        "turned {turned} of 60 degrees"
    );
}

/// Writes `cloth`'s first mesh collider's field as a KTX2 and a NPY file.
fn write_field(cloth: &Cloth, dir: &std::path::Path) -> (PathBuf, PathBuf, [f32; 6]) {
    let v = cloth
        .collider_volumes()
        .into_iter()
        .flatten()
        .next()
        .unwrap();
    let hi = [0, 1, 2].map(|k| v.lo[k] + v.voxel[k] * v.dims[k] as f32);
    let domain = distmap::sdf::Domain::new(v.lo, hi, v.dims.map(|n| n as usize)).unwrap();
    let sdf = distmap::sdf::Sdf {
        domain,
        values: v.values.clone(),
        band: v.band,
        far_bound: v.far_bound,
    };
    let (bytes, worst) = sdf.ktx2_bytes(distmap::MapFormat::R32F).unwrap();
    assert_eq!(worst, 0.0);
    let ktx2 = dir.join("field.ktx2");
    std::fs::write(&ktx2, bytes).unwrap();
    let npy = dir.join("field.npy");
    let arr = ndarray::Array3::from_shape_vec(
        (v.dims[2] as usize, v.dims[1] as usize, v.dims[0] as usize),
        v.values.clone(),
    )
    .unwrap();
    ndarray_npy::write_npy(&npy, &arr).unwrap();
    (ktx2, npy, [v.lo[0], v.lo[1], v.lo[2], hi[0], hi[1], hi[2]])
}

#[test]
fn a_field_read_from_a_file_runs_as_the_mesh_it_was_baked_from() {
    let dir = scratch("file");
    let baked = scene(10, 10, 0.08, 1.2, MESH_SPHERE);
    let (ktx2, npy, b) = write_field(&Cloth::build(&baked).unwrap(), &dir);
    let run = |s: &Scene| {
        let mut c = CpuSolver::new(s).unwrap();
        let mut m = Vec::new();
        c.step_frames(30, &mut m).unwrap();
        c.positions_world()
    };
    let reference = run(&baked);
    let from_ktx2 = format!(
        "shape = \"mesh\"\nsdf = {:?}\ncenter = [0.0, 0.6, 0.0]\nfriction = 0.4",
        ktx2.display().to_string()
    );
    assert_eq!(run(&scene(10, 10, 0.08, 1.2, &from_ktx2)), reference);
    let from_npy = format!(
        "shape = \"mesh\"\nsdf = {:?}\nbounds = {b:?}\ncenter = [0.0, 0.6, 0.0]\nfriction = 0.4",
        npy.display().to_string()
    );
    assert_eq!(run(&scene(10, 10, 0.08, 1.2, &from_npy)), reference);
    // A scale applies to the box and the distances: twice the size is a sphere of radius 1.
    let scaled = format!(
        "shape = \"mesh\"\nsdf = {:?}\ncenter = [0.0, 0.0, 0.0]\nscale = 2.0\nfriction = 0.4",
        ktx2.display().to_string()
    );
    let c = Cloth::build(&scene(4, 4, 0.1, 3.0, &scaled)).unwrap();
    let col = &c.colliders_at(0.0, c.substep_len())[0];
    let (d, n) = collider_sdf(
        col,
        c.volume_data(),
        Vec3::new(0.0, 1.3, 0.0) - Vec3::new(0.0, 3.0, 0.0),
    );
    // The point is 1.3 m from the centre, at local y = -1.7 from the cloth's origin at 3 m.
    assert!((d - 0.3).abs() < 0.02, "{d}");
    assert!(n.y > 0.99, "{n}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pictures_draw_a_turned_mesh_where_the_cloth_meets_it() {
    // A box mesh from a file (no symmetry a turn could hide), turned about a tilted axis, and
    // an oriented box turned the same way: every vertex of what the pictures draw lies on the
    // surface the solver collides with.
    let dir = scratch("picture");
    let obj = dir.join("box.obj");
    let m = mesh::shapes::cuboid([0.3, 0.1, 0.2]);
    let mut text = String::new();
    for p in &m.positions {
        text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &m.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(&obj, text).unwrap();
    let path = r#"path = [{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 0.0 }, { t = 1.0, offset = [0.1, 0.0, 0.0], angle = 100.0 }]"#;
    let s = Scene::from_toml_str(&format!(
        r#"
[cloth]
width = 4
height = 4
origin = [0.0, 2.0, 0.0]
[[colliders]]
shape = "mesh"
mesh = {:?}
center = [0.2, 0.5, -0.1]
axis = [0.3, 1.0, 0.5]
angle = 25.0
resolution = 48
sign = "pseudonormal"
{path}
[[colliders]]
shape = "oriented_box"
center = [0.2, 0.5, -0.1]
half_extents = [0.3, 0.1, 0.2]
axis = [0.3, 1.0, 0.5]
angle = 25.0
{path}
"#,
        obj.display().to_string()
    ))
    .unwrap();
    let c = Cloth::build(&s).unwrap();
    let volumes = c.collider_volumes();
    for t in [0.0, 0.37, 1.0] {
        let cols = c.colliders_at(t, c.substep_len());
        for (k, col) in cols.iter().enumerate() {
            let drawn = cloth::picture::collider_mesh(col, volumes[k].as_deref()).unwrap();
            // The field's voxel is 0.6 m / 48: its interpolation rounds the box's edges.
            let tol = if col.kind == collider_kind::MESH {
                0.6 / 48.0
            } else {
                1e-5
            };
            for p in &drawn.positions {
                let (d, _) = collider_sdf(col, c.volume_data(), Vec3::from(*p));
                assert!(
                    d.abs() < tol,
                    "t {t}, collider {k}: vertex {p:?} is {d} m off"
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
