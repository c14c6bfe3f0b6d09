//! `gpgpu cloth` and `gpgpu cloth sweep` end to end, on the CPU twin at tiny sizes: the files a
//! run writes, what it refuses, and clear errors (never a panic) for bad scenes and arguments.

mod common;

use std::path::Path;
use std::process::Command;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};

fn files_with_ext(dir: &Path, ext: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(ext))
        .collect();
    v.sort();
    v
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path).unwrap().to_rgb8()
}

#[test]
fn a_run_writes_meshes_stats_images_and_a_summary() {
    let d = TempDir::new("run");
    let out = d.path("out");
    let args = [
        "cloth", "--scene", "drape", "--size", "8x6", "--frames", "7", "--every", "3", "--cpu",
    ];
    let stdout = ok(&gpgpu(&[&args[..], &["--out", p(&out)]].concat()));
    // Meshes at frames 3 and 6, and the last frame, 7.
    assert_eq!(
        files_with_ext(&out, ".obj"),
        ["frame_00003.obj", "frame_00006.obj", "frame_00007.obj"]
    );
    let obj = std::fs::read_to_string(out.join("frame_00007.obj")).unwrap();
    let count = |prefix: &str| obj.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!((count("v "), count("vn "), count("vt ")), (48, 48, 48));
    assert_eq!(count("f "), 2 * 7 * 5);

    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let rows: Vec<&str> = stats.lines().collect();
    assert_eq!(rows.len(), 7 + 1, "{stats}");
    assert!(rows[0].starts_with("frame,time,"));
    assert!(rows[7].starts_with("7,0.116667,"), "{}", rows[7]);

    let last = png(&out.join("last.png"));
    assert_eq!(last.dimensions(), (960, 720));
    let sheet = png(&out.join("contact_sheet.png"));
    // Six evenly spaced frames (0, 1, 3, 4, 6, 7) as 3 x 2 tiles of 320 x 240.
    assert_eq!(sheet.dimensions(), (4 + 3 * 324, 4 + 2 * 244));
    let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(
        scene.contains("width = 8") && scene.contains("height = 6"),
        "{scene}"
    );
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert_eq!(summary, stdout);
    for key in [
        "frames       7 of 7",
        "ms/frame",
        "strain",
        "energy",
        "penetration",
        "skipped while sleeping",
        "CPU",
        "pictures     CPU rasteriser, no shadows (--cpu)",
    ] {
        assert!(summary.contains(key), "{key:?} not in {summary}");
    }
}

#[test]
fn a_self_collision_run_writes_the_checker_columns() {
    let d = TempDir::new("run-selfcol");
    let out = d.path("out");
    let args = [
        "cloth", "--scene", "layers", "--size", "8x8", "--frames", "4", "--every", "2", "--cpu",
    ];
    ok(&gpgpu(&[&args[..], &["--out", p(&out)]].concat()));
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let rows: Vec<Vec<&str>> = stats.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4 + 1, "{stats}");
    let n = rows[0].len();
    assert_eq!(
        rows[0][n - 2..],
        ["intersections", "min_distance"],
        "{stats}"
    );
    for r in &rows[1..] {
        assert_eq!(r.len(), n, "{r:?}");
        // The CPU twin checks every frame: no pair intersects, the distance is a number.
        assert_eq!(r[n - 2], "0", "{r:?}");
        assert!(r[n - 1].parse::<f64>().is_ok(), "{r:?}");
    }
    // Four sheets of 8 x 8: no triangle across two sheets.
    let obj = std::fs::read_to_string(out.join("frame_00004.obj")).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        4 * 2 * 7 * 7
    );
}

#[test]
fn the_summary_says_plainly_when_the_cloth_ends_over_its_stretch_limit() {
    let d = TempDir::new("limit");
    // A sheet hanging from its top corners stretches more than 0.1% at once, and less than 50%.
    for (limit, says) in [
        ("0.001", "limit        OVER: the cloth ends stretched by"),
        (
            "0.5",
            "limit        within its stretch limit 0.5 in every frame",
        ),
    ] {
        let scene = d.path(&format!("limit {limit}.toml"));
        std::fs::write(
            &scene,
            format!(
                "[cloth]\nwidth = 6\nheight = 6\nplane = \"vertical\"\n\n[constraints]\n\
                 stretch_limit = {limit}\n\n[[pins]]\nselect = \"top_corners\"\n"
            ),
        )
        .unwrap();
        let out = d.path(&format!("out {limit}"));
        let args = [
            "cloth",
            p(&scene),
            "--frames",
            "5",
            "--cpu",
            "--out",
            p(&out),
        ];
        let summary = ok(&gpgpu(&args));
        assert!(summary.contains(says), "{says:?} not in {summary}");
        if limit == "0.001" {
            assert!(
                summary.contains("over its stretch limit 0.001 (over it in 5 of 5 frames)"),
                "{summary}"
            );
        }
    }
    // A scene without a stretch limit has no such line.
    let out = d.path("out none");
    let summary = ok(&gpgpu(&[
        "cloth",
        "--scene",
        "hang",
        "--size",
        "6x6",
        "--frames",
        "2",
        "--cpu",
        "--out",
        p(&out),
    ]));
    assert!(!summary.contains("limit "), "{summary}");
}

#[test]
fn the_default_path_runs_the_gpu_solver() {
    let d = TempDir::new("gpu");
    let out = d.path("out");
    let o = gpgpu(&[
        "cloth",
        "--size",
        "8x8",
        "--frames",
        "4",
        "--every",
        "2",
        "--out",
        p(&out),
    ]);
    let stdout = ok(&o);
    let device = stdout.lines().find(|l| l.starts_with("device")).unwrap();
    // Where no adapter opens (not on CI, which has lavapipe) the run says it fell back.
    assert!(
        !device.contains("CPU (") || device.contains("no GPU could be opened"),
        "{device}"
    );
    assert_eq!(
        files_with_ext(&out, ".obj"),
        ["frame_00002.obj", "frame_00004.obj"]
    );
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    assert_eq!(stats.lines().count(), 4 + 1);
    // The cloth falls: the last row's time is 4 frames in and something moved.
    let last: Vec<&str> = stats.lines().last().unwrap().split(',').collect();
    assert_eq!(last[1], "0.066667");
    assert!(
        last[9].parse::<f64>().unwrap() > 0.1,
        "max speed {}",
        last[9]
    );
    png(&out.join("last.png"));
}

#[test]
fn ply_frames_and_scene_overrides() {
    let d = TempDir::new("ply");
    let out = d.path("out");
    let args = [
        "cloth",
        "--scene",
        "hang",
        "--size",
        "5x4",
        "--frames",
        "4",
        "--every",
        "2",
        "--substeps",
        "3",
        "--iterations",
        "2",
        "--solver",
        "colored",
        "--format",
        "ply",
        "--cpu",
        "--out",
        p(&out),
    ];
    let stdout = ok(&gpgpu(&args));
    assert!(
        stdout.contains("5x4 particles, 3 substeps x 2 iterations, colored"),
        "{stdout}"
    );
    assert_eq!(
        files_with_ext(&out, ".ply"),
        ["frame_00002.ply", "frame_00004.ply"]
    );
    let ply = std::fs::read(out.join("frame_00004.ply")).unwrap();
    assert!(ply.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    assert!(String::from_utf8_lossy(&ply).contains("element vertex 20\n"));
    let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(
        scene.contains("substeps = 3") && scene.contains("method = \"colored\""),
        "{scene}"
    );
}

#[test]
fn a_folder_that_is_not_empty_needs_force() {
    let d = TempDir::new("force");
    let out = d.path("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    std::fs::write(out.join("frame_00099.obj"), "stale").unwrap();
    let args = [
        "cloth",
        "--size",
        "4x4",
        "--frames",
        "2",
        "--cpu",
        "--out",
        p(&out),
    ];
    fails_with(&gpgpu(&args), &["is not empty", "--force"]);
    assert!(
        !out.join("stats.csv").exists(),
        "wrote into a folder it refused"
    );

    ok(&gpgpu(&[&args[..], &["--force"]].concat()));
    // The earlier run's mesh frames go, other files stay.
    assert_eq!(files_with_ext(&out, ".obj"), ["frame_00002.obj"]);
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).unwrap(),
        "mine"
    );
    // An empty existing folder is fine without --force.
    let empty = d.path("empty");
    std::fs::create_dir_all(&empty).unwrap();
    ok(&gpgpu(&[
        "cloth",
        "--size",
        "4x4",
        "--frames",
        "1",
        "--cpu",
        "--out",
        p(&empty),
    ]));
}

#[test]
fn scene_mistakes_name_the_line() {
    let d = TempDir::new("scene");
    let bad = d.path("bad.toml");
    std::fs::write(
        &bad,
        "name = \"x\"\n\n[cloth]\nwidth = 8\nheight = 8\nstifness = 3\n",
    )
    .unwrap();
    let out = d.path("out");
    let err = fails_with(
        &gpgpu(&["cloth", p(&bad), "--cpu", "--out", p(&out)]),
        &["bad.toml", "line 6", "stifness"],
    );
    assert!(
        !out.exists(),
        "created the output folder for a bad scene: {err}"
    );

    let range = d.path("range.toml");
    std::fs::write(
        &range,
        "[cloth]\nwidth = 8\nheight = 8\n\n[solver]\nsubsteps = 0\n",
    )
    .unwrap();
    fails_with(
        &gpgpu(&["cloth", p(&range), "--cpu", "--out", p(&out)]),
        &["line 6", "solver.substeps"],
    );

    fails_with(
        &gpgpu(&["cloth", "--scene", "nope", "--out", p(&out)]),
        &["unknown built-in scene", "drape"],
    );
    fails_with(
        &gpgpu(&["cloth", p(&d.path("missing.toml")), "--out", p(&out)]),
        &["missing.toml"],
    );
}

#[test]
fn bad_arguments_are_refused() {
    let d = TempDir::new("args");
    let out = d.path("out");
    let o = p(&out);
    fails_with(
        &gpgpu(&["cloth", "--size", "8", "--out", o]),
        &["--size", "WIDTHxHEIGHT"],
    );
    fails_with(
        &gpgpu(&["cloth", "--size", "0x8", "--out", o]),
        &["--size", "from 1 to 2048"],
    );
    fails_with(
        &gpgpu(&["cloth", "--size", "4096x8", "--out", o]),
        &["--size", "from 1 to 2048"],
    );
    fails_with(&gpgpu(&["cloth", "--size", "1x1", "--out", o]), &["1x1"]);
    fails_with(
        &gpgpu(&["cloth", "--substeps", "0", "--out", o]),
        &["--substeps"],
    );
    fails_with(
        &gpgpu(&["cloth", "--frames", "0", "--out", o]),
        &["--frames"],
    );
    fails_with(&gpgpu(&["cloth", "--every", "0", "--out", o]), &["--every"]);
    fails_with(
        &gpgpu(&["cloth", "--solver", "euler", "--out", o]),
        &["--solver", "jacobi"],
    );
    fails_with(&gpgpu(&["cloth", "--cpu"]), &["--out"]);
    assert!(!out.exists());
}

#[test]
fn a_blow_up_names_the_frame_and_keeps_the_last_good_mesh() {
    let d = TempDir::new("nan");
    // Wind drag on a heavy-tailed, huge-velocity sheet: explicit aerodynamics diverge quickly.
    let scene = d.path("blow.toml");
    std::fs::write(
        &scene,
        "[cloth]\nwidth = 6\nheight = 6\nmass = 0.001\nplane = \"vertical\"\n\n[solver]\ndt = 0.1\nsubsteps = 1\n\n\
         [physics]\ndamping = 0\n\n[wind]\nvelocity = [1000, 1000, 1000]\ndrag = 100\nlift = 100\n",
    )
    .unwrap();
    let out = d.path("out");
    let o = gpgpu(&[
        "cloth",
        p(&scene),
        "--frames",
        "200",
        "--every",
        "1000",
        "--cpu",
        "--out",
        p(&out),
    ]);
    let err = fails_with(
        &o,
        &["non-finite at frame", "likely cause", "last good frame"],
    );
    let frame: u64 = err
        .split("non-finite at frame ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    let good = frame - 1;
    assert!(frame < 200, "{err}");
    let mesh = out.join(format!("frame_{good:05}.obj"));
    assert!(err.contains(p(&mesh)), "{err}");
    let obj = std::fs::read_to_string(&mesh).unwrap();
    assert!(
        obj.lines()
            .filter(|l| l.starts_with("v "))
            .all(|l| !l.contains("NaN") && !l.contains("inf"))
    );
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    assert_eq!(stats.lines().count() as u64, good + 1);
    png(&out.join("last.png"));
}

#[cfg(unix)]
#[test]
fn ctrl_c_writes_what_there_is() {
    let d = TempDir::new("ctrlc");
    let out = d.path("out");
    let child = Command::new(env!("CARGO_BIN_EXE_gpgpu"))
        .args([
            "cloth",
            "--size",
            "24x24",
            "--frames",
            "1000000",
            "--every",
            "1",
            "--cpu",
            "--out",
            p(&out),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The handler is in place once frames are being written.
    let t = std::time::Instant::now();
    while !out.join("frame_00002.obj").exists() {
        assert!(t.elapsed().as_secs() < 60, "no frames written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = fails_with(&o, &["interrupted at frame", "of 1000000"]);
    let frame: u64 = err
        .split("interrupted at frame ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    assert_eq!(stats.lines().count() as u64, frame + 1);
    assert!(out.join(format!("frame_{frame:05}.obj")).exists());
    png(&out.join("last.png"));
    png(&out.join("contact_sheet.png"));
    assert!(
        std::fs::read_to_string(out.join("summary.txt"))
            .unwrap()
            .contains(&format!("{frame} of 1000000"))
    );
}

#[test]
fn sweep_writes_its_table_csv_and_plots() {
    let d = TempDir::new("sweep");
    let out = d.path("out");
    let args = [
        "cloth",
        "sweep",
        "--scene",
        "hang",
        "--substeps",
        "1,4",
        "--iterations",
        "1",
        "--solver",
        "jacobi,colored",
        "--frames",
        "5",
        "--size",
        "6x6",
        "--reference",
        "8x2",
        "--cpu",
        "--out",
        p(&out),
    ];
    let stdout = ok(&gpgpu(&args));
    assert!(stdout.contains("4 runs (0 failed)"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    for r in &rows {
        assert_eq!(
            (r[0], r[1], r[2], r[6], r[18]),
            ("hang", "6", "6", "5", "ok"),
            "{r:?}"
        );
        let (t, rms, max): (f64, f64, f64) = (
            r[7].parse().unwrap(),
            r[9].parse().unwrap(),
            r[10].parse().unwrap(),
        );
        assert!(t > 0.0 && rms > 0.0 && max >= rms, "{r:?}");
    }
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("## hang (6x6)") && md.contains("| colored | 4 | 1 |"),
        "{md}"
    );
    assert!(md.contains("Reference 8x2 colored"), "{md}");
    for svg in ["sweep_hang_error.svg", "sweep_hang_strain.svg"] {
        let s = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(s.starts_with("<svg") && s.contains("Pareto front"), "{svg}");
    }
    // Refuses to overwrite, like the runner.
    fails_with(&gpgpu(&args), &["is not empty", "--force"]);
}

#[test]
fn a_sweep_run_equal_to_the_reference_has_zero_error() {
    let d = TempDir::new("sweep0");
    let out = d.path("out");
    let args = [
        "cloth",
        "sweep",
        "--scene",
        "drape",
        "--substeps",
        "2,8",
        "--iterations",
        "2",
        "--solver",
        "colored",
        "--frames",
        "30",
        "--size",
        "6x6",
        "--reference",
        "8x2",
        "--cpu",
        "--out",
        p(&out),
    ];
    ok(&gpgpu(&args));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rms: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(9).unwrap().parse().unwrap())
        .collect();
    // The same settings as the reference (the CPU twin is deterministic), and a coarser run.
    assert_eq!(rms.len(), 2);
    assert!(rms[0] > 1e-6, "{csv}");
    assert_eq!(rms[1], 0.0, "{csv}");
}

#[test]
fn a_scene_with_a_mesh_collider_bakes_it_once_and_names_bad_meshes() {
    let d = TempDir::new("mesh-collider");
    // An OBJ next to the scene, named relative to it: a 0.6 m box the cloth falls onto.
    let m = mesh::shapes::cuboid([0.3, 0.2, 0.3]);
    let mut obj = String::new();
    for v in &m.positions {
        obj += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for t in &m.triangles {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(d.path("block.obj"), obj).unwrap();
    let scene = "[cloth]\nwidth = 8\nheight = 8\nspacing = 0.1\norigin = [0.0, 0.3, 0.0]\n\
                 [[colliders]]\nshape = \"mesh\"\nmesh = \"block.obj\"\nresolution = 16\n\
                 sign = \"pseudonormal\"\n";
    std::fs::write(d.path("scene.toml"), scene).unwrap();
    let cache = d.path("cache");
    let env = [("GPGPU_CACHE_DIR", p(&cache))];
    let scene_file = d.path("scene.toml");
    let run = |out: &str| {
        let out = d.path(out);
        let args = [
            "cloth",
            p(&scene_file),
            "--frames",
            "12",
            "--cpu",
            "--out",
            p(&out),
        ];
        ok(&common::cli::gpgpu_env(&args, &env))
    };
    let first = run("a");
    assert!(
        first.contains("collider 0") && first.contains("block.obj"),
        "{first}"
    );
    let cached: Vec<_> = std::fs::read_dir(cache.join("sdf")).unwrap().collect();
    assert_eq!(cached.len(), 1, "one field in the cache");
    // The second run reads the cached field: the same frames, byte for byte.
    run("b");
    assert_eq!(
        std::fs::read(d.path("a/stats.csv")).unwrap(),
        std::fs::read(d.path("b/stats.csv")).unwrap()
    );
    // The block holds the cloth up: what lies over its top (y = 0.2) rests on it.
    let last = std::fs::read_to_string(d.path("a/frame_00012.obj")).unwrap();
    let mut over = 0;
    for l in last.lines().filter(|l| l.starts_with("v ")) {
        let v: Vec<f64> = l[2..]
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        if v[0].abs() < 0.2 && v[2].abs() < 0.2 {
            over += 1;
            assert!(
                v[1] > 0.2 && v[1] < 0.23,
                "a particle over the block at y = {}",
                v[1]
            );
        }
    }
    assert!(over >= 9, "{over} particles over the block");
    // A mesh file that is not there, and one that is empty, are named with their collider.
    let bad = scene.replace("block.obj", "nothere.obj");
    std::fs::write(d.path("bad.toml"), bad).unwrap();
    let (bad_file, c) = (d.path("bad.toml"), d.path("c"));
    let bad_run = [
        "cloth",
        p(&bad_file),
        "--frames",
        "1",
        "--cpu",
        "--out",
        p(&c),
    ];
    let o = common::cli::gpgpu_env(&bad_run, &env);
    fails_with(&o, &["collider 0", "nothere.obj", "cannot read"]);
    std::fs::write(d.path("empty.obj"), "").unwrap();
    std::fs::write(d.path("bad.toml"), scene.replace("block.obj", "empty.obj")).unwrap();
    let o = common::cli::gpgpu_env(&bad_run, &env);
    fails_with(&o, &["collider 0", "empty.obj"]);
    let left = std::fs::read_dir(&c).map_or(0, |d| d.count());
    assert_eq!(left, 0, "a failed run writes nothing");
}

#[test]
fn a_mesh_cloth_scene_writes_frames_in_the_files_topology() {
    let d = TempDir::new("mesh");
    // Two quads with a UV seam down the middle: 8 file vertices, 6 particles once welded.
    std::fs::write(
        d.path("sheet.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         f 1/1 2/2 3/3 4/4\nf 5/5 6/6 7/7 8/8\n",
    )
    .unwrap();
    let scene = d.path("sheet.toml");
    std::fs::write(
        &scene,
        "name = \"sheet\"\n[cloth]\nmesh = \"sheet.obj\"\nscale = 0.5\n[[pins]]\nvertices = [3, 6]\n",
    )
    .unwrap();
    let out = d.path("out");
    let args = [
        "cloth",
        p(&scene),
        "--frames",
        "5",
        "--every",
        "2",
        "--cpu",
        "--out",
        p(&out),
    ];
    let stdout = ok(&gpgpu(&args));
    assert_eq!(
        files_with_ext(&out, ".obj"),
        ["frame_00002.obj", "frame_00004.obj", "frame_00005.obj"]
    );
    let obj = std::fs::read_to_string(out.join("frame_00005.obj")).unwrap();
    let count = |prefix: &str| obj.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!(
        (count("v "), count("vn "), count("vt "), count("f ")),
        (8, 8, 8, 4)
    );
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    assert_eq!(stats.lines().count(), 6, "{stats}");
    assert!(
        stdout.contains("6 particles") && stdout.contains("welded 2"),
        "{stdout}"
    );
    assert!(stdout.contains("colours"), "{stdout}");
    assert_eq!(png(&out.join("last.png")).dimensions(), (960, 720));
    // gpgpu render draws a mesh cloth's folder too.
    let img = d.path("render.png");
    ok(&gpgpu(&[
        "render",
        p(&out),
        "--size",
        "160x120",
        "--out",
        p(&img),
    ]));
    assert_eq!(png(&img).dimensions(), (160, 120));
    // The scene written beside the output still finds its mesh.
    let written = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    let again = d.path("again");
    std::fs::write(d.path("copy.toml"), &written).unwrap();
    let copy = d.path("copy.toml");
    ok(&gpgpu(&[
        "cloth",
        p(&copy),
        "--frames",
        "1",
        "--cpu",
        "--out",
        p(&again),
    ]));
    // Grid-only flags are refused with the reason.
    fails_with(
        &gpgpu(&[
            "cloth",
            p(&scene),
            "--size",
            "8x8",
            "--cpu",
            "--out",
            p(&d.path("x")),
        ]),
        &["--size is for grid cloths"],
    );
    // A non-manifold mesh is an error naming the edge.
    std::fs::write(
        d.path("fin.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap();
    std::fs::write(d.path("fin.toml"), "[cloth]\nmesh = \"fin.obj\"\n").unwrap();
    let fin = d.path("fin.toml");
    fails_with(
        &gpgpu(&["cloth", p(&fin), "--cpu", "--out", p(&d.path("y"))]),
        &["non-manifold", "file vertices 0 and 1"],
    );
}
