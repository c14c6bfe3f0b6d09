//! `gpgpu bench` end to end at tiny sizes: the reports exist, name the adapter, CPU and date,
//! and their numbers hang together (speedup = CPU / GPU, errors finite and where the oracle
//! says); bad input fails with a message that names the problem.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::cli::{TempDir, fails_with, fits, gpgpu, gpgpu_env, ok, p};

/// The CSV as one map per row, by column name.
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), head.len(), "ragged CSV row: {l}");
            head.iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, col: &str) -> f64 {
    let v = &row[col];
    v.parse()
        .unwrap_or_else(|_| panic!("{col} = {v:?} is not a number in {row:?}"))
}

/// Runs the cheap families at tiny sizes into `dir` and returns the CSV rows.
fn bench(dir: &Path, only: &str, sizes: &str) -> Vec<HashMap<String, String>> {
    // A short interval, so that even a run of seconds shows its plain progress lines.
    let out = gpgpu_env(
        &[
            "bench",
            "--quick",
            "--only",
            only,
            "--sizes",
            sizes,
            "--out",
            p(dir),
        ],
        &[("GPGPU_PROGRESS_SECS", "0.1")],
    );
    let stdout = ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Not a terminal: no bar drawn into the logs, but plain progress lines on stderr (and none
    // on stdout, which holds the results).
    assert!(
        !stderr.contains("eta") && stderr.contains("progress: ") && stderr.contains(" cases ("),
        "no plain progress lines, or a bar drawn to a pipe: {stderr}"
    );
    assert!(!stdout.contains("progress: "), "{stdout}");
    for col in ["case", "CPU", "GPU", "GPU wall", "speedup", "error"] {
        assert!(stdout.contains(col), "no {col} column in:\n{stdout}");
    }
    // The table fits a terminal of 100 columns; every column is in the CSV.
    fits(&stdout, 100);
    // It says how long it took, measured.
    let last = stdout.lines().last().unwrap_or("");
    assert!(
        last.starts_with("quick mode: ") && last.contains(" families in ") && last.ends_with(" s"),
        "{stdout}"
    );
    assert!(stdout.contains("bench.csv"), "{stdout}");
    assert!(
        stdout.contains("adapter: ") && stdout.contains("CPU: "),
        "{stdout}"
    );
    for f in ["bench.md", "bench.csv", "bench.json"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(dir.join("bench.md")).unwrap();
    for needle in [
        "- adapter: ",
        "driver",
        "- CPU: ",
        "- date: 20",
        "- method: quick mode: ",
    ] {
        assert!(md.contains(needle), "{needle:?} not in bench.md:\n{md}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    for key in ["adapter", "driver", "backend", "cpu", "date"] {
        let v = json["context"][key].as_str().unwrap_or("");
        assert!(!v.is_empty(), "context.{key} empty in bench.json");
    }
    let rows = read_csv(&dir.join("bench.csv"));
    assert_eq!(
        rows.len(),
        json["rows"].as_array().unwrap().len(),
        "CSV and JSON disagree"
    );
    for r in &rows {
        assert!(num(r, "gpu_wall_median_s") > 0.0, "{r:?}");
        // The renderer's CPU twins are sphere tracing's (plain and finished by bisection); the
        // other methods have only GPU rows.
        if r["family"] == "render" && !["sphere", "sphere-bisect"].contains(&r["series"].as_str()) {
            assert!(
                r["cpu_median_s"].is_empty() && r["speedup"].is_empty(),
                "{r:?}"
            );
            continue;
        }
        let (cpu, gpu) = (num(r, "cpu_median_s"), num(r, "gpu_median_s"));
        assert!(cpu > 0.0 && gpu > 0.0, "{r:?}");
        let speedup = num(r, "speedup");
        assert!(
            (speedup - cpu / gpu).abs() <= 1e-6 * speedup,
            "speedup {speedup} != {cpu} / {gpu}"
        );
        assert!(num(r, "gpu_wall_median_s") > 0.0, "{r:?}");
        assert!(num(r, "cpu_threads") >= 1.0);
        assert!(num(r, "gpu_min_s") <= gpu && gpu <= num(r, "gpu_max_s"));
        assert!(num(r, "cpu_min_s") <= cpu && cpu <= num(r, "cpu_max_s"));
        let e = num(r, "error");
        assert!(e.is_finite() && e >= 0.0, "{r:?}");
        assert!(!r["error_kind"].is_empty());
        assert!(["timestamps", "wall"].contains(&r["gpu_clock"].as_str()));
        assert!(!r["adapter"].is_empty() && !r["date"].is_empty());
    }
    rows
}

fn by_series<'a>(
    rows: &'a [HashMap<String, String>],
    family: &str,
    series: &str,
) -> Vec<&'a HashMap<String, String>> {
    let v: Vec<_> = rows
        .iter()
        .filter(|r| r["family"] == family && r["series"] == series)
        .collect();
    assert!(!v.is_empty(), "no {family} / {series} rows");
    v
}

#[test]
fn primitives_carry_cpu_gpu_speedup_and_error() {
    let d = TempDir::new("bench-prim");
    // A power of two and a length that is not a multiple of the workgroup or of 4.
    let rows = bench(d.dir(), "reduce,scan", "4096,1001");
    assert_eq!(rows.len(), 2 * (5 + 3));
    for r in by_series(&rows, "reduce", "sum-fast") {
        let e = num(r, "error");
        assert!(e < 1e-5, "fast sum off by {e}");
    }
    for r in by_series(&rows, "reduce", "sum-accurate") {
        let e = num(r, "error");
        assert!(e < 1e-12, "accurate sum off by {e}");
        assert!(num(r, "cpu_error") < 1e-15);
    }
    // Exact kernels: nothing wrong against the oracle.
    for (fam, series) in [
        ("reduce", "argmax"),
        ("reduce", "copy"),
        ("reduce", "kernel-copy"),
        ("scan", "scan"),
        ("scan", "compact"),
        ("scan", "kernel-copy"),
    ] {
        for r in by_series(&rows, fam, series) {
            assert_eq!(num(r, "error"), 0.0, "{r:?}");
        }
    }
    let sizes: Vec<&str> = by_series(&rows, "scan", "scan")
        .iter()
        .map(|r| r["size"].as_str())
        .collect();
    assert_eq!(sizes, ["4096", "1001"]);
    for f in [
        "reduce_time.svg",
        "scan_time.svg",
        "reduce_error_4096.svg",
        "reduce_error_1001.svg",
    ] {
        let svg = std::fs::read_to_string(d.path(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(svg.starts_with("<svg"), "{f}");
    }
    let err = std::fs::read_to_string(d.path("reduce_error_4096.svg")).unwrap();
    assert!(err.contains("Pareto front"));

    // A second run does not overwrite the first without --force, and leaves it alone.
    let before = std::fs::read_to_string(d.path("bench.csv")).unwrap();
    let again = gpgpu(&[
        "bench",
        "--quick",
        "--only",
        "scan",
        "--sizes",
        "64",
        "--out",
        p(d.dir()),
    ]);
    fails_with(&again, &["already exists", "--force"]);
    assert_eq!(
        std::fs::read_to_string(d.path("bench.csv")).unwrap(),
        before
    );
    ok(&gpgpu(&[
        "bench",
        "--quick",
        "--only",
        "scan",
        "--sizes",
        "64",
        "--out",
        p(d.dir()),
        "--force",
    ]));
    assert_eq!(read_csv(&d.path("bench.csv")).len(), 3);
}

#[test]
fn stencil_error_is_against_f64() {
    let d = TempDir::new("bench-stencil");
    let rows = bench(d.dir(), "stencil", "33,64");
    assert_eq!(rows.len(), 4);
    for r in by_series(&rows, "stencil", "stencil") {
        let (e, c) = (num(r, "error"), num(r, "cpu_error"));
        // Ten f32 steps of values in [0, 1): a few roundings, far from a wrong stencil.
        assert!(e > 0.0 && e < 1e-5, "GPU error {e}");
        assert!(c < 1e-5, "CPU error {c}");
    }
    assert_eq!(by_series(&rows, "stencil", "stencil")[0]["size"], "1089");
}

#[test]
fn jump_flooding_and_bakes_against_the_exact_transform() {
    let d = TempDir::new("bench-approx");
    let rows = bench(d.dir(), "edt,jfa", "96");
    let exact = by_series(&rows, "jfa", "exact");
    assert_eq!(num(exact[0], "error"), 0.0);
    for series in ["jfa", "jfa+1", "jfa+2", "1+jfa"] {
        let r = by_series(&rows, "jfa", series)[0];
        let share = num(r, "error");
        assert!((0.0..0.5).contains(&share), "{series}: {share}");
        // Jump flooding finds some seed, never one nearer than the nearest.
        assert_eq!(num(r, "max_under"), 0.0, "{series}");
        assert!(num(r, "max_over") >= 0.0);
        // The twin runs the same passes, so it is wrong where the GPU is.
        assert_eq!(num(r, "cpu_error"), share, "{series}");
    }
    assert_eq!(num(by_series(&rows, "edt", "exact")[0], "error"), 0.0);
    assert_eq!(by_series(&rows, "edt", "exact")[0]["cpu_threads"], "1");
    assert!(d.path("jfa_error_9216.svg").is_file());
    assert!(d.path("edt_error_9216.svg").is_file());

    let d = TempDir::new("bench-bake");
    let rows = bench(d.dir(), "bake", "40");
    assert_eq!(rows.len(), 2);
    let exact = by_series(&rows, "bake", "exact")[0];
    assert_eq!(exact["size"], (40 * 40 * 16).to_string());
    // The GPU's exact bake stores what the CPU twin stores, voxel for voxel.
    assert_eq!(num(exact, "error"), 0.0);
    assert_eq!(
        (num(exact, "max_over"), num(exact, "max_under")),
        (0.0, 0.0)
    );
    let jfa = by_series(&rows, "bake", "1+jfa")[0];
    assert!(num(jfa, "error") < 0.5);
    assert_eq!(num(jfa, "max_under"), 0.0);
    assert!(d.path("bake_error_25600.svg").is_file());
}

#[test]
fn renderer_methods_against_the_reference() {
    let d = TempDir::new("bench-render");
    let rows = bench(d.dir(), "render", "80");
    // Seven methods at two iteration counts, one 80 x 64 frame.
    assert_eq!(rows.len(), 14);
    for r in &rows {
        assert_eq!(r["size"], (80 * 64).to_string());
        let e = num(r, "error");
        assert!(e.is_finite() && e >= 0.0, "{r:?}");
    }
    // Only sphere tracing has CPU twins, and their speedup is the ratio of the medians.
    for series in ["sphere", "sphere-bisect"] {
        for r in by_series(&rows, "render", series) {
            let (c, g) = (num(r, "cpu_median_s"), num(r, "gpu_median_s"));
            assert!((num(r, "speedup") - c / g).abs() <= 0.05 * c / g, "{r:?}");
        }
    }
    // The bisection's finish lands nearer the surface than sphere tracing alone.
    let (plain, bisect) = (
        by_series(&rows, "render", "sphere"),
        by_series(&rows, "render", "sphere-bisect"),
    );
    assert!(
        num(bisect[1], "error") < num(plain[1], "error"),
        "{plain:?} {bisect:?}"
    );
    // More iterations of relief mapping's search never hurt.
    let relief = by_series(&rows, "render", "relief");
    assert!(
        num(relief[1], "error") <= num(relief[0], "error"),
        "{relief:?}"
    );
    assert!(d.path("render_error_5120.svg").is_file());
}

#[test]
fn help_names_every_family() {
    let o = gpgpu(&["bench", "--only", "nosuch"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let known = err
        .split("known: ")
        .nth(1)
        .expect("the error lists the families");
    let help = ok(&gpgpu(&["bench", "--help"]));
    let only = help
        .split("--only <ONLY>")
        .nth(1)
        .and_then(|t| t.split("--sizes").next())
        .unwrap()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for name in known.trim().split(", ") {
        assert!(
            only.contains(&format!(" {name},")) || only.ends_with(&format!(" {name}")),
            "--only's help lacks {name}: {only}"
        );
        // And each family's meaning of a size is listed.
        assert!(help.contains(&format!("\n  {name} ")), "{name}: {help}");
    }
}

#[test]
fn bad_input_fails_cleanly() {
    fails_with(
        &gpgpu(&["bench", "--only", "nosuch"]),
        &["unknown bench family \"nosuch\"", "reduce"],
    );
    fails_with(&gpgpu(&["bench", "--sizes", "0"]), &["at least 1"]);
    fails_with(&gpgpu(&["bench", "--sizes", "abc"]), &["abc", "not a size"]);
    fails_with(&gpgpu(&["bench", "--sizes", "64,"]), &["empty size"]);
    fails_with(&gpgpu(&["bench", "--quick", "--full"]), &["--full"]);
    fails_with(
        &gpgpu(&["bench", "--only", "edt", "--sizes", "20000"]),
        &["edt", "16384", "20000"],
    );
    fails_with(
        &gpgpu(&["bench", "--only", "stencil", "--sizes", "70000"]),
        &["stencil", "70000x70000"],
    );
    fails_with(
        &gpgpu(&["bench", "--only", "reduce", "--sizes", "2^33"]),
        &["reduce", "8589934592 elements", "2^32"],
    );
    fails_with(
        &gpgpu(&["bench", "--only", "bake", "--sizes", "12000"]),
        &["bake", "2^31"],
    );
    let d = TempDir::new("bench-bad");
    let file = d.path("a-file");
    std::fs::write(&file, "x").unwrap();
    fails_with(
        &gpgpu(&["bench", "--only", "scan", "--out", p(&file)]),
        &["a-file", "is a file"],
    );
    fails_with(
        &gpgpu(&["bench", "--only", "scan", "--out", p(&file.join("sub"))]),
        &["a-file", "cannot create the folder"],
    );
    std::fs::write(d.path("bench.md"), "mine").unwrap();
    fails_with(
        &gpgpu(&["bench", "--only", "scan", "--out", p(d.dir())]),
        &["bench.md", "already exists"],
    );
    assert_eq!(std::fs::read_to_string(d.path("bench.md")).unwrap(), "mine");
}
