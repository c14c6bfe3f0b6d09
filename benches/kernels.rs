//! CPU twin against GPU for every kernel (reductions, scan, compaction, stencil) at three sizes.
//!
//! GPU cases are timed on the GPU: criterion's iterations are recorded back to back into one
//! submit (in batches of at most 256) inside one timing scope, so they measure the kernels
//! themselves, not submit and readback; `gpu-blocking` cases time the convenience call with its
//! readback, as a caller sees it. Where the adapter has no timestamps the scopes fall back to wall
//! time.
//!
//! Default sizes suit a software GPU (`cargo bench --bench kernels -- --quick`). On a real GPU:
//! `GPGPU_BENCH_FULL=1` uses large sizes (2^20, 2^24 and 2^28 elements; 1024^2, 4096^2 and
//! 8192^2 stencil grids), or `GPGPU_BENCH_SIZES=a,b,c` and `GPGPU_BENCH_GRIDS=a,b,c` pick others.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gpgpu::core::{Buffer, Gpu, Recorder, Result};
use gpgpu::kernels::bench::{synthetic_f32, synthetic_u32};
use gpgpu::kernels::reduce::{self, ReduceOp, Reducer, SumMode, upload_chunks};
use gpgpu::kernels::scan::{self, ScanKind, Scanner};
use gpgpu::kernels::stencil::{self, Boundary, Stencil, Weights};

/// The sizes `var` lists ([`gpgpu::sizes::parse_sizes`]), if it is set.
fn env_sizes(var: &str) -> Option<Vec<usize>> {
    let s = std::env::var(var).ok()?;
    Some(gpgpu::sizes::parse_sizes(&s).unwrap_or_else(|e| panic!("{var}: {e}")))
}

fn full() -> bool {
    std::env::var("GPGPU_BENCH_FULL").is_ok_and(|v| v == "1")
}

/// Element counts for the 1D kernels.
fn sizes() -> Vec<usize> {
    env_sizes("GPGPU_BENCH_SIZES").unwrap_or_else(|| {
        if full() {
            vec![1 << 20, 1 << 24, 1 << 28]
        } else {
            vec![1 << 12, 1 << 16, 1 << 20]
        }
    })
}

/// Grid sides for the stencil.
fn grids() -> Vec<usize> {
    env_sizes("GPGPU_BENCH_GRIDS").unwrap_or_else(|| {
        if full() {
            vec![1024, 4096, 8192]
        } else {
            vec![64, 256, 512]
        }
    })
}

/// GPU time of `iters` back-to-back recordings of `f`.
fn gpu_time(gpu: &Gpu, iters: u64, mut f: impl FnMut(&mut Recorder) -> Result<()>) -> Duration {
    let mut total = Duration::ZERO;
    let mut left = iters;
    while left > 0 {
        let batch = left.min(256);
        let mut rec = gpu.recorder();
        let start = Instant::now();
        rec.scope("batch", |r| (0..batch).try_for_each(|_| f(r)))
            .unwrap();
        let t = rec.run().unwrap();
        total += t.get("batch").unwrap_or_else(|| start.elapsed());
        left -= batch;
    }
    total
}

fn label(n: usize) -> String {
    if n.is_power_of_two() {
        format!("2^{}", n.trailing_zeros())
    } else {
        n.to_string()
    }
}

fn reductions(c: &mut Criterion, gpu: &Gpu) {
    let reducer = Reducer::new(gpu).unwrap();
    for (name, op, modes) in [
        (
            "reduce_sum_f32",
            ReduceOp::Sum,
            &[SumMode::Fast, SumMode::Accurate][..],
        ),
        ("reduce_argmax_f32", ReduceOp::ArgMax, &[SumMode::Fast][..]),
    ] {
        let mut g = c.benchmark_group(name);
        for n in sizes() {
            let data = synthetic_f32(n, 1);
            let bufs = upload_chunks(gpu, &data).unwrap();
            let refs: Vec<&Buffer<f32>> = bufs.iter().collect();
            g.throughput(Throughput::Bytes(4 * n as u64));
            for &mode in modes {
                let tag = if op.is_sum() {
                    format!("-{}", mode.name())
                } else {
                    String::new()
                };
                g.bench_with_input(
                    BenchmarkId::new(format!("cpu{tag}"), label(n)),
                    &n,
                    |b, _| b.iter(|| reduce::cpu::reduce(&data, op, mode).unwrap()),
                );
                let plan = reducer.plan_chunks(&refs, op, mode).unwrap();
                g.bench_with_input(
                    BenchmarkId::new(format!("gpu{tag}"), label(n)),
                    &n,
                    |b, _| b.iter_custom(|iters| gpu_time(gpu, iters, |r| plan.record(r))),
                );
            }
            g.bench_with_input(BenchmarkId::new("gpu-blocking", label(n)), &n, |b, _| {
                b.iter(|| reducer.reduce_chunks(&refs, op, SumMode::Fast).unwrap())
            });
        }
        g.finish();
    }

    let mut g = c.benchmark_group("reduce_sumsq_u32");
    for n in sizes() {
        let data = synthetic_u32(n, 2);
        let bufs = upload_chunks(gpu, &data).unwrap();
        let refs: Vec<&Buffer<u32>> = bufs.iter().collect();
        g.throughput(Throughput::Bytes(4 * n as u64));
        g.bench_with_input(BenchmarkId::new("cpu", label(n)), &n, |b, _| {
            b.iter(|| reduce::cpu::reduce(&data, ReduceOp::SumSq, SumMode::Fast).unwrap())
        });
        let plan = reducer
            .plan_chunks(&refs, ReduceOp::SumSq, SumMode::Fast)
            .unwrap();
        g.bench_with_input(BenchmarkId::new("gpu", label(n)), &n, |b, _| {
            b.iter_custom(|iters| gpu_time(gpu, iters, |r| plan.record(r)))
        });
    }
    g.finish();
}

fn scans(c: &mut Criterion, gpu: &Gpu) {
    let scanner = Scanner::new(gpu).unwrap();
    let max = Buffer::<u32>::max_len(gpu);
    let mut g = c.benchmark_group("scan_exclusive_u32");
    for n in sizes().into_iter().filter(|&n| n <= max) {
        let data = synthetic_u32(n, 3);
        let input = Buffer::from_slice(gpu, &data).unwrap();
        let output = Buffer::<u32>::zeroed(gpu, n).unwrap();
        g.throughput(Throughput::Bytes(8 * n as u64));
        g.bench_with_input(BenchmarkId::new("cpu", label(n)), &n, |b, _| {
            b.iter(|| scan::cpu::scan(&data, ScanKind::Exclusive))
        });
        let plan = scanner.plan(&input, &output, ScanKind::Exclusive).unwrap();
        g.bench_with_input(BenchmarkId::new("gpu", label(n)), &n, |b, _| {
            b.iter_custom(|iters| gpu_time(gpu, iters, |r| plan.record(r)))
        });
        g.bench_with_input(BenchmarkId::new("gpu-copy", label(n)), &n, |b, _| {
            b.iter_custom(|iters| gpu_time(gpu, iters, |r| r.copy(&input, &output)))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("compact_u32");
    for n in sizes().into_iter().filter(|&n| n <= max) {
        let flags: Vec<u32> = synthetic_u32(n, 4).into_iter().map(|v| v & 1).collect();
        let fb = Buffer::from_slice(gpu, &flags).unwrap();
        g.throughput(Throughput::Bytes(4 * n as u64));
        g.bench_with_input(BenchmarkId::new("cpu", label(n)), &n, |b, _| {
            b.iter(|| scan::cpu::compact(&flags))
        });
        let plan = scanner.compact_plan(&fb, 256).unwrap();
        g.bench_with_input(BenchmarkId::new("gpu", label(n)), &n, |b, _| {
            b.iter_custom(|iters| gpu_time(gpu, iters, |r| plan.record(r)))
        });
    }
    g.finish();
}

fn stencils(c: &mut Criterion, gpu: &Gpu) {
    let mut g = c.benchmark_group("stencil_heat_wrap_step");
    let (w, b) = (Weights::heat(0.2), Boundary::Wrap);
    for side in grids()
        .into_iter()
        .filter(|&s| s * s <= Buffer::<f32>::max_len(gpu))
    {
        let init =
            ndarray::Array2::from_shape_vec((side, side), synthetic_f32(side * side, 5)).unwrap();
        let mut tmp = init.clone();
        g.throughput(Throughput::Bytes(8 * (side * side) as u64));
        let id = format!("{side}x{side}");
        g.bench_with_input(BenchmarkId::new("cpu", &id), &side, |bch, _| {
            bch.iter(|| stencil::cpu::step(init.view(), tmp.view_mut(), w, b))
        });
        let st = Stencil::new(gpu, side, side, w, b).unwrap();
        let mut field = st.field(init.view()).unwrap();
        g.bench_with_input(BenchmarkId::new("gpu", &id), &side, |bch, _| {
            bch.iter_custom(|iters| gpu_time(gpu, iters, |r| st.record(r, &mut field, 1)))
        });
    }
    g.finish();
}

fn bench(c: &mut Criterion) {
    let gpu = match Gpu::new() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no GPU, skipping the kernel benches: {e}");
            return;
        }
    };
    reductions(c, &gpu);
    scans(c, &gpu);
    stencils(c, &gpu);
}

criterion_group!(benches, bench);
criterion_main!(benches);
