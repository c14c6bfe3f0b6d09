//! `gpgpu distmap sweep`: every method, iteration count and view angle timed and measured, as a
//! Markdown table, a CSV and SVG plots of error against time with the Pareto front.

use std::path::PathBuf;

use clap::Args;
use distmap::render::sweep::{self, SweepOptions, SweepRow};
use distmap::render::{Camera, Method, Renderer};
use gpgpu::plot::{self, Point};
use gpgpu_core::Gpu;
use gpgpu_core::fsutil::{self, Overwrite};

use super::scene::{SceneArgs, check_iterations, load_scene, ms, parse_size, source_name};
use crate::cli::error::CliResult;
use crate::cli::files::prepare_out_dir;
use crate::cli::progress;

/// Arguments of `gpgpu distmap sweep`.
#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Methods, comma-separated (default: all but the reference).
    #[arg(long, value_delimiter = ',')]
    methods: Vec<Method>,
    /// Iteration counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64")]
    iterations: Vec<u32>,
    /// View angles in degrees off the quad's normal (or head-on, grazing), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0,45,80")]
    views: Vec<String>,
    /// Image size: WIDTHxHEIGHT, the image's NumPy shape HEIGHT,WIDTH (rows first), or
    /// x=WIDTH,y=HEIGHT.
    #[arg(long, default_value = "640x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Frames timed per case (median).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Self-shadowing.
    #[arg(long)]
    shadows: bool,
    /// Folder for sweep.md, sweep.csv, sweep.svg and one SVG per view.
    #[arg(long)]
    out: PathBuf,
    /// Write into a folder that is not empty.
    #[arg(long)]
    force: bool,
}

fn view_file(v: f64) -> String {
    match v {
        0.0 => "sweep-head-on.svg".into(),
        80.0 => "sweep-grazing.svg".into(),
        v => format!("sweep-{v}deg.svg"),
    }
}

fn points(rows: &[&SweepRow]) -> Vec<Point> {
    rows.iter()
        .map(|r| Point {
            series: r.method.to_string(),
            label: if r.method.iterates() {
                format!("{} it", r.iterations)
            } else {
                String::new()
            },
            time: r.time.median.as_secs_f64(),
            error: r.metrics.mean_hit_error,
        })
        .collect()
}

/// Runs `gpgpu distmap sweep`.
pub fn run(a: SweepArgs) -> CliResult {
    for &n in &a.iterations {
        check_iterations(n)?;
    }
    if a.iterations.is_empty() {
        return Err("--iterations needs at least one count".into());
    }
    if !(1..=1000).contains(&a.reps) {
        return Err(format!("--reps {} is out of range: 1 to 1000", a.reps).into());
    }
    let views = a
        .views
        .iter()
        .map(|v| Camera::view_angle(v))
        .collect::<distmap::Result<Vec<f64>>>()?;
    for &v in &views {
        if !(0.0..=89.0).contains(&v) {
            return Err(format!("view {v} degrees is out of range: 0 to 89").into());
        }
    }
    let methods = if a.methods.is_empty() {
        Method::TRACED.to_vec()
    } else if a.methods.contains(&Method::Reference) {
        return Err(
            "the reference is what the sweep measures against; leave it out of --methods".into(),
        );
    } else {
        a.methods.clone()
    };
    let ins = [
        &a.scene.height,
        &a.scene.color,
        &a.scene.normal,
        &a.scene.map,
    ];
    if ins
        .iter()
        .any(|i| i.as_deref().is_some_and(|p| p.starts_with(&a.out)))
    {
        return Err(format!("{} holds an input; pick another folder", a.out.display()).into());
    }
    prepare_out_dir(&a.out, a.force)?;
    let gpu = Gpu::new()?;
    let (scene, desc) = load_scene(&a.scene, &gpu)?;
    let mut r = Renderer::new(&gpu, &scene)?;
    let opts = SweepOptions {
        width: a.size.0,
        height: a.size.1,
        methods,
        iterations: a.iterations.clone(),
        views,
        reps: a.reps,
        shadows: a.shadows,
    };
    println!("{desc}; {} ({})", gpu.info().name, gpu.info().backend);
    let cases_per_view: usize = opts
        .methods
        .iter()
        .map(|m| {
            if m.iterates() {
                opts.iterations.len()
            } else {
                1
            }
        })
        .sum();
    let pb = progress::bar((cases_per_view * opts.views.len()) as u64, "cases");
    let rows = sweep::sweep(&mut r, &opts, |row| {
        pb.inc(1);
        pb.set_message(format!(
            "{} {} it, {} degrees",
            row.method, row.iterations, row.view
        ));
        pb.suspend(|| println!(
            "{:>9} {:>3} it {:>4} deg: {:.4} ms, mean hit error {:.3} texels, {:.1}% off > 0.5, PSNR {:.1} dB",
            row.method.name(),
            row.iterations,
            row.view,
            ms(row.time.median),
            row.metrics.mean_hit_error,
            row.metrics.bad_share * 100.0,
            row.metrics.psnr
        ))
    })?;
    pb.finish_and_clear();
    let source = rows
        .first()
        .map(|r| source_name(r.time.source))
        .unwrap_or("none");
    let header = format!(
        "# Displacement mapping: run time against error\n\n{desc}, {}x{} pixels, {} on {} ({}), median of {} frames ({source}){}.\n\
         Errors are against the CPU reference (fine march and bisection on the bilinear height field); \
         the hit error is the distance between hit points in texel widths; * marks the Pareto front \
         of GPU time against mean hit error.",
        a.size.0,
        a.size.1,
        "GPU time per frame",
        gpu.info().name,
        gpu.info().backend,
        a.reps,
        if a.shadows {
            ", with self-shadowing"
        } else {
            ""
        }
    );
    let overwrite = Overwrite::forced(a.force);
    let write = |name: &str, bytes: &[u8]| -> CliResult {
        let p = a.out.join(name);
        fsutil::write_atomic(&p, bytes, overwrite)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        Ok(())
    };
    write("sweep.csv", sweep::csv(&rows).as_bytes())?;
    write("sweep.md", sweep::markdown(&rows, &header).as_bytes())?;
    // Per view, then all views averaged per method and iteration count.
    let mut seen: Vec<f64> = Vec::new();
    for v in rows.iter().map(|r| r.view) {
        if seen.contains(&v) {
            continue;
        }
        seen.push(v);
        let vr: Vec<&SweepRow> = rows.iter().filter(|r| r.view == v).collect();
        let p = a.out.join(view_file(v));
        plot::error_vs_time(
            &p,
            &format!("Displacement mapping at {v} degrees: error against GPU time"),
            "mean hit error (texels)",
            &points(&vr),
            overwrite,
        )
        .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    let mut avg: Vec<Point> = Vec::new();
    for r0 in rows.iter().filter(|r| r.view == seen[0]) {
        let same: Vec<&SweepRow> = rows
            .iter()
            .filter(|r| r.method == r0.method && r.iterations == r0.iterations)
            .collect();
        let k = same.len() as f64;
        avg.push(Point {
            series: r0.method.to_string(),
            label: if r0.method.iterates() {
                format!("{} it", r0.iterations)
            } else {
                String::new()
            },
            time: same
                .iter()
                .map(|r| r.time.median.as_secs_f64())
                .sum::<f64>()
                / k,
            error: same.iter().map(|r| r.metrics.mean_hit_error).sum::<f64>() / k,
        });
    }
    let p = a.out.join("sweep.svg");
    plot::error_vs_time(
        &p,
        "Displacement mapping: error against GPU time (mean over the views)",
        "mean hit error (texels)",
        &avg,
        overwrite,
    )
    .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    println!(
        "wrote sweep.md, sweep.csv, sweep.svg and {} per-view plots into {}",
        seen.len(),
        a.out.display()
    );
    Ok(())
}
