//! Warming a GPU up before timing it: an idle GPU runs at a low clock and takes a while under
//! load to raise it, so the first runs after a pause time slow.

use std::time::{Duration, Instant};

use crate::Gpu;

/// The least wall time GPU warm-up runs take before timed repetitions.
pub const WARMUP_TIME: Duration = Duration::from_millis(300);
/// The most: a GPU that has sat idle may take a second or more to raise its clock.
pub const WARMUP_MAX: Duration = Duration::from_secs(3);
/// How long the time a run takes must stop falling before the warm-up ends.
const SETTLE: Duration = Duration::from_millis(300);

/// Warm-up until the GPU's clock has come up. An H100 or H200 left idle (by a CPU twin, say)
/// drops its clock from 1980 to 345 MHz within a second, and under load takes from 0.2 to more
/// than 1 s to raise it again (BENCHMARKS.md has the clock logs): a fixed 200 ms warm-up left
/// whole benchmark rows timed at a low clock, 2 to 5 times slow.
///
/// `batch(k)` runs about `k` runs in one submit and returns how many it ran and their GPU time
/// (wall time where the adapter has no timestamps); batches grow until a submit keeps the GPU
/// busy for a few milliseconds. The warm-up ends once [`WARMUP_TIME`] has passed and the time a
/// run takes has not fallen by 3% for 300 ms, or at [`WARMUP_MAX`]; on a software adapter,
/// whose clock does not ramp (and whose times jitter by more than 3%), at [`WARMUP_TIME`].
pub fn warm_up<E>(
    gpu: &Gpu,
    mut batch: impl FnMut(usize) -> std::result::Result<(usize, Duration), E>,
) -> std::result::Result<(), E> {
    let min = WARMUP_TIME;
    let max = if gpu.info().device_type.starts_with("CPU") {
        min
    } else {
        WARMUP_MAX
    };
    let t0 = Instant::now();
    let mut k = 1usize;
    let mut best = f64::INFINITY;
    let mut gained = t0;
    loop {
        let t = Instant::now();
        let (runs, busy) = batch(k)?;
        if t.elapsed() < Duration::from_millis(5) && k < 1024 {
            k *= 2;
        }
        let per = busy.as_secs_f64() / runs.max(1) as f64;
        if per < best * 0.97 {
            gained = Instant::now();
        }
        best = best.min(per);
        let el = t0.elapsed();
        if el >= max || (el >= min && gained.elapsed() >= SETTLE) {
            return Ok(());
        }
    }
}
