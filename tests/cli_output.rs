//! The output a person reads: no Rust debug names of enums (`Fixed(0.7)`, `GpuTimestamps`,
//! `Gl`) and no Rust ranges (`1..18446744073709551615`) in what the commands print, their
//! errors included.

mod common;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};

/// Debug renderings of the enums the commands print, and Rust range syntax.
const DEBUG_NAMES: &[&str] = &[
    "GpuTimestamps",
    "Wall)",
    "Fixed(",
    "Clamp)",
    "Wrap)",
    "DiscreteGpu",
    "IntegratedGpu",
    "VirtualGpu",
    "[Gl,",
    "(Gl)",
    "Backends(",
    "Quick mode",
    "Normal mode",
    "Full mode",
    "..=",
    "18446744073709551615",
];

fn no_debug_names(what: &str, text: &str) {
    for d in DEBUG_NAMES {
        assert!(!text.contains(d), "{what} prints {d:?}:\n{text}");
    }
}

/// Stdout and stderr of a run that succeeded.
fn both(args: &[&str]) -> String {
    let o = gpgpu(args);
    let out = ok(&o);
    format!("{out}{}", String::from_utf8_lossy(&o.stderr))
}

#[test]
fn enums_are_printed_in_words() {
    let d = TempDir::new("output-words");
    let s = both(&[
        "stencil",
        "--size",
        "16x16",
        "--steps",
        "3",
        "--boundary",
        "fixed",
        "--value",
        "0.7",
        "--out",
        p(&d.path("u.npy")),
    ]);
    no_debug_names("stencil", &s);
    assert!(s.contains("boundary: fixed at 0.7"), "{s}");
    assert!(
        s.contains("GPU timestamps") || s.contains("wall time"),
        "{s}"
    );
    let s = both(&[
        "stencil",
        "--size",
        "8x8",
        "--steps",
        "1",
        "--boundary",
        "wrap",
        "--out",
        p(&d.path("w.npy")),
    ]);
    no_debug_names("stencil", &s);
    assert!(s.contains("boundary: wrap"), "{s}");

    let s = both(&[
        "distmap",
        "bake",
        "--size",
        "16x16",
        "--repeat",
        "1",
        "--out",
        p(&d.path("m.ktx2")),
    ]);
    no_debug_names("distmap bake", &s);
    assert!(
        s.contains("(GPU timestamps:") || s.contains("(wall time:"),
        "{s}"
    );

    let s = both(&["info"]);
    no_debug_names("info", &s);
    assert!(s.contains("subgroups: "), "{s}");
}

#[test]
fn range_errors_are_said_in_words() {
    let d = TempDir::new("output-ranges");
    let out = d.path("out");
    for (args, words) in [
        (&["cloth", "--frames", "0"][..], "must be at least 1"),
        (&["cloth", "--every", "0"], "must be at least 1"),
        (&["cloth", "--substeps", "0"], "must be from 1 to 1000"),
        (&["cloth", "--iterations", "1001"], "must be from 1 to 1000"),
        (&["cloth", "sweep", "--frames", "0"], "must be at least 1"),
        (
            &["cloth", "sweep", "--substeps", "4,0"],
            "must be from 1 to 1000",
        ),
        (
            &["cloth", "sweep", "--iterations", "2000"],
            "must be from 1 to 1000",
        ),
        (
            &["cloth", "--frames", "x"],
            "must be a whole number, at least 1",
        ),
        (&["cloth", "--size", "0x8"], "must be from 1 to 2048"),
        (&["distmap", "bake", "--size", "4x99999"], "must be from"),
    ] {
        let mut argv = args.to_vec();
        argv.extend(["--out", p(&out)]);
        let e = fails_with(&gpgpu(&argv), &[words]);
        no_debug_names(&argv.join(" "), &e);
    }
    assert!(!out.exists());
}
