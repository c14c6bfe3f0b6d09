//! `gpgpu sort` and `gpgpu histogram` end to end: results against the CPU twins (and NumPy's
//! conventions), and clear errors for bad files and arguments.

mod common;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};
use ndarray::{Array1, Array2};
use ndarray_npy::{read_npy, write_npy};

/// Deterministic keys with repeats, so that stability shows.
fn keys(n: usize) -> Vec<u32> {
    (0..n as u32)
        .map(|i| i.wrapping_mul(2_654_435_761) % 97)
        .collect()
}

#[test]
fn sort_writes_sorted_keys_values_and_an_argsort() {
    let d = TempDir::new("sort");
    let k = keys(1001);
    let kf = d.path("k.npy");
    write_npy(&kf, &Array1::from(k.clone())).unwrap();
    let out = d.path("s.npy");
    ok(&gpgpu(&["sort", p(&kf), "--out", p(&out)]));
    let got: Array1<u32> = read_npy(&out).unwrap();
    let mut want = k.clone();
    want.sort();
    assert_eq!(got.to_vec(), want);

    // The argsort is stable (equal keys in input order) and int64, as numpy.argsort.
    let perm_f = d.path("perm.npy");
    ok(&gpgpu(&["sort", p(&kf), "--argsort", "--out", p(&perm_f)]));
    let perm: Array1<i64> = read_npy(&perm_f).unwrap();
    let mut idx: Vec<i64> = (0..k.len() as i64).collect();
    idx.sort_by_key(|&i| k[i as usize]);
    assert_eq!(perm.to_vec(), idx);

    // Values follow their keys, descending and stable, in the values' own dtype.
    let vals: Vec<f32> = (0..k.len()).map(|i| i as f32 * 0.5).collect();
    let vf = d.path("v.npy");
    write_npy(&vf, &Array1::from(vals.clone())).unwrap();
    let (ko, vo) = (d.path("ks.npy"), d.path("vs.npy"));
    ok(&gpgpu(&[
        "sort",
        p(&kf),
        "--descending",
        "--values",
        p(&vf),
        "--values-out",
        p(&vo),
        "--out",
        p(&ko),
    ]));
    let mut order: Vec<usize> = (0..k.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(k[i]));
    let ks: Array1<u32> = read_npy(&ko).unwrap();
    let vs: Array1<f32> = read_npy(&vo).unwrap();
    assert_eq!(ks.to_vec(), order.iter().map(|&i| k[i]).collect::<Vec<_>>());
    assert_eq!(
        vs.to_vec(),
        order.iter().map(|&i| vals[i]).collect::<Vec<_>>()
    );
}

#[test]
fn sort_orders_floats_as_numpy_with_every_nan_last() {
    let d = TempDir::new("sortf");
    let x = vec![
        2.0f32,
        f32::NAN,
        -0.0,
        0.0,
        -f32::NAN,
        f32::NEG_INFINITY,
        -3.5,
    ];
    let f = d.path("x.npy");
    write_npy(&f, &Array1::from(x)).unwrap();
    let out = d.path("s.npy");
    ok(&gpgpu(&["sort", p(&f), "--out", p(&out)]));
    let got: Array1<f32> = read_npy(&out).unwrap();
    let bits: Vec<u32> = got.iter().map(|v| v.to_bits()).collect();
    assert_eq!(
        &bits[..5],
        &[
            f32::NEG_INFINITY.to_bits(),
            (-3.5f32).to_bits(),
            (-0.0f32).to_bits(),
            0.0f32.to_bits(),
            2.0f32.to_bits()
        ]
    );
    assert!(got[5].is_nan() && got[6].is_nan());
}

#[test]
fn sort_refuses_what_it_cannot_sort_and_never_clobbers() {
    let d = TempDir::new("sortbad");
    let two_d = d.path("m.npy");
    write_npy(&two_d, &Array2::<u32>::zeros((3, 4))).unwrap();
    let out = d.path("o.npy");
    fails_with(
        &gpgpu(&["sort", p(&two_d), "--out", p(&out)]),
        &["one-dimensional", "[3, 4]"],
    );
    let kf = d.path("k.npy");
    write_npy(&kf, &Array1::from(keys(10))).unwrap();
    let short = d.path("v.npy");
    write_npy(&short, &Array1::from(vec![1u32, 2, 3])).unwrap();
    fails_with(
        &gpgpu(&[
            "sort",
            p(&kf),
            "--values",
            p(&short),
            "--values-out",
            p(&d.path("vo.npy")),
            "--out",
            p(&out),
        ]),
        &["v.npy", "length 10"],
    );
    std::fs::write(&out, b"keep me").unwrap();
    fails_with(&gpgpu(&["sort", p(&kf), "--out", p(&out)]), &["o.npy"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
    fails_with(
        &gpgpu(&[
            "sort",
            p(&d.path("missing.npy")),
            "--out",
            p(&d.path("x.npy")),
        ]),
        &["missing.npy"],
    );
}

#[test]
fn histogram_counts_as_bincount_and_over_a_range() {
    let d = TempDir::new("hist");
    let v: Vec<u32> = (0..5000u32).map(|i| i * 7 % 300).collect();
    let f = d.path("v.npy");
    write_npy(&f, &Array1::from(v.clone())).unwrap();
    let out = d.path("h.npy");
    let o = gpgpu(&["histogram", p(&f), "--bins", "256", "--out", p(&out)]);
    let text = ok(&o);
    let h: Array1<i64> = read_npy(&out).unwrap();
    let mut want = vec![0i64; 256];
    let mut above = 0;
    for &x in &v {
        if x < 256 {
            want[x as usize] += 1;
        } else {
            above += 1;
        }
    }
    assert_eq!(h.to_vec(), want);
    assert!(text.contains(&format!("{above} above")), "{text}");

    let x: Vec<f32> = (0..1000)
        .map(|i| i as f32 * 0.01 - 2.0)
        .chain([f32::NAN])
        .collect();
    let xf = d.path("x.npy");
    write_npy(&xf, &Array1::from(x.clone())).unwrap();
    let out2 = d.path("h2.npy");
    let o = gpgpu(&[
        "histogram",
        p(&xf),
        "--bins",
        "10",
        "--range",
        "-1,4",
        "--out",
        p(&out2),
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    let h: Array1<i64> = read_npy(&out2).unwrap();
    let mut want = vec![0i64; 10];
    for &v in x.iter().filter(|v| (-1.0..4.0).contains(*v)) {
        want[(((v + 1.0) * 2.0) as usize).min(9)] += 1;
    }
    assert_eq!(h.to_vec(), want);
    assert_eq!(
        (j["below"].as_u64(), j["nan"].as_u64()),
        (Some(100), Some(1))
    );

    fails_with(
        &gpgpu(&[
            "histogram",
            p(&xf),
            "--bins",
            "10",
            "--out",
            p(&d.path("a.npy")),
        ]),
        &["--range"],
    );
    fails_with(
        &gpgpu(&[
            "histogram",
            p(&f),
            "--bins",
            "0",
            "--out",
            p(&d.path("b.npy")),
        ]),
        &["at least 1"],
    );
    fails_with(
        &gpgpu(&[
            "histogram",
            p(&xf),
            "--bins",
            "4",
            "--range",
            "3,1",
            "--out",
            p(&d.path("c.npy")),
        ]),
        &["lo < hi"],
    );
    let neg = d.path("n.npy");
    write_npy(&neg, &Array1::from(vec![3i32, -2, 5])).unwrap();
    fails_with(
        &gpgpu(&[
            "histogram",
            p(&neg),
            "--bins",
            "8",
            "--out",
            p(&d.path("e.npy")),
        ]),
        &["element 1", "-2"],
    );
}

#[test]
fn numpy_integer_and_bool_dtypes_sort_and_count_in_their_own_dtype() {
    let d = TempDir::new("sortdtypes");
    // int64, NumPy's default integer, with negatives: sorted, stable, written back as int64.
    let k: Vec<i64> = keys(777).iter().map(|&v| v as i64 - 48).collect();
    let kf = d.path("i64.npy");
    write_npy(&kf, &Array1::from(k.clone())).unwrap();
    let out = d.path("s.npy");
    ok(&gpgpu(&["sort", p(&kf), "--out", p(&out), "--descending"]));
    let got: Array1<i64> = read_npy(&out).unwrap();
    let mut want = k.clone();
    want.sort_by(|a, b| b.cmp(a));
    assert_eq!(got.to_vec(), want);
    // An argsort of the same keys equals the stable permutation.
    let perm_out = d.path("perm.npy");
    ok(&gpgpu(&[
        "sort",
        p(&kf),
        "--argsort",
        "--out",
        p(&perm_out),
    ]));
    let perm: Array1<i64> = read_npy(&perm_out).unwrap();
    let mut want_perm: Vec<i64> = (0..k.len() as i64).collect();
    want_perm.sort_by_key(|&i| k[i as usize]);
    assert_eq!(perm.to_vec(), want_perm);
    // uint8 and bool keep their dtypes.
    let u: Vec<u8> = keys(300).iter().map(|&v| v as u8).collect();
    let uf = d.path("u8.npy");
    write_npy(&uf, &Array1::from(u.clone())).unwrap();
    let uout = d.path("su8.npy");
    ok(&gpgpu(&["sort", p(&uf), "--out", p(&uout)]));
    let mut uw = u.clone();
    uw.sort();
    assert_eq!(read_npy::<_, Array1<u8>>(&uout).unwrap().to_vec(), uw);
    let b: Vec<bool> = keys(50).iter().map(|&v| v % 3 == 0).collect();
    let bf = d.path("b.npy");
    write_npy(&bf, &Array1::from(b.clone())).unwrap();
    let bout = d.path("sb.npy");
    ok(&gpgpu(&["sort", p(&bf), "--out", p(&bout)]));
    let mut bw = b.clone();
    bw.sort();
    assert_eq!(read_npy::<_, Array1<bool>>(&bout).unwrap().to_vec(), bw);

    // A histogram of uint8 values is numpy.bincount's.
    let hout = d.path("h.npy");
    ok(&gpgpu(&[
        "histogram",
        p(&uf),
        "--bins",
        "97",
        "--out",
        p(&hout),
    ]));
    let h: Array1<i64> = read_npy(&hout).unwrap();
    let mut hw = vec![0i64; 97];
    for &v in &u {
        hw[v as usize] += 1;
    }
    assert_eq!(h.to_vec(), hw);

    // What does not fit 32 bits, negative counts and float64 are refused in words.
    let big = d.path("big.npy");
    write_npy(&big, &Array1::from(vec![1i64, 2, 1 << 40])).unwrap();
    fails_with(
        &gpgpu(&["sort", p(&big), "--out", p(&d.path("x.npy"))]),
        &["element 2", "1099511627776", "int32"],
    );
    fails_with(
        &gpgpu(&[
            "histogram",
            p(&kf),
            "--bins",
            "4",
            "--out",
            p(&d.path("y.npy")),
        ]),
        &["element 0", "non-negative"],
    );
    let f = d.path("f64.npy");
    write_npy(&f, &Array1::from(vec![0.5f64, 0.25])).unwrap();
    fails_with(
        &gpgpu(&["sort", p(&f), "--out", p(&d.path("z.npy"))]),
        &["float64", "32-bit keys", "astype(numpy.float32)"],
    );
    assert!(!d.path("x.npy").exists() && !d.path("z.npy").exists());
}
