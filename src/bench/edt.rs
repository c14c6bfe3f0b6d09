//! Distance transforms: the exact GPU EDT and 1+JFA against the exact CPU twin, on the peers'
//! inputs (random masks with 0.1% zeros in 2D and 1% in 3D, as `anchors.py` makes them).

use std::time::Instant;

use gpgpu_core::Gpu;
use kernels::edt::{Edt, ErrorReport, Grid, JfaVariant, Mask, Method, Options, cpu, time_case};

use super::report::Row;
use super::stats::Stats;

type BoxResult<T> = Result<T, Box<dyn std::error::Error>>;

/// Shapes (x, y, z) and zero shares for a mode.
pub fn plan(full: bool, quick: bool) -> Vec<([usize; 3], f64)> {
    if full {
        vec![
            ([2048, 2048, 1], 0.001),
            ([4096, 4096, 1], 0.001),
            ([256, 256, 16], 0.01),
            ([512, 512, 64], 0.01),
        ]
    } else if quick {
        vec![([256, 256, 1], 0.001), ([64, 64, 8], 0.01)]
    } else {
        vec![([1024, 1024, 1], 0.001), ([128, 128, 16], 0.01)]
    }
}

/// The edt rows of `gpgpu bench`.
pub fn rows(gpu: &Gpu, full: bool, quick: bool) -> BoxResult<Vec<Row>> {
    let edt = Edt::new(gpu)?;
    let reps = if quick { 3 } else { 10 };
    let opts = Options::default();
    let mut rows = Vec::new();
    for (i, (shape, zeros)) in plan(full, quick).into_iter().enumerate() {
        let grid = if shape[2] == 1 {
            Grid::new2(shape[0], shape[1])
        } else {
            Grid::new3(shape[0], shape[1], shape[2])
        };
        let mask = Mask::random(grid, zeros, 1 + i as u64)?;
        let name = if shape[2] == 1 {
            format!("{}x{}", shape[0], shape[1])
        } else {
            format!("{}x{}x{}", shape[0], shape[1], shape[2])
        };
        // The CPU twin on one thread, as SciPy runs.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
        let t0 = Instant::now();
        let exact = pool.install(|| cpu::exact(&mask, &opts))?;
        let cpu_t = Stats::of(&[t0.elapsed()]);
        for method in [Method::Exact, Method::Jfa(JfaVariant::OnePlusJfa)] {
            let t = time_case(&edt, &mask, method, &opts, reps)?;
            let mut r = Row::new(
                "edt",
                &format!("{} {name}", method.name()),
                grid.len() as u64,
            );
            r.gpu = Some(Stats {
                median: t.median.as_secs_f64(),
                min: t.min.as_secs_f64(),
                max: t.max.as_secs_f64(),
                n: t.reps,
            });
            r.gpu_clock = match t.source {
                gpgpu_core::TimingSource::GpuTimestamps => "timestamps".into(),
                gpgpu_core::TimingSource::Wall => "wall".into(),
            };
            if method == Method::Exact {
                r.cpu = Some(cpu_t);
                r.cpu_threads = 1;
            }
            let got = edt.run(&mask, method, &opts)?;
            let report = ErrorReport::compare(&got, &exact)?;
            r.error = Some(report.wrong_share);
            r.error_kind = "share of voxels wrong".into();
            r.note = format!(
                "{} dispatches, {:.1} MiB of GPU memory; CPU: the exact twin on 1 thread",
                t.dispatches,
                t.gpu_bytes as f64 / (1 << 20) as f64
            );
            rows.push(r);
        }
    }
    Ok(rows)
}
