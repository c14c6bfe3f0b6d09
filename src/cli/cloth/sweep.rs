//! `gpgpu cloth sweep`: run time against error over substeps x iterations x solver. Each
//! combination runs the same frames as a reference with many substeps; the error is the position
//! difference at the last frame, and the maximum strain there is the other measure of quality.
//! Writes `sweep.md`, `sweep.csv` and per scene two SVG plots with the Pareto front marked.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use cloth::{Scene, Solver, SolverMethod};
use gpgpu::plot::{Point, error_vs_time, pareto_front};
use gpgpu::sizes::Shape;
use gpgpu_core::fsutil::{self, Overwrite};

use super::backend::Backend;
use super::options::{MethodArg, Overrides, load_scene, parse_size};
use crate::cli::error::CliResult;
use crate::cli::files::prepare_out_dir;
use crate::cli::progress;

/// Arguments of `gpgpu cloth sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// Scenes, comma-separated: built-in names or TOML files.
    #[arg(long, value_delimiter = ',', default_values = ["hang", "drape"])]
    scene: Vec<String>,
    /// Substeps per frame to try, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 2, 4, 8, 16, 32],
          value_parser = crate::cli::range::u32_in::<1, 1000>)]
    substeps: Vec<u32>,
    /// Iterations per substep to try, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 2, 4, 8],
          value_parser = crate::cli::range::u32_in::<1, 1000>)]
    iterations: Vec<u32>,
    /// Solvers to try, comma-separated.
    #[arg(long, value_delimiter = ',', value_enum, default_values = ["jacobi", "colored"])]
    solver: Vec<MethodArg>,
    /// Frames per run.
    #[arg(long, default_value_t = 40, value_parser = crate::cli::range::u64_at_least::<1>)]
    frames: u64,
    /// Grid size WIDTHxHEIGHT for every scene (physical size and mass kept).
    #[arg(long, value_name = "WxH", default_value = "24x24", value_parser = parse_size)]
    size: (u32, u32),
    /// The reference run, SUBSTEPSxITERATIONS, with the coloured solver.
    #[arg(long, value_name = "SxI", default_value = "64x4", value_parser = parse_reference)]
    reference: (u32, u32),
    /// Run the CPU twin instead of the GPU solver.
    #[arg(long)]
    cpu: bool,
    /// Write into a folder that is not empty.
    #[arg(long)]
    force: bool,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

fn parse_reference(s: &str) -> Result<(u32, u32), String> {
    let shape = Shape::new(["SUBSTEPS", "ITERATIONS"], "64x4").at_most(1000);
    let [a, b] = shape.parse(s)?.map(|v| v as u32);
    Ok((a, b))
}

fn method_name(m: SolverMethod) -> &'static str {
    match m {
        SolverMethod::Jacobi => "jacobi",
        SolverMethod::Colored => "colored",
    }
}

/// What one run gives.
struct Outcome {
    /// Wall time per frame, s: the median over batches of [`BATCH`] frames.
    per_frame: f64,
    max_strain: f32,
    positions: Vec<[f64; 3]>,
    device: String,
}

/// Frames per `step_frames` call and per timing sample: the median over batches keeps a moment
/// of contention on a shared machine out of the time.
const BATCH: u64 = 10;

/// Runs `frames` frames of `scene`; the error is the solver's (a non-finite state names its
/// frame).
fn simulate(
    backend: &Backend,
    scene: &Scene,
    frames: u64,
) -> CliResult<Result<Outcome, cloth::Error>> {
    let mut solver: Box<dyn Solver> = backend.solver(scene)?;
    let mut metrics = Vec::new();
    let mut samples = Vec::new();
    // Several frames per call, so the GPU solver can put them in one submit.
    while solver.frame() < frames {
        let n = (frames - solver.frame()).min(BATCH);
        let start = Instant::now();
        if let Err(e) = solver.step_frames(n as u32, &mut metrics) {
            return Ok(Err(e));
        }
        samples.push(start.elapsed() / n as u32);
    }
    let device = solver.device();
    let cloth = match solver.sync() {
        Ok(c) => c,
        Err(e) => return Ok(Err(e)),
    };
    Ok(Ok(Outcome {
        per_frame: gpgpu_core::stats::median(&samples).as_secs_f64(),
        max_strain: metrics.last().map_or(0.0, |m| m.max_strain()),
        positions: cloth.positions_world(),
        device,
    }))
}

/// RMS and largest distance between matching particles, m.
fn position_error(a: &[[f64; 3]], b: &[[f64; 3]]) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (p, q) in a.iter().zip(b) {
        let d2 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>();
        sum += d2;
        max = max.max(d2.sqrt());
    }
    ((sum / a.len().max(1) as f64).sqrt(), max)
}

/// The measures of one run that finished.
#[derive(Clone, Copy)]
struct Measured {
    /// s.
    per_frame: f64,
    strain: f32,
    /// m.
    rms: f64,
    /// m.
    max: f64,
}

struct Row {
    method: SolverMethod,
    substeps: u32,
    iterations: u32,
    /// Time per frame (s), strain at the end, RMS and max error (m); or why there is none.
    result: Result<Measured, String>,
}

struct SceneResult {
    name: String,
    size: (u32, u32),
    reference: (f64, f32),
    rows: Vec<Row>,
}

/// A file-name-safe form of a scene's name.
fn slug(s: &str) -> String {
    let t: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if t.is_empty() { "scene".into() } else { t }
}

/// Runs `gpgpu cloth sweep`.
pub fn run(a: SweepArgs) -> CliResult {
    let started = Instant::now();
    let mut scenes = Vec::new();
    for spec in &a.scene {
        let mut s = load_scene(spec)?;
        // Every frame is stepped, so that times compare and no run freezes early.
        s.sleep = None;
        Overrides {
            size: Some(a.size),
            ..Overrides::default()
        }
        .apply(&mut s)?;
        let name = if s.name.is_empty() {
            Path::new(spec)
                .file_stem()
                .map_or(spec.clone(), |n| n.to_string_lossy().into_owned())
        } else {
            s.name.clone()
        };
        scenes.push((slug(&name), s));
    }
    let mut names: Vec<&str> = scenes.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        return Err("two scenes of the sweep have the same name; their files would collide".into());
    }
    prepare_out_dir(&a.out, a.force)?;
    let methods: Vec<SolverMethod> = dedup(a.solver.iter().map(|&m| m.into()).collect());
    let substeps = dedup(a.substeps.clone());
    let iterations = dedup(a.iterations.clone());

    let backend = Backend::new(a.cpu)?;
    let runs = scenes.len() * (1 + methods.len() * substeps.len() * iterations.len());
    let pb = progress::bar(runs as u64, "runs");
    let mut device = String::new();
    let mut results = Vec::new();
    for (name, base) in &scenes {
        let (rs, ri) = a.reference;
        let mut rscene = base.clone();
        Overrides {
            substeps: Some(rs),
            iterations: Some(ri),
            method: Some(SolverMethod::Colored),
            ..Overrides::default()
        }
        .apply(&mut rscene)?;
        pb.set_message(format!("{name} reference"));
        let reference = simulate(&backend, &rscene, a.frames)?
            .map_err(|e| format!("{name}: the reference run ({rs}x{ri} colored) failed: {e}"))?;
        device.clone_from(&reference.device);
        pb.inc(1);
        let mut rows = Vec::new();
        for &method in &methods {
            for &s in &substeps {
                for &i in &iterations {
                    let mut sc = base.clone();
                    Overrides {
                        substeps: Some(s),
                        iterations: Some(i),
                        method: Some(method),
                        ..Overrides::default()
                    }
                    .apply(&mut sc)?;
                    pb.set_message(format!("{name} {} {s}x{i}", method_name(method)));
                    let result = match simulate(&backend, &sc, a.frames)? {
                        Ok(o) => {
                            let (rms, max) = position_error(&o.positions, &reference.positions);
                            Ok(Measured {
                                per_frame: o.per_frame,
                                strain: o.max_strain,
                                rms,
                                max,
                            })
                        }
                        Err(e) => Err(e.to_string()),
                    };
                    rows.push(Row {
                        method,
                        substeps: s,
                        iterations: i,
                        result,
                    });
                    pb.inc(1);
                }
            }
        }
        results.push(SceneResult {
            name: name.clone(),
            size: (base.cloth.width, base.cloth.height),
            reference: (reference.per_frame, reference.max_strain),
            rows,
        });
    }
    pb.finish_and_clear();
    if let Some(why) = &backend.fallback {
        device = format!("{device} ({why})");
    }

    let mut csv = String::from(
        "scene,width,height,solver,substeps,iterations,frames,ms_per_frame,max_strain,rms_error_m,\
         max_error_m,status\n",
    );
    for r in &results {
        for row in &r.rows {
            let head = format!(
                "{},{},{},{},{},{},{}",
                r.name,
                r.size.0,
                r.size.1,
                method_name(row.method),
                row.substeps,
                row.iterations,
                a.frames
            );
            match &row.result {
                Ok(Measured {
                    per_frame: t,
                    strain,
                    rms,
                    max,
                }) => {
                    let _ = writeln!(csv, "{head},{:.6},{strain:e},{rms:e},{max:e},ok", t * 1e3);
                }
                Err(e) => {
                    let _ = writeln!(csv, "{head},,,,,\"{}\"", e.replace('"', "'"));
                }
            }
        }
    }
    let overwrite = Overwrite::forced(a.force);
    fsutil::write_atomic(&a.out.join("sweep.csv"), csv.as_bytes(), overwrite)?;

    let (rs, ri) = a.reference;
    let dt = scenes.first().map_or(1.0 / 60.0, |(_, s)| s.solver.dt);
    let mut md = String::from("# Cloth: run time against error\n\n");
    let _ = writeln!(
        md,
        "Device: {device}. {} frames per run ({:.2} s simulated). **Time**: wall time per \
         frame (the median over batches of {BATCH} frames; sleeping is off). **Strain**: the \
         largest stretch (length - rest) / rest of any constraint at the last frame. **Error**: \
         distance of each particle at the last frame from the reference run ({rs} substeps x \
         {ri} iterations, coloured Gauss-Seidel), RMS and largest, in metres. **Front**: on the \
         Pareto front of time against that measure (no run is both faster and better).\n",
        a.frames,
        a.frames as f64 * dt
    );
    for r in &results {
        let ok: Vec<(usize, Measured)> = (r.rows.iter().enumerate())
            .filter_map(|(k, row)| row.result.as_ref().ok().map(|v| (k, *v)))
            .collect();
        let by = |f: &dyn Fn(&Measured) -> f64| -> Vec<usize> {
            let pts: Vec<(f64, f64)> = ok.iter().map(|(_, v)| (v.per_frame, f(v))).collect();
            pareto_front(&pts).into_iter().map(|i| ok[i].0).collect()
        };
        let front_err = by(&|v| v.rms);
        let front_strain = by(&|v| v.strain as f64);
        let _ = writeln!(
            md,
            "## {} ({}x{})\n\nReference {rs}x{ri} colored: {:.3} ms/frame, max strain {:.4}.\n",
            r.name,
            r.size.0,
            r.size.1,
            r.reference.0 * 1e3,
            r.reference.1
        );
        md.push_str(
            "| solver | substeps | iterations | ms/frame | max strain | RMS error (m) | max error (m) | front |\n\
             |---|---:|---:|---:|---:|---:|---:|---|\n",
        );
        for (k, row) in r.rows.iter().enumerate() {
            let head = format!(
                "| {} | {} | {} ",
                method_name(row.method),
                row.substeps,
                row.iterations
            );
            match &row.result {
                Ok(Measured {
                    per_frame: t,
                    strain,
                    rms,
                    max,
                }) => {
                    let front: Vec<&str> = [
                        (front_err.contains(&k), "error"),
                        (front_strain.contains(&k), "strain"),
                    ]
                    .iter()
                    .filter(|(on, _)| *on)
                    .map(|(_, n)| *n)
                    .collect();
                    let _ = writeln!(
                        md,
                        "{head}| {:.3} | {strain:.4} | {rms:.2e} | {max:.2e} | {} |",
                        t * 1e3,
                        front.join(", ")
                    );
                }
                Err(e) => {
                    let _ = writeln!(md, "{head}| - | - | - | - | {} |", e.replace('|', "/"));
                }
            }
        }
        let title = format!("{} {}x{}, {} frames", r.name, r.size.0, r.size.1, a.frames);
        let points = |f: &dyn Fn(&Measured) -> f64| -> Vec<Point> {
            ok.iter()
                .map(|(k, v)| {
                    let row = &r.rows[*k];
                    Point {
                        series: method_name(row.method).into(),
                        label: format!("{}x{}", row.substeps, row.iterations),
                        time: v.per_frame,
                        error: f(v),
                    }
                })
                .collect()
        };
        let err_svg = format!("sweep_{}_error.svg", r.name);
        let strain_svg = format!("sweep_{}_strain.svg", r.name);
        error_vs_time(
            &a.out.join(&err_svg),
            &format!("{title}: RMS error against {rs}x{ri} colored"),
            "RMS position error at the end (m)",
            &points(&|v| v.rms),
            overwrite,
        )?;
        error_vs_time(
            &a.out.join(&strain_svg),
            &format!("{title}: maximum strain at the end"),
            "max strain",
            &points(&|v| v.strain as f64),
            overwrite,
        )?;
        let _ = writeln!(
            md,
            "\nPlots (labels: substeps x iterations): [error]({err_svg}), [strain]({strain_svg}).\n"
        );
    }
    fsutil::write_atomic(&a.out.join("sweep.md"), md.as_bytes(), overwrite)?;
    let total: usize = results.iter().map(|r| r.rows.len()).sum();
    let failed: usize = results
        .iter()
        .flat_map(|r| &r.rows)
        .filter(|r| r.result.is_err())
        .count();
    println!(
        "{total} runs ({failed} failed) and {} references on {device} in {:.1} s -> {}",
        results.len(),
        started.elapsed().as_secs_f64(),
        a.out.join("sweep.md").display()
    );
    Ok(())
}

/// Keeps the first of repeated values, in order.
fn dedup<T: PartialEq>(v: Vec<T>) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len());
    for x in v {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_error_is_rms_and_max_distance() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let b = [[0.0, 3.0, 4.0], [1.0, 0.0, 0.0]];
        let (rms, max) = position_error(&a, &b);
        assert!((rms - (25.0f64 / 2.0).sqrt()).abs() < 1e-12 && max == 5.0);
    }

    #[test]
    fn references_and_slugs_parse() {
        assert_eq!(parse_reference("64x4"), Ok((64, 4)));
        assert!(parse_reference("0x4").is_err() && parse_reference("64").is_err());
        assert_eq!(slug("my scene/1"), "my_scene_1");
        assert_eq!(dedup(vec![2, 1, 2, 3, 1]), vec![2, 1, 3]);
    }
}
