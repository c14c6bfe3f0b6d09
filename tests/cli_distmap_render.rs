//! `gpgpu distmap render` and `gpgpu distmap sweep` end to end: a PNG of the asked size, the
//! sweep's files, and clean failures on bad input.

mod common;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};

fn png_size(path: &std::path::Path) -> (u32, u32) {
    let img = image::open(path).unwrap();
    (img.width(), img.height())
}

fn write_height(path: &std::path::Path, w: u32, h: u32) {
    let img = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([(((x * 7 + y * 3) % 32) * 8) as u8])
    });
    img.save(path).unwrap();
}

#[test]
fn render_writes_a_png_of_the_asked_size_and_refuses_to_overwrite() {
    let d = TempDir::new("distmap-render");
    let out = d.path("img.png");
    let o = gpgpu(&[
        "distmap",
        "render",
        "--size",
        "96x64",
        "--iterations",
        "8",
        "--view",
        "grazing",
        "--reps",
        "2",
        "--out",
        p(&out),
    ]);
    let s = ok(&o);
    assert!(s.contains("GPU time per frame") && s.contains("fps"), "{s}");
    // The default method is sphere tracing finished by bisection, the one the sweep puts on
    // the Pareto front at the default iterations.
    assert!(s.contains("\nsphere-bisect 96x64, 8 iterations"), "{s}");
    assert_eq!(png_size(&out), (96, 64));
    // Not overwritten without --force.
    let before = std::fs::read(&out).unwrap();
    fails_with(
        &gpgpu(&["distmap", "render", "--size", "8x8", "--out", p(&out)]),
        &["already exists", "--force"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    ok(&gpgpu(&[
        "distmap",
        "render",
        "--size",
        "8x8",
        "--reps",
        "1",
        "--out",
        p(&out),
        "--force",
    ]));
    assert_eq!(png_size(&out), (8, 8));
}

#[test]
fn render_from_files_compares_with_the_reference() {
    let d = TempDir::new("distmap-render-files");
    let hp = d.path("h.png");
    write_height(&hp, 40, 32);
    let out = d.path("img.png");
    let rf = d.path("ref.png");
    let o = gpgpu(&[
        "distmap",
        "render",
        p(&hp),
        "--method",
        "pom",
        "--size",
        "64x48",
        "--iterations",
        "16",
        "--camera",
        "0.5,-0.3,0.9,0.5,0.4,0,50",
        "--shadows",
        "--reps",
        "1",
        "--compare-reference",
        "--reference-out",
        p(&rf),
        "--out",
        p(&out),
    ]);
    let s = ok(&o);
    assert!(s.contains("mean hit error") && s.contains("PSNR"), "{s}");
    assert_eq!(png_size(&out), (64, 48));
    assert_eq!(png_size(&rf), (64, 48));
    // Adaptive iterations: the fewest that reach the target.
    let o = gpgpu(&[
        "distmap",
        "render",
        p(&hp),
        "--method",
        "relief",
        "--size",
        "48x32",
        "--reps",
        "1",
        "--target-error",
        "0.2",
        "--out",
        p(&d.path("a.png")),
    ]);
    let s = ok(&o);
    assert!(
        s.contains("adaptive:") && s.contains("iterations reach"),
        "{s}"
    );
}

#[test]
fn bad_render_inputs_fail_cleanly() {
    let d = TempDir::new("distmap-render-bad");
    let out = d.path("x.png");
    let o = |args: &[&str]| {
        let mut v = vec!["distmap", "render"];
        v.extend_from_slice(args);
        v.extend_from_slice(&["--out", p(&out)]);
        gpgpu(&v)
    };
    fails_with(&o(&["--size", "0x5"]), &["--size", "0x5"]);
    fails_with(
        &o(&["--method", "marching"]),
        &["unknown method", "marching"],
    );
    fails_with(&o(&["--method", "cones"]), &["unknown method", "cone,"]);
    fails_with(&o(&["--iterations", "0"]), &["iterations", "0"]);
    fails_with(&o(&["--iterations", "100000"]), &["iterations", "100000"]);
    fails_with(
        &o(&[p(&d.path("missing.png"))]),
        &["missing.png", "no such file"],
    );
    fails_with(
        &o(&["--color", p(&d.path("nocolor.png"))]),
        &["nocolor.png"],
    );
    std::fs::write(d.path("junk.png"), b"not a png").unwrap();
    fails_with(
        &o(&["--normal", p(&d.path("junk.png"))]),
        &["junk.png", "PNG"],
    );
    // The bake's flags are shared with `distmap bake`, and fail the same way.
    fails_with(
        &o(&["--bump-depth", "-2"]),
        &["bump depth -2 must be a positive"],
    );
    fails_with(&o(&["--depth", "0"]), &["depth"]);
    fails_with(&o(&["--view", "sideways"]), &["sideways"]);
    fails_with(
        &o(&["--camera", "0.5,0.5,-1,0.5,0.5,0"]),
        &["above the quad"],
    );
    fails_with(&o(&["--light", "0,0,0"]), &["not all zero"]);
    fails_with(&o(&["--map", p(&d.path("none.ktx2"))]), &["none.ktx2"]);
    assert!(!out.exists());
}

#[test]
fn a_map_of_another_size_than_the_height_map_is_refused() {
    let d = TempDir::new("distmap-render-map");
    let hp = d.path("h.png");
    write_height(&hp, 24, 16);
    let map = d.path("m.ktx2");
    let other = distmap::HeightMap::pattern(distmap::Pattern::Bumps, 16, 16).unwrap();
    let baked = distmap::bake_cpu(&other, &distmap::BakeOptions::default()).unwrap();
    distmap::export::write_ktx2(&baked.map, &map, distmap::export::Overwrite::Replace).unwrap();
    fails_with(
        &gpgpu(&[
            "distmap",
            "render",
            p(&hp),
            "--map",
            p(&map),
            "--size",
            "16x16",
            "--out",
            p(&d.path("x.png")),
        ]),
        &["m.ktx2", "16x16x16", "24x16"],
    );
    // The right map renders.
    let h = distmap::HeightMap::load(&hp).unwrap();
    let right = d.path("r.ktx2");
    let baked = distmap::bake_cpu(&h, &distmap::BakeOptions::default()).unwrap();
    distmap::export::write_ktx2(&baked.map, &right, distmap::export::Overwrite::Replace).unwrap();
    ok(&gpgpu(&[
        "distmap",
        "render",
        p(&hp),
        "--map",
        p(&right),
        "--size",
        "16x16",
        "--reps",
        "1",
        "--out",
        p(&d.path("y.png")),
    ]));
}

#[test]
fn sweep_writes_table_csv_and_plots() {
    let d = TempDir::new("distmap-sweep");
    let out = d.path("sweep");
    let o = gpgpu(&[
        "distmap",
        "sweep",
        "--size",
        "32x24",
        "--iterations",
        "1,4",
        "--views",
        "head-on,grazing",
        "--reps",
        "1",
        "--out",
        p(&out),
    ]);
    ok(&o);
    for f in [
        "sweep.md",
        "sweep.csv",
        "sweep.svg",
        "sweep-head-on.svg",
        "sweep-grazing.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    // 2 views x (7 iterating methods x 2 counts + bump + parallax).
    assert_eq!(csv.lines().count(), 1 + 2 * 16, "{csv}");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("Pareto")
            && md.contains("| sphere | 4 |")
            && md.contains("| sphere-bisect | 4 |"),
        "{md}"
    );
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Pareto front"));
    // A folder that is not empty needs --force.
    fails_with(
        &gpgpu(&[
            "distmap",
            "sweep",
            "--size",
            "8x8",
            "--iterations",
            "1",
            "--out",
            p(&out),
        ]),
        &["not empty", "--force"],
    );
    fails_with(
        &gpgpu(&[
            "distmap",
            "sweep",
            "--iterations",
            "0",
            "--out",
            p(&d.path("s2")),
        ]),
        &["iterations", "0"],
    );
    fails_with(
        &gpgpu(&[
            "distmap",
            "sweep",
            "--views",
            "95",
            "--out",
            p(&d.path("s3")),
        ]),
        &["95"],
    );
}

/// The `[default: ...]` clap's `--help` shows for `flag`.
fn help_default(help: &str, flag: &str) -> String {
    let at = help
        .find(&format!("--{flag} "))
        .unwrap_or_else(|| panic!("no --{flag} in:\n{help}"));
    let rest = &help[at..];
    let d = rest
        .find("[default: ")
        .unwrap_or_else(|| panic!("no default for --{flag}"));
    rest[d + 10..].split(']').next().unwrap().to_string()
}

#[test]
fn the_sweep_covers_the_render_default() {
    use distmap::render::{DEFAULT_ITERATIONS, Method};
    let render = ok(&gpgpu(&["distmap", "render", "--help"]));
    assert_eq!(help_default(&render, "method"), Method::DEFAULT.name());
    assert!(
        render.contains(&format!("{DEFAULT_ITERATIONS} by default")),
        "{render}"
    );
    // The sweep that picks the default measures it: its default iterations include the
    // render's, and its default methods are every traced one, the default among them.
    let sweep = ok(&gpgpu(&["distmap", "sweep", "--help"]));
    let its: Vec<u32> = help_default(&sweep, "iterations")
        .split(',')
        .map(|n| n.parse().unwrap())
        .collect();
    assert!(its.contains(&DEFAULT_ITERATIONS), "{its:?}");
    assert!(Method::TRACED.contains(&Method::DEFAULT));
    assert!(sweep.contains("default: all but the reference"), "{sweep}");
}
