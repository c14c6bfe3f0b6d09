//! The displacement renderer: GPU time per frame of each tracing method at several iteration
//! counts, its error against the CPU reference intersection (mean hit error in texel widths),
//! and for sphere tracing its CPU twin's time. The scene is the built-in 256 x 256 x 16 map
//! (tiling, R8), viewed at 45 degrees; one view per run, so the error-against-time plot of a
//! size compares methods on equal terms (`gpgpu distmap sweep` covers every view).
//!
//! Sizes: the image width; the height is four fifths of it (1280 -> 1280 x 1024, the renderer's
//! default frame).

use distmap::render::{
    Camera, Method, Relief, Renderer, Scene, Settings, compare, refine_cpu, sphere_cpu,
};
use distmap::{BakeOptions, Baker, HeightMap};
use gpgpu_core::{Gpu, TimingSource};
use indicatif::ProgressBar;

use super::harness::{Settings as BenchSettings, time_cpu};
use super::report::Row;
use super::stats::Stats;

type BoxResult<T> = Result<T, Box<dyn std::error::Error>>;

/// The view angle off the quad's normal, degrees.
pub const VIEW: f64 = 45.0;

/// The methods timed, cheapest first: those whose iteration count matters.
pub fn methods() -> impl Iterator<Item = Method> {
    Method::TRACED.into_iter().filter(|m| m.iterates())
}

/// Image sizes and iteration counts of a mode, or the `--sizes` widths.
pub fn plan(s: &BenchSettings) -> (Vec<(u32, u32)>, Vec<u32>) {
    let iterations = s.pick(vec![4, 16], vec![4, 16, 64], vec![4, 16, 64]);
    let sizes = match &s.sizes {
        Some(w) => w
            .iter()
            .map(|&w| (w as u32, (w as u32 * 4 / 5).max(1)))
            .collect(),
        None => s.pick(vec![(320, 256)], vec![(640, 512)], vec![(1280, 1024)]),
    };
    (sizes, iterations)
}

/// Refuses an image width the renderer cannot take.
pub fn check_width(n: usize) -> Result<(), String> {
    if !(1..=8192).contains(&n) {
        return Err(format!("render: an image width must be 1 to 8192, not {n}"));
    }
    Ok(())
}

/// Units of work for the progress bar: one per row.
pub fn units(s: &BenchSettings) -> u64 {
    let (sizes, its) = plan(s);
    (sizes.len() * its.len() * methods().count()) as u64
}

fn clock(source: TimingSource) -> &'static str {
    match source {
        TimingSource::GpuTimestamps => "timestamps",
        _ => "wall",
    }
}

/// The render rows of `gpgpu bench`.
pub fn rows(gpu: &Gpu, s: &BenchSettings, pb: &ProgressBar) -> BoxResult<Vec<Row>> {
    let height = HeightMap::builtin();
    let opts = BakeOptions {
        wrap: true,
        ..Default::default()
    };
    let map = Baker::new(gpu)?.bake(&height, &opts)?.map;
    let mut r = Renderer::new(gpu, &Scene::new(height, map.clone())?)?;
    let threads = rayon::current_num_threads();
    let (sizes, iterations) = plan(s);
    let mut rows = Vec::new();
    for (w, h) in sizes {
        let camera = Camera::view(VIEW, w as f64 / h as f64, 1.0)?;
        pb.set_message(format!("render reference {w}x{h}"));
        let probe = Settings::new(Method::Sphere, 16, w, h, camera);
        let truth = r.reference(&probe)?;
        let truth_frame = r.render_reference(&probe, &truth)?;
        for &n in &iterations {
            for m in methods() {
                pb.set_message(format!("render {m} {n} {w}x{h}"));
                let st = Settings::new(m, n, w, h, camera);
                let frame = r.render(&st)?;
                let metrics = compare(&frame, &truth, &truth_frame);
                // time_frame warms the GPU to its working clock first.
                let t = r.time_frame(&st, s.gpu_reps)?;
                let mut row = Row::new("render", &format!("{m} {n} it {w}x{h}"), (w * h) as u64);
                row.series = m.name().into();
                row.gpu = Some(Stats {
                    median: t.median.as_secs_f64(),
                    min: t.min.as_secs_f64(),
                    max: t.max.as_secs_f64(),
                    n: t.reps,
                });
                row.gpu_clock = clock(t.source).into();
                row.gpu_wall = Some(Stats {
                    median: t.wall[0].as_secs_f64(),
                    min: t.wall[1].as_secs_f64(),
                    max: t.wall[2].as_secs_f64(),
                    n: t.reps,
                });
                if m == Method::Sphere {
                    let (cpu, _) = time_cpu(s.cpu_reps, s.cpu_budget, || {
                        sphere_cpu(&map, &truth.rays, n, st.epsilon)
                    });
                    row.cpu = Some(cpu);
                    row.cpu_threads = threads;
                }
                if m == Method::SphereBisect {
                    let (steps, bin) = m.steps(n);
                    let g = map.geometry;
                    let relief = Relief::new(r.height(), g.slab_depth() as f64, g.wrap);
                    let (cpu, _) = time_cpu(s.cpu_reps, s.cpu_budget, || {
                        let traced = sphere_cpu(&map, &truth.rays, steps, st.epsilon);
                        refine_cpu(&relief, &truth.rays, &traced, bin)
                    });
                    row.cpu = Some(cpu);
                    row.cpu_threads = threads;
                }
                row.error = Some(metrics.mean_hit_error);
                row.error_kind = "mean hit error, texel widths".into();
                row.max_over = Some(metrics.max_beyond.max(0.0));
                row.error_plot = true;
                row.note = format!(
                    "{VIEW} degrees; {:.1} samples a pixel; {:.1}% of pixels off by more than half a texel; PSNR {:.1} dB; {:.1} Mpixel/s{}",
                    metrics.mean_samples,
                    100.0 * metrics.bad_share,
                    metrics.psnr,
                    (w * h) as f64 / t.median.as_secs_f64() / 1e6,
                    match m {
                        Method::Sphere =>
                            format!("; CPU: the twin tracer (sphere_cpu) on {threads} threads"),
                        Method::SphereBisect => format!(
                            "; CPU: the twin tracer and finish (sphere_cpu, refine_cpu) on {threads} threads"
                        ),
                        _ => String::new(),
                    }
                );
                rows.push(row);
                pb.inc(1);
            }
        }
    }
    Ok(rows)
}
