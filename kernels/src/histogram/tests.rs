//! The histograms on the GPU against their CPU twin.

use rand::Rng;

use super::*;
use gpgpu_core::Buffer;

use crate::testutil::{gpu, rng};

fn lengths() -> Vec<usize> {
    let gl = gpu().info().backend.eq_ignore_ascii_case("gl");
    vec![0, 1, 3, 4, 5, 255, 1025, if gl { 30_011 } else { 300_007 }]
}

#[test]
fn u32_histograms_match_the_twin() {
    let g = gpu();
    let mut rg = rng(1);
    // Privatised (with several copies and with one), and global atomics alone.
    for h in [
        Histogrammer::new(g).unwrap(),
        Histogrammer::with_shared_words(g, 300).unwrap(),
        Histogrammer::with_shared_words(g, 0).unwrap(),
    ] {
        for bins in [1u32, 7, 256, 1000, 20_000] {
            for n in lengths() {
                let v: Vec<u32> = (0..n)
                    .map(|_| match rg.random_range(0..10) {
                        0 => rg.random(),
                        1 => 3 % bins,
                        _ => rg.random_range(0..bins),
                    })
                    .collect();
                let got = h.histogram_u32(&v, bins).unwrap();
                let want = cpu::histogram_u32(&v, bins);
                assert_eq!(got, want, "bins={bins} n={n} copies={}", h.copies(bins));
                assert_eq!(got.total(), n as u64);
            }
        }
    }
    let h = Histogrammer::new(g).unwrap();
    assert_eq!(h.copies(20_000), 0);
    assert!(h.copies(256) > 1);
}

#[test]
fn skewed_data_counts_exactly() {
    let h = Histogrammer::new(gpu()).unwrap();
    let n = 200_003;
    let same = vec![5u32; n];
    let got = h.histogram_u32(&same, 256).unwrap();
    assert_eq!(got.bins[5], n as u32);
    assert_eq!(got, cpu::histogram_u32(&same, 256));
}

#[test]
fn f32_histograms_bin_as_the_twin_with_every_special_value() {
    let g = gpu();
    let mut rg = rng(2);
    let (lo, hi) = (-1.5f32, 2.25f32);
    // Edges, values a rounding away from them, infinities, NaNs of both signs.
    let specials = [
        lo,
        hi,
        f32::from_bits(lo.to_bits() + 1),
        f32::from_bits(hi.to_bits() - 1),
        f32::from_bits(lo.to_bits() - 1),
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        0.0,
        -0.0,
        1e30,
        -1e30,
    ];
    for h in [
        Histogrammer::new(g).unwrap(),
        Histogrammer::with_shared_words(g, 0).unwrap(),
    ] {
        for bins in [1u32, 3, 256, 5000] {
            for n in lengths() {
                let v: Vec<f32> = (0..n)
                    .map(|_| {
                        if rg.random_bool(0.1) {
                            specials[rg.random_range(0..specials.len())]
                        } else {
                            rg.random_range(-2.0f32..3.0)
                        }
                    })
                    .collect();
                let got = h.histogram_f32(&v, bins, lo, hi).unwrap();
                let want = cpu::histogram_f32(&v, bins, lo, hi);
                assert_eq!(got, want, "bins={bins} n={n}");
            }
        }
    }
    let got = Histogrammer::new(g)
        .unwrap()
        .histogram_f32(&[lo, hi, f32::NAN, -2.0, 0.0], 3, lo, hi)
        .unwrap();
    assert_eq!(
        (got.bins, got.below, got.above, got.nan),
        (vec![1, 1, 0], 1, 1, 1)
    );
}

#[test]
fn a_plan_counts_afresh_each_run() {
    let g = gpu();
    let h = Histogrammer::new(g).unwrap();
    let v: Vec<u32> = (0..10_000).map(|i| i % 300).collect();
    let b = Buffer::from_slice(g, &v).unwrap();
    let plan = h.plan(&b, Bins::U32 { bins: 256 }).unwrap();
    for _ in 0..2 {
        let mut rec = g.recorder();
        plan.record(&mut rec).unwrap();
        rec.run().unwrap();
        assert_eq!(plan.read().unwrap(), cpu::histogram_u32(&v, 256));
    }
}

#[test]
fn bad_bins_are_errors() {
    let g = gpu();
    let h = Histogrammer::new(g).unwrap();
    let f = Buffer::from_slice(g, &[1.0f32]).unwrap();
    let u = Buffer::from_slice(g, &[1u32]).unwrap();
    assert!(h.plan(&u, Bins::U32 { bins: 0 }).is_err());
    for (lo, hi) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (0.0, f32::INFINITY),
        (f32::NAN, 1.0),
    ] {
        assert!(
            h.plan(&f, Bins::F32 { bins: 4, lo, hi }).is_err(),
            "{lo}..{hi}"
        );
    }
    assert!(h.plan(&f, Bins::U32 { bins: 4 }).is_err());
    assert!(
        h.plan(
            &u,
            Bins::F32 {
                bins: 4,
                lo: 0.0,
                hi: 1.0
            }
        )
        .is_err()
    );
}
