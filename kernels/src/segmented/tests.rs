//! The segmented operations on the GPU against their CPU twin.

use rand::Rng;

use super::*;
use gpgpu_core::Buffer;

use crate::element::Element;
use crate::testutil::{gpu, rng};

/// Lengths around reduce-by-key's tile of 2048 and several tiles.
fn lengths() -> Vec<usize> {
    let gl = gpu().info().backend.eq_ignore_ascii_case("gl");
    vec![
        0,
        1,
        2,
        255,
        2047,
        2048,
        2049,
        6145,
        if gl { 20_011 } else { 200_003 },
    ]
}

/// Sorted keys whose runs are about `mean` long: short runs, runs crossing tiles, and one run
/// spanning many tiles.
fn runs_of(n: usize, mean: usize, rg: &mut impl Rng) -> Vec<u32> {
    let mut k = 0u32;
    (0..n)
        .map(|_| {
            if rg.random_range(0..mean.max(1)) == 0 {
                k += rg.random_range(1..4);
            }
            k
        })
        .collect()
}

fn check_runs<K: Element>(s: &Segmenter, keys: &[K], what: &str) {
    let (u, l) = s.run_length_encode(keys).unwrap();
    let (wu, wl) = cpu::run_length_encode(keys);
    let bits = |v: &[K]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&u), bits(&wu), "{what}: unique keys, n={}", keys.len());
    assert_eq!(l, wl, "{what}: lengths, n={}", keys.len());
    assert_eq!(
        s.segment_starts(keys).unwrap(),
        cpu::segment_starts(keys),
        "{what}: starts"
    );
}

#[test]
fn runs_match_the_twin() {
    let s = Segmenter::new(gpu()).unwrap();
    let mut rg = rng(1);
    for n in lengths() {
        for mean in [1, 3, 100, 5000, usize::MAX] {
            let keys = runs_of(n, mean.min(n + 1), &mut rg);
            check_runs(&s, &keys, &format!("mean run {mean}"));
        }
        // Unsorted keys: every stretch is a run; f32 keys compare bits (-0.0 is not 0.0).
        let f: Vec<f32> = (0..n)
            .map(|_| [0.0, -0.0, 1.5, f32::NAN][rg.random_range(0..4)])
            .collect();
        check_runs(&s, &f, "f32 stretches");
    }
    assert_eq!(s.unique(&[3i32, 3, -1, -1, 3]).unwrap(), [3, -1, 3]);
}

fn check_reduce<V: Element>(s: &Segmenter, keys: &[u32], vals: &[V], what: &str) {
    for op in SegmentOp::ALL {
        let (k, v) = s.reduce_by_key(keys, vals, op).unwrap();
        let (wk, wv) = cpu::reduce_by_key(keys, vals, op);
        assert_eq!(k, wk, "{what} {op:?}: keys, n={}", keys.len());
        if let Some(r) = (0..wv.len()).find(|&r| v[r].to_bits() != wv[r].to_bits()) {
            panic!(
                "{what} {op:?} {:?} n={}: run {r}: {:?} vs {:?}",
                V::KIND,
                keys.len(),
                v[r],
                wv[r]
            );
        }
    }
}

#[test]
fn reduce_by_key_matches_the_twin() {
    let s = Segmenter::new(gpu()).unwrap();
    let mut rg = rng(2);
    for n in lengths() {
        for mean in [1, 7, 3000, usize::MAX] {
            let keys = runs_of(n, mean.min(n + 1), &mut rg);
            let u: Vec<u32> = (0..n).map(|_| rg.random()).collect();
            let i: Vec<i32> = (0..n).map(|_| rg.random()).collect();
            // Small integers: f32 sums are exact in any order, so they must match bit for bit.
            let f: Vec<f32> = (0..n)
                .map(|_| rg.random_range(-100i32..100) as f32)
                .collect();
            let what = format!("mean run {mean}");
            check_reduce(&s, &keys, &u, &what);
            check_reduce(&s, &keys, &i, &what);
            check_reduce(&s, &keys, &f, &what);
        }
    }
}

#[test]
fn f32_min_max_order_totally_and_keep_special_values() {
    let s = Segmenter::new(gpu()).unwrap();
    let mut rg = rng(3);
    let specials = [
        f32::NAN,
        -f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.0,
        -0.0,
        1.0,
    ];
    let n = 5000;
    let keys = runs_of(n, 4, &mut rg);
    let vals: Vec<f32> = (0..n)
        .map(|_| specials[rg.random_range(0..specials.len())])
        .collect();
    for op in [SegmentOp::Min, SegmentOp::Max] {
        let (_, v) = s.reduce_by_key(&keys, &vals, op).unwrap();
        let (_, w) = cpu::reduce_by_key(&keys, &vals, op);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&v), bits(&w), "{op:?}");
    }
    let (_, m) = s
        .reduce_by_key(&[1u32, 1, 1], &[0.0f32, -0.0, 2.0], SegmentOp::Min)
        .unwrap();
    assert_eq!(m[0].to_bits(), (-0.0f32).to_bits());
}

#[test]
fn plans_keep_their_results_on_the_gpu_and_run_again() {
    let g = gpu();
    let s = Segmenter::new(g).unwrap();
    let mut rg = rng(4);
    let n = 9000;
    let k = Buffer::<u32>::zeroed(g, n).unwrap();
    let v = Buffer::<u32>::zeroed(g, n).unwrap();
    let plan = s.reduce_by_key_plan(&k, &v, SegmentOp::Sum).unwrap();
    for mean in [2, 500] {
        let keys = runs_of(n, mean, &mut rg);
        let vals: Vec<u32> = (0..n as u32).collect();
        k.write(0, &keys).unwrap();
        v.write(0, &vals).unwrap();
        let mut rec = g.recorder();
        plan.record(&mut rec).unwrap();
        rec.run().unwrap();
        let (wk, wv) = cpu::reduce_by_key(&keys, &vals, SegmentOp::Sum);
        assert_eq!(plan.runs().read_count().unwrap(), wk.len());
        assert_eq!(plan.runs().read_unique::<u32>().unwrap(), wk);
        assert_eq!(plan.read_values().unwrap(), wv);
    }
    let short = Buffer::<u32>::zeroed(g, n - 1).unwrap();
    assert!(s.reduce_by_key_plan(&k, &short, SegmentOp::Max).is_err());
}
