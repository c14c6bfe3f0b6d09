//! Primitives: GPU time and bandwidth of reductions, scan, compaction and the stencil, with the
//! copy bandwidth measured in the same run as their yardstick.

use kernels::bench::{BenchOp, time_op};

use gpgpu_core::Gpu;

use super::report::Row;
use super::stats::Stats;

fn stats(r: &kernels::bench::BenchReport) -> Stats {
    Stats {
        median: r.median.as_secs_f64(),
        min: r.min.as_secs_f64(),
        max: r.median.as_secs_f64(),
        n: r.reps,
    }
}

/// (op, size) pairs for a mode; the stencil's size is the grid side.
pub fn plan(family: &str, full: bool, quick: bool) -> Vec<(BenchOp, usize)> {
    let big = if full {
        1 << 28
    } else if quick {
        1 << 20
    } else {
        1 << 24
    };
    let small = if quick { 1 << 16 } else { 1 << 20 };
    match family {
        "reduce" => vec![
            (BenchOp::Copy, big),
            (BenchOp::KernelCopy, big),
            (BenchOp::SumFast, small),
            (BenchOp::SumFast, big),
            (BenchOp::SumAccurate, small),
            (BenchOp::SumAccurate, big),
            (BenchOp::ArgMax, big),
        ],
        "scan" => vec![
            (BenchOp::KernelCopy, big),
            (BenchOp::ScanExclusive, big),
            (BenchOp::Compact, big),
        ],
        "stencil" => {
            let side = if full {
                8192
            } else if quick {
                512
            } else {
                2048
            };
            vec![
                (BenchOp::KernelCopy, side * side),
                (BenchOp::Stencil, side),
                (BenchOp::Stencil, side.min(1024)),
            ]
        }
        _ => Vec::new(),
    }
}

/// Rows for one primitive family.
pub fn rows(gpu: &Gpu, family: &str, full: bool, quick: bool) -> gpgpu_core::Result<Vec<Row>> {
    let reps = if quick { 5 } else { 20 };
    let mut rows = Vec::new();
    let mut copy_gbps = None;
    for (op, size) in plan(family, full, quick) {
        let r = time_op(gpu, op, size, reps)?;
        let elems = if op == BenchOp::Stencil {
            (size * size) as u64
        } else {
            size as u64
        };
        let mut row = Row::new(family, op.name(), elems);
        row.gpu = Some(stats(&r));
        row.gpu_clock = match r.source {
            gpgpu_core::TimingSource::GpuTimestamps => "timestamps".into(),
            gpgpu_core::TimingSource::Wall => "wall".into(),
        };
        row.bytes = Some(r.bytes);
        let batched = format!("batched {:.0} GB/s, {} passes", r.batched_gbps, r.passes);
        row.note = match (op, copy_gbps) {
            (BenchOp::KernelCopy, _) => {
                copy_gbps = Some(r.batched_gbps.max(r.gbps));
                format!("{batched}; the copy-bandwidth yardstick")
            }
            (BenchOp::Copy, _) => format!("{batched}; a copy command, DMA on some GPUs"),
            (_, Some(c)) if c > 0.0 => format!(
                "{batched}; {:.0}% of copy bandwidth",
                100.0 * r.batched_gbps.max(r.gbps) / c
            ),
            _ => batched,
        };
        if op == BenchOp::Stencil {
            row.case = format!(
                "stencil {size}x{size} step ({:.0} steps/s batched)",
                1.0 / r.batched_mean.as_secs_f64().max(1e-12)
            );
        }
        rows.push(row);
    }
    Ok(rows)
}
