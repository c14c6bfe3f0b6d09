//! `gpgpu cloth sweep`'s errors that chaos leaves stable (Hausdorff distance of the final
//! shapes, sag, time-averaged kinetic energy, peak strain): computed, zero for a run equal to
//! the reference, larger for a coarser setting; written to the CSV, the JSON, the table and a
//! plot each; and plain progress lines on a stderr that is not a terminal.

mod common;

use std::collections::HashMap;

use common::cli::{TempDir, gpgpu_env, ok, p};

const MEASURES: [&str; 6] = [
    "rms_error_m",
    "max_error_m",
    "hausdorff_m",
    "sag_error_m",
    "energy_error_rel",
    "peak_strain_error",
];

#[test]
fn stable_errors_are_zero_for_the_reference_and_grow_as_the_setting_coarsens() {
    let d = TempDir::new("sweep-stable");
    let out = d.path("out");
    let o = gpgpu_env(
        &[
            "cloth",
            "sweep",
            "--scene",
            "hang",
            "--substeps",
            "1,4,16",
            "--iterations",
            "2",
            "--solver",
            "colored",
            "--frames",
            "30",
            "--size",
            "10x10",
            "--reference",
            "16x2",
            "--cpu",
            "--out",
            p(&out),
        ],
        &[("GPGPU_PROGRESS_SECS", "0.02")],
    );
    let stdout = ok(&o);
    assert!(stdout.contains("3 runs (0 failed)"), "{stdout}");
    // Not a terminal: plain progress lines, on stderr only.
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr
            .lines()
            .any(|l| l.starts_with("progress: ") && l.contains(" runs (")),
        "no progress lines on stderr: {stderr}"
    );
    assert!(!stdout.contains("progress: "), "{stdout}");

    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<HashMap<&str, &str>> = lines
        .map(|l| head.iter().copied().zip(l.split(',')).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let get = |substeps: &str, col: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| r["substeps"] == substeps)
            .unwrap_or_else(|| panic!("no row of {substeps} substeps in {csv}"));
        assert_eq!(r["status"], "ok", "{r:?}");
        r[col]
            .parse()
            .unwrap_or_else(|_| panic!("{col} = {:?} is not a number", r[col]))
    };
    // The run with the reference's settings is the reference (the CPU twin is deterministic).
    for m in MEASURES {
        assert_eq!(
            get("16", m),
            0.0,
            "{m} of the reference against itself: {csv}"
        );
    }
    // Coarser settings end farther from the reference's shape, by every stable measure.
    for m in [
        "hausdorff_m",
        "sag_error_m",
        "energy_error_rel",
        "peak_strain_error",
    ] {
        let (coarse, fine) = (get("1", m), get("4", m));
        assert!(
            coarse > fine && fine > 0.0 && coarse.is_finite(),
            "{m}: 1 substep {coarse}, 4 substeps {fine}: {csv}"
        );
    }
    // A shape is at most as far as the particles that make it.
    assert!(get("1", "hausdorff_m") <= get("1", "max_error_m"), "{csv}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let runs = json["scenes"][0]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for m in MEASURES {
        assert!(runs[0][m].as_f64().unwrap() > 0.0, "{m} in {json}");
    }
    assert!(json["scenes"][0]["reference"]["mean_height_m"].is_f64());

    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    for needle in ["Hausdorff", "sag", "energy", "peak strain", "chaotic"] {
        assert!(md.contains(needle), "{needle} not in {md}");
    }
    for svg in [
        "error",
        "strain",
        "hausdorff",
        "sag",
        "energy",
        "peak_strain",
    ] {
        let path = out.join(format!("sweep_hang_{svg}.svg"));
        let s = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        assert!(s.starts_with("<svg") && s.contains("Pareto front"), "{svg}");
    }
}

#[test]
fn a_self_collision_scene_sweeps_thickness_rebuild_and_passes() {
    let d = TempDir::new("sweep-selfcol");
    let out = d.path("out");
    let args = [
        "cloth",
        "sweep",
        "--scene",
        "layers",
        "--substeps",
        "2",
        "--iterations",
        "1",
        "--solver",
        "jacobi",
        "--frames",
        "12",
        "--size",
        "8x8",
        "--reference",
        "2x1",
        "--self-thickness",
        "1.5,2",
        "--self-rebuild",
        "1,3",
        "--self-iterations",
        "1",
        "--cpu",
        "--out",
        p(&out),
    ];
    let stdout = ok(&common::cli::gpgpu(&args));
    assert!(stdout.contains("4 self-collision runs"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("selfcol.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    let mut settings = Vec::new();
    for r in &rows {
        assert_eq!((r[0], r[9]), ("layers", ""), "{r:?}");
        // The invariant at every frame, and a time and a strain measured.
        assert_eq!(r[6], "0", "{r:?}");
        let (t, strain): (f64, f64) = (r[5].parse().unwrap(), r[7].parse().unwrap());
        assert!(t > 0.0 && strain > 0.0, "{r:?}");
        settings.push((r[2], r[3], r[4]));
    }
    assert_eq!(
        settings,
        [
            ("1.5", "1", "1"),
            ("1.5", "3", "1"),
            ("2", "1", "1"),
            ("2", "3", "1")
        ]
    );
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("# Self-collision") && md.contains("## layers"),
        "{md}"
    );
    let svg = std::fs::read_to_string(out.join("selfcol_layers_strain.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    // A thickness at or under the reach is refused before anything runs.
    let bad_out = d.path("bad");
    let bad = [
        &args[..16],
        &["--self-thickness", "1", "--out", p(&bad_out)],
    ]
    .concat();
    let o = common::cli::gpgpu(&bad);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--self-thickness 1"));
}
