//! The timing harness every family shares: warm-up runs until the GPU's clock has come up, then
//! repetitions, each GPU repetition its own submit (so each has a GPU time from timestamps and a
//! host wall time beside it), and CPU repetitions within a time budget.

use std::time::{Duration, Instant};

use gpgpu_core::{Gpu, Recorder, TimingSource, warm_up};

use super::stats::Stats;

/// How hard to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    /// Small sizes, few repetitions (all families in under two minutes on a software GPU).
    Quick,
    /// Default sizes.
    Normal,
    /// Large sizes and more repetitions, for a real GPU.
    Full,
}

impl std::fmt::Display for Mode {
    /// The flag's word: "quick", "normal" (no flag) or "full".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::Quick => "quick",
            Mode::Normal => "normal",
            Mode::Full => "full",
        })
    }
}

/// What every family needs to know about the run: the mode, the sizes asked for, and the
/// repetition counts that follow from the mode.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Settings {
    /// How hard to measure.
    pub mode: Mode,
    /// `--sizes`, replacing each family's default sizes (see [`super::FAMILIES`] for their unit).
    pub sizes: Option<Vec<usize>>,
    /// Untimed GPU runs before the timed ones (compilation, first touch, clocks ramping up).
    pub warmup: usize,
    /// Timed GPU repetitions.
    pub gpu_reps: usize,
    /// Timed CPU repetitions at most (fewer when `cpu_budget` runs out first).
    pub cpu_reps: usize,
    /// Time the CPU twin may take per case after its warm-up run.
    pub cpu_budget: Duration,
}

impl Settings {
    /// The repetition counts of `mode`.
    pub fn new(mode: Mode, sizes: Option<Vec<usize>>) -> Self {
        let (warmup, gpu_reps, cpu_reps, budget) = match mode {
            Mode::Quick => (1, 5, 3, 0.5),
            Mode::Normal => (2, 15, 7, 2.0),
            Mode::Full => (3, 30, 10, 5.0),
        };
        Self {
            mode,
            sizes,
            warmup,
            gpu_reps,
            cpu_reps,
            cpu_budget: Duration::from_secs_f64(budget),
        }
    }

    /// `--sizes` if given, else `default`.
    pub fn sizes_or(&self, default: &[usize]) -> Vec<usize> {
        self.sizes.clone().unwrap_or_else(|| default.to_vec())
    }

    /// Picks the value of the current mode.
    pub fn pick<T>(&self, quick: T, normal: T, full: T) -> T {
        match self.mode {
            Mode::Quick => quick,
            Mode::Normal => normal,
            Mode::Full => full,
        }
    }
}

/// GPU time and host wall time of repeated runs.
#[derive(Debug, Clone, Copy)]
pub struct GpuTiming {
    /// Per repetition: the recorded work's timing scopes summed (GPU timestamps, or wall time
    /// where the adapter has none; see `source`).
    pub gpu: Stats,
    /// Per repetition: host wall time from recording to the GPU being done.
    pub wall: Stats,
    /// Where `gpu` came from.
    pub source: TimingSource,
    /// Mean GPU time of one run when all repetitions share one scope of one submit (scoped work
    /// only): the per-pass cost of the timestamps and the gaps between submits drop out, which
    /// matters for kernels of a few microseconds.
    pub batched: Option<f64>,
}

/// The name reports give a timing source.
pub fn clock_name(source: TimingSource) -> &'static str {
    match source {
        TimingSource::GpuTimestamps => "timestamps",
        TimingSource::Wall => "wall",
    }
}

/// Runs `record` untimed `warmup` times and then in batches until the GPU's clock has come up
/// ([`gpgpu_core::warm_up`]), then `reps` times timed, each run its own submit.
///
/// With `scoped`, each run is recorded inside one timing scope, and a last submit holds all
/// `reps` runs in one scope for [`GpuTiming::batched`]; without, the work opens its own scopes
/// (a bake's voxelize, edt and finish) and their sum is the run's GPU time.
pub fn time_gpu<E: From<gpgpu_core::Error>>(
    gpu: &Gpu,
    warmup: usize,
    reps: usize,
    scoped: bool,
    mut record: impl FnMut(&mut Recorder) -> std::result::Result<(), E>,
) -> std::result::Result<GpuTiming, E> {
    let run = |record: &mut dyn FnMut(&mut Recorder) -> std::result::Result<(), E>|
     -> std::result::Result<_, E> {
        let t0 = Instant::now();
        let mut rec = gpu.recorder();
        if scoped {
            rec.begin_scope("bench")?;
            let r = record(&mut rec);
            rec.end_scope()?;
            r?;
        } else {
            record(&mut rec)?;
        }
        let t = rec.run()?;
        Ok((t.total(), t0.elapsed(), t.source))
    };
    for _ in 0..warmup {
        run(&mut record)?;
    }
    warm_up(gpu, |k| -> std::result::Result<(usize, Duration), E> {
        let mut rec = gpu.recorder();
        if scoped {
            rec.begin_scope("warm-up")?;
        }
        let r = (0..k).try_for_each(|_| record(&mut rec));
        if scoped {
            rec.end_scope()?;
        }
        r?;
        let t = rec.run()?;
        Ok((k, t.total()))
    })?;
    let (mut g, mut w) = (Vec::new(), Vec::new());
    let mut source = TimingSource::Wall;
    for _ in 0..reps.max(1) {
        let (gt, wt, s) = run(&mut record)?;
        g.push(gt);
        w.push(wt);
        source = s;
    }
    let batched = if scoped {
        let reps = reps.max(1);
        let mut rec = gpu.recorder();
        rec.begin_scope("batch")?;
        let r = (0..reps).try_for_each(|_| record(&mut rec));
        rec.end_scope()?;
        r?;
        Some(rec.run()?.total().as_secs_f64() / reps as f64)
    } else {
        None
    };
    Ok(GpuTiming {
        gpu: Stats::of(&g),
        wall: Stats::of(&w),
        source,
        batched,
    })
}

/// Times `f` on the CPU: one warm-up run, then up to `reps` timed runs while `budget` lasts
/// (at least one). A warm-up that alone takes longer than `budget` is the only sample, so a
/// twin that needs seconds per run is not run again and again. Returns the last run's result
/// (for the error check) with the statistics.
pub fn time_cpu<T>(reps: usize, budget: Duration, mut f: impl FnMut() -> T) -> (Stats, T) {
    let t0 = Instant::now();
    let mut out = f();
    let first = t0.elapsed();
    if first > budget {
        return (Stats::of(&[first]), out);
    }
    let mut samples = Vec::new();
    let start = Instant::now();
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        out = f();
        samples.push(t.elapsed());
        if start.elapsed() > budget {
            break;
        }
    }
    (Stats::of(&samples), out)
}

/// Runs `f` on a rayon pool of `threads` threads (the CPU twins parallelise with rayon).
pub fn on_threads<T: Send>(
    threads: usize,
    f: impl FnOnce() -> T + Send,
) -> std::result::Result<T, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    Ok(pool.install(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_timing_respects_reps_and_budget() {
        let mut calls = 0;
        let (s, last) = time_cpu(4, Duration::from_secs(10), || {
            calls += 1;
            calls
        });
        // One warm-up, then four timed runs; the result is the last run's.
        assert_eq!((s.n, calls, last), (4, 5, 5));
        let (s, _) = time_cpu(100, Duration::from_millis(20), || {
            std::thread::sleep(Duration::from_millis(5))
        });
        assert!(s.n >= 1 && s.n < 100, "{s:?}");
        assert!(s.min <= s.median && s.median <= s.max);
        // A warm-up longer than the budget is the only sample.
        let (s, _) = time_cpu(5, Duration::from_millis(1), || {
            std::thread::sleep(Duration::from_millis(5))
        });
        assert_eq!(s.n, 1);
        assert!(s.median >= 0.005);
    }

    #[test]
    fn settings_follow_the_mode() {
        let q = Settings::new(Mode::Quick, None);
        let f = Settings::new(Mode::Full, Some(vec![7]));
        assert!(q.gpu_reps < f.gpu_reps && q.cpu_budget < f.cpu_budget);
        assert_eq!(q.sizes_or(&[1, 2]), vec![1, 2]);
        assert_eq!(f.sizes_or(&[1, 2]), vec![7]);
        assert_eq!(q.pick(1, 2, 3), 1);
        assert_eq!(f.pick(1, 2, 3), 3);
    }
}
