//! `gpgpu distmap bake` end to end: the built-in map, PNG and NPY height maps, every output,
//! the error report; bad inputs fail with a message that names the problem.

mod common;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};
use gpgpu::distmap::{BakeOptions, HeightMap, MapFormat, Pattern, bake_cpu, export};
use ndarray::Array2;
use ndarray_npy::{ReadNpyExt, WriteNpyExt};

#[test]
fn built_in_map_bakes_with_every_output() {
    let t = TempDir::new("bake-builtin");
    let (k, n, s, nm) = (
        t.path("m.ktx2"),
        t.path("m.npy"),
        t.path("s.png"),
        t.path("n.png"),
    );
    let out = ok(&gpgpu(&[
        "distmap",
        "bake",
        "--size",
        "40x30",
        "--depth",
        "8",
        "--format",
        "r16",
        "--out",
        p(&k),
        "--npy",
        p(&n),
        "--slices",
        p(&s),
        "--normal-map",
        p(&nm),
        "--repeat",
        "2",
    ]));
    assert!(out.contains("40x30x8 r16"), "{out}");
    assert!(out.contains("2 repeats"), "{out}");
    // The file holds what the CPU twin bakes from the same built-in map.
    let h = HeightMap::pattern(Pattern::Cobbles, 40, 30).unwrap();
    let want = bake_cpu(
        &h,
        &BakeOptions {
            depth: 8,
            format: MapFormat::R16,
            ..Default::default()
        },
    )
    .unwrap();
    let got = export::read_ktx2(&k).unwrap();
    assert_eq!(got.geometry, want.map.geometry);
    for (a, b) in got.values.iter().zip(&want.map.values) {
        assert!((a - b).abs() <= 1.0 / 65535.0 + 1e-7);
    }
    let npy = ndarray::Array3::<f32>::read_npy(std::fs::File::open(&n).unwrap()).unwrap();
    assert_eq!(npy.dim(), (8, 30, 40));
    assert_eq!(npy.as_slice().unwrap(), &got.values[..]);
    assert!(image::open(&s).unwrap().width() > 40);
    assert_eq!(image::open(&nm).unwrap().width(), 40);
}

#[test]
fn npy_and_png_heights_on_the_cpu_with_a_report() {
    let t = TempDir::new("bake-inputs");
    let h = HeightMap::pattern(Pattern::Text, 24, 20).unwrap();
    let a = Array2::from_shape_vec((20, 24), h.data().to_vec()).unwrap();
    let npy = t.path("h e ight-é.npy");
    a.write_npy(std::fs::File::create(&npy).unwrap()).unwrap();
    let out = ok(&gpgpu(&[
        "distmap",
        "bake",
        p(&npy),
        "--depth",
        "6",
        "--cpu",
        "--conservative",
        "--wrap",
        "--bump-depth",
        "0.5",
        "--out",
        p(&t.path("a.ktx2")),
        "--report",
    ]));
    assert!(out.contains("CPU"), "{out}");
    for m in [
        "| exact | raw | 0 |",
        "| jfa |",
        "| 1+jfa |",
        "| danielsson |",
    ] {
        assert!(out.contains(m), "{m} missing from {out}");
    }
    let map = export::read_ktx2(&t.path("a.ktx2")).unwrap();
    assert!(map.conservative && map.geometry.wrap && map.geometry.slice == 0.5);

    let png = t.path("h.png");
    let img = image::GrayImage::from_fn(16, 12, |x, _| image::Luma([(x * 16) as u8]));
    img.save(&png).unwrap();
    let out = ok(&gpgpu(&[
        "distmap",
        "bake",
        p(&png),
        "--method",
        "1+jfa",
        "--out",
        p(&t.path("b.ktx2")),
    ]));
    assert!(out.contains("1+jfa: 16x12x16"), "{out}");
}

#[test]
fn bad_inputs_fail_cleanly() {
    let t = TempDir::new("bake-bad");
    let out = t.path("m.ktx2");
    let o = p(&out);
    std::fs::write(t.path("junk.png"), b"not an image").unwrap();
    std::fs::write(t.path("empty.npy"), b"").unwrap();
    let mut vol = Vec::new();
    ndarray::Array3::<f64>::zeros((3, 3, 2))
        .write_npy(&mut vol)
        .unwrap();
    std::fs::write(t.path("vol.npy"), &vol).unwrap();
    let mut high = Vec::new();
    Array2::<f32>::from_elem((3, 3), 1.5)
        .write_npy(&mut high)
        .unwrap();
    std::fs::write(t.path("high.npy"), &high).unwrap();
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (vec!["/nonexistent/h.png".into()], vec!["no such file"]),
        (
            vec![p(&t.path("junk.png")).into()],
            vec!["neither a PNG nor an NPY"],
        ),
        (vec![p(&t.path("empty.npy")).into()], vec!["empty"]),
        (vec![p(&t.path("vol.npy")).into()], vec!["3 axes", "2D"]),
        (vec![p(&t.path("high.npy")).into()], vec!["[0, 1]"]),
        (vec![t.dir().to_str().unwrap().into()], vec![]),
        (vec!["--depth".into(), "0".into()], vec!["depth"]),
        (vec!["--floor".into(), "20".into()], vec!["floor"]),
        (
            vec!["--bump-depth".into(), "NaN".into()],
            vec!["bump depth"],
        ),
        (vec!["--bump-depth".into(), "-2".into()], vec!["bump depth"]),
        (vec!["--size".into(), "0x4".into()], vec!["--size"]),
        (vec!["--size".into(), "20000x4".into()], vec!["--size"]),
        (vec!["--format".into(), "r4".into()], vec!["unknown format"]),
        (
            vec!["--method".into(), "nope".into()],
            vec!["unknown method"],
        ),
        (
            vec![
                "--size".into(),
                "8x8".into(),
                "--depth".into(),
                "100000".into(),
            ],
            vec!["depth"],
        ),
        (
            vec![
                "--size".into(),
                "8x8".into(),
                "--repeat".into(),
                "20000".into(),
            ],
            vec!["--repeat"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args: Vec<String> = vec!["distmap".into(), "bake".into()];
        args.extend(extra);
        args.extend(["--out".into(), o.into()]);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        fails_with(&gpgpu(&refs), &needles);
        assert!(!out.exists(), "{refs:?} wrote output");
    }
    // Outputs: never over an existing file without --force, never over the input, never twice.
    ok(&gpgpu(&["distmap", "bake", "--size", "8x8", "--out", o]));
    let before = std::fs::read(&out).unwrap();
    fails_with(
        &gpgpu(&["distmap", "bake", "--size", "9x9", "--out", o]),
        &["already exists", "--force"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    ok(&gpgpu(&[
        "distmap", "bake", "--size", "9x9", "--out", o, "--force",
    ]));
    assert_ne!(std::fs::read(&out).unwrap(), before);
    let n = t.path("x.npy");
    fails_with(
        &gpgpu(&["distmap", "bake", "--out", p(&n), "--npy", p(&n)]),
        &["two outputs"],
    );
    fails_with(
        &gpgpu(&[
            "distmap",
            "bake",
            p(&t.path("high.npy")),
            "--out",
            p(&t.path("high.npy")),
            "--force",
        ]),
        &["input"],
    );
    fails_with(
        &gpgpu(&["distmap", "bake", "--out", p(&t.path("nodir/m.ktx2"))]),
        &["no such directory"],
    );
    fails_with(
        &gpgpu(&["distmap", "bake", "--out", p(t.dir())]),
        &["directory"],
    );
    fails_with(
        &gpgpu(&[
            "distmap",
            "bake",
            p(&t.path("high.npy")),
            "--size",
            "4x4",
            "--out",
            p(&t.path("q.ktx2")),
        ]),
        &["--size"],
    );
}

#[test]
fn height_maps_of_numpy_dtypes_bake_as_their_values() {
    let t = TempDir::new("bake-dtypes");
    let h = HeightMap::pattern(Pattern::Steps, 20, 12).unwrap();
    let f32s = Array2::from_shape_vec((12, 20), h.data().to_vec()).unwrap();
    let bake = |input: &std::path::Path, name: &str| -> Vec<f32> {
        let (k, n) = (
            t.path(&format!("{name}-map.ktx2")),
            t.path(&format!("{name}-map.npy")),
        );
        ok(&gpgpu(&[
            "distmap",
            "bake",
            p(input),
            "--depth",
            "4",
            "--cpu",
            "--out",
            p(&k),
            "--npy",
            p(&n),
        ]));
        let a = ndarray::Array3::<f32>::read_npy(std::fs::File::open(&n).unwrap()).unwrap();
        a.iter().copied().collect()
    };
    let a = t.path("f32.npy");
    f32s.write_npy(std::fs::File::create(&a).unwrap()).unwrap();
    let want = bake(&a, "f32");
    // float64 (NumPy's default): the same heights, the same map.
    let b = t.path("f64.npy");
    f32s.mapv(|v| v as f64)
        .write_npy(std::fs::File::create(&b).unwrap())
        .unwrap();
    assert_eq!(bake(&b, "f64"), want);
    // A bool or integer array is read as its values: 0 and 1 are heights, 200 is not.
    let mask = Array2::from_shape_fn((12, 20), |(y, x)| (x + y) % 5 == 0);
    let c = t.path("bool.npy");
    mask.write_npy(std::fs::File::create(&c).unwrap()).unwrap();
    let d = t.path("i64.npy");
    mask.mapv(|v| v as i64)
        .write_npy(std::fs::File::create(&d).unwrap())
        .unwrap();
    assert_eq!(bake(&c, "bool"), bake(&d, "i64"));
    let e = t.path("u8.npy");
    mask.mapv(|v| if v { 200u8 } else { 0 })
        .write_npy(std::fs::File::create(&e).unwrap())
        .unwrap();
    fails_with(
        &gpgpu(&["distmap", "bake", p(&e), "--out", p(&t.path("u8.ktx2"))]),
        &["u8.npy", "200", "[0, 1]", "255"],
    );
}

#[test]
fn sizes_take_the_array_order_or_names() {
    let t = TempDir::new("bake-size-forms");
    // 40 wide, 30 tall: WxH as ever, rows first as a NumPy shape, or named.
    for (k, size) in ["40x30", "30,40", "x=40,y=30", "y=30,x=40"]
        .iter()
        .enumerate()
    {
        let m = t.path(&format!("m{k}.ktx2"));
        let out = ok(&gpgpu(&[
            "distmap",
            "bake",
            "--size",
            size,
            "--depth",
            "4",
            "--cpu",
            "--out",
            p(&m),
        ]));
        assert!(out.contains("40x30x4"), "--size {size}: {out}");
    }
    fails_with(
        &gpgpu(&[
            "distmap",
            "bake",
            "--size",
            "x=40",
            "--out",
            p(&t.path("q.ktx2")),
        ]),
        &["--size", "y"],
    );
}
