//! `gpgpu render`, `gpgpu render sweep` and `gpgpu cloth`'s GPU pictures end to end, at tiny
//! sizes: a cloth output folder's frames and a mesh file drawn into PNGs, per-pass times, the
//! error against the reference, the sweep's files, the video, and clear refusals.

mod common;

use std::path::Path;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};

fn png(path: &Path) -> image::RgbImage {
    image::open(path).unwrap().to_rgb8()
}

/// A `gpgpu cloth` run on the GPU (8 x 8 drape, 20 frames, meshes every 10) into `out`.
fn cloth_run(out: &Path, extra: &[&str]) -> String {
    let args = [
        "cloth",
        "--size",
        "8x8",
        "--frames",
        "20",
        "--every",
        "10",
        "--out",
        p(out),
    ];
    ok(&gpgpu(&[&args[..], extra].concat()))
}

#[test]
fn a_cloth_frame_and_a_mesh_file_are_drawn_timed_and_measured() {
    let d = TempDir::new("render");
    let run = d.path("run");
    let video = d.path("run.png");
    let summary = cloth_run(&run, &["--video", p(&video)]);
    assert!(
        summary.contains("pictures     GPU rasteriser, pcss shadows"),
        "{summary}"
    );
    assert_eq!(png(&run.join("last.png")).dimensions(), (960, 720));
    // An animated PNG of the written frames, 10 and 20.
    let apng = std::fs::read(&video).unwrap();
    let count = |tag: &[u8]| apng.windows(4).filter(|w| *w == tag).count();
    assert_eq!((count(b"acTL"), count(b"fcTL")), (1, 2), "frames 10 and 20");

    let img = d.path("f10.png");
    let args = [
        "render",
        p(&run),
        "--frame",
        "10",
        "--size",
        "64x48",
        "--map-size",
        "256",
        "--reference-grid",
        "4",
        "--repeat",
        "2",
        "--compare-reference",
        "--out",
        p(&img),
    ];
    let out = ok(&gpgpu(&args));
    assert!(out.contains("frame_00010.obj (frame 10"), "{out}");
    assert!(
        out.contains("median of 2") && out.contains("shadow") && out.contains("shade"),
        "{out}"
    );
    assert!(
        out.contains("visibility MAE") && out.contains("SSIM"),
        "{out}"
    );
    let pic = png(&img);
    assert_eq!(pic.dimensions(), (64, 48));
    let distinct: std::collections::HashSet<_> = pic.pixels().collect();
    assert!(distinct.len() > 20, "{} colours", distinct.len());
    // Again without --force: refused, the picture kept.
    fails_with(&gpgpu(&args), &["already exists", "--force"]);

    let obj = d.path("tet.obj");
    std::fs::write(
        &obj,
        "v 0 0.2 0\nv 1 0.2 0\nv 0 1.2 0\nv 0 0.2 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let img = d.path("tet.png");
    for shadows in ["none", "hard", "pcf", "reference"] {
        let out = ok(&gpgpu(&[
            "render",
            p(&obj),
            "--shadows",
            shadows,
            "--size",
            "48x32",
            "--map-size",
            "128",
            "--reference-grid",
            "2",
            "--out",
            p(&img),
            "--force",
        ]));
        assert!(
            out.contains("4 triangles") && out.contains(shadows),
            "{out}"
        );
        assert_eq!(png(&img).dimensions(), (48, 32));
    }
}

#[test]
fn bad_input_is_refused_with_the_reason() {
    let d = TempDir::new("render-bad");
    let run = d.path("run");
    cloth_run(&run, &[]);
    let out = d.path("x.png");
    let r = |extra: &[&str]| gpgpu(&[&["render"][..], extra, &["--out", p(&out)]].concat());
    fails_with(
        &r(&[p(&run), "--frame", "7"]),
        &["no mesh of frame 7", "10, 20"],
    );
    fails_with(&r(&[p(&d.path("none"))]), &["no such file or folder"]);
    fails_with(&r(&[p(d.dir())]), &["not a `gpgpu cloth` output folder"]);
    fails_with(
        &r(&[p(&run), "--light-size", "-1"]),
        &["--light-size", "not a size"],
    );
    fails_with(&r(&[p(&run), "--map-size", "8"]), &["shadow map size 8"]);
    fails_with(&r(&[p(&run), "--size", "0x10"]), &["WIDTH"]);
    fails_with(&r(&[p(&run.join("last.png"))]), &["last.png"]);
    assert!(!out.exists());
}

#[test]
fn sweep_writes_its_table_csv_and_plot() {
    let d = TempDir::new("render-sweep");
    let run = d.path("run");
    cloth_run(&run, &[]);
    let out = d.path("sweep");
    let stdout = ok(&gpgpu(&[
        "render",
        "sweep",
        p(&run),
        "--techniques",
        "hard,pcss",
        "--filter-samples",
        "4,16",
        "--blocker-samples",
        "4",
        "--map-sizes",
        "128",
        "--reference-grid",
        "2",
        "--reps",
        "1",
        "--size",
        "48x36",
        "--out",
        p(&out),
    ]));
    assert!(stdout.contains("wrote sweep.md"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 1 + 2, "{csv}");
    assert!(
        csv.lines().skip(1).any(|l| l.contains(",true,")),
        "no Pareto point: {csv}"
    );
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(md.contains("| pcss | 4/16 taps, map 128 |"), "{md}");
    assert!(
        std::fs::read_to_string(out.join("sweep.svg"))
            .unwrap()
            .contains("<svg")
    );
    fails_with(
        &gpgpu(&[
            "render",
            "sweep",
            p(&run),
            "--techniques",
            "reference",
            "--out",
            p(&d.path("s2")),
        ]),
        &["the reference is what the sweep measures against"],
    );
}
