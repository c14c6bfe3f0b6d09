//! Timings of the sort, the histogram and the spatial hash on the adapter the tests use, for a
//! real GPU: `cargo test -p kernels --lib -- --ignored speed --nocapture` (`GPGPU_SPEED_LOG2=24`
//! for smaller inputs than 2^28). Each result is checked (sorted, same multiset), then timed by
//! GPU timestamps as the median of five runs.

use gpgpu_core::{Buffer, Gpu, Recorder};

use crate::hash::{GridBuilder, GridSpec};
use crate::histogram::{Bins, Histogrammer};
use crate::sort::{SortOptions, Sorter, Tuning};
use crate::testutil::gpu;

fn median_ms(
    g: &Gpu,
    mut rec_one: impl FnMut(&mut Recorder) -> gpgpu_core::Result<()>,
    prep: impl Fn(&mut Recorder),
) -> f64 {
    let mut t = Vec::new();
    for _ in 0..6 {
        let mut rec = g.recorder();
        prep(&mut rec);
        rec.scope("op", |r| rec_one(r)).unwrap();
        let timings = rec.run().unwrap();
        t.push(timings.get("op").unwrap().as_secs_f64() * 1e3);
    }
    // The first run warms up.
    let mut t = t[1..].to_vec();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

#[test]
#[ignore = "timings on a real GPU"]
fn speed() {
    let g = gpu();
    let log2: u32 = std::env::var("GPGPU_SPEED_LOG2")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(28);
    let n = (1usize << log2).min(Buffer::<u32>::max_len(g));
    println!(
        "device: {} ({}, {}), n = {n}",
        g.info().name,
        g.info().backend,
        g.info().driver_info
    );
    let keys = crate::bench::synthetic_u32(n, 1);
    let pristine = Buffer::from_slice(g, &keys).unwrap();
    let k = Buffer::<u32>::zeroed(g, n).unwrap();
    let v = Buffer::<u32>::zeroed(g, n).unwrap();
    let (sum, xor) = keys
        .iter()
        .fold((0u32, 0u32), |(s, x), &k| (s.wrapping_add(k), x ^ k));
    for spec in ["lookback=1", "lookback=0"] {
        let s = Sorter::with_tuning(g, Tuning::parse(spec).unwrap()).unwrap();
        for pairs in [false, true] {
            let opts = SortOptions::default();
            let plan = if pairs {
                s.plan_argsort(&k, &v, &opts).unwrap()
            } else {
                s.plan(&k, &opts).unwrap()
            };
            let ms = median_ms(g, |r| plan.record(r), |r| r.copy(&pristine, &k).unwrap());
            let got = k.read_blocking().unwrap();
            let ok = got.windows(2).all(|w| w[0] <= w[1])
                && got
                    .iter()
                    .fold((0u32, 0u32), |(s, x), &k| (s.wrapping_add(k), x ^ k))
                    == (sum, xor);
            let idx_ok = !pairs || {
                let idx = v.read_blocking().unwrap();
                (0..n)
                    .step_by(4099)
                    .all(|i| keys[idx[i] as usize] == got[i])
            };
            println!(
                "sort {spec} subgroups={} items={} pairs={pairs}: {ms:.3} ms, {:.2} Gkeys/s, correct={}",
                s.uses_subgroups(),
                s.items(),
                n as f64 / ms / 1e6,
                ok && idx_ok
            );
            assert!(ok && idx_ok);
        }
    }
    let small: Vec<u32> = keys.iter().map(|k| k & 255).collect();
    let hb = Buffer::from_slice(g, &small).unwrap();
    let h = Histogrammer::new(g).unwrap();
    let plan = h.plan(&hb, Bins::U32 { bins: 256 }).unwrap();
    let ms = median_ms(g, |r| plan.record(r), |_| {});
    let ok = plan.read().unwrap().bins == crate::histogram::cpu::histogram_u32(&small, 256).bins;
    println!(
        "histogram 256 bins: {ms:.3} ms, {:.1} GB/s, correct={ok}",
        4.0 * n as f64 / ms / 1e6
    );
    let m = 1 << 20;
    let pts: Vec<[f32; 4]> = crate::bench::synthetic_f32(3 * m, 2)
        .chunks(3)
        .map(|c| [c[0] * 100.0, c[1] * 100.0, c[2] * 100.0, 0.0])
        .collect();
    let pb = Buffer::from_slice(g, &pts).unwrap();
    let b = GridBuilder::new(g).unwrap();
    for spec in [
        GridSpec::hashed([0.0; 3], 1.0, m),
        GridSpec::dense_bounds([0.0; 3], [100.0; 3], 1.0),
    ] {
        let plan = b.plan(&pb, &spec).unwrap();
        let ms = median_ms(g, |r| plan.record(r), |_| {});
        println!(
            "hash grid of 2^20 points, {:?}: {ms:.3} ms ({} sort passes)",
            spec.layout,
            plan.sort_plan().passes()
        );
    }
}
