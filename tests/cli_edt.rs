//! `gpgpu edt` end to end: PNG and NPY masks in, NPY distances and features out, checked against
//! the library's CPU twin; bad inputs fail with a message that names the problem.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::cli::{gpgpu, ok};

use gpgpu::kernels::edt::{Mask, Method, Options, cpu};
use ndarray::{Array2, Array3, ArrayD};
use ndarray_npy::{ReadNpyExt, WriteNpyExt};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpgpu-cli-edt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exits non-zero, names `needle` in its message, and does not panic.
fn fails_with(o: &Output, needle: &str) {
    common::cli::fails_with(o, &[needle]);
}

fn read_f32(p: &Path) -> ArrayD<f32> {
    ArrayD::<f32>::read_npy(std::fs::File::open(p).unwrap()).unwrap()
}

fn write_npy<A: ndarray_npy::WritableElement, D: ndarray::Dimension>(
    p: &Path,
    a: &ndarray::Array<A, D>,
) {
    a.write_npy(std::fs::File::create(p).unwrap()).unwrap();
}

fn ulps(a: f32, b: f32) -> u32 {
    if a == b {
        0
    } else {
        a.to_bits().abs_diff(b.to_bits())
    }
}

#[test]
fn png_mask_gives_scipy_distances_and_features() {
    let d = dir("png");
    let (w, h) = (23u32, 17u32);
    // Zero pixels (the seeds) on a sparse lattice and a diagonal; RGB, so any channel counts.
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let seed = (x % 7 == 3 && y % 5 == 1) || x == y;
        if seed {
            image::Rgb([0, 0, 0])
        } else {
            image::Rgb([0, (x * 11) as u8 | 1, 0])
        }
    });
    let png = d.join("mask.png");
    img.save(&png).unwrap();
    let out = d.join("dist.npy");
    let feat = d.join("feat.npy");
    let stdout = ok(&gpgpu(&[
        "edt",
        s(&png),
        "--out",
        s(&out),
        "--features",
        s(&feat),
        "--report",
    ]));
    assert!(stdout.contains("exact (GPU)"), "{stdout}");

    let mask = Mask::from_fn(
        gpgpu::kernels::edt::Grid::new2(w as usize, h as usize),
        |x, y, _| !((x % 7 == 3 && y % 5 == 1) || x == y),
    )
    .unwrap();
    let want = cpu::exact(&mask, &Options::default()).unwrap();
    let got = read_f32(&out);
    assert_eq!(got.shape(), &[h as usize, w as usize]);
    for (g, w) in got.iter().zip(&want.dist) {
        assert!(ulps(*g, *w) <= 1, "{g} vs {w}");
    }
    let idx = ArrayD::<i32>::read_npy(std::fs::File::open(&feat).unwrap()).unwrap();
    assert_eq!(idx, want.feature_coords().unwrap());
    // Nothing but the two outputs and the input is left in the directory.
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["dist.npy", "feat.npy", "mask.png"]);
}

#[test]
fn npy_volume_with_options_matches_the_cpu_twin() {
    let d = dir("npy");
    let a = Array3::from_shape_fn((5, 9, 11), |(z, y, x)| (x * 3 + y * 5 + z * 7) % 13 != 0);
    let m = d.join("vol.npy");
    write_npy(&m, &a);
    let mask = Mask::from_bools(&a).unwrap();
    let opts = Options {
        sampling: [1.0, 1.5, 2.0],
        wrap: [true, false, true],
        signed: true,
        max_distance: None,
    };
    for method in [Method::Exact, Method::Danielsson] {
        let out = d.join(format!("{}.npy", method.name()));
        ok(&gpgpu(&[
            "edt",
            s(&m),
            "--method",
            method.name(),
            // SciPy's order, z first: x 1, y 1.5, z 2.
            "--sampling",
            "2,1.5,1",
            "--wrap",
            "x,z",
            "--signed",
            "--cpu",
            "--out",
            s(&out),
        ]));
        let want = cpu::run(&mask, method, &opts).unwrap();
        let got = read_f32(&out);
        assert_eq!(got.shape(), &[5, 9, 11]);
        assert_eq!(
            got.iter().copied().collect::<Vec<_>>(),
            want.dist,
            "{method}"
        );
    }
}

#[test]
fn every_method_runs_and_reports() {
    let d = dir("methods");
    let a = Array2::from_shape_fn((40, 50), |(y, x)| (x * 7 + y * 13) % 97 != 0);
    let m = d.join("m.npy");
    write_npy(&m, &a.mapv(|b| b as u8));
    for method in Method::ALL {
        let out = d.join(format!("{}.npy", method.name().replace('+', "p")));
        let stdout = ok(&gpgpu(&[
            "edt",
            s(&m),
            "--method",
            method.name(),
            "--max-distance",
            "6",
            "--report",
            "--out",
            s(&out),
        ]));
        assert!(stdout.contains("wrong"), "{stdout}");
        assert!(stdout.contains(method.name()), "{stdout}");
        let got = read_f32(&out);
        assert!(got.iter().all(|&v| (0.0..=6.0).contains(&v)), "{method}");
    }
}

#[test]
fn repeat_times_every_pass_of_the_plan() {
    let d = dir("repeat");
    let a = Array2::from_shape_fn((33, 70), |(y, x)| (x * 5 + y * 3) % 41 != 0);
    let m = d.join("m.npy");
    write_npy(&m, &a.mapv(|b| b as u8));
    let out = d.join("d.npy");
    let run = |method: &str, extra: &[&str]| {
        let mut args = vec!["edt", s(&m), "--method", method, "--repeat", "3", "--force"];
        args.extend_from_slice(&["--out", s(&out)]);
        args.extend_from_slice(extra);
        ok(&gpgpu(&args))
    };
    // 1+jfa on 70 columns: step 1, then 64 down to 1.
    let jfa = run("1+jfa", &[]);
    let steps: Vec<&str> = jfa
        .lines()
        .filter(|l| l.contains(" ms  jfa step "))
        .collect();
    let want = [1, 64, 32, 16, 8, 4, 2, 1];
    assert_eq!(steps.len(), want.len(), "{jfa}");
    for (l, k) in steps.iter().zip(want) {
        assert!(l.ends_with(&format!("jfa step {k}")), "{jfa}");
    }
    assert!(
        jfa.contains("8 passes on") && jfa.contains("median of 3"),
        "{jfa}"
    );
    let exact = run("exact", &[]);
    assert!(exact.contains(" ms  envelope x"), "{exact}");
    let cpu = run("exact", &["--cpu"]);
    assert!(cpu.contains("CPU wall time, median of 3"), "{cpu}");
    // The result written is the transform's, whatever the repeats.
    let want = cpu::exact(
        &Mask::from_array(&a.mapv(|b| b as u8).into_dyn()).unwrap(),
        &Options::default(),
    )
    .unwrap();
    assert_eq!(read_f32(&out).as_slice().unwrap(), &want.dist[..]);
}

#[test]
fn bad_inputs_fail_with_a_message() {
    let d = dir("bad");
    let out = d.join("out.npy");
    let o = s(&out);

    fails_with(
        &gpgpu(&["edt", s(&d.join("missing.npy")), "--out", o]),
        "no such file",
    );
    fails_with(
        &gpgpu(&["edt", s(&d.join("missing.png")), "--out", o]),
        "no such file",
    );

    // A float mask is a mask, nonzero the foreground (as SciPy reads one).
    let f = d.join("float.npy");
    let mut fm = Array2::<f64>::zeros((3, 3));
    fm[[1, 1]] = 0.5;
    write_npy(&f, &fm);
    let fout = d.join("float-out.npy");
    ok(&gpgpu(&["edt", s(&f), "--out", s(&fout)]));
    let dist = read_f32(&fout);
    assert_eq!(dist.as_slice().unwrap()[4], 1.0);
    assert_eq!(dist.iter().filter(|&&v| v == 0.0).count(), 8);

    let junk = d.join("junk.npy");
    std::fs::write(&junk, b"not an npy file at all").unwrap();
    fails_with(&gpgpu(&["edt", s(&junk), "--out", o]), "junk.npy");

    let png = d.join("fake.png");
    std::fs::write(&png, b"\x89PNG but not really").unwrap();
    fails_with(&gpgpu(&["edt", s(&png), "--out", o]), "not a readable PNG");

    let txt = d.join("mask.txt");
    std::fs::write(&txt, b"0 1").unwrap();
    fails_with(&gpgpu(&["edt", s(&txt), "--out", o]), ".png or .npy");

    let four = d.join("four.npy");
    write_npy(&four, &ndarray::Array4::<u8>::zeros((2, 2, 2, 2)));
    fails_with(&gpgpu(&["edt", s(&four), "--out", o]), "4 axes");

    let empty = d.join("empty.npy");
    write_npy(&empty, &Array2::<u8>::zeros((0, 4)));
    fails_with(&gpgpu(&["edt", s(&empty), "--out", o]), "empty");

    let m = d.join("m.npy");
    write_npy(&m, &Array2::<u8>::ones((4, 6)));
    fails_with(
        &gpgpu(&["edt", s(&m), "--sampling", "1,2,3", "--out", o]),
        "--sampling",
    );
    fails_with(
        &gpgpu(&["edt", s(&m), "--sampling", "1,-2", "--out", o]),
        "sampling",
    );
    fails_with(&gpgpu(&["edt", s(&m), "--wrap", "w", "--out", o]), "--wrap");
    fails_with(
        &gpgpu(&["edt", s(&m), "--wrap", "z", "--out", o]),
        "no such axis",
    );
    fails_with(
        &gpgpu(&["edt", s(&m), "--method", "fast", "--out", o]),
        "unknown method",
    );
    fails_with(
        &gpgpu(&["edt", s(&m), "--out", o, "--features", o]),
        "same file",
    );
    assert!(!out.exists());

    // An existing output is kept unless --force.
    std::fs::write(&out, b"precious").unwrap();
    fails_with(&gpgpu(&["edt", s(&m), "--out", o]), "--force");
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    ok(&gpgpu(&["edt", s(&m), "--out", o, "--force"]));
    // An all-nonzero mask has no zero element: infinite distances, not NaN, not an error.
    assert!(read_f32(&out).iter().all(|&v| v == f32::INFINITY));
}
