//! `gpgpu reduce`, `gpgpu scan` and `gpgpu stencil` end to end: results against the CPU twins,
//! and clear errors (never a panic) for bad files and arguments.

mod common;

use std::process::Output;

use common::cli::{TempDir, fails_with, gpgpu, ok as stdout, p};

use gpgpu::kernels::stencil::{Boundary, Weights, cpu as stencil_cpu};
use ndarray::{Array1, Array2, ArrayD};
use ndarray_npy::{read_npy, write_npy};

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(o)).unwrap()
}

#[test]
fn reduce_prints_results_for_each_dtype() {
    let d = TempDir::new("reduce");
    let f = d.path("x.npy");
    write_npy(&f, &Array1::from(vec![1.5f32, -2.0, 4.25, -2.0])).unwrap();
    assert_eq!(
        stdout(&gpgpu(&["reduce", "--op", "sum", p(&f)])).trim(),
        "sum = 1.75"
    );
    assert_eq!(
        stdout(&gpgpu(&["reduce", "--op", "argmin", p(&f)])).trim(),
        "argmin = 1 (value -2.0)"
    );
    let v = json(&gpgpu(&[
        "reduce",
        "--op",
        "mean",
        "--mode",
        "accurate",
        "--json",
        p(&f),
    ]));
    assert_eq!(v["value"], 0.4375);
    assert_eq!(
        (v["dtype"].as_str(), v["len"].as_u64(), v["mode"].as_str()),
        (Some("float32"), Some(4), Some("accurate"))
    );

    // A 2D int32 array: the flat index and the (row, column) one.
    let g = d.path("i.npy");
    write_npy(
        &g,
        &Array2::from_shape_vec((2, 3), vec![4i32, -7, 9, 9, 0, -7]).unwrap(),
    )
    .unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "argmax", "--json", p(&g)]));
    assert_eq!(
        (v["index"].as_u64(), v["value"].as_i64()),
        (Some(2), Some(9))
    );
    assert_eq!(v["nd_index"], serde_json::json!([0, 2]));
    assert_eq!(
        stdout(&gpgpu(&["reduce", "--op", "min", p(&g)])).trim(),
        "min = -7"
    );

    // uint32 sums of squares past 2^64 stay exact.
    let u = d.path("u.npy");
    write_npy(&u, &Array1::from(vec![u32::MAX; 5])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sumsq", "--json", p(&u)]));
    assert_eq!(
        v["exact"].as_str(),
        Some((5 * (u32::MAX as u128).pow(2)).to_string().as_str())
    );
}

#[test]
fn reduce_accurate_mode_keeps_what_fast_drops() {
    let d = TempDir::new("accurate");
    let f = d.path("x.npy");
    write_npy(&f, &Array1::from(vec![1e8f32, 1.0, -1e8])).unwrap();
    assert_eq!(
        stdout(&gpgpu(&[
            "reduce",
            "--op",
            "sum",
            "--mode",
            "accurate",
            p(&f)
        ]))
        .trim(),
        "sum = 1.0"
    );
    assert_eq!(
        stdout(&gpgpu(&["reduce", "--op", "sum", "--mode", "fast", p(&f)])).trim(),
        "sum = 0.0"
    );
}

#[test]
fn reduce_reports_bad_inputs_clearly() {
    let d = TempDir::new("bad");
    let missing = d.path("missing.npy");
    fails_with(
        &gpgpu(&["reduce", "--op", "sum", p(&missing)]),
        &["missing.npy", "no such file"],
    );

    let text = d.path("notes.npy");
    std::fs::write(&text, "just some text, not an array\n").unwrap();
    fails_with(
        &gpgpu(&["reduce", "--op", "max", p(&text)]),
        &["notes.npy", "not an NPY file"],
    );

    let f64s = d.path("f64.npy");
    write_npy(&f64s, &Array1::from(vec![1.0f64, 2.0])).unwrap();
    fails_with(
        &gpgpu(&["reduce", "--op", "sum", p(&f64s)]),
        &["f64.npy", "unsupported dtype", "f8"],
    );

    let empty = d.path("empty.npy");
    write_npy(&empty, &Array1::<f32>::zeros(0)).unwrap();
    fails_with(
        &gpgpu(&["reduce", "--op", "min", p(&empty)]),
        &["empty.npy", "empty"],
    );

    let truncated = d.path("short.npy");
    write_npy(&truncated, &Array1::from(vec![1.0f32; 100])).unwrap();
    let bytes = std::fs::read(&truncated).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() - 40]).unwrap();
    fails_with(
        &gpgpu(&["reduce", "--op", "sum", p(&truncated)]),
        &["short.npy", "truncated"],
    );

    fails_with(&gpgpu(&["reduce", "--op", "median", p(&f64s)]), &["median"]);
}

#[test]
fn scan_writes_prefix_sums_and_never_overwrites_unasked() {
    let d = TempDir::new("scan");
    let x = d.path("x.npy");
    let data: Vec<i32> = (0..5000).map(|i| (i % 17) - 8).collect();
    write_npy(&x, &Array1::from(data.clone())).unwrap();
    let out = d.path("out.npy");
    stdout(&gpgpu(&["scan", p(&x), "--out", p(&out)]));
    let got: ArrayD<i32> = read_npy(&out).unwrap();
    let mut acc = 0;
    let want: Vec<i32> = data
        .iter()
        .map(|v| {
            let e = acc;
            acc += v;
            e
        })
        .collect();
    assert_eq!(got.iter().copied().collect::<Vec<_>>(), want);
    assert_eq!(got.shape(), &[5000]);

    // An existing output stays as it is without --force.
    let before = std::fs::read(&out).unwrap();
    fails_with(
        &gpgpu(&["scan", p(&x), "--out", p(&out), "--inclusive"]),
        &["out.npy", "already exists", "--force"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    stdout(&gpgpu(&[
        "scan",
        p(&x),
        "--out",
        p(&out),
        "--inclusive",
        "--force",
    ]));
    let got: ArrayD<i32> = read_npy(&out).unwrap();
    assert_eq!(got[[4999]], data.iter().sum::<i32>());
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(d.dir())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");

    // Shape and dtype carry over.
    let m = d.path("m.npy");
    write_npy(
        &m,
        &Array2::from_shape_vec((2, 2), vec![0.5f32, 0.25, 1.0, 2.0]).unwrap(),
    )
    .unwrap();
    let mo = d.path("mo.npy");
    stdout(&gpgpu(&["scan", p(&m), "--out", p(&mo), "--inclusive"]));
    let got: ArrayD<f32> = read_npy(&mo).unwrap();
    assert_eq!(
        got,
        Array2::from_shape_vec((2, 2), vec![0.5f32, 0.75, 1.75, 3.75])
            .unwrap()
            .into_dyn()
    );

    fails_with(
        &gpgpu(&[
            "scan",
            p(&d.path("nope.npy")),
            "--out",
            p(&d.path("o2.npy")),
        ]),
        &["nope.npy", "no such file"],
    );
    fails_with(
        &gpgpu(&["scan", p(&x), "--out", p(&d.path("no/dir/o.npy"))]),
        &["does not exist"],
    );
}

#[test]
fn stencil_matches_the_twin_and_checks_its_arguments() {
    let d = TempDir::new("stencil");
    let init = Array2::from_shape_fn((9, 16), |(y, x)| ((x * 7 + y * 3) % 11) as f32 / 11.0);
    let i = d.path("init.npy");
    write_npy(&i, &init).unwrap();
    let out = d.path("out.npy");
    let args = [
        "stencil",
        "--size",
        "16x9",
        "--steps",
        "13",
        "--boundary",
        "fixed",
        "--value",
        "0.5",
        "--alpha",
        "0.15",
    ];
    let o = gpgpu(&[&args[..], &["--init", p(&i), "--out", p(&out)]].concat());
    assert!(stdout(&o).contains("13 steps"));
    let got: Array2<f32> = read_npy(&out).unwrap();
    let want = stencil_cpu::run(init.view(), 13, Weights::heat(0.15), Boundary::Fixed(0.5));
    let diff = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(diff <= 1e-5, "max diff {diff}");

    // The default initial field: a hot disc, whose heat a clamped (insulated) grid keeps.
    let o2 = d.path("disc.npy");
    stdout(&gpgpu(&[
        "stencil",
        "--size",
        "32x20",
        "--steps",
        "40",
        "--out",
        p(&o2),
    ]));
    let disc: Array2<f32> = read_npy(&o2).unwrap();
    assert_eq!(disc.dim(), (20, 32));
    let heat: f64 = disc.iter().map(|&v| v as f64).sum();
    let start = (0..20)
        .flat_map(|y| (0..32).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (dx, dy) = (x as f64 + 0.5 - 16.0, y as f64 + 0.5 - 10.0);
            dx * dx + dy * dy <= 25.0
        });
    assert!((heat - start.count() as f64).abs() < 1e-3, "heat {heat}");

    fails_with(
        &gpgpu(&[
            "stencil",
            "--size",
            "16by9",
            "--steps",
            "1",
            "--out",
            p(&d.path("a.npy")),
        ]),
        &["16by9"],
    );
    fails_with(
        &gpgpu(&[
            "stencil",
            "--size",
            "9x16",
            "--steps",
            "1",
            "--init",
            p(&i),
            "--out",
            p(&d.path("b.npy")),
        ]),
        &["init.npy", "(16, 9)"],
    );
    let ints = d.path("ints.npy");
    write_npy(&ints, &Array2::<i32>::zeros((9, 16))).unwrap();
    fails_with(
        &gpgpu(&[
            "stencil",
            "--size",
            "16x9",
            "--steps",
            "1",
            "--init",
            p(&ints),
            "--out",
            p(&d.path("c.npy")),
        ]),
        &["ints.npy", "unsupported dtype"],
    );
    fails_with(
        &gpgpu(&[
            "stencil",
            "--size",
            "16x9",
            "--steps",
            "1",
            "--out",
            p(&out),
        ]),
        &["out.npy", "already exists"],
    );
}

#[test]
fn stencil_refuses_an_unstable_alpha_unless_asked() {
    let d = TempDir::new("stencil-alpha");
    let run = |alpha: &str, extra: &[&str], out: &str| {
        let o = d.path(out);
        let mut args = vec![
            "stencil", "--size", "16x16", "--steps", "100", "--alpha", alpha, "--out",
        ];
        args.push(p(&o));
        args.extend_from_slice(extra);
        (gpgpu(&args), o)
    };
    // The explicit 5-point heat step is stable for 0 <= alpha <= 0.25; past that the
    // checkerboard mode grows by |1 - 8 alpha| a step (2e12 after 100 steps at 0.3).
    for bad in ["0.3", "1.5", "0.2500001", "-0.01"] {
        let (o, out) = run(bad, &[], "bad.npy");
        let e = fails_with(&o, &["--alpha", bad, "0.25", "--allow-unstable"]);
        assert!(e.contains("stable"), "{e}");
        assert!(!out.exists(), "nothing is written for a refused alpha");
    }
    // The bound itself and zero are stable.
    for good in ["0.25", "0"] {
        let (o, out) = run(good, &[], &format!("ok{good}.npy"));
        stdout(&o);
        let f: Array2<f32> = read_npy(&out).unwrap();
        assert!(f.iter().all(|v| (0.0..=1.0).contains(v)), "alpha {good}");
    }
    // Asked for, the blow-up runs (and is what it is: the field leaves [0, 1]).
    let (o, out) = run("0.3", &["--allow-unstable"], "blowup.npy");
    let msg = stdout(&o);
    assert!(msg.contains("unstable"), "{msg}");
    let f: Array2<f32> = read_npy(&out).unwrap();
    assert!(
        f.iter().any(|v| v.abs() > 1e6),
        "the unstable run should blow up"
    );
    // Jacobi has no alpha to check.
    stdout(&gpgpu(&[
        "stencil",
        "--size",
        "16x16",
        "--steps",
        "3",
        "--jacobi",
        "--out",
        p(&d.path("j.npy")),
    ]));
}

#[test]
fn stencil_size_takes_the_array_order_or_names() {
    let d = TempDir::new("stencil-size");
    // 16 wide, 9 tall: the output's shape is (9, 16) whichever way it is written.
    for (k, size) in ["16x9", "9,16", "x=16,y=9", "y=9, x=16"].iter().enumerate() {
        let o = d.path(&format!("o{k}.npy"));
        stdout(&gpgpu(&[
            "stencil",
            "--size",
            size,
            "--steps",
            "1",
            "--out",
            p(&o),
        ]));
        let f: Array2<f32> = read_npy(&o).unwrap();
        assert_eq!(f.dim(), (9, 16), "--size {size}");
    }
    fails_with(
        &gpgpu(&[
            "stencil",
            "--size",
            "9,16,3",
            "--steps",
            "1",
            "--out",
            p(&d.path("bad.npy")),
        ]),
        &["9,16,3"],
    );
}
