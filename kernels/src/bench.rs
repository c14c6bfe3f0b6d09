//! GPU timings of the kernels at a given size, for `gpgpu bench` and BENCHMARKS.md.
//!
//! [`time_op`] uploads synthetic input, runs the op once untimed (compilation, first touch), then
//! records `reps` repetitions into one submit, each in its own timing scope (GPU timestamps where
//! the adapter has them), and reports the median and the minimum. A second submit holds all
//! repetitions in one scope, which hides the per-pass cost of the timestamps; its mean is reported
//! too. Throughput counts the bytes an ideal kernel must move (see [`BenchOp::bytes`]).

use std::time::Duration;

use gpgpu_core::{Buffer, Error, Gpu, Recorder, Result, TimingSource};
use rayon::prelude::*;

use crate::reduce::{ReduceOp, Reducer, SumMode, upload_chunks};
use crate::scan::{ScanKind, Scanner};
use crate::stencil::{Boundary, Stencil, Weights};

/// What to time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BenchOp {
    /// Buffer-to-buffer copy command of `size` u32 (on NVIDIA a DMA engine: not the
    /// bandwidth reference, see `KernelCopy`).
    Copy,
    /// A vec4 copy kernel over `size` u32: the device-memory bandwidth yardstick, as CuPy's
    /// `copyto` and the peers' plain WGSL copy measure it.
    KernelCopy,
    /// f32 sum in [`SumMode::Fast`] over `size` elements.
    SumFast,
    /// f32 sum in [`SumMode::Accurate`] over `size` elements.
    SumAccurate,
    /// f32 argmax over `size` elements.
    ArgMax,
    /// Exclusive scan of `size` u32.
    ScanExclusive,
    /// Compaction of `size` u32 flags, half of them set.
    Compact,
    /// One heat-diffusion step (wrap boundary) on a `size` x `size` f32 grid per repetition.
    Stencil,
}

impl BenchOp {
    /// Every op.
    pub const ALL: [BenchOp; 8] = [
        BenchOp::Copy,
        BenchOp::KernelCopy,
        BenchOp::SumFast,
        BenchOp::SumAccurate,
        BenchOp::ArgMax,
        BenchOp::ScanExclusive,
        BenchOp::Compact,
        BenchOp::Stencil,
    ];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BenchOp::Copy => "copy",
            BenchOp::KernelCopy => "kernel-copy",
            BenchOp::SumFast => "sum-fast",
            BenchOp::SumAccurate => "sum-accurate",
            BenchOp::ArgMax => "argmax",
            BenchOp::ScanExclusive => "scan",
            BenchOp::Compact => "compact",
            BenchOp::Stencil => "stencil",
        }
    }

    /// Parses [`BenchOp::name`].
    pub fn parse(s: &str) -> Option<BenchOp> {
        Self::ALL.into_iter().find(|o| o.name() == s)
    }

    /// Bytes one repetition must move at least: reads plus writes (copy and scan: 8 per element;
    /// reductions: 4; compaction: 4 per flag plus 4 per index written; stencil: 8 per cell).
    pub fn bytes(self, size: usize) -> u64 {
        let n = size as u64;
        match self {
            BenchOp::Copy | BenchOp::KernelCopy | BenchOp::ScanExclusive => 8 * n,
            BenchOp::SumFast | BenchOp::SumAccurate | BenchOp::ArgMax => 4 * n,
            BenchOp::Compact => 4 * n + 4 * n.div_ceil(2),
            BenchOp::Stencil => 8 * n * n,
        }
    }
}

/// What [`time_op`] measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchReport {
    /// The op.
    pub op: BenchOp,
    /// Its size argument (elements, or the grid side for the stencil).
    pub size: usize,
    /// Repetitions timed.
    pub reps: usize,
    /// Median time of one repetition, each in its own scope.
    pub median: Duration,
    /// Fastest repetition.
    pub min: Duration,
    /// Mean of one repetition when all of them share one scope.
    pub batched_mean: Duration,
    /// Bytes one repetition moves (see [`BenchOp::bytes`]).
    pub bytes: u64,
    /// `bytes / median`, in GB/s (10^9 bytes).
    pub gbps: f64,
    /// `bytes / batched_mean`, in GB/s.
    pub batched_gbps: f64,
    /// Dispatches (or copies) per repetition.
    pub passes: usize,
    /// GPU timestamps or wall time.
    pub source: TimingSource,
    /// The adapter.
    pub device: String,
}

/// Times `op` at `size` over `reps` repetitions (at least 1).
pub fn time_op(gpu: &Gpu, op: BenchOp, size: usize, reps: usize) -> Result<BenchReport> {
    if size == 0 {
        return Err(Error::invalid("bench size must be at least 1"));
    }
    let reps = reps.max(1);
    let work = Work::new(gpu, op, size)?;
    // Untimed: compiles nothing new, but pays first-touch costs.
    let mut rec = gpu.recorder();
    work.record(&mut rec)?;
    rec.run()?;

    let mut rec = gpu.recorder();
    for i in 0..reps {
        rec.scope(&format!("rep{i}"), |r| work.record(r))?;
    }
    let t = rec.run()?;
    let mut times: Vec<Duration> = t.scopes.iter().map(|s| s.duration).collect();
    times.sort();
    let median = times[times.len() / 2];
    let min = times[0];

    let mut rec = gpu.recorder();
    rec.scope("batch", |r| (0..reps).try_for_each(|_| work.record(r)))?;
    let tb = rec.run()?;
    let batched_mean = tb.get("batch").unwrap_or_default() / reps as u32;

    let bytes = op.bytes(size);
    let gbps = |d: Duration| {
        if d.is_zero() {
            0.0
        } else {
            bytes as f64 / d.as_secs_f64() / 1e9
        }
    };
    Ok(BenchReport {
        op,
        size,
        reps,
        median,
        min,
        batched_mean,
        bytes,
        gbps: gbps(median),
        batched_gbps: gbps(batched_mean),
        passes: work.passes(),
        source: t.source,
        device: gpu.info().name.clone(),
    })
}

/// Deterministic pseudo-random values in [0, 1), filled in parallel (inputs of 2^28 elements
/// would take seconds through a sequential generator).
pub fn synthetic_f32(n: usize, seed: u64) -> Vec<f32> {
    (0..n)
        .into_par_iter()
        .map(|i| (mix(i as u64 ^ seed) >> 40) as f32 * (1.0 / (1u64 << 24) as f32))
        .collect()
}

/// Deterministic pseudo-random u32s, filled in parallel.
pub fn synthetic_u32(n: usize, seed: u64) -> Vec<u32> {
    (0..n)
        .into_par_iter()
        .map(|i| (mix(i as u64 ^ seed) >> 32) as u32)
        .collect()
}

const KERNEL_COPY: &str = "#include \"gpgpu/index.wgsl\"
@group(0) @binding(0) var<storage, read> src: array<vec4<u32>>;
@group(0) @binding(1) var<storage, read_write> dst: array<vec4<u32>>;
@compute @workgroup_size(256)
fn copy4(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
         @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, 256u);
    if i < arrayLength(&dst) { dst[i] = src[i]; }
}
";

/// SplitMix64's finaliser.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Prepared inputs and plans, recorded once per repetition.
// Inputs ride along with their plans so that they live as long as the bench does.
enum Work {
    Copy(Buffer<u32>, Buffer<u32>),
    KernelCopy {
        kernel: gpgpu_core::Kernel,
        bind: gpgpu_core::wgpu::BindGroup,
        n4: u64,
        _io: [Buffer<u32>; 2],
    },
    Reduce {
        plan: crate::reduce::ReducePlan,
        _input: Vec<Buffer<f32>>,
    },
    Scan {
        plan: crate::scan::ScanPlan,
        _io: [Buffer<u32>; 2],
    },
    Compact {
        plan: crate::scan::Compaction,
        _flags: Buffer<u32>,
    },
    Stencil(Stencil, std::cell::RefCell<crate::stencil::Field>),
}

impl Work {
    fn new(gpu: &Gpu, op: BenchOp, size: usize) -> Result<Self> {
        Ok(match op {
            BenchOp::Copy => {
                let src = Buffer::from_slice(gpu, &synthetic_u32(size, 1))?;
                let dst = Buffer::<u32>::zeroed(gpu, size)?;
                Work::Copy(src, dst)
            }
            BenchOp::KernelCopy => {
                let src = Buffer::from_slice(gpu, &synthetic_u32(size, 1))?;
                let dst = Buffer::<u32>::zeroed(gpu, size)?;
                let k = gpu.kernel("kernel_copy.wgsl", KERNEL_COPY, "copy4")?;
                let bind = k.bind(&[src.binding(), dst.binding()])?;
                // One vec4 per invocation; a tail of size % 4 is left alone (bench sizes are
                // powers of two).
                Work::KernelCopy {
                    kernel: k,
                    bind,
                    n4: (size / 4) as u64,
                    _io: [src, dst],
                }
            }
            BenchOp::SumFast | BenchOp::SumAccurate | BenchOp::ArgMax => {
                let bufs = upload_chunks(gpu, &synthetic_f32(size, 2))?;
                let refs: Vec<&Buffer<f32>> = bufs.iter().collect();
                let (rop, mode) = match op {
                    BenchOp::SumFast => (ReduceOp::Sum, SumMode::Fast),
                    BenchOp::SumAccurate => (ReduceOp::Sum, SumMode::Accurate),
                    _ => (ReduceOp::ArgMax, SumMode::Fast),
                };
                let plan = Reducer::new(gpu)?.plan_chunks(&refs, rop, mode)?;
                Work::Reduce { plan, _input: bufs }
            }
            BenchOp::ScanExclusive => {
                let input = Buffer::from_slice(gpu, &synthetic_u32(size, 3))?;
                let output = Buffer::<u32>::zeroed(gpu, size)?;
                let plan = Scanner::new(gpu)?.plan(&input, &output, ScanKind::Exclusive)?;
                Work::Scan {
                    plan,
                    _io: [input, output],
                }
            }
            BenchOp::Compact => {
                let flags: Vec<u32> = synthetic_u32(size, 4).into_iter().map(|v| v & 1).collect();
                let flags = Buffer::from_slice(gpu, &flags)?;
                let c = Scanner::new(gpu)?.compact_plan(&flags, 256)?;
                Work::Compact {
                    plan: c,
                    _flags: flags,
                }
            }
            BenchOp::Stencil => {
                let st = Stencil::new(gpu, size, size, Weights::heat(0.2), Boundary::Wrap)?;
                let init =
                    ndarray::Array2::from_shape_vec((size, size), synthetic_f32(size * size, 5))
                        .map_err(|e| Error::invalid(e.to_string()))?;
                let field = st.field(init.view())?;
                Work::Stencil(st, std::cell::RefCell::new(field))
            }
        })
    }

    fn record(&self, rec: &mut Recorder) -> Result<()> {
        match self {
            Work::Copy(s, d) => rec.copy(s, d),
            Work::KernelCopy {
                kernel, bind, n4, ..
            } => rec.dispatch_1d(kernel, &[bind], *n4),
            Work::Reduce { plan, .. } => plan.record(rec),
            Work::Scan { plan, .. } => plan.record(rec),
            Work::Compact { plan, .. } => plan.record(rec),
            Work::Stencil(st, f) => st.record(rec, &mut f.borrow_mut(), 1),
        }
    }

    fn passes(&self) -> usize {
        match self {
            Work::Copy(..) | Work::KernelCopy { .. } | Work::Stencil(..) => 1,
            Work::Reduce { plan, .. } => plan.pass_count(),
            Work::Scan { plan, .. } => plan.pass_count(),
            Work::Compact { plan, .. } => plan.pass_count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::gpu;

    #[test]
    fn every_op_times_at_a_small_size() {
        for op in BenchOp::ALL {
            let size = if op == BenchOp::Stencil { 64 } else { 100_000 };
            let r = time_op(gpu(), op, size, 3).unwrap();
            assert_eq!(
                (r.op, r.size, r.reps, r.bytes),
                (op, size, 3, op.bytes(size))
            );
            // A copy in a scope of its own is timed too, not just dispatches.
            assert!(
                !r.median.is_zero() && !r.batched_mean.is_zero(),
                "{op:?}: {r:?}"
            );
            assert!(r.min <= r.median && r.gbps > 0.0, "{op:?}: {r:?}");
            assert!(
                (r.gbps - r.bytes as f64 / r.median.as_secs_f64() / 1e9).abs()
                    < 1e-9 * r.gbps.max(1.0)
            );
            assert_eq!(BenchOp::parse(op.name()), Some(op));
        }
        assert!(time_op(gpu(), BenchOp::Copy, 0, 1).is_err());
    }

    #[test]
    fn copies_inside_a_scope_are_timed() {
        // A scope's begin stamp used to wait for the next compute pass, after the copies.
        let small = time_op(gpu(), BenchOp::Copy, 1024, 3).unwrap();
        let big = time_op(gpu(), BenchOp::Copy, 1 << 22, 3).unwrap();
        assert!(
            big.median > small.median * 4,
            "{:?} vs {:?}",
            big.median,
            small.median
        );
    }

    #[test]
    fn synthetic_data_is_deterministic_and_in_range() {
        let a = synthetic_f32(10_000, 3);
        assert_eq!(a, synthetic_f32(10_000, 3));
        assert_ne!(a, synthetic_f32(10_000, 4));
        assert!(a.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = a.iter().map(|&x| x as f64).sum::<f64>() / a.len() as f64;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
    }
}
