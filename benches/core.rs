//! Fixed costs of the stream layer: upload and download bandwidth, and dispatch overhead
//! (N tiny dispatches in one submit against N submits).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gpgpu::core::{Buffer, Gpu, KernelSpec};

const TINY: &str = "@group(0) @binding(0) var<storage, read_write> c: array<u32>;\n\
@compute @workgroup_size(64) fn tiny(@builtin(global_invocation_id) g: vec3<u32>) { if g.x < arrayLength(&c) { c[g.x] = c[g.x] + 1u; } }\n";

fn bench(c: &mut Criterion) {
    let gpu = match Gpu::new() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no GPU, skipping the core benches: {e}");
            return;
        }
    };
    let mut g = c.benchmark_group("transfer");
    for &mib in &[1usize, 16] {
        let n = mib << 18;
        let data: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let buf = Buffer::<f32>::zeroed(&gpu, n).unwrap();
        g.throughput(Throughput::Bytes((n * 4) as u64));
        g.bench_with_input(
            BenchmarkId::new("upload", format!("{mib}MiB")),
            &n,
            |b, _| {
                b.iter(|| {
                    buf.write(0, &data).unwrap();
                    gpu.wait_idle().unwrap();
                })
            },
        );
        g.bench_with_input(
            BenchmarkId::new("download", format!("{mib}MiB")),
            &n,
            |b, _| b.iter(|| buf.read_blocking().unwrap()),
        );
    }
    g.finish();

    let k = gpu.kernel(&KernelSpec::new("tiny", TINY, "tiny")).unwrap();
    let buf = Buffer::<u32>::zeroed(&gpu, 64).unwrap();
    let bg = k.bind(&[buf.binding()]).unwrap();

    // What a checked bind costs: the checks alone (element type, size, access against the
    // shader's reflection), and the whole bind group with them.
    let mut g = c.benchmark_group("bind");
    g.bench_function("checks only", |b| {
        b.iter(|| k.check(0, &[buf.binding()]).unwrap())
    });
    g.bench_function("checked bind", |b| {
        b.iter(|| k.bind(&[buf.binding()]).unwrap())
    });
    g.bench_function("checked bind by name", |b| {
        b.iter(|| k.bind_named(&[("c", buf.binding())]).unwrap())
    });
    g.bench_function("plain wgpu bind", |b| {
        let layout = k.pipeline().get_bind_group_layout(0);
        b.iter(|| {
            gpu.device()
                .create_bind_group(&gpgpu::core::wgpu::BindGroupDescriptor {
                    label: None,
                    layout: &layout,
                    entries: &[gpgpu::core::wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buf.raw().as_entire_binding(),
                    }],
                })
        })
    });
    g.finish();
    let mut g = c.benchmark_group("dispatch");
    let n = 100u64;
    g.throughput(Throughput::Elements(n));
    g.bench_function("100 in one submit", |b| {
        b.iter(|| {
            let mut rec = gpu.recorder();
            for _ in 0..n {
                rec.dispatch(&k, &[&bg], [1, 1, 1]).unwrap();
            }
            rec.run().unwrap()
        })
    });
    g.bench_function("100 submits", |b| {
        b.iter(|| {
            for _ in 0..n {
                let mut rec = gpu.recorder();
                rec.dispatch(&k, &[&bg], [1, 1, 1]).unwrap();
                rec.run().unwrap();
            }
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
