//! Primitives: reductions, scan, compaction and the stencil, each against its CPU twin (time,
//! threads) and against the exact or f64 oracle (error), with a copy kernel measured in the same
//! run as the bandwidth yardstick.
//!
//! Sizes: elements for `reduce` and `scan`, the grid side for `stencil` (side x side cells).

use gpgpu_core::{Buffer, Error, Gpu, Kernel, Result};
use kernels::bench::{BenchOp, synthetic_f32, synthetic_u32};
use kernels::reduce::{self, ReduceOp, ReducePlan, Reducer, SumMode, upload_chunks};
use kernels::scan::{self, Compaction, ScanKind, ScanPlan, Scanner};
use kernels::stencil::{self, Boundary, Field, Stencil, Weights};
use ndarray::Array2;
use rayon::prelude::*;

use super::harness::{GpuTiming, Settings, clock_name, time_cpu, time_gpu};
use super::report::Row;

/// Steps of the stencil's error check: the error of one step is at the level of one rounding,
/// ten let it accumulate the way a run does.
const STENCIL_CHECK_STEPS: u32 = 10;

/// The stencil's weights and boundary.
const HEAT: f32 = 0.2;

/// Default sizes of a family (elements, or the side for the stencil).
pub fn default_sizes(family: &str, s: &Settings) -> Vec<usize> {
    match family {
        "stencil" => s.pick(vec![256, 512], vec![1024, 2048], vec![1024, 4096, 8192]),
        _ => s.pick(
            vec![1 << 16, 1 << 20],
            vec![1 << 20, 1 << 24],
            vec![1 << 20, 1 << 24, 1 << 28],
        ),
    }
}

/// The ops a family times at each size.
pub fn ops(family: &str) -> &'static [BenchOp] {
    match family {
        "reduce" => &[
            BenchOp::Copy,
            BenchOp::KernelCopy,
            BenchOp::SumFast,
            BenchOp::SumAccurate,
            BenchOp::ArgMax,
        ],
        "scan" => &[
            BenchOp::KernelCopy,
            BenchOp::ScanExclusive,
            BenchOp::Compact,
        ],
        "stencil" => &[BenchOp::KernelCopy, BenchOp::Stencil],
        _ => &[],
    }
}

/// (op, size argument) pairs of a family: sizes from `--sizes` or the mode. For the stencil
/// family the copy yardstick copies side x side elements.
pub fn plan(family: &str, s: &Settings) -> Vec<(BenchOp, usize)> {
    let sizes = s.sizes.clone().unwrap_or_else(|| default_sizes(family, s));
    let mut out = Vec::new();
    for n in sizes {
        for &op in ops(family) {
            let arg = if family == "stencil" && op != BenchOp::Stencil {
                n * n
            } else {
                n
            };
            out.push((op, arg));
        }
    }
    out
}

/// Refuses sizes the family cannot run before anything is allocated: zero, past 32-bit
/// indices, or (for one-buffer kernels) past the adapter's largest storage binding.
pub fn check_size(gpu: &Gpu, family: &str, n: usize) -> Result<()> {
    let max_binding = Buffer::<u32>::max_len(gpu);
    let (elems, what) = match family {
        "stencil" => (n.saturating_mul(n), format!("a {n}x{n} stencil grid")),
        _ => (n, format!("{n} elements")),
    };
    if n == 0 {
        return Err(Error::invalid(format!(
            "{family}: sizes must be at least 1"
        )));
    }
    if elems > u32::MAX as usize {
        return Err(Error::invalid(format!(
            "{family}: {what} is past the 2^32 - 1 elements 32-bit indices address"
        )));
    }
    // Reductions split their input over several bindings; scans and stencils need one.
    if family != "reduce" && elems > max_binding {
        return Err(Error::invalid(format!(
            "{family}: {what} needs {} MiB in one storage binding; the adapter allows {} MiB",
            (elems * 4) >> 20,
            (max_binding * 4) >> 20
        )));
    }
    Ok(())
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

/// Share of positions where `a` and `b` differ, a length mismatch counting every missing one.
fn share_wrong<T: PartialEq>(a: &[T], b: &[T]) -> f64 {
    let n = a.len().max(b.len());
    if n == 0 {
        return 0.0;
    }
    let same = a.iter().zip(b).filter(|(x, y)| x == y).count();
    (n - same) as f64 / n as f64
}

fn rel_error(got: f64, exact: f64) -> f64 {
    if got == exact {
        0.0
    } else {
        (got - exact).abs() / exact.abs().max(f64::MIN_POSITIVE)
    }
}

/// One heat step in f64 with a wrapped boundary: the stencil's oracle.
fn heat_step_f64(src: &Array2<f64>, dst: &mut Array2<f64>, alpha: f64) {
    let (h, w) = src.dim();
    dst.axis_iter_mut(ndarray::Axis(0))
        .into_par_iter()
        .enumerate()
        .for_each(|(y, mut row)| {
            let (yn, ys) = ((y + h - 1) % h, (y + 1) % h);
            for x in 0..w {
                let (xw, xe) = ((x + w - 1) % w, (x + 1) % w);
                let s = src[[y, xw]] + src[[y, xe]] + src[[yn, x]] + src[[ys, x]];
                row[x] = (1.0 - 4.0 * alpha) * src[[y, x]] + alpha * s;
            }
        });
}

fn max_abs_diff(a: &Array2<f32>, b: &Array2<f64>) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(&x, &y)| (x as f64 - y).abs())
        .fold(0.0, f64::max)
}

/// What one op measured besides its timings.
struct Outcome {
    gpu: GpuTiming,
    cpu: super::Stats,
    error: f64,
    error_kind: &'static str,
    cpu_error: Option<f64>,
    passes: usize,
}

/// Times `op` at `size` on the GPU and on its CPU twin and checks both against the oracle.
fn measure(gpu: &Gpu, op: BenchOp, size: usize, s: &Settings) -> Result<Outcome> {
    let (w, r) = (s.warmup, s.gpu_reps);
    let cpu_time = |f: &mut dyn FnMut()| time_cpu(s.cpu_reps, s.cpu_budget, f).0;
    match op {
        BenchOp::Copy | BenchOp::KernelCopy => {
            let data = synthetic_u32(size, 1);
            // Padded to whole vec4s, so the copy kernel covers any length.
            let padded = size.div_ceil(4) * 4;
            let mut host = data.clone();
            host.resize(padded, 0);
            let src = Buffer::from_slice(gpu, &host)?;
            let dst = Buffer::<u32>::zeroed(gpu, padded)?;
            let (timing, passes) = if op == BenchOp::Copy {
                (time_gpu(gpu, w, r, true, |rec| rec.copy(&src, &dst))?, 1)
            } else {
                let k: Kernel = gpu.kernel(&gpgpu_core::KernelSpec::new(
                    "kernel_copy.wgsl",
                    KERNEL_COPY,
                    "copy4",
                ))?;
                let bind = k.bind(&[src.binding(), dst.binding()])?;
                let n4 = (padded / 4) as u64;
                (
                    time_gpu(gpu, w, r, true, |rec| rec.dispatch_1d(&k, &[&bind], n4))?,
                    1,
                )
            };
            let mut back = dst.read_blocking()?;
            back.truncate(size);
            let mut out = vec![0u32; size];
            let cpu = cpu_time(&mut || {
                out.par_chunks_mut(1 << 16)
                    .zip(data.par_chunks(1 << 16))
                    .for_each(|(o, i)| o.copy_from_slice(i))
            });
            Ok(Outcome {
                gpu: timing,
                cpu,
                error: share_wrong(&back, &data),
                error_kind: "share of elements wrong",
                cpu_error: Some(share_wrong(&out, &data)),
                passes,
            })
        }
        BenchOp::SumFast | BenchOp::SumAccurate | BenchOp::ArgMax => {
            let data = synthetic_f32(size, 2);
            let bufs = upload_chunks(gpu, &data)?;
            let refs: Vec<&Buffer<f32>> = bufs.iter().collect();
            let (rop, mode) = match op {
                BenchOp::SumFast => (ReduceOp::Sum, SumMode::Fast),
                BenchOp::SumAccurate => (ReduceOp::Sum, SumMode::Accurate),
                _ => (ReduceOp::ArgMax, SumMode::Fast),
            };
            let plan: ReducePlan = Reducer::new(gpu)?.plan_chunks(&refs, rop, mode)?;
            let timing = time_gpu(gpu, w, r, true, |rec| plan.record(rec))?;
            let got = plan.read()?;
            let mut twin = None;
            let cpu = cpu_time(&mut || twin = Some(reduce::cpu::reduce(&data, rop, mode)));
            let twin = twin.ok_or_else(|| Error::invalid("the CPU twin did not run"))??;
            let (error, kind, cpu_error) = if rop == ReduceOp::Sum {
                // The exact sum (rounded once to f64) is the oracle of both modes.
                let exact = reduce::cpu::sum_exact_f32(&data);
                (
                    rel_error(got.value.as_f64(), exact),
                    "relative error vs exact sum",
                    Some(rel_error(twin.value.as_f64(), exact)),
                )
            } else {
                // The twin is the oracle: the first largest element, by index and value.
                let same = got.index == twin.index && got.value == twin.value;
                (
                    if same { 0.0 } else { 1.0 },
                    "wrong (0 or 1) vs first max",
                    None,
                )
            };
            Ok(Outcome {
                gpu: timing,
                cpu,
                error,
                error_kind: kind,
                cpu_error,
                passes: plan.pass_count(),
            })
        }
        BenchOp::ScanExclusive => {
            let data = synthetic_u32(size, 3);
            let input = Buffer::from_slice(gpu, &data)?;
            let output = Buffer::<u32>::zeroed(gpu, size)?;
            let plan: ScanPlan = Scanner::new(gpu)?.plan(&input, &output, ScanKind::Exclusive)?;
            let timing = time_gpu(gpu, w, r, true, |rec| plan.record(rec))?;
            let got = output.read_blocking()?;
            let mut twin = Vec::new();
            let cpu = cpu_time(&mut || twin = scan::cpu::scan(&data, ScanKind::Exclusive));
            // u32 sums wrap, so the twin's result is exact: it is the oracle.
            Ok(Outcome {
                gpu: timing,
                cpu,
                error: share_wrong(&got, &twin),
                error_kind: "share of elements wrong",
                cpu_error: None,
                passes: plan.pass_count(),
            })
        }
        BenchOp::Compact => {
            let flags: Vec<u32> = synthetic_u32(size, 4).into_iter().map(|v| v & 1).collect();
            let fb = Buffer::from_slice(gpu, &flags)?;
            let plan: Compaction = Scanner::new(gpu)?.compact_plan(&fb, 256)?;
            let timing = time_gpu(gpu, w, r, true, |rec| plan.record(rec))?;
            let got = plan.read_indices()?;
            let mut twin = Vec::new();
            let cpu = cpu_time(&mut || twin = scan::cpu::compact(&flags));
            Ok(Outcome {
                gpu: timing,
                cpu,
                error: share_wrong(&got, &twin),
                error_kind: "share of indices wrong",
                cpu_error: None,
                passes: plan.pass_count(),
            })
        }
        BenchOp::Stencil => {
            let (wt, b) = (Weights::heat(HEAT), Boundary::Wrap);
            let st = Stencil::new(gpu, size, size, wt, b)?;
            let init = Array2::from_shape_vec((size, size), synthetic_f32(size * size, 5))
                .map_err(|e| Error::invalid(e.to_string()))?;
            let mut field: Field = st.field(init.view())?;
            let timing = time_gpu(gpu, w, r, true, |rec| st.record(rec, &mut field, 1))?;
            let mut tmp = init.clone();
            let cpu = cpu_time(&mut || stencil::cpu::step(init.view(), tmp.view_mut(), wt, b));
            // The error check: a fresh run of several steps against the same steps in f64.
            let got = st.run(init.view(), STENCIL_CHECK_STEPS)?;
            let twin = stencil::cpu::run(init.view(), STENCIL_CHECK_STEPS, wt, b);
            let mut a = init.mapv(|v| v as f64);
            let mut t = a.clone();
            for _ in 0..STENCIL_CHECK_STEPS {
                heat_step_f64(&a, &mut t, HEAT as f64);
                std::mem::swap(&mut a, &mut t);
            }
            Ok(Outcome {
                gpu: timing,
                cpu,
                error: max_abs_diff(&got, &a),
                error_kind: "max abs error vs f64 (10 steps)",
                cpu_error: Some(max_abs_diff(&twin, &a)),
                passes: 1,
            })
        }
    }
}

/// The case name of `op` at its size argument.
pub fn case_name(op: BenchOp, size: usize) -> String {
    if op == BenchOp::Stencil {
        format!("stencil {size}x{size} step")
    } else if size.is_power_of_two() && size >= 1024 {
        format!("{} 2^{}", op.name(), size.trailing_zeros())
    } else {
        format!("{} {size}", op.name())
    }
}

/// The row of one (op, size) of a primitive family. `copy_gbps` carries the copy kernel's
/// bandwidth of the same size to the rows after it, which report their share of it.
pub fn row(
    gpu: &Gpu,
    family: &str,
    op: BenchOp,
    size: usize,
    s: &Settings,
    copy_gbps: &mut Option<(u64, f64)>,
) -> Result<Row> {
    let o = measure(gpu, op, size, s)?;
    let elems = if op == BenchOp::Stencil {
        (size * size) as u64
    } else {
        size as u64
    };
    let mut row = Row::new(family, &case_name(op, size), elems);
    row.cpu = Some(o.cpu);
    row.cpu_threads = rayon::current_num_threads();
    row.gpu = Some(o.gpu.gpu);
    row.gpu_wall = Some(o.gpu.wall);
    row.gpu_clock = clock_name(o.gpu.source).into();
    row.bytes = Some(op.bytes(size));
    row.error = Some(o.error);
    row.error_kind = o.error_kind.into();
    row.cpu_error = o.cpu_error;
    // Fast against accurate sums is a time-for-error trade; those two go into the plot.
    row.error_plot = matches!(op, BenchOp::SumFast | BenchOp::SumAccurate);
    let gbps = row.gbps().unwrap_or(0.0);
    let mut note = format!("{} passes", o.passes);
    if let Some(b) = o.gpu.batched.filter(|&b| b > 0.0) {
        note.push_str(&format!(
            "; batched {} a run ({:.1} GB/s)",
            super::report::fmt_seconds(b),
            op.bytes(size) as f64 / b / 1e9
        ));
    }
    match op {
        BenchOp::KernelCopy => {
            *copy_gbps = Some((elems, gbps));
            note.push_str("; the copy-bandwidth yardstick");
        }
        BenchOp::Copy => note.push_str("; a copy command (DMA on some GPUs)"),
        _ => {
            // Against the copy of the same element count only (no let chains: MSRV 1.85).
            if let Some((_, c)) = copy_gbps.filter(|&(n, c)| n == elems && c > 0.0) {
                note.push_str(&format!("; {:.0}% of copy bandwidth", 100.0 * gbps / c));
            }
        }
    }
    if op == BenchOp::Stencil {
        // Steps a second with all steps in one submit (the batched time), as the stencil's
        // goal counts them; a submit a step pays the submit's fixed cost each time.
        let (per_step, how) = match o.gpu.batched.filter(|&b| b > 0.0) {
            Some(b) => (b, "all in one submit"),
            None => (o.gpu.gpu.median, "a submit each"),
        };
        note.push_str(&format!(
            "; {:.0} steps/s ({how})",
            1.0 / per_step.max(1e-12)
        ));
    }
    row.note = note;
    Ok(row)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oracle_helpers() {
        assert_eq!(share_wrong(&[1, 2, 3, 4], &[1, 2, 0, 4]), 0.25);
        assert_eq!(share_wrong(&[1, 2], &[1, 2, 3, 4]), 0.5);
        assert_eq!(share_wrong::<u32>(&[], &[]), 0.0);
        assert_eq!(rel_error(2.0, 2.0), 0.0);
        assert!((rel_error(2.0, 4.0) - 0.5).abs() < 1e-15);
        // A constant field is a fixed point of the heat step.
        let a = Array2::from_elem((5, 7), 3.0f64);
        let mut b = Array2::zeros((5, 7));
        heat_step_f64(&a, &mut b, 0.2);
        assert!(b.iter().all(|&v| (v - 3.0).abs() < 1e-12));
    }

    #[test]
    fn plans_follow_sizes() {
        let s = Settings::new(super::super::harness::Mode::Quick, Some(vec![64]));
        assert_eq!(
            plan("stencil", &s),
            vec![(BenchOp::KernelCopy, 64 * 64), (BenchOp::Stencil, 64)]
        );
        assert_eq!(plan("scan", &s).len(), 3);
        assert_eq!(case_name(BenchOp::SumFast, 1 << 16), "sum-fast 2^16");
        assert_eq!(case_name(BenchOp::Compact, 1000), "compact 1000");
        assert_eq!(case_name(BenchOp::Stencil, 64), "stencil 64x64 step");
    }
}
