//! The sort on the GPU against its CPU twin, on both algorithms, with and without subgroups.

use rand::Rng;

use super::*;
use gpgpu_core::Buffer;

use crate::element::Element;
use crate::testutil::{gpu, rng};

fn gl() -> bool {
    gpu().info().backend.eq_ignore_ascii_case("gl")
}

/// Every way the sort runs on this adapter: both algorithms, with and without subgroups, the
/// look-back's fallback forced (no polls: every unpublished predecessor is counted by its
/// successor), and tiles of an odd number of elements per invocation.
fn sorters() -> Vec<(String, Sorter)> {
    let g = gpu();
    let t = |s: &str| Tuning::parse(s).unwrap();
    let mut v = Vec::new();
    for (name, tuning) in [
        ("rts", t("lookback=0")),
        ("onesweep", t("lookback=1")),
        ("onesweep-fallback", t("lookback=1,spins=0,items=3")),
        ("rts-items3", t("lookback=0,items=3")),
        ("onesweep-wide", t("lookback=1,wide=1")),
    ] {
        v.push((
            format!("{name} tree"),
            Sorter::without_subgroups(g, tuning).unwrap(),
        ));
        let s = Sorter::with_tuning(g, tuning).unwrap();
        if s.uses_subgroups() {
            v.push((format!("{name} subgroups"), s));
        }
    }
    v
}

/// Lengths around a tile of `items` per invocation, and a few tiles.
fn sizes(items: u32) -> Vec<usize> {
    let t = (WG * items) as usize;
    let mut v = vec![0, 1, 2, 3, 255, 256, 257, t - 1, t, t + 1, 3 * t + 17];
    v.push(if gl() { 20_011 } else { 100_003 });
    v
}

fn check<K: Element>(what: &str, s: &Sorter, keys: &[K], opts: &SortOptions, pairs: bool) {
    let n = keys.len();
    let bits = |v: &[K]| v.iter().map(|k| k.to_bits()).collect::<Vec<_>>();
    let want_idx = cpu::argsort(keys, opts);
    let want: Vec<K> = want_idx.iter().map(|&i| keys[i as usize]).collect();
    let ctx = format!(
        "{what} {:?} n={n} {opts:?} pairs={pairs} algorithm={:?} items={}",
        K::KIND,
        s.algorithm_for(n),
        s.items()
    );
    if pairs {
        let got_idx = s.argsort(keys, opts).unwrap();
        if let Some(i) = (0..n).find(|&i| got_idx[i] != want_idx[i]) {
            panic!(
                "{ctx}: argsort differs at {i}: {} vs {}",
                got_idx[i], want_idx[i]
            );
        }
        // Values other than the indices travel too.
        let vals: Vec<u32> = (0..n as u32)
            .map(|i| i.wrapping_mul(2_654_435_761))
            .collect();
        let (gk, gv) = s.sort_pairs_slice(keys, &vals, opts).unwrap();
        let wv: Vec<u32> = want_idx.iter().map(|&i| vals[i as usize]).collect();
        same(
            &bits(&gk),
            &bits(&want),
            &format!("{ctx}: keys of the pairs"),
        );
        same(&gv, &wv, &format!("{ctx}: values"));
    } else {
        let got = s.sort_slice(keys, opts).unwrap();
        if let Some(i) = (0..n).find(|&i| got[i].to_bits() != want[i].to_bits()) {
            panic!("{ctx}: element {i}: {:?} vs {:?}", got[i], want[i]);
        }
    }
}

/// Equal vectors, or a panic naming the first difference (not the whole vectors).
fn same(got: &[u32], want: &[u32], ctx: &str) {
    assert_eq!(got.len(), want.len(), "{ctx}: lengths");
    if let Some(i) = (0..got.len()).find(|&i| got[i] != want[i]) {
        panic!("{ctx}: element {i}: {} vs {}", got[i], want[i]);
    }
}

#[test]
fn tuning_parses_and_refuses_what_it_cannot_run() {
    assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
    let t = Tuning::parse("items=7,lookback=1,spins=3").unwrap();
    assert_eq!((t.items, t.algorithm, t.spins), (7, Algorithm::OneSweep, 3));
    assert_eq!(
        Tuning::parse("lookback=0").unwrap().algorithm,
        Algorithm::ReduceThenScan
    );
    for bad in ["items=33", "lookback=2", "spins=65537", "tile=4", "items"] {
        let e = Tuning::parse(bad).unwrap_err().to_string();
        assert!(e.contains("sort tuning"), "{bad}: {e}");
    }
    let limit = gpu().limits().max_compute_workgroup_storage_size;
    let too_many = (1..=32).find(|&i| 4 * workgroup_words(i, None) > limit);
    if let Some(i) = too_many {
        let e = Sorter::without_subgroups(gpu(), Tuning::parse(&format!("items={i}")).unwrap())
            .unwrap_err();
        assert!(
            e.to_string().contains("max_compute_workgroup_storage_size"),
            "{e}"
        );
    }
    // Auto picks the most that fits, up to AUTO_ITEMS.
    let s = Sorter::without_subgroups(gpu(), Tuning::default()).unwrap();
    assert!(4 * workgroup_words(s.items(), None) <= limit && s.items() <= AUTO_ITEMS);
}

#[test]
fn bad_arguments_are_errors() {
    let g = gpu();
    let s = Sorter::new(g).unwrap();
    let k = Buffer::<u32>::zeroed(g, 10).unwrap();
    let v = Buffer::<u32>::zeroed(g, 11).unwrap();
    let all = SortOptions::default();
    assert!(
        s.plan_pairs(&k, &v, &all)
            .unwrap_err()
            .to_string()
            .contains("11")
    );
    for (a, b) in [(0, 0), (5, 5), (0, 33), (9, 3)] {
        let bits = a..b;
        let e = s.plan(&k, &all.clone().bits(bits.clone())).unwrap_err();
        assert!(e.to_string().contains("key bits"), "{bits:?}: {e}");
    }
    assert!(s.sort_slice::<f32>(&[], &all).unwrap().is_empty());
    assert!(s.argsort::<i32>(&[], &all).unwrap().is_empty());
    assert_eq!(s.argsort(&[7u32], &all).unwrap(), [0]);
}

#[test]
fn u32_keys_match_the_twin_on_every_path_and_length() {
    let mut rg = rng(1);
    for (name, s) in sorters() {
        for n in sizes(s.items()) {
            let keys: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            check(&name, &s, &keys, &SortOptions::default(), false);
            check(&name, &s, &keys, &SortOptions::default(), true);
        }
    }
}

/// f32 keys with every special value (both NaN signs and payloads, infinities, zeros of both
/// signs, denormals) and i32 keys with their extremes, both orders.
#[test]
fn i32_and_f32_keys_in_both_orders_with_special_values() {
    let mut rg = rng(2);
    let specials = [
        f32::NAN,
        -f32::NAN,
        f32::from_bits(0x7f80_0001),
        f32::from_bits(0xffc0_1234),
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.0,
        -0.0,
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        f32::from_bits(1),
        f32::from_bits(0x8000_0001),
        f32::MAX,
        f32::MIN,
        1.0,
        -1.0,
    ];
    for (name, s) in sorters() {
        for n in [17usize, 5000, if gl() { 9000 } else { 70_001 }] {
            let f: Vec<f32> = (0..n)
                .map(|_| {
                    if rg.random_bool(0.2) {
                        specials[rg.random_range(0..specials.len())]
                    } else {
                        (rg.random::<f32>() - 0.5) * 1e3
                    }
                })
                .collect();
            let i: Vec<i32> = (0..n)
                .map(|_| match rg.random_range(0..8) {
                    0 => i32::MIN,
                    1 => i32::MAX,
                    2 => 0,
                    3 => -1,
                    _ => rg.random(),
                })
                .collect();
            for order in [Order::Ascending, Order::Descending] {
                let opts = SortOptions::default().order(order);
                check(&name, &s, &f, &opts, false);
                check(&name, &s, &f, &opts, true);
                check(&name, &s, &i, &opts, true);
            }
        }
    }
}

#[test]
fn f32_order_is_total_cmp_with_every_nan_last() {
    let s = Sorter::new(gpu()).unwrap();
    let keys = [
        3.0f32,
        -1.0,
        f32::NAN,
        -0.0,
        0.0,
        -f32::NAN,
        f32::NEG_INFINITY,
    ];
    let got = s.sort_slice(&keys, &SortOptions::default()).unwrap();
    // total_cmp's order, but for the negative NaN, which goes last with the other NaN.
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let want = [f32::NEG_INFINITY, -1.0, -0.0, 0.0, 3.0, f32::NAN, -f32::NAN];
    assert_eq!(bits(&got), bits(&want));
    assert!(got[5].is_nan() && got[6].is_nan() && got[6].is_sign_negative());
    assert!(!got[..5].iter().any(|x| x.is_nan()));
    let desc = s
        .argsort(&keys, &SortOptions::default().order(Order::Descending))
        .unwrap();
    assert_eq!(desc, [5, 2, 0, 4, 3, 1, 6]);
}

/// Equal keys keep their input order, both ways: few distinct keys, all equal, and equal
/// compared bits under a bit range. The twin is a stable sort, so equal indices are equal
/// orders.
#[test]
fn sorts_are_stable_both_ways() {
    let mut rg = rng(3);
    for (name, s) in sorters() {
        let n = if gl() { 9000 } else { 40_000 };
        let four: Vec<u32> = (0..n)
            .map(|_| [7, 1 << 31, 7 << 20, 0][rg.random_range(0..4)])
            .collect();
        let same = vec![0x1234_5678u32; n];
        let fours: Vec<f32> = four.iter().map(|&k| (k % 5) as f32 - 2.0).collect();
        for order in [Order::Ascending, Order::Descending] {
            let opts = SortOptions::default().order(order);
            check(&name, &s, &four, &opts, true);
            check(&name, &s, &same, &opts, true);
            check(&name, &s, &fours, &opts, true);
        }
    }
}

/// Bit ranges: the low k bits (cell ids), a range in the middle, and keys whose other bits are
/// set (they must not move anything).
#[test]
fn bit_ranges_compare_only_their_bits() {
    let mut rg = rng(4);
    let n = if gl() { 9000 } else { 50_000 };
    for (name, s) in sorters() {
        for bits in [0..1, 0..7, 0..8, 0..9, 0..17, 0..24, 4..20, 13..32, 31..32] {
            let keys: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            let opts = SortOptions::default().bits(bits.clone());
            let plan_passes = opts.passes();
            assert_eq!(plan_passes, (bits.len() as u32).div_ceil(8));
            check(&name, &s, &keys, &opts, true);
            let f: Vec<f32> = (0..n).map(|_| rg.random::<f32>() - 0.5).collect();
            check(&name, &s, &f, &opts.order(Order::Descending), false);
        }
    }
    assert_eq!(SortOptions::for_max_key(0).bits, 0..1);
    assert_eq!(SortOptions::for_max_key(255).bits, 0..8);
    assert_eq!(SortOptions::for_max_key(256).bits, 0..9);
    assert_eq!(SortOptions::for_max_key(u32::MAX).bits, 0..32);
}

/// A plan records many times (the look-back's states and the histograms are cleared each run),
/// and sorts what its buffers hold at each run.
#[test]
fn a_plan_runs_again_on_new_contents() {
    let g = gpu();
    let mut rg = rng(5);
    let n = 30_001;
    for (name, s) in sorters() {
        let k = Buffer::<u32>::zeroed(g, n).unwrap();
        let v = Buffer::<u32>::zeroed(g, n).unwrap();
        let opts = SortOptions::default().bits(0..24);
        let plan = s.plan_argsort(&k, &v, &opts).unwrap();
        assert_eq!(plan.passes(), 3);
        assert_eq!(plan.algorithm(), s.algorithm_for(n));
        for _ in 0..2 {
            let keys: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            k.write(0, &keys).unwrap();
            let mut rec = g.recorder();
            plan.record(&mut rec).unwrap();
            rec.run().unwrap();
            same(
                &v.read_blocking().unwrap(),
                &cpu::argsort(&keys, &opts),
                &name,
            );
            same(&k.read_blocking().unwrap(), &cpu::sort(&keys, &opts), &name);
        }
    }
}

#[test]
fn auto_takes_reduce_then_scan_and_the_one_sweep_on_request() {
    let g = gpu();
    let s = Sorter::with_tuning(g, Tuning::default()).unwrap();
    assert_eq!(s.algorithm_for(1000), Algorithm::ReduceThenScan);
    assert_eq!(s.algorithm_for(1 << 30), Algorithm::ReduceThenScan);
    let one = Sorter::with_tuning(g, Tuning::parse("lookback=1").unwrap()).unwrap();
    assert_eq!(one.algorithm_for(1000), Algorithm::OneSweep);
    let k = Buffer::from_slice(g, &vec![1u32; 5000]).unwrap();
    let plan = one.plan(&k, &SortOptions::default()).unwrap();
    // The global histogram, then one dispatch a pass.
    assert_eq!(plan.dispatch_count(), 5);
}

/// Millions of keys, both algorithms (longer with `GPGPU_LONG_TESTS=1`).
#[test]
fn long_inputs_match_the_twin() {
    let long = std::env::var("GPGPU_LONG_TESTS").is_ok_and(|v| v == "1");
    let n = match (long, gl()) {
        (true, _) => (1 << 24) + 3,
        (false, false) => (1 << 21) + 13,
        (false, true) => (1 << 18) + 13,
    };
    let keys = crate::bench::synthetic_u32(n, 7);
    let g = gpu();
    for lookback in [0, 1] {
        let s = Sorter::with_tuning(g, Tuning::parse(&format!("lookback={lookback}")).unwrap())
            .unwrap();
        check("long", &s, &keys, &SortOptions::default(), true);
    }
}
