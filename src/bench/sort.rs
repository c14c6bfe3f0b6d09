//! The sort family: radix sorts (keys, pairs, f32, low-entropy keys), the 256-bin histogram and
//! the spatial hash build, each against the CPU sort a user would pick (rayon's
//! `par_sort_unstable`; `slice::sort_unstable` on one thread in the note) and checked against
//! the CPU twin.
//!
//! Sizes: keys (or values, or points for the hash build).

use gpgpu_core::{Buffer, Gpu, Recorder, Result};
use kernels::bench::{synthetic_f32, synthetic_u32};
use kernels::hash::{GridBuilder, GridSpec};
use kernels::histogram::{self, Histogrammer};
use kernels::sort::{self, Algorithm, SortOptions, Sorter, Tuning};
use rayon::prelude::*;

use super::harness::{Settings, clock_name, time_cpu, time_gpu};
use super::report::Row;

/// What one row sorts or counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// Random u32 keys.
    Keys,
    /// Random u32 keys with their indices (an argsort).
    Pairs,
    /// Random f32 keys.
    F32,
    /// u32 keys of four distinct values.
    Four,
    /// u32 keys all equal.
    Equal,
    /// 256-bin histogram of random u32 values.
    Histogram,
    /// Spatial hash build of random points in the unit cube, 128^3 cells.
    Hash,
}

impl Case {
    fn name(self) -> &'static str {
        match self {
            Case::Keys => "sort-u32",
            Case::Pairs => "sort-pairs",
            Case::F32 => "sort-f32",
            Case::Four => "sort-4-values",
            Case::Equal => "sort-equal",
            Case::Histogram => "histogram-256",
            Case::Hash => "hash-build",
        }
    }
}

/// Default sizes.
pub fn default_sizes(s: &Settings) -> Vec<usize> {
    s.pick(
        vec![1 << 16, 1 << 20],
        vec![1 << 20, 1 << 24],
        vec![1 << 10, 1 << 16, 1 << 20, 1 << 24, 1 << 28],
    )
}

/// (case, size, algorithm) of every row.
pub fn plan(s: &Settings) -> Vec<(Case, usize, Algorithm)> {
    let sizes = s.sizes.clone().unwrap_or_else(|| default_sizes(s));
    let mut out = Vec::new();
    for n in sizes {
        for alg in [Algorithm::OneSweep, Algorithm::ReduceThenScan] {
            out.push((Case::Keys, n, alg));
        }
        for c in [Case::Pairs, Case::F32, Case::Four, Case::Equal] {
            out.push((c, n, Algorithm::Auto));
        }
        out.push((Case::Histogram, n, Algorithm::Auto));
        if n <= 1 << 24 {
            out.push((Case::Hash, n, Algorithm::Auto));
        }
    }
    out
}

/// Units of work for the progress bar.
pub fn units(s: &Settings) -> u64 {
    plan(s).len() as u64
}

/// Refuses a size the family cannot run.
pub fn check_size(gpu: &Gpu, n: usize) -> Result<()> {
    if n == 0 || n > Buffer::<u32>::max_len(gpu) {
        return Err(gpgpu_core::Error::invalid(format!(
            "sort: {n} keys: must be at least 1 and at most {} (one storage binding)",
            Buffer::<u32>::max_len(gpu)
        )));
    }
    Ok(())
}

fn case_label(c: Case, n: usize, alg: Algorithm) -> String {
    let size = if n.is_power_of_two() && n >= 1024 {
        format!("2^{}", n.trailing_zeros())
    } else {
        n.to_string()
    };
    match alg {
        Algorithm::OneSweep => format!("{} {size} one-sweep", c.name()),
        Algorithm::ReduceThenScan => format!("{} {size} reduce-then-scan", c.name()),
        Algorithm::Auto => format!("{} {size}", c.name()),
    }
}

fn share_wrong<T: PartialEq>(a: &[T], b: &[T]) -> f64 {
    let wrong = a.iter().zip(b).filter(|(x, y)| x != y).count() + a.len().abs_diff(b.len());
    wrong as f64 / a.len().max(b.len()).max(1) as f64
}

/// The row of one case.
pub fn row(gpu: &Gpu, c: Case, n: usize, alg: Algorithm, s: &Settings) -> Result<Row> {
    let (w, r) = (s.warmup, s.gpu_reps);
    let cpu_time = |f: &mut dyn FnMut()| time_cpu(s.cpu_reps, s.cpu_budget, f).0;
    let mut row = Row::new("sort", &case_label(c, n, alg), n as u64);
    row.series = match alg {
        Algorithm::Auto => c.name().into(),
        _ => case_label(c, 0, alg).replace(" 0", ""),
    };
    row.cpu_threads = rayon::current_num_threads();
    let opts = SortOptions::default();
    let sorter = Sorter::with_tuning(
        gpu,
        Tuning {
            algorithm: alg,
            ..Tuning::from_env()?
        },
    )?;
    // Each timed run sorts the same input again: a copy restores it, outside the timed scope.
    let timed_sort = |pristine: &Buffer<u32>, keys: &Buffer<u32>, plan: &sort::SortPlan| {
        time_gpu(gpu, w, r, false, |rec: &mut Recorder| {
            rec.copy(pristine, keys)?;
            rec.scope("sort", |rec| plan.record(rec))
        })
    };
    let (timing, error, cpu, note) = match c {
        Case::Keys | Case::Four | Case::Equal | Case::Pairs => {
            let mut data = synthetic_u32(n, 11);
            match c {
                Case::Four => data.iter_mut().for_each(|k| *k &= 3),
                Case::Equal => data.iter_mut().for_each(|k| *k = 0x9e37_79b9),
                _ => {}
            }
            let pristine = Buffer::from_slice(gpu, &data)?;
            let keys = Buffer::<u32>::zeroed(gpu, n)?;
            let idx = Buffer::<u32>::zeroed(gpu, n)?;
            let plan = if c == Case::Pairs {
                sorter.plan_argsort(&keys, &idx, &opts)?
            } else {
                sorter.plan(&keys, &opts)?
            };
            let t = timed_sort(&pristine, &keys, &plan)?;
            let got = keys.read_blocking()?;
            let mut want = data.clone();
            let (cpu, error) = if c == Case::Pairs {
                let perm = idx.read_blocking()?;
                let twin = sort::cpu::argsort(&data, &opts);
                let mut pairs: Vec<(u32, u32)> = Vec::new();
                let cpu = cpu_time(&mut || {
                    pairs = data.iter().copied().zip(0..n as u32).collect();
                    pairs.par_sort_unstable_by_key(|p| p.0);
                });
                (cpu, share_wrong(&perm, &twin))
            } else {
                let cpu = cpu_time(&mut || {
                    want.copy_from_slice(&data);
                    want.par_sort_unstable();
                });
                (cpu, share_wrong(&got, &want))
            };
            // One thread's sort_unstable, a peer users would pick, up to 2^24 keys (past it, a
            // run of 2^28 keys would take tens of seconds a row).
            let single = if n <= 1 << 24 {
                let mut one = data.clone();
                let t = time_cpu(1, s.cpu_budget, || {
                    one.copy_from_slice(&data);
                    one.sort_unstable();
                })
                .0;
                format!(
                    "sort_unstable on one thread {}",
                    super::report::fmt_seconds(t.median)
                )
            } else {
                "sort_unstable on one thread not timed past 2^24 keys".into()
            };
            let note = format!(
                "{} passes, {}; {single}",
                plan.passes(),
                match plan.algorithm() {
                    Algorithm::OneSweep => "one sweep",
                    _ => "reduce-then-scan",
                }
            );
            (t, error, cpu, note)
        }
        Case::F32 => {
            let data: Vec<f32> = synthetic_f32(n, 12).iter().map(|x| x - 0.5).collect();
            let pristine = Buffer::from_slice(gpu, &data)?;
            let keys = Buffer::<f32>::zeroed(gpu, n)?;
            let plan = sorter.plan(&keys, &opts)?;
            let t = time_gpu(gpu, w, r, false, |rec: &mut Recorder| {
                rec.copy(&pristine, &keys)?;
                rec.scope("sort", |rec| plan.record(rec))
            })?;
            let got = keys.read_blocking()?;
            let mut want = data.clone();
            let cpu = cpu_time(&mut || {
                want.copy_from_slice(&data);
                want.par_sort_unstable_by(f32::total_cmp);
            });
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let note = format!("{} passes", plan.passes());
            (t, share_wrong(&bits(&got), &bits(&want)), cpu, note)
        }
        Case::Histogram => {
            let data = synthetic_u32(n, 13);
            let h = Histogrammer::new(gpu)?;
            let bins = histogram::Bins::U32 { bins: 256 };
            let masked: Vec<u32> = data.iter().map(|v| v & 255).collect();
            let mb = Buffer::from_slice(gpu, &masked)?;
            let plan = h.plan(&mb, bins)?;
            let t = time_gpu(gpu, w, r, true, |rec: &mut Recorder| plan.record(rec))?;
            let got = plan.read()?;
            let twin = histogram::cpu::histogram_u32(&masked, 256);
            let mut counts = vec![0u64; 256];
            let cpu = cpu_time(&mut || {
                counts = masked
                    .par_chunks(1 << 16)
                    .fold(
                        || vec![0u64; 256],
                        |mut c, ch| {
                            ch.iter().for_each(|&v| c[v as usize] += 1);
                            c
                        },
                    )
                    .reduce(
                        || vec![0u64; 256],
                        |mut a, b| {
                            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                            a
                        },
                    );
            });
            (
                t,
                share_wrong(&got.bins, &twin.bins),
                cpu,
                "256 bins of u32 values".into(),
            )
        }
        Case::Hash => {
            let coords = synthetic_f32(3 * n, 14);
            let points: Vec<[f32; 4]> = coords
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2], 0.0])
                .collect();
            let pb = Buffer::from_slice(gpu, &points)?;
            let spec = GridSpec::dense([0.0; 3], 1.0 / 128.0, [128; 3]);
            let builder = GridBuilder::with_sorter(sorter)?;
            let plan = builder.plan(&pb, &spec)?;
            let t = time_gpu(gpu, w, r, true, |rec: &mut Recorder| plan.record(rec))?;
            let got = plan.read()?;
            let mut twin = None;
            let cpu = cpu_time(&mut || twin = Some(kernels::hash::cpu::build(&points, &spec)));
            let twin = twin.expect("ran");
            (
                t,
                share_wrong(&got.order, &twin.order),
                cpu,
                "dense 128^3 cells: cell ids, sort, cell ranges, gather".into(),
            )
        }
    };
    row.gpu = Some(timing.gpu);
    row.gpu_wall = Some(timing.wall);
    row.gpu_clock = clock_name(timing.source).into();
    row.cpu = Some(cpu);
    row.error = Some(error);
    row.error_kind = "share of elements wrong vs the CPU twin".into();
    row.bytes = Some(match c {
        // Read and written once a pass at least (keys; pairs twice that).
        Case::Pairs => 16 * n as u64,
        Case::Hash => 40 * n as u64,
        Case::Histogram => 4 * n as u64,
        _ => 8 * n as u64,
    });
    row.note = note;
    Ok(row)
}
