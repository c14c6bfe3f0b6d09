//! The scans and compaction on the GPU against their CPU twin.

use rand::Rng;

use super::*;
use gpgpu_core::{Buffer, KernelSpec};

use crate::element::Element;
use crate::testutil::{gpu, rng};

/// Sizes around one tile, two levels, and (the last) three levels of tile sums.
const SIZES: &[usize] = &[
    1,
    2,
    3,
    255,
    256,
    257,
    2047,
    2048,
    2049,
    4097,
    100_003,
    2048 * 2048 + 1,
];

fn scanners() -> Vec<Scanner> {
    let g = gpu();
    let mut v = vec![Scanner::without_subgroups(g).unwrap()];
    if crate::reduce::subgroups_usable(g, WG) {
        v.push(Scanner::new(g).unwrap());
    }
    // Tiles of an odd number of elements per invocation: deeper levels, odd strides.
    v.push(Scanner::with_tuning(g, Tuning::parse("items=3").unwrap()).unwrap());
    v
}

#[test]
fn tuning_parses_and_refuses_what_it_cannot_run() {
    assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
    assert_eq!(Tuning::parse("items=16").unwrap().items, 16);
    let t = Tuning::parse("lookback=1,spins=7,window=2").unwrap();
    assert!(t.lookback && t.spins == 7 && t.window == 2);
    assert_eq!(t.items, Tuning::default().items);
    for bad in [
        "items=0",
        "items=33",
        "groups=4",
        "items",
        "lookback=2",
        "spins=65537",
        "window=0",
        "window=9",
    ] {
        let e = Tuning::parse(bad).unwrap_err().to_string();
        assert!(e.contains("scan tuning"), "{bad}: {e}");
    }
    let items = |items| Tuning {
        items,
        ..Tuning::default()
    };
    assert!(Scanner::with_tuning(gpu(), items(0)).is_err());
    // The most elements per invocation whose downsweep fits this adapter's workgroup memory
    // compiles and scans (the check counts every workgroup array, so the pipeline does not
    // fail later); one more is refused up front, naming the limit.
    let limit = gpu().limits().max_compute_workgroup_storage_size as u64;
    let fits = |i| workgroup_bytes(items(i), false) <= limit;
    let most = crate::tuning::ITEMS
        .rev()
        .find(|&i| fits(i))
        .expect("items=1 fits");
    // (llvmpipe's GL compiles a shader of that size for minutes: there the check alone.)
    if gpu().info().backend != "OpenGL" {
        let s = Scanner::build(gpu(), false, items(most)).unwrap();
        let data: Vec<u32> = (0..70_000u32).map(|i| i % 7).collect();
        let got = s.scan_slice(&data, ScanKind::Exclusive).unwrap();
        assert_eq!(got, cpu::scan(&data, ScanKind::Exclusive), "items={most}");
    }
    if most < 32 {
        let e = Scanner::build(gpu(), false, items(most + 1)).unwrap_err();
        assert!(
            e.to_string().contains("max_compute_workgroup_storage_size"),
            "{e}"
        );
    }
}

fn sweep_int<T: Element>(make: impl Fn(&mut rand::rngs::StdRng) -> T, seed: u64) {
    let mut rg = rng(seed);
    for s in scanners() {
        for &n in SIZES {
            let data: Vec<T> = (0..n).map(|_| make(&mut rg)).collect();
            for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                let got = s.scan_slice(&data, kind).unwrap();
                let want = cpu::scan(&data, kind);
                if let Some(i) = (0..n).find(|&i| got[i] != want[i]) {
                    panic!(
                        "{:?} {kind:?} n={n} subgroups={} {:?}: element {i}: {:?} vs {:?}",
                        T::KIND,
                        s.uses_subgroups(),
                        s.tuning(),
                        got[i],
                        want[i]
                    );
                }
            }
        }
    }
}

/// The chained scan against reduce-then-scan and the twin, with its fallback forced: with no
/// polls a tile sums every predecessor it finds unpublished; with one, most waits end so.
#[test]
fn chained_scan_and_its_fallback_match_reduce_then_scan() {
    let g = gpu();
    let mut rg = rng(9);
    let two_level = Scanner::new(g).unwrap();
    for spec in [
        "lookback=1",
        "lookback=1,spins=0",
        "lookback=1,items=1,spins=1,window=1",
        "lookback=1,items=3,spins=0,window=8",
    ] {
        let s = Scanner::with_tuning(g, Tuning::parse(spec).unwrap()).unwrap();
        for n in [2049usize, 70_001, 300_007] {
            let data: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            let input = Buffer::from_slice(g, &data).unwrap();
            let output = Buffer::<u32>::zeroed(g, n).unwrap();
            for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                let plan = s.plan(&input, &output, kind).unwrap();
                assert!(plan.is_chained() && plan.pass_count() == 1, "{spec}");
                // Twice through one plan: the tile states are cleared between runs.
                for _ in 0..2 {
                    let mut rec = g.recorder();
                    plan.record(&mut rec).unwrap();
                    rec.run().unwrap();
                    let got = output.read_blocking().unwrap();
                    assert_eq!(got, cpu::scan(&data, kind), "{spec:?} n={n} {kind:?}");
                    let total = data.iter().fold(0u32, |a, &b| a.wrapping_add(b));
                    assert_eq!(plan.read_total::<u32>().unwrap(), total);
                }
                let other = two_level.scan_slice(&data, kind).unwrap();
                assert_eq!(other, cpu::scan(&data, kind), "reduce-then-scan n={n}");
            }
            let flags: Vec<u32> = (0..n).map(|i| (data[i] % 3 == 0) as u32).collect();
            let fb = Buffer::from_slice(g, &flags).unwrap();
            let c = s.compact(&fb, 64).unwrap();
            assert_eq!(
                c.read_indices().unwrap(),
                cpu::compact(&flags),
                "{spec:?} n={n}"
            );
        }
    }
    // f32 keeps its fixed order of additions: never chained; integers only when asked.
    let f = Buffer::from_slice(g, &vec![1.0f32; 5000]).unwrap();
    let o = Buffer::<f32>::zeroed(g, 5000).unwrap();
    let chained = Scanner::with_tuning(g, Tuning::parse("lookback=1").unwrap()).unwrap();
    assert!(
        !chained
            .plan(&f, &o, ScanKind::Inclusive)
            .unwrap()
            .is_chained()
    );
    let u = Buffer::from_slice(g, &vec![1u32; 5000]).unwrap();
    let v = Buffer::<u32>::zeroed(g, 5000).unwrap();
    let plan = two_level.plan(&u, &v, ScanKind::Inclusive).unwrap();
    assert!(!plan.is_chained() && plan.pass_count() == 3);
}

#[test]
fn u32_scans_are_exact_and_wrap() {
    sweep_int(|r| r.random::<u32>(), 1);
}

#[test]
fn i32_scans_are_exact_and_wrap() {
    sweep_int(|r| r.random::<i32>(), 2);
}

#[test]
fn f32_scans_are_within_the_tree_error_bound() {
    let mut rg = rng(3);
    for s in scanners() {
        for &n in SIZES {
            let data: Vec<f32> = (0..n).map(|_| rg.random::<f32>() * 2.0 - 0.5).collect();
            for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                let got = s.scan_slice(&data, kind).unwrap();
                let twin = cpu::scan(&data, kind);
                // Exact prefixes in f64 (these sums of f32 have few enough bits), and the scale
                // of the rounding: the prefix of magnitudes times the tree depth.
                let (mut exact, mut mag) = (0.0f64, 0.0f64);
                for i in 0..n {
                    if kind == ScanKind::Inclusive {
                        exact += data[i] as f64;
                        mag += data[i].abs() as f64;
                    }
                    // The GPU adds along trees (depth under 64); the twin sequentially within
                    // chunks, so its bound grows with the index.
                    let u = (-24f64).exp2();
                    for (who, v, tol) in [
                        ("gpu", got[i], 64.0 * u * mag),
                        ("cpu twin", twin[i], (i + 2) as f64 * u * mag),
                    ] {
                        assert!(
                            (v as f64 - exact).abs() <= tol,
                            "{kind:?} n={n} subgroups={} {:?} element {i}: {who} {v} vs {exact}",
                            s.uses_subgroups(),
                            s.tuning()
                        );
                    }
                    if kind == ScanKind::Exclusive {
                        exact += data[i] as f64;
                        mag += data[i].abs() as f64;
                    }
                }
            }
        }
    }
}

#[test]
fn f32_scans_repeat_bit_for_bit() {
    let data = crate::bench::synthetic_f32(300_001, 4);
    for s in scanners() {
        let a = s.scan_slice(&data, ScanKind::Inclusive).unwrap();
        let b = s.scan_slice(&data, ScanKind::Inclusive).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

#[test]
fn total_is_the_grand_sum() {
    let g = gpu();
    let s = Scanner::new(g).unwrap();
    for n in [1usize, 2048, 5000, 2048 * 2048 + 7] {
        let data: Vec<u32> = (0..n as u32).map(|i| i % 13).collect();
        let input = Buffer::from_slice(g, &data).unwrap();
        let output = Buffer::<u32>::zeroed(g, n).unwrap();
        let plan = s.plan(&input, &output, ScanKind::Exclusive).unwrap();
        let mut rec = g.recorder();
        plan.record(&mut rec).unwrap();
        rec.run().unwrap();
        assert_eq!(
            plan.read_total::<u32>().unwrap(),
            data.iter().sum::<u32>(),
            "n={n}"
        );
    }
}

#[test]
fn bad_arguments_are_errors() {
    let g = gpu();
    let s = Scanner::new(g).unwrap();
    let a = Buffer::<u32>::zeroed(g, 10).unwrap();
    let b = Buffer::<u32>::zeroed(g, 11).unwrap();
    assert!(
        s.plan(&a, &b, ScanKind::Exclusive)
            .unwrap_err()
            .to_string()
            .contains("11")
    );
    assert!(
        s.plan(&a, &a, ScanKind::Exclusive)
            .unwrap_err()
            .to_string()
            .contains("different")
    );
    assert!(s.compact_plan(&a, 0).is_err());
    assert!(
        s.scan_slice::<f32>(&[], ScanKind::Inclusive)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn compaction_matches_the_twin() {
    let g = gpu();
    let max_dim = g.limits().max_compute_workgroups_per_dimension;
    let mut rg = rng(5);
    for s in scanners() {
        for &n in &[0usize, 1, 2, 257, 2049, 100_003, 2048 * 2048 + 1] {
            for density in [0.0, 0.01, 0.5, 1.0] {
                // Any non-zero flag counts as set.
                let flags: Vec<u32> = (0..n)
                    .map(|_| {
                        if rg.random_bool(density) {
                            rg.random_range(1..=u32::MAX)
                        } else {
                            0
                        }
                    })
                    .collect();
                let buf = Buffer::from_slice(g, &flags).unwrap();
                let c = s.compact(&buf, 64).unwrap();
                let want = cpu::compact(&flags);
                let what = format!(
                    "n={n} density={density} subgroups={} {:?}",
                    s.uses_subgroups(),
                    s.tuning()
                );
                assert_eq!(c.read_count().unwrap() as usize, want.len(), "{what}");
                assert_eq!(c.read_indices().unwrap(), want, "{what}");
                assert_eq!(
                    c.read_args().unwrap(),
                    cpu::indirect_args(want.len() as u32, 64, max_dim),
                    "{what}"
                );
            }
        }
    }
}

/// Dispatches a kernel over the compacted elements with the GPU-written arguments: it must touch
/// every set element once and nothing else, with exactly ceil(count / 64) workgroups (folded
/// into 2D when `group` is small enough to pass the per-dimension limit).
fn indirect_touches_exactly_the_set_elements(flags: &[u32], group: u32) {
    let g = gpu();
    let s = Scanner::new(g).unwrap();
    let fb = Buffer::from_slice(g, flags).unwrap();
    let c = s.compact_plan(&fb, group).unwrap();
    let touched = Buffer::<u32>::zeroed(g, flags.len()).unwrap();
    let launched = Buffer::<u32>::zeroed(g, 1).unwrap();
    let src = format!(
        "#include \"gpgpu/index.wgsl\"
         #include \"kernels/scan/result.wgsl\"
         @group(0) @binding(0) var<storage, read> idx: array<u32>;
         @group(0) @binding(1) var<storage, read> totals: ScanTotals;
         @group(0) @binding(2) var<storage, read_write> touched: array<u32>;
         @group(0) @binding(3) var<storage, read_write> launched: atomic<u32>;
         @compute @workgroup_size({group})
         fn main(@builtin(workgroup_id) w: vec3<u32>, @builtin(num_workgroups) n: vec3<u32>,
                 @builtin(local_invocation_index) l: u32) {{
             atomicAdd(&launched, 1u);
             let i = gpgpu_linear_index(w, n, l, {group}u);
             if i < compaction_count(totals) {{ touched[idx[i]] += 1u; }}
         }}"
    );
    let k = g
        .kernel(&KernelSpec::new("touch.wgsl", &src, "main").lib(&crate::SHADERS))
        .unwrap();
    let bind = k
        .bind(&[
            c.indices().binding(),
            c.totals().binding(),
            touched.binding(),
            launched.binding(),
        ])
        .unwrap();
    let mut rec = g.recorder();
    c.record(&mut rec).unwrap();
    c.dispatch(&mut rec, &k, &[&bind]).unwrap();
    rec.run().unwrap();
    let t = touched.read_blocking().unwrap();
    for (i, (&f, &t)) in flags.iter().zip(&t).enumerate() {
        assert_eq!(t, (f != 0) as u32, "element {i} (flag {f})");
    }
    let count = flags.iter().filter(|&&f| f != 0).count() as u32;
    let args = c.read_args().unwrap();
    assert_eq!(
        args,
        cpu::indirect_args(
            count,
            group,
            g.limits().max_compute_workgroups_per_dimension
        )
    );
    assert!(args[0] as u64 * args[1] as u64 * args[2] as u64 >= count.div_ceil(group) as u64);
    assert_eq!(
        launched.read_blocking().unwrap()[0],
        args[0] * args[1] * args[2] * group
    );
}

#[test]
fn indirect_dispatch_touches_exactly_the_set_elements() {
    let mut rg = rng(6);
    let flags: Vec<u32> = (0..50_001).map(|_| rg.random_bool(0.3) as u32).collect();
    indirect_touches_exactly_the_set_elements(&flags, 64);
}

#[test]
fn indirect_arguments_fold_past_the_dimension_limit() {
    let max = gpu().limits().max_compute_workgroups_per_dimension as usize;
    let mut flags = vec![1u32; max + 1000];
    flags[7] = 0;
    indirect_touches_exactly_the_set_elements(&flags, 1);
}

#[test]
fn compaction_result_can_be_bound_by_a_kernel_of_the_wrong_size_only_with_an_error() {
    let g = gpu();
    let s = Scanner::new(g).unwrap();
    let fb = Buffer::from_slice(g, &[1u32, 0, 1]).unwrap();
    let c = s.compact_plan(&fb, 128).unwrap();
    let k = g
        .kernel(&KernelSpec::new(
            "k",
            "@compute @workgroup_size(64) fn main() {}",
            "main",
        ))
        .unwrap();
    let mut rec = g.recorder();
    assert!(
        c.dispatch(&mut rec, &k, &[])
            .unwrap_err()
            .to_string()
            .contains("128")
    );
}

/// Every axis of 2D and 3D arrays whose lanes are not multiples of a workgroup or a tile: rows
/// of one element, rows of one tile and a bit, columns of a transpose's tile and a bit, lanes of
/// several levels of tile sums, and empty arrays. Integer-valued f32 keeps every sum exact, so
/// all three types compare bit for bit with the twin.
#[test]
fn scans_along_every_axis_match_the_twin() {
    let shapes: &[&[usize]] = &[
        &[3, 2049],
        &[2049, 3],
        &[1, 5000],
        &[5000, 1],
        &[7, 1],
        &[33, 257],
        &[3, 5, 700],
        &[4, 2100, 3],
        &[17, 2, 19],
        &[1, 1, 1],
        &[2, 0, 3],
    ];
    let mut rg = rng(21);
    for s in scanners() {
        for &shape in shapes {
            let n: usize = shape.iter().product();
            let ints: Vec<i32> = (0..n).map(|_| rg.random_range(-9..=9)).collect();
            let floats: Vec<f32> = ints.iter().map(|&v| v as f32).collect();
            let uints: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            for axis in 0..shape.len() {
                for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                    let what = format!(
                        "{shape:?} axis {axis} {kind:?} subgroups={} {:?}",
                        s.uses_subgroups(),
                        s.tuning()
                    );
                    let got = s.scan_axis_slice(&ints, shape, axis, kind).unwrap();
                    assert_eq!(got, cpu::scan_axis(&ints, shape, axis, kind), "i32 {what}");
                    let got = s.scan_axis_slice(&floats, shape, axis, kind).unwrap();
                    assert_eq!(
                        got,
                        cpu::scan_axis(&floats, shape, axis, kind),
                        "f32 {what}"
                    );
                    let got = s.scan_axis_slice(&uints, shape, axis, kind).unwrap();
                    assert_eq!(got, cpu::scan_axis(&uints, shape, axis, kind), "u32 {what}");
                }
            }
        }
    }
    // Rows long enough for three levels of tile sums with the smallest tiles (items=3: 768).
    let s = Scanner::with_tuning(gpu(), Tuning::parse("items=3").unwrap()).unwrap();
    let shape = [2, 600_001];
    let data: Vec<i32> = (0..2 * 600_001).map(|_| rg.random_range(-9..=9)).collect();
    let got = s
        .scan_axis_slice(&data, &shape, 1, ScanKind::Inclusive)
        .unwrap();
    assert_eq!(got, cpu::scan_axis(&data, &shape, 1, ScanKind::Inclusive));
}

/// A scan along the last axis is a segmented scan: each row starts from zero, however the rows
/// fall on the tiles; a bad row length is refused.
#[test]
fn row_scans_carry_nothing_across_rows() {
    let g = gpu();
    let s = Scanner::new(g).unwrap();
    let data = vec![1u32; 3 * 2049];
    let input = Buffer::from_slice(g, &data).unwrap();
    let output = Buffer::<u32>::zeroed(g, data.len()).unwrap();
    let plan = s
        .plan_rows(&input, &output, ScanKind::Inclusive, 2049)
        .unwrap();
    let mut rec = g.recorder();
    plan.record(&mut rec).unwrap();
    rec.run().unwrap();
    let got = output.read_blocking().unwrap();
    let want: Vec<u32> = (0..3).flat_map(|_| 1..=2049u32).collect();
    assert_eq!(got, want);
    for bad in [0, 2050] {
        let e = s
            .plan_rows(&input, &output, ScanKind::Inclusive, bad)
            .unwrap_err();
        assert!(e.to_string().contains("rows of"), "{e}");
    }
    let e = s
        .plan_axis(&input, &output, &[3, 2048], 1, ScanKind::Inclusive)
        .unwrap_err();
    assert!(e.to_string().contains("shape"), "{e}");
}
