//! The scene format, its checks and its error messages.

use super::*;
use crate::error::Error;

fn scene_err(src: &str) -> (Option<usize>, String, String) {
    match Scene::from_toml_str(src) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(Error::Scene {
            line, key, message, ..
        }) => (line, key, message),
        Err(e) => panic!("wrong error kind: {e}"),
    }
}

const GRID: &str = "[cloth]\nwidth = 8\nheight = 6\n";

#[test]
fn every_builtin_parses_validates_and_round_trips() {
    let names = Scene::builtin_names();
    assert_eq!(
        names,
        [
            "drape",
            "hang",
            "curtain",
            "flag",
            "tear",
            "fold",
            "layers",
            "pile",
            "knot",
            "turntable"
        ]
    );
    for name in names {
        let s = Scene::builtin(name).unwrap();
        assert_eq!(s.name, name);
        s.validate().unwrap();
        let again = Scene::from_toml_str(&s.to_toml().unwrap()).unwrap();
        assert_eq!(again, s, "{name} does not round-trip through TOML");
    }
    assert_eq!(Scene::default_scene().name, "drape");
}

#[test]
fn builtins_use_the_features_they_advertise() {
    let drape = Scene::builtin("drape").unwrap();
    assert!(drape.pins.is_empty() && drape.colliders.len() == 2);
    let hang = Scene::builtin("hang").unwrap();
    assert_eq!(hang.pins[0].select, PinSelect::TopCorners);
    let curtain = Scene::builtin("curtain").unwrap();
    assert!(curtain.wind.is_some() && curtain.pins[0].select == PinSelect::TopRow);
    let flag = Scene::builtin("flag").unwrap();
    assert!(flag.wind.as_ref().unwrap().turbulence.is_some());
    let tear = Scene::builtin("tear").unwrap();
    assert!(tear.tearing.is_some() && tear.pins.iter().any(|p| p.path.len() >= 2));
    for name in ["fold", "layers", "pile"] {
        let s = Scene::builtin(name).unwrap();
        assert!(s.self_collision.is_some(), "{name}");
    }
    let layers = Scene::builtin("layers").unwrap();
    assert!((4..=8).contains(&layers.cloth.sheets));
    for name in ["drape", "hang", "curtain", "flag", "tear"] {
        assert!(
            Scene::builtin(name).unwrap().self_collision.is_none(),
            "{name}"
        );
    }
}

#[test]
fn self_collision_and_sheets_are_checked() {
    let base = format!("{GRID}[constraints]\nstretch_limit = 0.1\n[self_collision]\n");
    Scene::from_toml_str(&base).unwrap();
    // The thickness must exceed the reach: 1.1 * 0.05 * sqrt(2) * (1/2 + 1/sqrt(3)) = 0.0838 m.
    let (_, key, msg) = scene_err(&format!("{base}thickness = 0.08\n"));
    assert_eq!(key, "self_collision.thickness");
    assert!(msg.contains("0.0837"), "{msg}");
    Scene::from_toml_str(&format!("{base}thickness = 0.085\n")).unwrap();
    let (_, key, msg) = scene_err(&format!("{GRID}[self_collision]\n"));
    assert_eq!(key, "self_collision");
    assert!(msg.contains("stretch_limit"), "{msg}");
    let (_, key, _) = scene_err(&format!("{base}kinetic_friction = 0.9\n"));
    assert_eq!(key, "self_collision.kinetic_friction");
    let (_, key, _) = scene_err(&format!("{base}filter = 0.5\n"));
    assert_eq!(key, "self_collision.filter");
    let sheets = "[cloth]\nwidth = 8\nheight = 6\nsheets = 3\n";
    Scene::from_toml_str(sheets).unwrap();
    let (_, key, msg) = scene_err(&format!("{sheets}[[pins]]\nselect = \"corners\"\n"));
    assert_eq!(key, "pins");
    assert!(msg.contains("several sheets"), "{msg}");
    let (_, key, _) = scene_err("[cloth]\nwidth = 8\nheight = 600\nsheets = 4\n");
    assert_eq!(key, "cloth.sheets");
}

#[test]
fn unknown_builtin_lists_the_known_names() {
    let e = Scene::builtin("drap").unwrap_err().to_string();
    assert!(e.contains("`drap`"), "{e}");
    for n in Scene::builtin_names() {
        assert!(e.contains(n), "{e}");
    }
}

#[test]
fn unknown_key_names_key_and_line() {
    let (line, key, msg) = scene_err(&format!("{GRID}colour = 3\n"));
    assert_eq!(line, Some(4));
    assert_eq!(key, "cloth.colour");
    assert!(msg.contains("unknown field `colour`"), "{msg}");
    // Inside an array of tables, the element is named too.
    let src = format!(
        "{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         [[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nfrobnicate = 2\n"
    );
    let (line, key, _) = scene_err(&src);
    assert_eq!((line, key.as_str()), (Some(12), "colliders[1].frobnicate"));
    let (line, key, _) = scene_err("[clothes]\nwidth = 8\n");
    assert_eq!((line, key.as_str()), (Some(1), "clothes"));
}

#[test]
fn wrong_type_names_key_and_line() {
    let (line, key, msg) = scene_err("[cloth]\nwidth = 8\nheight = \"tall\"\n");
    assert_eq!(line, Some(3));
    assert_eq!(key, "cloth.height");
    assert!(msg.contains("invalid type"), "{msg}");
    let (line, key, msg) = scene_err(&format!("{GRID}[wind]\nvelocity = [1, 2]\n"));
    assert_eq!((line, key.as_str()), (Some(5), "wind.velocity"));
    assert!(msg.contains("length 3"), "{msg}");
    let (line, key, msg) = scene_err(&format!("{GRID}[solver]\nmethod = \"multigrid\"\n"));
    assert_eq!((line, key.as_str()), (Some(5), "solver.method"));
    assert!(msg.contains("jacobi") && msg.contains("colored"), "{msg}");
}

#[test]
fn out_of_range_names_key_line_and_range() {
    let (line, key, msg) = scene_err(&format!("{GRID}\n[solver]\ndt = 0.5\n"));
    assert_eq!((line, key.as_str()), (Some(6), "solver.dt"));
    assert!(
        msg.contains("0.5") && msg.contains("from 0.0001 to 0.1"),
        "{msg}"
    );

    let (line, key, msg) = scene_err("[cloth]\nwidth = 8\nheight = 4096\n");
    assert_eq!((line, key.as_str()), (Some(3), "cloth.height"));
    assert!(msg.contains("from 1 to 2048"), "{msg}");

    let (line, key, msg) = scene_err(&format!(
        "{GRID}[constraints]\nstructural = {{ stiffness = 1.5 }}\n"
    ));
    assert_eq!(
        (line, key.as_str()),
        (Some(5), "constraints.structural.stiffness")
    );
    assert!(msg.contains("from 0 to 1"), "{msg}");

    let src = format!("{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n");
    let (line, key, msg) = scene_err(&src);
    assert_eq!((line, key.as_str()), (Some(7), "colliders[0].radius"));
    assert!(msg.contains("above 0, up to 1000000"), "{msg}");

    let src = format!("{GRID}[[pins]]\nselect = \"list\"\nparticles = [[0, 0], [9, 1]]\n");
    let (line, key, msg) = scene_err(&src);
    assert_eq!((line, key.as_str()), (Some(6), "pins[0].particles[1]"));
    assert!(msg.contains("8 x 6"), "{msg}");

    let (line, key, _) = scene_err("[cloth]\nwidth = 1\nheight = 1\n");
    assert_eq!((line, key.as_str()), (Some(2), "cloth.width"));
}

#[test]
fn collider_keys_must_fit_the_shape() {
    let src = format!("{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\n");
    let (line, key, msg) = scene_err(&src);
    assert_eq!((line, key.as_str()), (Some(5), "colliders[0].shape"));
    assert!(msg.contains("needs `radius`"), "{msg}");
    let src = format!(
        "{GRID}[[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 2\n"
    );
    let (line, key, msg) = scene_err(&src);
    assert_eq!((line, key.as_str()), (Some(8), "colliders[0].radius"));
    assert!(msg.contains("not used"), "{msg}");
    let src =
        format!("{GRID}[[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n");
    let (_, key, _) = scene_err(&src);
    assert_eq!(key, "colliders[0].normal");
}

#[test]
fn validate_names_keys_of_edited_scenes() {
    let mut s = Scene::minimal(8, 8);
    s.validate().unwrap();
    s.solver.substeps = 0;
    let e = s.validate().unwrap_err().to_string();
    assert!(
        e.contains("solver.substeps") && e.contains("from 1 to 1000"),
        "{e}"
    );
}

#[test]
fn syntax_errors_have_a_line() {
    match Scene::from_toml_str("[cloth]\nwidth = 8\nheight = 8\n[solver\n") {
        Err(Error::Scene { line, .. }) => assert_eq!(line, Some(4)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn paths_interpolate_and_hold() {
    let k = |t: f64, y: f64| Keyframe {
        t,
        offset: [0.0, y, 0.0],
        angle: None,
    };
    let path = [k(1.0, 0.0), k(3.0, -2.0), k(3.0, 5.0)];
    assert_eq!(path_offset(&path, 0.0)[1], 0.0);
    assert_eq!(path_offset(&path, 2.0)[1], -1.0);
    assert_eq!(path_offset(&path, 2.5)[1], -1.5);
    assert_eq!(path_offset(&path, 10.0)[1], 5.0);
    assert_eq!(path_offset(&[], 1.0), [0.0; 3]);
    assert!(path_moves(&path, 1.5, 1.6));
    assert!(!path_moves(&path, 3.5, 4.0));
    assert!(!path_moves(&path, 0.0, 0.9));
}

#[test]
fn resize_keeps_the_extent_of_each_axis_and_the_mass() {
    let extent = |c: &ClothSpec| {
        let [dx, dy] = c.spacing_xy();
        [dx * (c.width - 1) as f32, dy * (c.height - 1) as f32]
    };
    // A square grid for the 3:2 flag, a tall one for the square drape, a rope.
    for (name, w, h) in [("flag", 64, 64), ("drape", 16, 40), ("hang", 9, 30)] {
        let mut s = Scene::builtin(name).unwrap();
        let (before, mass) = (extent(&s.cloth), s.cloth.mass);
        s.resize(w, h);
        s.validate().unwrap();
        let after = extent(&s.cloth);
        for k in 0..2 {
            assert!(
                (before[k] - after[k]).abs() < 1e-5,
                "{name}: {before:?} -> {after:?}"
            );
        }
        assert_eq!(s.cloth.mass, mass, "{name}");
        // The spacing per axis survives a round trip through TOML, and back at the old size the
        // old spacing comes back (to f32 rounding).
        let again = Scene::from_toml_str(&s.to_toml().unwrap()).unwrap();
        assert_eq!(again.cloth.spacing_xy(), s.cloth.spacing_xy(), "{name}");
        let old = Scene::builtin(name).unwrap();
        s.resize(old.cloth.width, old.cloth.height);
        let (a, b) = (s.cloth.spacing_xy(), old.cloth.spacing_xy());
        assert!(
            (0..2).all(|k| (a[k] - b[k]).abs() <= 1e-6 * b[k]),
            "{name}: {a:?} {b:?}"
        );
    }
    let mut rope = Scene::minimal(1, 41);
    rope.cloth.spacing = 0.025;
    rope.resize(1, 81);
    assert_eq!(rope.cloth.spacing_xy(), [0.0125, 0.0125]);
}

#[test]
fn spacing_y_is_checked() {
    let (line, key, msg) = scene_err(&format!("{GRID}spacing_y = -1.0\n"));
    assert_eq!((line, key.as_str()), (Some(4), "cloth.spacing_y"), "{msg}");
}

#[test]
fn mesh_colliders_are_checked_key_by_key() {
    let col = |body: &str| format!("{GRID}[[colliders]]\nshape = \"mesh\"\n{body}\n");
    let (_, key, msg) = scene_err(&col("center = [0.0, 0.0, 0.0]"));
    assert!(
        key.ends_with("shape") && msg.contains("`mesh`") && msg.contains("`sdf`"),
        "{msg}"
    );
    let (_, key, msg) = scene_err(&col("mesh = \"a.obj\"\nsdf = \"a.ktx2\""));
    assert!(
        key.ends_with("sdf") && msg.contains("one of"),
        "{key}: {msg}"
    );
    let (line, key, msg) = scene_err(&col("sdf = \"f.npy\""));
    assert!(key.ends_with("sdf") && msg.contains("bounds"), "{msg}");
    assert!(line.is_some());
    let (_, key, msg) = scene_err(&col(
        "mesh = \"a.obj\"\nbounds = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]",
    ));
    assert!(key.ends_with("bounds") && msg.contains(".npy"), "{msg}");
    let (_, key, msg) = scene_err(&col(
        "sdf = \"f.npy\"\nbounds = [0.0, 0.0, 0.0, 1.0, -1.0, 1.0]",
    ));
    assert!(key.ends_with("bounds") && msg.contains("y range"), "{msg}");
    let (_, key, msg) = scene_err(&col("sdf = \"f.ktx2\"\nresolution = 64"));
    assert!(
        key.ends_with("resolution") && msg.contains("as it is"),
        "{msg}"
    );
    let (_, key, msg) = scene_err(&col("mesh = \"a.obj\"\nresolution = 4"));
    assert!(
        key.ends_with("resolution") && msg.contains("8 to 512"),
        "{msg}"
    );
    let (_, key, _) = scene_err(&col("mesh = \"a.obj\"\nscale = -1.0"));
    assert!(key.ends_with("scale"));
    let (_, key, _) = scene_err(&col("mesh = \"a.obj\"\nmargin = 2.0"));
    assert!(key.ends_with("margin"));
    let (_, key, msg) = scene_err(&col("mesh = \"  \""));
    assert!(key.ends_with("mesh") && msg.contains("no file"), "{msg}");
    // Mesh keys on another shape, and a turn where nothing turns.
    let (_, key, msg) = scene_err(&format!(
        "{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmesh = \"a.obj\"\n"
    ));
    assert!(key.ends_with("mesh") && msg.contains("not used"), "{msg}");
    let (_, key, msg) = scene_err(&format!(
        "{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\n\
         path = [{{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 10.0 }}]\n"
    ));
    assert!(
        key.ends_with("angle") && msg.contains("does not turn"),
        "{key}: {msg}"
    );
    let (_, key, msg) = scene_err(&format!(
        "{GRID}[[pins]]\nselect = \"top_corners\"\n\
         path = [{{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = 10.0 }}]\n"
    ));
    assert!(
        key.ends_with("angle") && msg.contains("a pin"),
        "{key}: {msg}"
    );
    let (_, key, _) = scene_err(&col(
        "mesh = \"a.obj\"\npath = [{ t = 0.0, offset = [0.0, 0.0, 0.0], angle = inf }]",
    ));
    assert!(key.ends_with("angle"));
    // A valid one parses without reading the file: the file is the build's to read.
    Scene::from_toml_str(&col("mesh = \"missing.obj\"\nresolution = 32")).unwrap();
}

#[test]
fn a_scene_file_names_its_mesh_relative_to_itself() {
    let dir = std::env::temp_dir().join(format!("gpgpu-scene-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.toml");
    std::fs::write(
        &f,
        format!("{GRID}[[colliders]]\nshape = \"mesh\"\nmesh = \"knot.obj\"\n[[colliders]]\nshape = \"mesh\"\nmesh = \"builtin:sphere\"\n"),
    )
    .unwrap();
    let s = Scene::from_file(&f).unwrap();
    assert_eq!(
        s.colliders[0].mesh.as_deref(),
        Some(dir.join("knot.obj").to_str().unwrap())
    );
    assert_eq!(s.colliders[1].mesh.as_deref(), Some("builtin:sphere"));
    std::fs::remove_dir_all(&dir).ok();
}
