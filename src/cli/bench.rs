//! `gpgpu bench`: CPU twins against GPU kernels, run time against error, one report.

use std::path::PathBuf;

use clap::Args;
use gpgpu::bench::overhead;
use gpgpu::bench::report::{Context, Report, Row, cpu_name, utc_now};
use gpgpu_core::{Gpu, GpuOptions};

use super::CliResult;

/// Kernel families `--only` accepts.
pub const FAMILIES: &[&str] = &["core", "reduce", "scan", "stencil", "edt", "cloth"];

/// Arguments of `gpgpu bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Small sizes and few repetitions (under two minutes on a software GPU).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The issues' sizes (for a real GPU).
    #[arg(long)]
    full: bool,
    /// Comma-separated families to run (default: all).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Directory for bench.md, bench.csv, bench.json and plots.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite existing reports in --out.
    #[arg(long)]
    force: bool,
}

/// How hard to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Small and fast.
    Quick,
    /// Default sizes.
    Normal,
    /// The issues' sizes.
    Full,
}

fn core_rows(gpu: &Gpu, mode: Mode) -> CliResult<Vec<Row>> {
    let (n, reps, mib) = match mode {
        Mode::Quick => (200, 5, 16),
        Mode::Normal => (1000, 10, 64),
        Mode::Full => (1000, 30, 256),
    };
    let o = overhead::measure(gpu, n, reps)?;
    let clock = if gpu.info().has_timestamps() {
        "timestamps"
    } else {
        "wall"
    };
    let mut rows = Vec::new();
    let mut push = |case: &str,
                    gpu_t: Option<gpgpu::bench::Stats>,
                    wall: gpgpu::bench::Stats,
                    note: String| {
        let mut r = Row::new("core", case, n as u64);
        r.gpu = gpu_t.or(Some(wall));
        r.gpu_clock = if gpu_t.is_some() {
            clock.into()
        } else {
            "wall".into()
        };
        r.gpu_wall = Some(wall);
        r.note = note;
        rows.push(r);
    };
    let ratio = |a: Option<gpgpu::bench::Stats>, b: Option<gpgpu::bench::Stats>| match (a, b) {
        (Some(a), Some(b)) if b.median > 0.0 => {
            format!("layer / plain wgpu = {:.3}", a.median / b.median)
        }
        _ => String::new(),
    };
    push(
        "dispatch in one pass, layer",
        o.layer_gpu_per_dispatch,
        o.layer_wall_per_dispatch,
        format!(
            "GPU {}; wall {}",
            ratio(o.layer_gpu_per_dispatch, o.raw_gpu_per_dispatch),
            ratio(
                Some(o.layer_wall_per_dispatch),
                Some(o.raw_wall_per_dispatch)
            )
        ),
    );
    push(
        "dispatch in one pass, plain wgpu",
        o.raw_gpu_per_dispatch,
        o.raw_wall_per_dispatch,
        String::new(),
    );
    push(
        "submit + wait, layer",
        None,
        o.layer_round_trip,
        ratio(Some(o.layer_round_trip), Some(o.raw_round_trip)),
    );
    push(
        "submit + wait, plain wgpu",
        None,
        o.raw_round_trip,
        String::new(),
    );
    let (up, down) = overhead::bandwidth(gpu, mib << 20, reps)?;
    for (case, s) in [("upload", up), ("download", down)] {
        let mut r = Row::new("core", &format!("{case} {mib} MiB"), (mib << 18) as u64);
        r.gpu = Some(s);
        r.gpu_clock = "wall".into();
        r.bytes = Some((mib << 20) as u64);
        rows.push(r);
    }
    Ok(rows)
}

/// Runs `gpgpu bench`.
pub fn run(a: BenchArgs) -> CliResult {
    let mode = if a.quick {
        Mode::Quick
    } else if a.full {
        Mode::Full
    } else {
        Mode::Normal
    };
    for f in &a.only {
        if !FAMILIES.contains(&f.as_str()) {
            return Err(
                format!("unknown bench family {f:?}; known: {}", FAMILIES.join(", ")).into(),
            );
        }
    }
    if let Some(dir) = &a.out {
        for f in ["bench.md", "bench.csv", "bench.json"] {
            gpgpu::fsutil::check_overwrite(&dir.join(f), a.force)?;
        }
    }
    let wanted = |f: &str| a.only.is_empty() || a.only.iter().any(|o| o == f);
    let gpu = Gpu::with_options(&GpuOptions::from_env()?)?;
    let info = gpu.info();
    let mut report = Report {
        context: Context {
            adapter: info.name.clone(),
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
            backend: info.backend.clone(),
            cpu: cpu_name(),
            date: utc_now(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
        },
        rows: Vec::new(),
    };
    if wanted("core") {
        report.rows.extend(core_rows(&gpu, mode)?);
    }
    for fam in ["reduce", "scan", "stencil"] {
        if wanted(fam) {
            report.rows.extend(gpgpu::bench::kernels::rows(
                &gpu,
                fam,
                mode == Mode::Full,
                mode == Mode::Quick,
            )?);
        }
    }
    if wanted("edt") {
        report.rows.extend(gpgpu::bench::edt::rows(
            &gpu,
            mode == Mode::Full,
            mode == Mode::Quick,
        )?);
    }
    if wanted("cloth") {
        report.rows.extend(gpgpu::bench::cloth::rows(
            &gpu,
            mode == Mode::Full,
            mode == Mode::Quick,
        )?);
    }
    println!(
        "adapter: {} ({}), CPU: {}, {}",
        report.context.adapter, report.context.backend, report.context.cpu, report.context.date
    );
    print!("{}", report.table());
    for r in &report.rows {
        if !r.note.is_empty() {
            println!("  {} / {}: {}", r.family, r.case, r.note);
        }
    }
    if let Some(dir) = &a.out {
        report.write(dir)?;
        write_plots(&report, dir)?;
        println!("wrote {}", dir.display());
    }
    Ok(())
}

/// Per family: time against size (CPU twin and GPU, one line per case), and for families with
/// an error column, error against GPU time with the Pareto front.
fn write_plots(report: &Report, dir: &std::path::Path) -> CliResult {
    let mut families: Vec<&str> = report.rows.iter().map(|r| r.family.as_str()).collect();
    families.dedup();
    for fam in families {
        let rows: Vec<&Row> = report.rows.iter().filter(|r| r.family == fam).collect();
        // The case name without its size, so one line joins the sizes of a case.
        let series_of = |r: &Row| r.case.split_whitespace().next().unwrap_or("").to_string();
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        let mut push = |name: String, x: f64, t: f64| match series.iter_mut().find(|s| s.0 == name)
        {
            Some(s) => s.1.push((x, t)),
            None => series.push((name, vec![(x, t)])),
        };
        for r in &rows {
            if let Some(g) = r.gpu {
                push(format!("{} GPU", series_of(r)), r.size as f64, g.median);
            }
            if let Some(c) = r.cpu {
                push(format!("{} CPU", series_of(r)), r.size as f64, c.median);
            }
        }
        if !series.is_empty() {
            gpgpu::plot::time_vs_size(
                &dir.join(format!("{fam}_time.svg")),
                &format!("{fam}: time against size"),
                &series,
            )?;
        }
        let points: Vec<gpgpu::plot::Point> = rows
            .iter()
            .filter_map(|r| {
                Some(gpgpu::plot::Point {
                    series: series_of(r),
                    label: r.size.to_string(),
                    time: r.gpu?.median,
                    error: r.error?,
                })
            })
            .collect();
        if points.len() >= 2 {
            let kind = rows
                .iter()
                .find(|r| r.error.is_some())
                .map(|r| r.error_kind.clone())
                .unwrap_or_default();
            gpgpu::plot::error_vs_time(
                &dir.join(format!("{fam}_error.svg")),
                &format!("{fam}: error against time"),
                &kind,
                &points,
            )?;
        }
    }
    Ok(())
}
