//! Times the kernels on the GPU with [`kernels::bench::time_op`], one line per (op, size).
//!
//! `cargo run --release -p kernels --example time_ops -- [REPS] [OP:SIZE ...]`, where OP is one of
//! copy, sum-fast, sum-accurate, argmax, scan, compact, stencil (SIZE: elements, or the grid side
//! for the stencil). Without OP:SIZE pairs it times every op at the sizes.

use gpgpu_core::Gpu;
use kernels::bench::{BenchOp, time_op};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).peekable();
    let reps: usize = match args.peek().and_then(|a| a.parse().ok()) {
        Some(r) => {
            args.next();
            r
        }
        None => 20,
    };
    let mut cases = Vec::new();
    for a in args {
        let (op, size) = a
            .split_once(':')
            .ok_or_else(|| format!("{a:?}: expected OP:SIZE"))?;
        let op = BenchOp::parse(op).ok_or_else(|| format!("{op:?}: unknown op"))?;
        cases.push((
            op,
            size.parse::<usize>()
                .map_err(|e| format!("{size:?}: {e}"))?,
        ));
    }
    if cases.is_empty() {
        for n in [1 << 20, 1 << 28] {
            cases.extend(
                [
                    BenchOp::Copy,
                    BenchOp::SumFast,
                    BenchOp::SumAccurate,
                    BenchOp::ArgMax,
                    BenchOp::ScanExclusive,
                    BenchOp::Compact,
                ]
                .map(|o| (o, n)),
            );
        }
        cases.extend([(BenchOp::Stencil, 1024), (BenchOp::Stencil, 8192)]);
    }
    let gpu = Gpu::new()?;
    println!(
        "{} ({}), {reps} repetitions",
        gpu.info().name,
        gpu.info().backend
    );
    println!(
        "{:<13} {:>11} {:>6} {:>12} {:>12} {:>12} {:>9} {:>9}",
        "op", "size", "passes", "median", "min", "batched", "GB/s", "batch GB/s"
    );
    for (op, size) in cases {
        match time_op(&gpu, op, size, reps) {
            Ok(r) => println!(
                "{:<13} {:>11} {:>6} {:>12?} {:>12?} {:>12?} {:>9.1} {:>9.1}",
                op.name(),
                size,
                r.passes,
                r.median,
                r.min,
                r.batched_mean,
                r.gbps,
                r.batched_gbps
            ),
            Err(e) => println!("{:<13} {:>11} error: {e}", op.name(), size),
        }
    }
    Ok(())
}
