//! `warm_up`: batches grow while submits are short, the warm-up lasts at least `WARMUP_TIME`
//! and at most `WARMUP_MAX` (whatever the runs report), and an error from a batch ends it.

use std::time::{Duration, Instant};

use gpgpu_core::{WARMUP_MAX, WARMUP_TIME, warm_up};

use gpgpu_core::testing::gpu;

#[test]
fn batches_grow_and_the_warm_up_ends_within_its_bounds() {
    let g = gpu();
    // A run that keeps getting faster never settles: only WARMUP_MAX (or, on a software
    // adapter, WARMUP_TIME) ends the warm-up.
    let mut sizes = Vec::new();
    let mut per = 1e-3;
    let t0 = Instant::now();
    warm_up(g, |k| -> Result<(usize, Duration), String> {
        sizes.push(k);
        per *= 0.9;
        Ok((k, Duration::from_secs_f64(per * k as f64)))
    })
    .unwrap();
    let took = t0.elapsed();
    assert!(took >= WARMUP_TIME, "{took:?}");
    assert!(took < WARMUP_MAX + Duration::from_millis(500), "{took:?}");
    assert_eq!(sizes[..3], [1, 2, 4]);
    assert!(sizes.windows(2).all(|w| w[1] == w[0] || w[1] == 2 * w[0]));
    assert!(*sizes.last().unwrap() <= 1024);
}

#[test]
fn a_steady_run_time_ends_the_warm_up_soon_after_its_least_time() {
    let g = gpu();
    let t0 = Instant::now();
    warm_up(g, |k| -> Result<(usize, Duration), String> {
        Ok((k, Duration::from_micros(50) * k as u32))
    })
    .unwrap();
    let took = t0.elapsed();
    assert!(took >= WARMUP_TIME, "{took:?}");
    // Settled from the first batch: WARMUP_TIME, and a settling time of the same order.
    assert!(took < 3 * WARMUP_TIME, "{took:?}");
}

#[test]
fn an_error_from_a_batch_ends_the_warm_up() {
    let g = gpu();
    let mut calls = 0;
    let e = warm_up(g, |_| -> Result<(usize, Duration), String> {
        calls += 1;
        if calls == 3 {
            Err("lost".into())
        } else {
            Ok((1, Duration::from_micros(10)))
        }
    })
    .unwrap_err();
    assert_eq!((e.as_str(), calls), ("lost", 3));
}
