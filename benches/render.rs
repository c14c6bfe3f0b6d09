//! The displacement renderer: the built-in 256 x 256 x 16 map (tiling, R8) at 45 degrees,
//! sphere tracing's CPU twins (`render::sphere_cpu`, and `refine_cpu` after it for
//! `sphere-bisect`; all threads) against the GPU tracers, at
//! 16 iterations. Frames are 320 x 256 (`GPGPU_BENCH_FULL=1`: also 1280 x 1024, the renderer's
//! default size).
//!
//! GPU cases report GPU time per frame (timestamps where the adapter has them; each frame its
//! own submit, as `Renderer::time_frame` measures it).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gpgpu::core::Gpu;
use gpgpu::distmap::render::{
    Camera, Method, Rays, Relief, Renderer, Scene, Settings, refine_cpu, sphere_cpu,
};
use gpgpu::distmap::{BakeOptions, Baker, HeightMap, bake_cpu};

fn bench(c: &mut Criterion) {
    let mut sizes = vec![(320u32, 256u32)];
    if std::env::var("GPGPU_BENCH_FULL").is_ok_and(|v| v == "1") {
        sizes.push((1280, 1024));
    }
    let height = HeightMap::builtin();
    let opts = BakeOptions {
        wrap: true,
        ..BakeOptions::default()
    };
    let gpu = match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("no GPU, the render benches run on the CPU only: {e}");
            None
        }
    };
    let map = match &gpu {
        Some(g) => Baker::new(g).unwrap().bake(&height, &opts).unwrap().map,
        None => bake_cpu(&height, &opts).unwrap().map,
    };
    let mut renderer = gpu
        .as_ref()
        .map(|g| Renderer::new(g, &Scene::new(height.clone(), map.clone()).unwrap()).unwrap());
    for (w, h) in sizes {
        let camera = Camera::view(45.0, w as f64 / h as f64, 1.0).unwrap();
        let mut g = c.benchmark_group(format!("render {w}x{h}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements((w * h) as u64));
        let probe = Settings::new(Method::Sphere, 16, w, h, camera);
        let geo = map.geometry;
        let rays = Rays::new(
            &camera,
            w,
            h,
            geo.width,
            geo.height,
            geo.slab_depth() as f64,
        )
        .unwrap();
        g.bench_function(BenchmarkId::new("cpu", "sphere 16"), |b| {
            b.iter(|| sphere_cpu(&map, &rays, 16, probe.epsilon))
        });
        let relief = Relief::new(&height, geo.slab_depth() as f64, geo.wrap);
        let (steps, bin) = Method::SphereBisect.steps(16);
        g.bench_function(BenchmarkId::new("cpu", "sphere-bisect 16"), |b| {
            b.iter(|| {
                let traced = sphere_cpu(&map, &rays, steps, probe.epsilon);
                refine_cpu(&relief, &rays, &traced, bin)
            })
        });
        if let Some(r) = renderer.as_mut() {
            for m in gpgpu::bench::render::methods() {
                let s = Settings::new(m, 16, w, h, camera);
                g.bench_function(BenchmarkId::new("gpu", format!("{m} 16")), |b| {
                    b.iter_custom(|iters| {
                        let t = r.time_frame(&s, iters as usize).unwrap();
                        t.median * iters as u32
                    })
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
