//! `gpgpu cloth batch` end to end at tiny sizes: manifests (TOML sweeps, JSON lines), a job's
//! output identical to the same run of `gpgpu cloth`, resuming, shards from the command line and
//! from Slurm's and Kubernetes' variables, collect, and clear errors for bad manifests.

mod common;

use std::path::Path;

use common::cli::{TempDir, fails_with, gpgpu, gpgpu_env, ok, p};

const MANIFEST: &str = r#"
[defaults]
frames = 6
every = 3
size = "8x8"

[[job]]
name = "drape"
scene = "drape"

[[job]]
scene = "hang"
"constraints.bending.stiffness" = 0.5

[[sweep]]
scene = "hang"
"solver.iterations" = [2, 4]
substeps = [2, 3]
"#;

fn rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    // No field of these jobs holds a quoted comma but the device's name, which is column 3.
    text.lines()
        .skip(1)
        .map(|l| {
            let mut v: Vec<String> = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            for c in l.chars() {
                match c {
                    '"' => quoted = !quoted,
                    ',' if !quoted => v.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            v.push(cur);
            v
        })
        .collect()
}

fn names(dir: &Path) -> Vec<String> {
    rows(dir).into_iter().map(|r| r[0].clone()).collect()
}

#[test]
fn a_toml_sweep_runs_every_job_into_its_folder_as_gpgpu_cloth_would() {
    let d = TempDir::new("batch-run");
    let m = d.path("m.toml");
    std::fs::write(&m, MANIFEST).unwrap();
    let out = d.path("out");
    let stdout = ok(&gpgpu(&["cloth", "batch", p(&m), "--out", p(&out)]));
    assert!(
        stdout.contains("6 jobs: 6 done, 0 failed, 0 not finished"),
        "{stdout}"
    );
    assert_eq!(
        names(&out),
        [
            "drape",
            "job00002",
            "hang-solver.iterations=2-substeps=2",
            "hang-solver.iterations=2-substeps=3",
            "hang-solver.iterations=4-substeps=2",
            "hang-solver.iterations=4-substeps=3",
        ]
    );
    for r in rows(&out) {
        assert_eq!(
            (r[1].as_str(), r[2].as_str(), r[6].as_str()),
            ("done", "0", "6")
        );
    }
    // The sweep's keys reached the scenes.
    let scene = std::fs::read_to_string(out.join("hang-solver.iterations_4-substeps_3/scene.toml"))
        .unwrap();
    assert!(
        scene.contains("iterations = 4") && scene.contains("substeps = 3"),
        "{scene}"
    );
    let scene = std::fs::read_to_string(out.join("job00002/scene.toml")).unwrap();
    assert!(scene.contains("bending = { stiffness = 0.5") || scene.contains("stiffness = 0.5"));

    // The same job run alone by `gpgpu cloth`, from the scene the job wrote, gives the same
    // frames and stats, byte for byte.
    let job = out.join("hang-solver.iterations_2-substeps_3");
    let lone_scene = d.path("lone.toml");
    std::fs::copy(job.join("scene.toml"), &lone_scene).unwrap();
    let alone = d.path("alone2");
    ok(&gpgpu(&[
        "cloth",
        p(&lone_scene),
        "--frames",
        "6",
        "--every",
        "3",
        "--out",
        p(&alone),
    ]));
    for f in ["stats.csv", "frame_00003.obj", "frame_00006.obj"] {
        assert_eq!(
            std::fs::read(job.join(f)).unwrap(),
            std::fs::read(alone.join(f)).unwrap(),
            "{f}"
        );
    }

    // A rerun skips every finished job; a lost summary (a crash mid-job) reruns that job only,
    // and the stale frame it left is gone.
    let again = ok(&gpgpu(&["cloth", "batch", p(&m), "--out", p(&out)]));
    assert!(
        again.contains("ran 0 jobs") && again.contains("skipped 6"),
        "{again}"
    );
    std::fs::remove_file(out.join("drape/summary.json")).unwrap();
    std::fs::write(out.join("drape/frame_00099.obj"), "stale").unwrap();
    let resumed = ok(&gpgpu(&["cloth", "batch", p(&m), "--out", p(&out)]));
    assert!(
        resumed.contains("ran 1 jobs") && resumed.contains("skipped 5"),
        "{resumed}"
    );
    assert!(!out.join("drape/frame_00099.obj").exists());
    let forced = ok(&gpgpu(&[
        "cloth",
        "batch",
        p(&m),
        "--out",
        p(&out),
        "--force",
        "--cpu",
    ]));
    assert!(forced.contains("ran 6 jobs"), "{forced}");

    // Another manifest into the same folder is refused, and nothing there changes.
    std::fs::write(&m, MANIFEST.replace("frames = 6", "frames = 5")).unwrap();
    let before = std::fs::read(out.join("summary.csv")).unwrap();
    fails_with(
        &gpgpu(&["cloth", "batch", p(&m), "--out", p(&out)]),
        &["holds a batch of another manifest", "--force"],
    );
    assert_eq!(std::fs::read(out.join("summary.csv")).unwrap(), before);
}

#[test]
fn shards_split_a_manifest_and_collect_merges_them() {
    let d = TempDir::new("batch-shards");
    let m = d.path("m.jsonl");
    let jobs: Vec<String> = (0..5)
        .map(|i| {
            format!(
                r#"{{"name": "j{i}", "scene": "hang", "size": "6x6", "frames": 2, "physics": {{"damping": 0.{i}}}}}"#
            )
        })
        .collect();
    std::fs::write(&m, jobs.join("\n") + "\n\n").unwrap();
    let out = d.path("out");
    let run = |extra: &[&str], env: &[(&str, &str)]| {
        gpgpu_env(
            &[
                &["cloth", "batch", p(&m), "--out", p(&out), "--cpu"][..],
                extra,
            ]
            .concat(),
            env,
        )
    };
    let first = ok(&run(&["--shard", "2/2"], &[]));
    assert!(
        first.contains("5 jobs: 2 done, 0 failed, 3 not finished"),
        "{first}"
    );
    assert_eq!(names(&out), ["j1", "j3"]);
    // Slurm's array task 1 of tasks 1..=2 is shard 1/2.
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ];
    let second = ok(&run(&[], &slurm));
    assert!(second.contains("5 jobs: 5 done"), "{second}");
    let collected = ok(&gpgpu(&["cloth", "batch", "collect", p(&out)]));
    assert!(
        collected.contains("5 jobs: 5 done, 0 failed, 0 not finished"),
        "{collected}"
    );
    assert_eq!(names(&out), ["j0", "j1", "j2", "j3", "j4"]);
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(csv.contains(r#""{""physics.damping"":0.3}""#), "{csv}");

    // A Kubernetes index needs the shard count beside it.
    fails_with(
        &run(&[], &[("JOB_COMPLETION_INDEX", "0")]),
        &["GPGPU_SHARD_COUNT is not"],
    );
    let k8s = ok(&run(
        &["--json"],
        &[("JOB_COMPLETION_INDEX", "2"), ("GPGPU_SHARD_COUNT", "3")],
    ));
    let last: serde_json::Value = serde_json::from_str(k8s.lines().last().unwrap()).unwrap();
    assert_eq!(last["shard"], "3/3");
    assert_eq!(last["skipped"], 1);
    fails_with(&run(&["--shard", "3/2"], &[]), &["--shard", "1 <= K <= N"]);
}

#[test]
fn every_adapter_takes_jobs_with_devices_all() {
    let d = TempDir::new("batch-devices");
    let m = d.path("m.jsonl");
    let jobs: Vec<String> = (0..6)
        .map(|i| format!(r#"{{"name": "d{i}", "scene": "hang", "size": "6x6", "frames": 3}}"#))
        .collect();
    std::fs::write(&m, jobs.join("\n")).unwrap();
    let out = d.path("out");
    let stdout = ok(&gpgpu(&[
        "cloth",
        "batch",
        p(&m),
        "--out",
        p(&out),
        "--devices",
        "all",
    ]));
    assert!(stdout.contains("6 jobs: 6 done"), "{stdout}");
    // Each job ran on one of the adapters the run names.
    let ran_on = stdout.lines().next().unwrap();
    for r in rows(&out) {
        assert!(
            ran_on.contains(r[3].as_str()),
            "{} ran on {:?}, not in {ran_on:?}",
            r[0],
            r[3]
        );
    }
}

#[test]
fn bad_manifests_are_refused_with_the_line_and_key_at_fault() {
    let d = TempDir::new("batch-bad");
    let out = d.path("out");
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "a.jsonl",
            "{\"scene\": \"hang\"}\n{\"frame\": 3}\n",
            &["a.jsonl:2", "unknown key \"frame\""],
        ),
        (
            "b.jsonl",
            "{\"scene\": \"hang\"\n",
            &["b.jsonl:1", "not JSON"],
        ),
        (
            "c.jsonl",
            "{\"name\": \"x\"}\n{\"name\": \"x\"}\n",
            &["c.jsonl:2", "\"x\" is also at", "c.jsonl:1"],
        ),
        ("d.jsonl", "{\"scene\": \"nope\"}\n", &["d.jsonl:1", "nope"]),
        (
            "e.jsonl",
            "{\"physics.damping\": -1}\n",
            &["physics.damping", "out of range"],
        ),
        ("f.jsonl", "", &["no jobs"]),
        (
            "g.toml",
            "[[sweep]]\nsize = []\n",
            &["size is an empty list"],
        ),
        ("h.toml", "jobs = 1\n", &["unknown key \"jobs\""]),
        ("i.yaml", "", &[".jsonl", ".toml"]),
        (
            "j.jsonl",
            "{\"name\": \"a/b\"}\n{\"name\": \"a_b\"}\n",
            &["share folder"],
        ),
    ];
    for (name, text, needles) in cases {
        let m = d.path(name);
        std::fs::write(&m, text).unwrap();
        fails_with(
            &gpgpu(&["cloth", "batch", p(&m), "--out", p(&out), "--cpu"]),
            needles,
        );
        assert!(
            !out.exists(),
            "{name}: nothing is written for a bad manifest"
        );
    }
    fails_with(
        &gpgpu(&["cloth", "batch", "collect", p(d.dir())]),
        &["no batch.json"],
    );
}

/// Every file a job folder holds but its summary (whose times differ), by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.file_name().unwrap() != "summary.json")
        .map(|f| {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&f).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn batched_worlds_write_what_one_job_at_a_time_writes() {
    let d = TempDir::new("batch-worlds");
    // A sheet in an updraft: nearly massless it blows up (non-finite), with mass it flutters.
    std::fs::write(
        d.path("gust.toml"),
        r#"name = "gust"
[cloth]
width = 5
height = 3
spacing = 0.1
mass = 1.0
[solver]
dt = 0.1
substeps = 1
[wind]
velocity = [0.0, 100.0, 0.0]
drag = 100.0
lift = 0.0
"#,
    )
    .unwrap();
    let mut jobs = Vec::new();
    for (i, (b, g)) in [(0.1, -9.81), (0.9, -9.81), (0.5, -4.0)].iter().enumerate() {
        jobs.push(format!(
            r#"{{"name": "d{i}", "scene": "drape", "size": "9x7", "frames": 7, "every": 3, "constraints.bending.stiffness": {b}, "physics.gravity": [0.3, {g}, 0.0]}}"#
        ));
    }
    for (i, (m, drag)) in [(1.0, 0.5), (0.001, 100.0), (2.0, 0.2)].iter().enumerate() {
        jobs.push(format!(
            r#"{{"name": "g{i}", "scene": "gust.toml", "frames": 30, "every": 4, "cloth.mass": {m}, "wind.drag": {drag}}}"#
        ));
    }
    jobs.push(
        r#"{"name": "hang", "scene": "hang", "size": "6x6", "frames": 7, "every": 3}"#.into(),
    );
    let m = d.path("m.jsonl");
    std::fs::write(&m, jobs.join("\n")).unwrap();
    let (a, b) = (d.path("batched"), d.path("alone"));
    let batched = gpgpu(&["cloth", "batch", p(&m), "--out", p(&a)]);
    let alone = gpgpu(&["cloth", "batch", p(&m), "--out", p(&b), "--no-batch"]);
    let err = String::from_utf8_lossy(&batched.stderr);
    assert!(
        err.contains("6 jobs in 2 batches of worlds (largest 3), 1 alone"),
        "{err}"
    );
    for o in [&batched, &alone] {
        // The job that blows up fails, alone or batched, and it alone.
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("1 jobs failed: g1 (") && e.contains("non-finite"),
            "{e}"
        );
    }
    for r in rows(&a) {
        let name = &r[0];
        assert_eq!(r[1], if name == "g1" { "failed" } else { "done" }, "{name}");
        let (ja, jb) = (a.join(name), b.join(name));
        assert_eq!(outputs(&ja), outputs(&jb), "{name}");
        let sa: serde_json::Value =
            serde_json::from_slice(&std::fs::read(ja.join("summary.json")).unwrap()).unwrap();
        let sb: serde_json::Value =
            serde_json::from_slice(&std::fs::read(jb.join("summary.json")).unwrap()).unwrap();
        for k in [
            "status",
            "nan",
            "error",
            "frames_run",
            "max_strain",
            "kinetic_energy",
        ] {
            assert_eq!(sa[k], sb[k], "{name} {k}");
        }
    }
    assert_eq!(rows(&a).len(), 7);
}
