//! Distance transforms: the exact CPU twin (one thread, as SciPy runs, and all threads) against
//! the exact GPU transform and 1+jfa, on random 2D masks of 0.1% seeds (the kind of mask the
//! peers, SciPy and CuPy, are timed on for BENCHMARKS.md) at three sizes.
//!
//! A second set of groups, `jfa NxN`, times every jump-flooding schedule (`jfa`, `jfa+1`,
//! `jfa+2`, `1+jfa`) on the GPU and its CPU twin (`cpu::jfa`, pass for pass as the GPU runs it,
//! all threads) on the same masks at smaller sizes (`JFA_BENCH_SIZES`, default 256 and 1024).
//!
//! GPU cases report GPU time (timestamps where the adapter has them): each criterion batch is
//! recorded into one submit with one timing scope per transform. On a software adapter the
//! largest size runs on the CPU only. `EDT_BENCH_SIZES=512,2048` picks other sizes.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gpgpu::core::Gpu;
use gpgpu::kernels::edt::{Edt, Grid, JfaVariant, Mask, Method, Options, cpu};

/// The sizes `var` lists ([`gpgpu::sizes::parse_sizes`]), else `default`.
fn env_sizes(var: &str, default: &[usize]) -> Vec<usize> {
    match std::env::var(var) {
        Ok(s) => gpgpu::sizes::parse_sizes(&s).unwrap_or_else(|e| panic!("{var}: {e}")),
        Err(_) => default.to_vec(),
    }
}

fn sizes() -> Vec<usize> {
    env_sizes("EDT_BENCH_SIZES", &[512, 1024, 4096])
}

/// GPU time of `iters` transforms recorded into one submit.
fn gpu_time(edt: &Edt, mask: &Mask, method: Method, iters: u64) -> Duration {
    let opts = Options::default();
    let plan = edt.plan(mask.grid(), method, &opts).unwrap();
    plan.upload(mask).unwrap();
    let mut rec = edt.gpu().recorder();
    for i in 0..iters {
        rec.scope(&format!("edt {i}"), |r| plan.record(r)).unwrap();
    }
    rec.run().unwrap().total()
}

fn bench(c: &mut Criterion) {
    let gpu = match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("no GPU, the edt benches run on the CPU only: {e}");
            None
        }
    };
    let edt = gpu.as_ref().map(|g| Edt::new(g).unwrap());
    let software = gpu
        .as_ref()
        .is_some_and(|g| g.info().device_type.contains("CPU"));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let opts = Options::default();
    for n in sizes() {
        let grid = Grid::new2(n, n);
        let mask = Mask::random(grid, 0.001, 7).unwrap();
        let mut g = c.benchmark_group(format!("edt {n}x{n}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(grid.len() as u64));
        g.bench_function(BenchmarkId::new("cpu exact", "1 thread"), |b| {
            b.iter(|| one.install(|| cpu::exact(&mask, &opts).unwrap()))
        });
        g.bench_function(BenchmarkId::new("cpu exact", "all threads"), |b| {
            b.iter(|| cpu::exact(&mask, &opts).unwrap())
        });
        if let Some(edt) = &edt {
            if software && n > 1024 {
                eprintln!("{n}x{n}: software adapter, GPU cases skipped");
            } else {
                let plan = edt.plan(grid, Method::Exact, &opts).unwrap();
                eprintln!(
                    "{n}x{n}: exact plan holds {:.1} MiB of GPU memory",
                    plan.gpu_bytes() as f64 / (1 << 20) as f64
                );
                for (name, method) in [
                    ("gpu exact", Method::Exact),
                    ("gpu 1+jfa", Method::Jfa(JfaVariant::OnePlusJfa)),
                ] {
                    // Compiles the kernels before the clock starts.
                    gpu_time(edt, &mask, method, 1);
                    g.bench_function(BenchmarkId::new(name, "gpu time"), |b| {
                        b.iter_custom(|iters| gpu_time(edt, &mask, method, iters))
                    });
                }
            }
        }
        g.finish();
    }
    jfa(c, edt.as_ref());
}

/// Every jump-flooding schedule, GPU against its CPU twin.
fn jfa(c: &mut Criterion, edt: Option<&Edt>) {
    let opts = Options::default();
    let variants = [
        JfaVariant::Jfa,
        JfaVariant::JfaPlus1,
        JfaVariant::JfaPlus2,
        JfaVariant::OnePlusJfa,
    ];
    for n in env_sizes("JFA_BENCH_SIZES", &[256, 1024]) {
        let grid = Grid::new2(n, n);
        let mask = Mask::random(grid, 0.001, 7).unwrap();
        let mut g = c.benchmark_group(format!("jfa {n}x{n}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(grid.len() as u64));
        for v in variants {
            let name = Method::Jfa(v).name();
            g.bench_function(BenchmarkId::new("cpu", name), |b| {
                b.iter(|| cpu::jfa(&mask, v, &opts).unwrap())
            });
            if let Some(edt) = edt {
                gpu_time(edt, &mask, Method::Jfa(v), 1);
                g.bench_function(BenchmarkId::new("gpu", name), |b| {
                    b.iter_custom(|iters| gpu_time(edt, &mask, Method::Jfa(v), iters))
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
