//! USD output: a run's frames as time samples of one file, read back with the same crate
//! (openusd); torn and multi-sheet cloth; colliders as prims; bad input.

use std::path::PathBuf;

use cloth::usd::{COLLIDERS_PRIM, FILE_NAME, UsdAnimation, UsdCloth};
use cloth::{CpuSolver, Mesh, Overwrite, Scene};
use openusd::sdf::Value;
use openusd::usd::Stage;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cloth-usd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `scene` on the CPU twin for `frames`, collecting frame 0 and every `every`-th frame.
fn record(scene: &Scene, frames: u64, every: u64) -> (UsdAnimation, Vec<(u64, Mesh)>) {
    let mut s = CpuSolver::new(scene).unwrap();
    let c = s.cloth();
    let mut anim = UsdAnimation::for_scene(scene, &c.collider_volumes(), c.origin, 4.0).unwrap();
    let mut meshes = vec![(0, Mesh::from_cloth(c))];
    while s.frame() < frames {
        s.step_frame().unwrap();
        if s.frame() % every == 0 {
            meshes.push((s.frame(), Mesh::from_cloth(s.cloth())));
        }
    }
    for (f, m) in &meshes {
        anim.push(*f as f64, m).unwrap();
    }
    (anim, meshes)
}

/// Every sample of `file` holds the mesh pushed for it: as many points, at the same places
/// (to the f32 rounding of points relative to the origin), the same triangles and UVs.
fn check_round_trip(file: &PathBuf, meshes: &[(u64, Mesh)], fps: f64) {
    let u = UsdCloth::open(file).unwrap();
    let times: Vec<f64> = meshes.iter().map(|(f, _)| *f as f64).collect();
    assert_eq!(u.times, times, "{}", file.display());
    assert_eq!((u.time_codes_per_second, u.frames_per_second), (fps, fps));
    assert_eq!(u.start_time_code, times[0]);
    assert_eq!(u.end_time_code, *times.last().unwrap());
    for (f, m) in meshes {
        let back = u.mesh_at(*f as f64).unwrap();
        assert_eq!(back.positions.len(), m.positions.len(), "frame {f}");
        assert_eq!(u.point_count(*f as f64).unwrap(), m.positions.len());
        for (a, b) in back.positions.iter().zip(&m.positions) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-5, "frame {f}: {a:?} against {b:?}");
            }
        }
        assert_eq!(back.triangles, m.triangles, "frame {f}");
        assert_eq!(back.uvs, m.uvs, "frame {f}");
        assert_eq!(back.normals, m.normals, "frame {f}");
    }
}

#[test]
fn a_run_reads_back_sample_for_sample() {
    let mut scene = Scene::builtin("drape").unwrap();
    scene.resize(9, 7);
    let (anim, meshes) = record(&scene, 30, 10);
    assert_eq!(meshes.len(), 4);
    let dir = tmp_dir("both");
    let path = dir.join(FILE_NAME);
    anim.write(&path, Overwrite::Refuse).unwrap();
    check_round_trip(&path, &meshes, 60.0);
    // Never over an existing file without Replace.
    let e = anim.write(&path, Overwrite::Refuse).unwrap_err();
    assert!(e.to_string().contains("exists"), "{e}");
    anim.write(&path, Overwrite::Replace).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    // The same frames make the same bytes.
    let again = dir.join("again.usda");
    anim.write(&again, Overwrite::Refuse).unwrap();
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);
    for needle in [
        "upAxis = \"Y\"",
        "metersPerUnit = 1",
        "defaultPrim = \"World\"",
        "point3f[] points.timeSamples",
        "normal3f[] normals.timeSamples",
        "texCoord2f[] primvars:st",
    ] {
        assert!(text.contains(needle), "no {needle:?} in the file");
    }
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

#[test]
fn a_torn_cloth_samples_its_growing_points_and_changed_faces() {
    let mut scene = Scene::builtin("tear").unwrap();
    scene.resize(16, 12);
    let (anim, meshes) = record(&scene, 180, 30);
    let first = meshes[0].1.positions.len();
    let last = meshes.last().unwrap().1.positions.len();
    assert!(
        last > first,
        "the scene must tear ({first} -> {last} points)"
    );
    let dir = tmp_dir("torn");
    let path = dir.join(FILE_NAME);
    anim.write(&path, Overwrite::Refuse).unwrap();
    check_round_trip(&path, &meshes, 60.0);
    // The faces are sampled where they changed, the UVs (one per corner) stay one value.
    let stage = Stage::open(path.to_str().unwrap()).unwrap();
    let faces = stage
        .time_samples(openusd::sdf::path("/World/Cloth.faceVertexIndices").unwrap())
        .unwrap()
        .expect("the faces of a torn cloth are time-sampled");
    assert!(
        faces.len() >= 2 && faces.len() <= meshes.len(),
        "{}",
        faces.len()
    );
    let st = stage
        .time_samples(openusd::sdf::path("/World/Cloth.primvars:st").unwrap())
        .unwrap();
    assert!(
        st.is_none(),
        "face-varying UVs do not change as the cloth tears"
    );
}

#[test]
fn several_sheets_are_one_mesh_of_all_of_them() {
    let mut scene = Scene::builtin("layers").unwrap();
    scene.resize(8, 8);
    let sheets = scene.cloth.sheets as usize;
    assert!(sheets > 1);
    let (anim, meshes) = record(&scene, 10, 5);
    assert_eq!(meshes[0].1.positions.len(), 8 * 8 * sheets);
    let dir = tmp_dir("sheets");
    let path = dir.join("cloth.usda");
    anim.write(&path, Overwrite::Refuse).unwrap();
    check_round_trip(&path, &meshes, 1.0 / scene.solver.dt);
}

const COLLIDERS: &str = r#"
[cloth]
width = 5
height = 4
spacing = 0.1
origin = [0.0, 1.0, 0.0]

[[colliders]]
shape = "sphere"
center = [0.0, 0.5, 0.0]
radius = 0.25
path = [
  { t = 0.0, offset = [0.0, 0.0, 0.0] },
  { t = 0.1, offset = [1.0, 0.0, 0.0] },
  { t = 10.0, offset = [1.0, 0.0, 0.0] },
]

[[colliders]]
shape = "capsule"
a = [-1.0, 0.2, 0.0]
b = [1.0, 0.2, 0.0]
radius = 0.1

[[colliders]]
shape = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 2.0, 0.0]

[[colliders]]
shape = "box"
center = [0.0, -1.0, 0.0]
half_extents = [0.5, 0.25, 1.0]

[[colliders]]
shape = "oriented_box"
center = [2.0, 0.0, 0.0]
half_extents = [0.5, 0.5, 0.5]
axis = [0.0, 1.0, 0.0]
angle = 90.0
"#;

#[test]
fn colliders_are_prims_placed_and_moved_as_in_the_scene() {
    let scene = Scene::from_toml_str(COLLIDERS).unwrap();
    let (anim, _) = record(&scene, 12, 3);
    let dir = tmp_dir("colliders");
    let path = dir.join("cloth.usda");
    anim.write(&path, Overwrite::Refuse).unwrap();
    let stage = Stage::open(path.to_str().unwrap()).unwrap();
    let p = |s: &str| openusd::sdf::path(format!("{COLLIDERS_PRIM}/{s}")).unwrap();
    let default = |s: &str| -> Value {
        stage
            .attribute(p(s))
            .get_at::<Value>(None::<openusd::usd::TimeCode>)
            .unwrap()
            .unwrap_or_else(|| panic!("no {s}"))
    };
    // The sphere moves 1 m along x in the first 0.1 s (frame 6) and stays: samples at the
    // run's ends and at the keyframe inside it.
    let samples = stage
        .time_samples(p("Sphere_0.xformOp:translate"))
        .unwrap()
        .expect("the moving sphere's translation is sampled");
    let at: Vec<(f64, [f64; 3])> = samples
        .iter()
        .map(|(t, v)| match v {
            Value::Vec3d(v) => (*t, [v.x, v.y, v.z]),
            v => panic!("{v:?}"),
        })
        .collect();
    assert_eq!(at.len(), 3, "{at:?}");
    assert_eq!(at[0], (0.0, [0.0, 0.5, 0.0]));
    assert!(
        (at[1].0 - 6.0).abs() < 1e-9 && (at[1].1[0] - 1.0).abs() < 1e-12,
        "{at:?}"
    );
    assert_eq!(at[2], (12.0, [1.0, 0.5, 0.0]));
    assert_eq!(default("Sphere_0.radius"), Value::Double(0.25));
    // A capsule along x: its middle, its length, turned from z onto x.
    assert!(
        matches!(default("Capsule_1.xformOp:translate"), Value::Vec3d(v) if [v.x, v.y, v.z] == [0.0, 0.2, 0.0])
    );
    assert_eq!(default("Capsule_1.height"), Value::Double(2.0));
    let Value::Quatf(q) = default("Capsule_1.xformOp:orient") else {
        panic!()
    };
    let q = glam::Quat::from_xyzw(q.x, q.y, q.z, q.w);
    assert!((q * glam::Vec3::Z - glam::Vec3::X).length() < 1e-6);
    // The plane's normal (normalised) is its axis, y.
    let Value::Quatf(q) = default("Plane_2.xformOp:orient") else {
        panic!()
    };
    let q = glam::Quat::from_xyzw(q.x, q.y, q.z, q.w);
    assert!((q * glam::Vec3::Y - glam::Vec3::Y).length() < 1e-6);
    // Boxes: a cube of size 2 scaled by the half extents; the oriented one turned 90 degrees
    // about y.
    assert!(
        matches!(default("Cube_3.xformOp:scale"), Value::Vec3d(v) if [v.x, v.y, v.z] == [0.5, 0.25, 1.0])
    );
    assert_eq!(default("Cube_3.size"), Value::Double(2.0));
    let Value::Quatf(q) = default("Cube_4.xformOp:orient") else {
        panic!()
    };
    let q = glam::Quat::from_xyzw(q.x, q.y, q.z, q.w);
    assert!(
        (q * glam::Vec3::X - glam::Vec3::NEG_Z).length() < 1e-6,
        "{q:?}"
    );
    for (prim, ty) in [
        ("Sphere_0", "Sphere"),
        ("Capsule_1", "Capsule"),
        ("Plane_2", "Plane"),
        ("Cube_3", "Cube"),
        ("Cube_4", "Cube"),
    ] {
        let t = stage
            .prim(p(prim))
            .type_name()
            .unwrap()
            .map(|t| t.as_str().to_string());
        assert_eq!(t.as_deref(), Some(ty), "{prim}");
    }
}

#[test]
fn a_turning_mesh_collider_is_its_mesh_turned_at_every_frame() {
    let turn = r#"path = [{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 0.0 }, { t = 0.2, offset = [0.0, 0.1, 0.0], angle = 270.0 }]"#;
    let scene = Scene::from_toml_str(&format!(
        r#"
[cloth]
width = 4
height = 4
origin = [0.0, 2.0, 0.0]
[[colliders]]
shape = "mesh"
mesh = "builtin:sphere"
center = [0.0, 0.5, 0.0]
axis = [0.0, 0.6, 0.8]
angle = 30.0
resolution = 12
sign = "pseudonormal"
{turn}
[[colliders]]
shape = "oriented_box"
center = [1.0, 0.5, 0.0]
half_extents = [0.5, 0.2, 0.1]
axis = [0.0, 0.6, 0.8]
angle = 30.0
{turn}
"#
    ))
    .unwrap();
    let (anim, _) = record(&scene, 12, 4);
    let dir = tmp_dir("mesh-collider");
    let path = dir.join("cloth.usda");
    anim.write(&path, Overwrite::Refuse).unwrap();
    let stage = Stage::open(path.to_str().unwrap()).unwrap();
    let p = |s: &str| openusd::sdf::path(format!("{COLLIDERS_PRIM}/{s}")).unwrap();
    let t = stage
        .prim(p("Mesh_0"))
        .type_name()
        .unwrap()
        .map(|t| t.as_str().to_string());
    assert_eq!(t.as_deref(), Some("Mesh"));
    let cloth = cloth::Cloth::build(&scene).unwrap();
    let v = cloth.collider_volumes()[0].clone().unwrap();
    let m = v.mesh.as_ref().unwrap();
    let get = |s: &str| {
        stage
            .attribute(p(s))
            .get_at::<Value>(None::<openusd::usd::TimeCode>)
            .unwrap()
            .unwrap()
    };
    let Value::Vec3fVec(points) = get("Mesh_0.points") else {
        panic!()
    };
    assert_eq!(points.len(), m.positions.len());
    let Value::IntVec(idx) = get("Mesh_0.faceVertexIndices") else {
        panic!()
    };
    assert_eq!(idx.len(), 3 * m.triangles.len());
    // The orientation at every frame of the run, each the solver's turn then (its rows are the
    // world-to-body rotation, so body axis k in the world is row k).
    for prim in ["Mesh_0", "Cube_1"] {
        let samples = stage
            .time_samples(p(&format!("{prim}.xformOp:orient")))
            .unwrap()
            .expect("a turning collider's orientation is sampled");
        assert_eq!(samples.len(), 13, "{prim}");
        for (time, q) in samples {
            let Value::Quatf(q) = q else { panic!() };
            let q = glam::Quat::from_xyzw(q.x, q.y, q.z, q.w);
            let k = if prim == "Mesh_0" { 0 } else { 1 };
            let c = &cloth.colliders_at(time * scene.solver.dt, cloth.substep_len())[k];
            for axis in 0..3 {
                let body = glam::Vec3::AXES[axis];
                let world = glam::Vec3::new(c.rot[axis][0], c.rot[axis][1], c.rot[axis][2]);
                assert!(
                    (q * body - world).length() < 1e-5,
                    "{prim} at {time}: {q:?}"
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_frames_are_refused_with_a_reason() {
    let scene = Scene::minimal(3, 3);
    let s = CpuSolver::new(&scene).unwrap();
    let mesh = Mesh::from_cloth(s.cloth());
    let mut anim = UsdAnimation::new(60.0, [0.0; 3]).unwrap();
    let dir = tmp_dir("bad");
    let e = anim
        .write(dir.join("empty.usda"), Overwrite::Refuse)
        .unwrap_err();
    assert!(e.to_string().contains("at least one frame"), "{e}");
    assert!(!dir.join("empty.usda").exists());
    anim.push(5.0, &mesh).unwrap();
    let e = anim.push(5.0, &mesh).unwrap_err();
    assert!(e.to_string().contains("must increase"), "{e}");
    let mut bad = mesh.clone();
    bad.triangles[0][1] = 99;
    assert!(
        anim.push(6.0, &bad)
            .unwrap_err()
            .to_string()
            .contains("past the")
    );
    let mut nan = mesh.clone();
    nan.positions[2][1] = f64::NAN;
    assert!(
        anim.push(6.0, &nan)
            .unwrap_err()
            .to_string()
            .contains("not finite")
    );
    let rope = Mesh::from_cloth(CpuSolver::new(&Scene::minimal(5, 1)).unwrap().cloth());
    assert!(
        anim.push(6.0, &rope)
            .unwrap_err()
            .to_string()
            .contains("rope")
    );
    assert!(UsdAnimation::new(0.0, [0.0; 3]).is_err());
    // A file that is not a cloth run.
    std::fs::write(
        dir.join("other.usda"),
        "#usda 1.0\ndef Xform \"World\" {}\n",
    )
    .unwrap();
    let e = UsdCloth::open(dir.join("other.usda")).err().unwrap();
    assert!(e.to_string().contains("other.usda"), "{e}");
    assert_eq!(anim.len(), 1);
}

#[test]
fn a_cloth_far_from_zero_keeps_its_precision() {
    // At 1e4 m a float has a step of about 1 mm; points relative to the prim's double-precision
    // translation keep the cloth's own scale.
    let mut scene = Scene::minimal(4, 3);
    scene.cloth.origin = [10000.25, -3.5, -20000.125];
    let (anim, meshes) = record(&scene, 6, 3);
    let dir = tmp_dir("far");
    let path = dir.join(FILE_NAME);
    anim.write(&path, Overwrite::Refuse).unwrap();
    check_round_trip(&path, &meshes, 1.0 / scene.solver.dt);
}
