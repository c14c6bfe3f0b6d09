//! `gpgpu cloth --format usd`: one `cloth.usda` per run, opened with USD's own library (pxr,
//! from PyPI's `usd-core`), which every DCC tool reads USD through: no finding of USD's
//! validators, its time samples, point counts, frame rate and units, and points and faces that
//! equal the OBJ frames the same run wrote; torn cloth too. Then `gpgpu render` of a folder that has only the USD file, `gpgpu cloth batch`
//! with `format = "usd"`, and the errors.
//!
//! pxr is a dependency of this test, not an option: without it the test fails, saying what to
//! install (`.ci/run` installs `usd-core`). `GPGPU_PYTHON=/path/to/python3` picks the
//! interpreter; otherwise the first of `python3` and `/usr/bin/python3` that imports pxr.

mod common;

use std::path::Path;
use std::process::Command;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};

/// Opens the file with pxr, runs USD's validators on it, and compares every sample with the OBJ
/// of its frame where there is one; prints one line of JSON.
const PXR: &str = r#"import json, os, sys
from pxr import Usd, UsdGeom, UsdValidation, Gf
path, folder = sys.argv[1], sys.argv[2]
stage = Usd.Stage.Open(path)
validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
problems = UsdValidation.ValidationContext(validators).Validate(stage)
mesh = UsdGeom.Mesh(stage.GetPrimAtPath('/World/Cloth'))
points = mesh.GetPointsAttr()
times = points.GetTimeSamples()
out = {'times': times, 'counts': [], 'compared': 0, 'worst': 0.0,
       'tcps': stage.GetTimeCodesPerSecond(), 'fps': stage.GetFramesPerSecond(),
       'start': stage.GetStartTimeCode(), 'end': stage.GetEndTimeCode(),
       'up': UsdGeom.GetStageUpAxis(stage), 'mpu': UsdGeom.GetStageMetersPerUnit(stage),
       'colliders': [], 'validators': len(validators),
       'problems': [e.GetName() + ': ' + e.GetMessage() for e in problems]}
colliders = stage.GetPrimAtPath('/World/Colliders')
if colliders:
    out['colliders'] = sorted(str(c.GetTypeName()) for c in colliders.GetChildren())
for t in times:
    xf = mesh.ComputeLocalToWorldTransform(t)
    world = [xf.Transform(Gf.Vec3d(q)) for q in points.Get(t)]
    out['counts'].append(len(world))
    obj = os.path.join(folder, 'frame_%05d.obj' % int(t))
    if not os.path.exists(obj):
        continue
    v, f = [], []
    for line in open(obj):
        w = line.split()
        if w and w[0] == 'v':
            v.append([float(x) for x in w[1:4]])
        elif w and w[0] == 'f':
            f.extend(int(c.split('/')[0]) - 1 for c in w[1:])
    if len(v) != len(world):
        sys.exit('frame %d: %d points in USD, %d in %s' % (t, len(world), len(v), obj))
    if list(mesh.GetFaceVertexIndicesAttr().Get(t)) != f:
        sys.exit('frame %d: the faces differ from %s' % (t, obj))
    for a, b in zip(world, v):
        out['worst'] = max(out['worst'], max(abs(a[k] - b[k]) for k in range(3)))
    out['compared'] += 1
print(json.dumps(out))
"#;

/// A python3 that imports pxr, or a panic naming what is missing.
fn python() -> String {
    let mut candidates: Vec<String> = Vec::new();
    if let Ok(p) = std::env::var("GPGPU_PYTHON") {
        candidates.push(p);
    }
    candidates.extend(["python3".to_string(), "/usr/bin/python3".to_string()]);
    let mut why = Vec::new();
    for c in &candidates {
        match Command::new(c).args(["-c", "from pxr import Usd"]).output() {
            Ok(o) if o.status.success() => return c.clone(),
            Ok(o) => why.push(format!(
                "{c}: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Err(e) => why.push(format!("{c}: not runnable: {e}")),
        }
    }
    panic!(
        "this test opens USD files with USD's own library and needs python3 with pxr \
         (pip install usd-core; .ci/run installs it; GPGPU_PYTHON picks another \
         interpreter):\n  {}",
        why.join("\n  ")
    );
}

/// What pxr makes of `file`, its samples compared with the OBJ frames in `folder`.
fn pxr_report(file: &Path, folder: &Path) -> serde_json::Value {
    let o = Command::new(python())
        .args(["-c", PXR, p(file), p(folder)])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "pxr: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn pxr_opens_a_run_whose_samples_are_the_obj_frames_of_the_same_run() {
    let d = TempDir::new("usd-drape");
    let out = d.path("out");
    let args = [
        "--frames", "20", "--every", "10", "--cpu", "--format", "usd,obj",
    ];
    let stdout = ok(&gpgpu(
        &[
            &["cloth", "--scene", "drape", "--size", "9x7"][..],
            &args[..],
            &["--out", p(&out)],
        ]
        .concat(),
    ));
    assert!(
        stdout.contains("2 OBJ frames, cloth.usda (3 frames)"),
        "{stdout}"
    );
    let r = pxr_report(&out.join("cloth.usda"), &out);
    assert!(r["validators"].as_u64().unwrap() > 10, "{r}");
    assert_eq!(
        r["problems"],
        serde_json::json!([]),
        "USD's validators: {r}"
    );
    // Frame 0 (the start) and every 10th.
    assert_eq!(floats(&r["times"]), [0.0, 10.0, 20.0]);
    assert_eq!(floats(&r["counts"]), [63.0; 3]);
    assert_eq!(r["compared"], 2, "{r}");
    assert!(r["worst"].as_f64().unwrap() < 1e-5, "{r}");
    assert_eq!(
        (r["tcps"].as_f64(), r["fps"].as_f64()),
        (Some(60.0), Some(60.0))
    );
    assert_eq!(
        (r["start"].as_f64(), r["end"].as_f64()),
        (Some(0.0), Some(20.0))
    );
    assert_eq!(
        (r["up"].as_str(), r["mpu"].as_f64()),
        (Some("Y"), Some(1.0))
    );
    assert_eq!(r["colliders"], serde_json::json!(["Plane", "Sphere"]));

    // A torn cloth: its particles split, so the samples grow, each still equal to its OBJ.
    let torn = d.path("torn");
    ok(&gpgpu(&[
        "cloth",
        "--scene",
        "tear",
        "--size",
        "12x9",
        "--frames",
        "150",
        "--every",
        "50",
        "--cpu",
        "--format",
        "obj,usd",
        "--out",
        p(&torn),
    ]));
    let r = pxr_report(&torn.join("cloth.usda"), &torn);
    assert_eq!(
        r["problems"],
        serde_json::json!([]),
        "USD's validators: {r}"
    );
    let counts = floats(&r["counts"]);
    assert_eq!(counts.len(), 4, "{r}");
    assert_eq!(counts[0], 108.0);
    assert!(counts[3] > counts[0], "the cloth did not tear: {r}");
    assert_eq!(r["compared"], 3, "{r}");
    assert_eq!(r["colliders"], serde_json::json!([]));
    assert!(r["worst"].as_f64().unwrap() < 1e-5, "{r}");

    // A turning mesh collider: a Mesh prim with its orientation sampled, which USD's
    // validators accept.
    let scene = d.path("mesh.toml");
    std::fs::write(
        &scene,
        "[cloth]\nwidth = 6\nheight = 6\norigin = [0.0, 1.5, 0.0]\n[[colliders]]\n\
         shape = \"mesh\"\nmesh = \"builtin:sphere\"\ncenter = [0.0, 0.5, 0.0]\n\
         resolution = 16\nsign = \"pseudonormal\"\npath = [\
         { t = 0.0, offset = [0.0, 0.0, 0.0], angle = 0.0 }, \
         { t = 1.0, offset = [0.0, 0.0, 0.0], angle = 90.0 }]\n",
    )
    .unwrap();
    let mesh = d.path("mesh");
    ok(&gpgpu(&[
        "cloth",
        p(&scene),
        "--frames",
        "6",
        "--cpu",
        "--format",
        "usd",
        "--out",
        p(&mesh),
    ]));
    let r = pxr_report(&mesh.join("cloth.usda"), &mesh);
    assert_eq!(
        r["problems"],
        serde_json::json!([]),
        "USD's validators: {r}"
    );
    assert_eq!(r["colliders"], serde_json::json!(["Mesh"]));
}

#[test]
fn render_and_batch_take_usd_folders_and_bad_requests_fail_cleanly() {
    let d = TempDir::new("usd-batch");
    let m = d.path("m.jsonl");
    std::fs::write(
        &m,
        r#"{"name": "u", "scene": "hang", "size": "6x6", "frames": 6, "every": 3, "format": "usd"}"#,
    )
    .unwrap();
    let out = d.path("out");
    let stdout = ok(&gpgpu(&[
        "cloth",
        "batch",
        p(&m),
        "--out",
        p(&out),
        "--cpu",
    ]));
    assert!(stdout.contains("1 done"), "{stdout}");
    let job = out.join("u");
    let names: Vec<String> = std::fs::read_dir(&job)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.contains(&"cloth.usda".to_string()) && !names.iter().any(|n| n.starts_with("frame_")),
        "{names:?}"
    );
    let u = cloth::UsdCloth::open(job.join("cloth.usda")).unwrap();
    assert_eq!(u.times, [0.0, 3.0, 6.0]);
    assert_eq!(u.point_count(6.0).unwrap(), 36);

    // `gpgpu render` draws a sample of the USD file.
    let img = d.path("f3.png");
    let stdout = ok(&gpgpu(&[
        "render",
        p(&job),
        "--frame",
        "3",
        "--size",
        "160x120",
        "--shadows",
        "hard",
        "--out",
        p(&img),
    ]));
    assert!(stdout.contains("cloth.usda (frame 3"), "{stdout}");
    assert!(img.is_file());
    fails_with(
        &gpgpu(&[
            "render",
            p(&job),
            "--frame",
            "4",
            "--out",
            p(&d.path("x.png")),
        ]),
        &["no mesh of frame 4", "0, 3, 6"],
    );

    // A rope has no triangles: refused before anything is written.
    let rope = d.path("rope");
    fails_with(
        &gpgpu(&[
            "cloth",
            "--scene",
            "hang",
            "--size",
            "6x1",
            "--frames",
            "2",
            "--cpu",
            "--format",
            "usd",
            "--out",
            p(&rope),
        ]),
        &["rope", "obj or ply"],
    );
    assert!(!rope.exists());
    std::fs::write(
        &m,
        r#"{"name": "r", "scene": "hang", "size": "6x1", "frames": 2, "format": "usd"}"#,
    )
    .unwrap();
    fails_with(
        &gpgpu(&["cloth", "batch", p(&m), "--out", p(&d.path("o2"))]),
        &["job r", "rope"],
    );

    // --force clears an earlier run's USD file along with its mesh frames.
    let again = d.path("again");
    let run = |format: &str, force: bool| {
        let mut a = vec![
            "cloth",
            "--scene",
            "hang",
            "--size",
            "6x6",
            "--frames",
            "2",
            "--cpu",
            "--format",
            format,
            "--out",
            p(&again),
        ];
        if force {
            a.push("--force");
        }
        gpgpu(&a)
    };
    ok(&run("usd", false));
    fails_with(&run("usd", false), &["--force"]);
    ok(&run("obj", true));
    assert!(!again.join("cloth.usda").exists());
    assert!(again.join("frame_00002.obj").is_file());
}

#[test]
fn a_run_that_blows_up_writes_a_file_of_the_frames_it_has() {
    let d = TempDir::new("usd-nan");
    // Wind drag on a huge-velocity, near-massless sheet diverges within a few frames.
    let scene = d.path("blow.toml");
    std::fs::write(
        &scene,
        "[cloth]\nwidth = 6\nheight = 6\nmass = 0.001\nplane = \"vertical\"\n\n[solver]\ndt = 0.1\nsubsteps = 1\n\n\
         [physics]\ndamping = 0\n\n[wind]\nvelocity = [1000, 1000, 1000]\ndrag = 100\nlift = 100\n",
    )
    .unwrap();
    let out = d.path("out");
    let err = fails_with(
        &gpgpu(&[
            "cloth",
            p(&scene),
            "--frames",
            "200",
            "--every",
            "1000",
            "--cpu",
            "--format",
            "usd",
            "--out",
            p(&out),
        ]),
        &["non-finite at frame", "last good frame", "cloth.usda"],
    );
    let frame: u64 = err
        .split("non-finite at frame ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    let good = (frame - 1) as f64;
    // The start and the last good frame, and a time range that claims no more.
    let u = cloth::UsdCloth::open(out.join("cloth.usda")).unwrap();
    assert_eq!(u.times, [0.0, good], "{err}");
    assert_eq!((u.start_time_code, u.end_time_code), (0.0, good));
    let m = u.mesh_at(good).unwrap();
    assert_eq!(m.positions.len(), 36);
    assert!(m.positions.iter().flatten().all(|v| v.is_finite()));
    assert!(m.normals.iter().flatten().all(|v| v.is_finite()));
}
