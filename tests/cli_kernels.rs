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

    // Unicode strings of one character: a dtype NumPy has and no reduction takes.
    let strings = d.path("strings.npy");
    write_npy(&strings, &Array1::from(vec![1.0f32, 2.0])).unwrap();
    let mut bytes = std::fs::read(&strings).unwrap();
    let at = bytes.windows(3).position(|w| w == b"<f4").unwrap();
    bytes[at..at + 3].copy_from_slice(b"<U1");
    std::fs::write(&strings, &bytes).unwrap();
    fails_with(
        &gpgpu(&["reduce", "--op", "sum", p(&strings)]),
        &["strings.npy", "unsupported dtype", "<U1"],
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

    fails_with(
        &gpgpu(&["reduce", "--op", "median", p(&strings)]),
        &["median"],
    );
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

    // Shape and dtype carry over; each row is scanned on its own (NumPy's cumsum along the
    // last axis).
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
        Array2::from_shape_vec((2, 2), vec![0.5f32, 0.75, 1.0, 3.0])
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

/// The sum of `x` to about 2^-100 of its magnitudes (Neumaier's compensated f64 sum of f64
/// pairs is enough for the test's inputs).
fn exact_sum(x: &[f64]) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for &v in x {
        let t = s + v;
        c += if s.abs() >= v.abs() {
            (s - t) + v
        } else {
            (v - t) + s
        };
        s = t;
    }
    s + c
}

#[test]
fn reduce_takes_float64_and_states_its_precision() {
    let d = TempDir::new("reduce-f64");
    let f = d.path("x.npy");
    // Each 1 + 2^-30 is no float32: a float32 sum of 1000 of them is 1000 exactly.
    let mut x: Vec<f64> = vec![1.0 + 2f64.powi(-30); 1000];
    // Cancellation and a wide range of magnitudes.
    x.extend([1e10, 0.1, -1e10, 3.0e-7, -2.5, 1e-30]);
    write_npy(&f, &Array1::from(x.clone())).unwrap();
    let want = exact_sum(&x);
    let mags: f64 = x.iter().map(|v| v.abs()).sum();
    let text = stdout(&gpgpu(&["reduce", "--op", "sum", p(&f)]));
    assert!(
        text.contains("float64") && text.contains("relative error"),
        "the precision must be stated: {text}"
    );
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&f)]));
    let got = v["value"].as_f64().unwrap();
    // 48 significant bits and a few levels of compensated sums: well within 1e-13 of the sum
    // of magnitudes, and far better than float32's 6e-8.
    assert!(
        (got - want).abs() <= 1e-13 * mags,
        "sum {got} against {want}: {:e} of the magnitudes",
        (got - want).abs() / mags
    );
    assert_eq!(v["dtype"], "float64");
    assert!(v["precision"].as_str().unwrap().contains("relative error"));
    let mean = json(&gpgpu(&["reduce", "--op", "mean", "--json", p(&f)]));
    let n = x.len() as f64;
    assert!((mean["value"].as_f64().unwrap() - want / n).abs() <= 1e-13 * mags / n);
    let sq = json(&gpgpu(&["reduce", "--op", "sumsq", "--json", p(&f)]));
    let want_sq = exact_sum(&x.iter().map(|v| v * v).collect::<Vec<_>>());
    assert!((sq["value"].as_f64().unwrap() - want_sq).abs() <= 1e-13 * want_sq);

    // Extremes of float64 are exact, also among values no float32 tells apart.
    let g = d.path("close.npy");
    let close = [
        1.0 + 2f64.powi(-40),
        1.0 + 2f64.powi(-45),
        1.0 + 2f64.powi(-41),
        1.0,
    ];
    write_npy(&g, &Array1::from(close.to_vec())).unwrap();
    for (op, idx) in [("argmin", 3), ("argmax", 0)] {
        let v = json(&gpgpu(&["reduce", "--op", op, "--json", p(&g)]));
        assert_eq!(v["index"].as_u64(), Some(idx), "{op}: {v}");
        assert_eq!(v["value"].as_f64(), Some(close[idx as usize]), "{op}");
    }
    let close2 = [
        1.0 + 2f64.powi(-40),
        1.0 + 2f64.powi(-45),
        1.0 + 2f64.powi(-41),
    ];
    write_npy(&g, &Array1::from(close2.to_vec())).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "min", "--json", p(&g)]));
    assert_eq!(v["value"].as_f64(), Some(close2[1]));
    let v = json(&gpgpu(&["reduce", "--op", "argmax", "--json", p(&g)]));
    assert_eq!(v["index"].as_u64(), Some(0));
}

#[test]
fn reduce_takes_numpy_integer_and_bool_dtypes() {
    let d = TempDir::new("reduce-ints");
    // int64, NumPy's default integer, with values past int32: sums are exact.
    let f = d.path("i64.npy");
    let big = [1i64 << 40, -3, 5, -(1 << 35), i64::MAX / 4];
    write_npy(&f, &Array1::from(big.to_vec())).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&f)]));
    let want: i128 = big.iter().map(|&v| v as i128).sum();
    assert_eq!(v["exact"].as_str(), Some(want.to_string().as_str()), "{v}");
    assert_eq!(v["dtype"], "int64");
    let v = json(&gpgpu(&["reduce", "--op", "argmin", "--json", p(&f)]));
    assert_eq!(v["index"].as_u64(), Some(3));
    assert_eq!(v["value"].as_i64(), Some(-(1 << 35)));
    let v = json(&gpgpu(&["reduce", "--op", "max", "--json", p(&f)]));
    assert_eq!(v["value"].as_i64(), Some(i64::MAX / 4));
    // Squares of values past int32 are past the exact 32-bit path: refused, by index.
    fails_with(
        &gpgpu(&["reduce", "--op", "sumsq", p(&f)]),
        &["i64.npy", "index 0", "int32"],
    );
    let small = d.path("i64small.npy");
    write_npy(&small, &Array1::from(vec![3i64, -4, 12])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sumsq", "--json", p(&small)]));
    assert_eq!(v["exact"].as_str(), Some("169"));

    let u = d.path("u64.npy");
    write_npy(&u, &Array1::from(vec![u64::MAX, 7, 1 << 33])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&u)]));
    let want = u64::MAX as u128 + 7 + (1 << 33);
    assert_eq!(v["exact"].as_str(), Some(want.to_string().as_str()));
    let v = json(&gpgpu(&["reduce", "--op", "argmin", "--json", p(&u)]));
    assert_eq!(v["index"].as_u64(), Some(1));

    // bool and the small integers widen exactly.
    let b = d.path("b.npy");
    write_npy(&b, &Array1::from(vec![true, false, true, true])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&b)]));
    assert_eq!(v["exact"].as_str(), Some("3"));
    assert_eq!(v["dtype"], "bool");
    let i8s = d.path("i8.npy");
    write_npy(&i8s, &Array1::from(vec![-128i8, 127, 5, -128])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&i8s)]));
    assert_eq!(v["exact"].as_str(), Some("-124"));
    let v = json(&gpgpu(&["reduce", "--op", "argmin", "--json", p(&i8s)]));
    assert_eq!(
        (v["index"].as_u64(), v["value"].as_i64()),
        (Some(0), Some(-128))
    );
    let u16s = d.path("u16.npy");
    write_npy(&u16s, &Array1::from(vec![65535u16, 1, 40000])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&u16s)]));
    assert_eq!(v["exact"].as_str(), Some("105536"));
    let i16s = d.path("i16.npy");
    write_npy(&i16s, &Array1::from(vec![-300i16, 2, 7])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "min", "--json", p(&i16s)]));
    assert_eq!(v["value"].as_i64(), Some(-300));
    let u8s = d.path("u8.npy");
    write_npy(&u8s, &Array1::from(vec![200u8, 100, 250])).unwrap();
    let v = json(&gpgpu(&["reduce", "--op", "sum", "--json", p(&u8s)]));
    assert_eq!(v["exact"].as_str(), Some("550"));
}

/// NumPy's cumsum of `x` along `axis` (inclusive), or its exclusive twin, in i128.
fn cumsum(x: &ArrayD<i128>, axis: usize, inclusive: bool) -> ArrayD<i128> {
    let mut out = x.clone();
    for mut lane in out.lanes_mut(ndarray::Axis(axis)) {
        let mut acc = 0i128;
        for v in lane.iter_mut() {
            let e = acc;
            acc += *v;
            *v = if inclusive { acc } else { e };
        }
    }
    out
}

#[test]
fn scan_runs_along_an_axis_in_the_inputs_dtype() {
    let d = TempDir::new("scan-axis");
    let out = d.path("o.npy");
    // A 2D int32 array: by default each row is scanned on its own (NumPy's axis=-1), no carry
    // from one row into the next.
    let shapes: [&[usize]; 3] = [&[5, 7], &[3, 4, 5], &[2, 2100]];
    for (k, shape) in shapes.into_iter().enumerate() {
        let n: usize = shape.iter().product();
        let data: Vec<i32> = (0..n as i32).map(|i| (i * 7919) % 23 - 11).collect();
        let x = ArrayD::from_shape_vec(ndarray::IxDyn(shape), data).unwrap();
        let f = d.path(&format!("x{k}.npy"));
        write_npy(&f, &x).unwrap();
        let wide = x.mapv(|v| v as i128);
        let nd = shape.len() as i64;
        let mut axes: Vec<Option<i64>> = vec![None];
        axes.extend((-nd..nd).map(Some));
        for axis in axes {
            for inclusive in [false, true] {
                let a = axis.map(|a| a.to_string());
                let mut args = vec!["scan", p(&f), "--out", p(&out), "--force"];
                if let Some(a) = &a {
                    args.extend(["--axis", a.as_str()]);
                }
                if inclusive {
                    args.push("--inclusive");
                }
                stdout(&gpgpu(&args));
                let got: ArrayD<i32> = read_npy(&out).unwrap();
                let ax = axis.unwrap_or(-1).rem_euclid(nd) as usize;
                let want = cumsum(&wide, ax, inclusive).mapv(|v| v as i32);
                assert_eq!(got, want, "{shape:?} axis {axis:?} inclusive {inclusive}");
            }
        }
    }
    let f = d.path("x0.npy");
    fails_with(
        &gpgpu(&["scan", p(&f), "--out", p(&out), "--force", "--axis", "2"]),
        &["--axis 2", "2 axes"],
    );
    fails_with(
        &gpgpu(&["scan", p(&f), "--out", p(&out), "--force", "--axis=-3"]),
        &["--axis -3", "2 axes"],
    );
}

#[test]
fn scan_takes_numpy_dtypes_and_refuses_what_would_overflow() {
    let d = TempDir::new("scan-dtypes");
    let out = d.path("o.npy");
    let scan = |f: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["scan", p(f), "--out", p(&out), "--force", "--inclusive"];
        args.extend_from_slice(extra);
        gpgpu(&args)
    };
    // int64 in, int64 out.
    let f = d.path("i64.npy");
    write_npy(
        &f,
        &Array2::from_shape_vec((2, 3), vec![1i64, -2, 3, 40, 50, -60]).unwrap(),
    )
    .unwrap();
    stdout(&scan(&f, &[]));
    let got: ArrayD<i64> = read_npy(&out).unwrap();
    assert_eq!(
        got.iter().copied().collect::<Vec<_>>(),
        [1, -1, 2, 40, 90, 30]
    );
    stdout(&scan(&f, &["--axis", "0"]));
    let got: ArrayD<i64> = read_npy(&out).unwrap();
    assert_eq!(
        got.iter().copied().collect::<Vec<_>>(),
        [1, -2, 3, 41, 48, -57]
    );
    // A value past int32 is refused by its index; so is a sum that could pass int32.
    write_npy(&f, &Array1::from(vec![1i64, 2, 1 << 40])).unwrap();
    fails_with(&scan(&f, &[]), &["i64.npy", "index 2", "int32"]);
    let g = d.path("i32.npy");
    write_npy(&g, &Array1::from(vec![1i32 << 30, 1 << 30, 5])).unwrap();
    fails_with(&scan(&g, &[]), &["i32.npy", "overflow", "int32"]);
    // bool counts (NumPy's cumsum of bool is int64), uint8 widens to uint64 as NumPy's does.
    let b = d.path("b.npy");
    write_npy(&b, &Array1::from(vec![true, false, true, true])).unwrap();
    stdout(&scan(&b, &[]));
    let got: ArrayD<i64> = read_npy(&out).unwrap();
    assert_eq!(got.iter().copied().collect::<Vec<_>>(), [1, 1, 2, 3]);
    let u = d.path("u8.npy");
    write_npy(&u, &Array1::from(vec![200u8, 100, 250])).unwrap();
    stdout(&scan(&u, &[]));
    let got: ArrayD<u64> = read_npy(&out).unwrap();
    assert_eq!(got.iter().copied().collect::<Vec<_>>(), [200, 300, 550]);
    // float64 in, float64 out, to about 48 bits of each prefix's magnitudes (float32 would
    // lose the 2^-30 of every 1 + 2^-30), the precision stated.
    let x = d.path("f64.npy");
    let mut v: Vec<f64> = vec![1.0 + 2f64.powi(-30); 50];
    v.extend([0.1, -0.3, 1e10, -1e10, 0.7]);
    write_npy(&x, &Array1::from(v.clone())).unwrap();
    let text = stdout(&scan(&x, &[]));
    assert!(
        text.contains("float64") && text.contains("sum of magnitudes"),
        "{text}"
    );
    let got: ArrayD<f64> = read_npy(&out).unwrap();
    let (mut acc, mut mags) = (0.0f64, 0.0f64);
    for (g, x) in got.iter().zip(&v) {
        acc += x;
        mags += x.abs();
        assert!((g - acc).abs() <= 1e-12 * mags, "{g} vs {acc}");
    }
}

#[test]
fn edt_masks_of_any_dtype_follow_scipy() {
    let d = TempDir::new("edt-dtypes");
    // Nonzero elements get their distance to the nearest zero, whatever the dtype: NaN is
    // nonzero, -0.0 is zero.
    let pattern = |i: usize| i % 7 != 3;
    let n = 6 * 9;
    let reference = d.path("u8.npy");
    write_npy(
        &reference,
        &Array2::from_shape_vec((6, 9), (0..n).map(|i| pattern(i) as u8).collect()).unwrap(),
    )
    .unwrap();
    let want_out = d.path("want.npy");
    stdout(&gpgpu(&[
        "edt",
        p(&reference),
        "--cpu",
        "--out",
        p(&want_out),
    ]));
    let want: ArrayD<f32> = read_npy(&want_out).unwrap();
    let f64s: Vec<f64> = (0..n)
        .map(|i| {
            if !pattern(i) {
                if i % 2 == 0 { -0.0 } else { 0.0 }
            } else {
                [f64::NAN, -2.5, 1e-300, f64::INFINITY][i % 4]
            }
        })
        .collect();
    type Writer<'a> = Box<dyn Fn(&std::path::Path) + 'a>;
    let cases: Vec<(&str, Writer)> = vec![
        (
            "f64",
            Box::new(|f| {
                write_npy(f, &Array2::from_shape_vec((6, 9), f64s.clone()).unwrap()).unwrap()
            }),
        ),
        (
            "f32",
            Box::new(|f| {
                // 1e-300 is no float32: a denormal stands in for it (nonzero all the same).
                let v: Vec<f32> = f64s
                    .iter()
                    .map(|&x| {
                        if x != 0.0 && x as f32 == 0.0 {
                            1e-40
                        } else {
                            x as f32
                        }
                    })
                    .collect();
                write_npy(f, &Array2::from_shape_vec((6, 9), v).unwrap()).unwrap()
            }),
        ),
        (
            "i64",
            Box::new(|f| {
                let v: Vec<i64> = (0..n)
                    .map(|i| if pattern(i) { -(i as i64) - 1 } else { 0 })
                    .collect();
                write_npy(f, &Array2::from_shape_vec((6, 9), v).unwrap()).unwrap()
            }),
        ),
        (
            "i16",
            Box::new(|f| {
                let v: Vec<i16> = (0..n).map(|i| if pattern(i) { 300 } else { 0 }).collect();
                write_npy(f, &Array2::from_shape_vec((6, 9), v).unwrap()).unwrap()
            }),
        ),
        (
            "u64",
            Box::new(|f| {
                let v: Vec<u64> = (0..n)
                    .map(|i| if pattern(i) { u64::MAX } else { 0 })
                    .collect();
                write_npy(f, &Array2::from_shape_vec((6, 9), v).unwrap()).unwrap()
            }),
        ),
    ];
    for (name, write) in cases {
        let f = d.path(&format!("{name}.npy"));
        write(&f);
        let o = d.path(&format!("{name}-out.npy"));
        stdout(&gpgpu(&["edt", p(&f), "--cpu", "--out", p(&o)]));
        let got: ArrayD<f32> = read_npy(&o).unwrap();
        assert_eq!(got, want, "{name} mask");
    }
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
