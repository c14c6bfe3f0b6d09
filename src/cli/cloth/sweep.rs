//! `gpgpu cloth sweep`: run time against error over substeps x iterations x solver. Each
//! combination runs the same frames as a reference with many substeps, and is compared with it
//! by measures of two kinds. Particle by particle at the last frame (RMS and largest distance):
//! exact, but cloth is chaotic, so after a second or so of contact or wind every setting
//! differs from the reference by about as much, and these say little. And measures that chaos
//! leaves stable, because they do not ask where each particle went: the peak strain of the run,
//! the sag (the cloth's mean height at the last frame), the kinetic energy averaged over the
//! run, and the Hausdorff distance between the final shapes as point sets. Writes `sweep.md`,
//! `sweep.csv`, `sweep.json` and per scene one SVG plot of time against each measure, the
//! Pareto front marked.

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
use super::sweep_selfcol;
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
    /// Self-collision thickness to try, as multiples of the reach, comma-separated (scenes
    /// with self-collision only; their runs go to selfcol.csv and sweep.md).
    #[arg(long, value_delimiter = ',', default_values_t = [1.25f32, 2.0, 3.0])]
    self_thickness: Vec<f32>,
    /// Substeps between self-collision broadphase rebuilds to try, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 2, 4],
          value_parser = crate::cli::range::u32_in::<1, 100>)]
    self_rebuild: Vec<u32>,
    /// Self-collision passes per substep to try, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1u32, 2, 4],
          value_parser = crate::cli::range::u32_in::<1, 100>)]
    self_iterations: Vec<u32>,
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
    /// The largest strain at the last frame.
    max_strain: f32,
    /// The shape and motion of the run, compared with the reference's.
    summary: Summary,
    positions: Vec<[f64; 3]>,
    device: String,
}

/// What a run is compared by that chaos leaves stable.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Summary {
    /// The largest strain of any constraint over all frames.
    peak_strain: f64,
    /// The cloth's mean height at the last frame (m, along minus gravity): how far it sags.
    sag: f64,
    /// Kinetic energy averaged over the frames, J.
    mean_energy: f64,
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
    let positions = cloth.positions_world();
    let summary = Summary {
        peak_strain: metrics
            .iter()
            .map(|m| m.max_strain() as f64)
            .fold(0.0, f64::max),
        sag: mean_height(&positions, scene.physics.gravity),
        mean_energy: metrics.iter().map(|m| m.kinetic_energy).sum::<f64>()
            / metrics.len().max(1) as f64,
    };
    Ok(Ok(Outcome {
        per_frame: gpgpu_core::stats::median(&samples).as_secs_f64(),
        max_strain: metrics.last().map_or(0.0, |m| m.max_strain()),
        summary,
        positions,
        device,
    }))
}

/// The mean height of `points` along minus `gravity` (along world y where there is none), m.
fn mean_height(points: &[[f64; 3]], gravity: [f32; 3]) -> f64 {
    let g = gravity.map(f64::from);
    let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let up = if len > 0.0 {
        g.map(|c| -c / len)
    } else {
        [0.0, 1.0, 0.0]
    };
    let sum: f64 = points
        .iter()
        .map(|p| p[0] * up[0] + p[1] * up[1] + p[2] * up[2])
        .sum();
    sum / points.len().max(1) as f64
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

/// The symmetric Hausdorff distance between two point sets, m: the farthest any point of one
/// lies from the nearest point of the other. Which particle is where does not enter, only the
/// shape the particles make.
fn hausdorff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    directed_hausdorff(a, b).max(directed_hausdorff(b, a))
}

/// The farthest a point of `from` lies from its nearest point of `to`. The nearest point is
/// searched outward from `from`'s x in `to` sorted by x, until the x gap alone exceeds the best
/// distance so far (or the best falls under the farthest found, which it then cannot raise).
fn directed_hausdorff(from: &[[f64; 3]], to: &[[f64; 3]]) -> f64 {
    let d2 = |p: &[f64; 3], q: &[f64; 3]| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>();
    let mut sorted = to.to_vec();
    sorted.sort_by(|p, q| p[0].total_cmp(&q[0]));
    let mut worst = 0.0f64;
    for p in from {
        let i = sorted.partition_point(|q| q[0] < p[0]);
        let mut best = f64::INFINITY;
        for q in &sorted[i..] {
            if (q[0] - p[0]).powi(2) >= best || best <= worst {
                break;
            }
            best = best.min(d2(p, q));
        }
        for q in sorted[..i].iter().rev() {
            if (p[0] - q[0]).powi(2) >= best || best <= worst {
                break;
            }
            best = best.min(d2(p, q));
        }
        worst = worst.max(best);
    }
    worst.sqrt()
}

/// How a run's stable measures differ from the reference's: the peak strain's difference,
/// the sag's difference (m) and the mean kinetic energy's difference relative to the
/// reference's (absolute, in J, where the reference's is 0).
fn summary_error(run: &Summary, reference: &Summary) -> (f64, f64, f64) {
    let de = (run.mean_energy - reference.mean_energy).abs();
    (
        (run.peak_strain - reference.peak_strain).abs(),
        (run.sag - reference.sag).abs(),
        if reference.mean_energy > 0.0 {
            de / reference.mean_energy
        } else {
            de
        },
    )
}

/// The measures of one run that finished.
#[derive(Clone, Copy)]
struct Measured {
    /// s.
    per_frame: f64,
    /// At the last frame.
    strain: f32,
    /// m.
    rms: f64,
    /// m.
    max: f64,
    /// The run's own stable measures.
    summary: Summary,
    /// |peak strain - the reference's|.
    strain_err: f64,
    /// |sag - the reference's|, m.
    sag_err: f64,
    /// |mean kinetic energy - the reference's| / the reference's.
    energy_err: f64,
    /// Hausdorff distance of the final shapes, m.
    hausdorff: f64,
}

impl Measured {
    /// A run's measures against the reference's.
    fn of(o: &Outcome, reference: &Outcome) -> Self {
        let (rms, max) = position_error(&o.positions, &reference.positions);
        let (strain_err, sag_err, energy_err) = summary_error(&o.summary, &reference.summary);
        Measured {
            per_frame: o.per_frame,
            strain: o.max_strain,
            rms,
            max,
            summary: o.summary,
            strain_err,
            sag_err,
            energy_err,
            hausdorff: hausdorff(&o.positions, &reference.positions),
        }
    }
}

/// The measures plotted against time, each with its Pareto front: (key, file suffix, what it
/// is, its axis label).
type Measure = (
    &'static str,
    &'static str,
    &'static str,
    &'static str,
    fn(&Measured) -> f64,
);

const MEASURES: [Measure; 6] = [
    (
        "rms",
        "error",
        "RMS position error",
        "RMS position error at the end (m)",
        |v| v.rms,
    ),
    (
        "strain",
        "strain",
        "maximum strain at the end",
        "max strain",
        |v| v.strain as f64,
    ),
    (
        "hausdorff",
        "hausdorff",
        "Hausdorff distance of the final shape",
        "Hausdorff distance at the end (m)",
        |v| v.hausdorff,
    ),
    (
        "sag",
        "sag",
        "sag error",
        "|mean height - reference's| at the end (m)",
        |v| v.sag_err,
    ),
    (
        "energy",
        "energy",
        "error of the time-averaged kinetic energy",
        "|mean kinetic energy - reference's| / reference's",
        |v| v.energy_err,
    ),
    (
        "peak strain",
        "peak_strain",
        "error of the peak strain",
        "|peak strain - reference's|",
        |v| v.strain_err,
    ),
];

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
    /// Time per frame (s), strain at the end, and the stable measures of the reference.
    reference: (f64, f32, Summary),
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

    let grid = sweep_selfcol::Grid {
        thickness: dedup(a.self_thickness.clone()),
        rebuild: dedup(a.self_rebuild.clone()),
        iterations: dedup(a.self_iterations.clone()),
    };
    grid.check()?;
    let self_scenes = scenes
        .iter()
        .filter(|(_, s)| s.self_collision.is_some())
        .count();

    let backend = Backend::new(a.cpu)?;
    let runs = scenes.len() * (1 + methods.len() * substeps.len() * iterations.len())
        + self_scenes * grid.runs();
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
                        Ok(o) => Ok(Measured::of(&o, &reference)),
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
            reference: (reference.per_frame, reference.max_strain, reference.summary),
            rows,
        });
    }
    let mut self_results = Vec::new();
    for (name, base) in scenes.iter().filter(|(_, s)| s.self_collision.is_some()) {
        let rows = sweep_selfcol::sweep(&backend, base, &grid, a.frames, |what| {
            pb.set_message(format!("{name} self-collision {what}"));
            pb.inc(1);
        })?;
        self_results.push((name.clone(), rows));
    }
    pb.finish_and_clear();
    if let Some(why) = &backend.fallback {
        device = format!("{device} ({why})");
    }

    let overwrite = Overwrite::forced(a.force);
    let (rs, ri) = a.reference;
    fsutil::write_atomic(
        &a.out.join("sweep.csv"),
        csv(&results, a.frames).as_bytes(),
        overwrite,
    )?;
    let json = serde_json::to_string_pretty(&json(&results, a.frames, a.reference, &device))?;
    fsutil::write_atomic(&a.out.join("sweep.json"), json.as_bytes(), overwrite)?;

    let dt = scenes.first().map_or(1.0 / 60.0, |(_, s)| s.solver.dt);
    let mut md = String::from("# Cloth: run time against error\n\n");
    let _ = writeln!(
        md,
        "Device: {device}. {} frames per run ({:.2} s simulated), each against a reference run \
         of {rs} substeps x {ri} iterations (coloured Gauss-Seidel). **Time**: wall time per \
         frame (the median over batches of {BATCH} frames; sleeping is off). **Strain**: the \
         largest stretch (length - rest) / rest of any constraint at the last frame.\n\n\
         Particle by particle, at the last frame: **RMS** and **max**, the RMS and largest \
         distance of each particle from itself in the reference (m). Cloth in contact or wind \
         is chaotic: rounding alone sends runs apart within a second or so, so these end up \
         about equal for every setting.\n\n\
         Stable under chaos, because they do not follow single particles: **Hausdorff**, the \
         farthest any particle of one final shape lies from the other shape (m; symmetric, over \
         the particle positions); **sag**, the difference of the mean height of the cloth at \
         the last frame (m); **energy**, the difference of the kinetic energy averaged over \
         the frames, relative to the reference's; **peak strain**, the difference of the \
         largest strain over all frames. **Front**: the measures on whose Pareto front of time \
         against that measure the run lies (no run is both faster and better).\n",
        a.frames,
        a.frames as f64 * dt
    );
    for r in &results {
        let ok: Vec<(usize, Measured)> = (r.rows.iter().enumerate())
            .filter_map(|(k, row)| row.result.as_ref().ok().map(|v| (k, *v)))
            .collect();
        let fronts: Vec<Vec<usize>> = MEASURES
            .iter()
            .map(|m| {
                let pts: Vec<(f64, f64)> =
                    ok.iter().map(|(_, v)| (v.per_frame, (m.4)(v))).collect();
                pareto_front(&pts).into_iter().map(|i| ok[i].0).collect()
            })
            .collect();
        let (rt, rstrain, rsum) = r.reference;
        let _ = writeln!(
            md,
            "## {} ({}x{})\n\nReference {rs}x{ri} colored: {:.3} ms/frame, max strain {:.4} at \
             the end and {:.4} at its peak, mean height {:.4} m at the end, mean kinetic energy \
             {:.4e} J.\n",
            r.name,
            r.size.0,
            r.size.1,
            rt * 1e3,
            rstrain,
            rsum.peak_strain,
            rsum.sag,
            rsum.mean_energy
        );
        md.push_str(
            "| solver | substeps | iterations | ms/frame | max strain | RMS (m) | max (m) | \
             Hausdorff (m) | sag (m) | energy | peak strain | front |\n\
             |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
        );
        for (k, row) in r.rows.iter().enumerate() {
            let head = format!(
                "| {} | {} | {} ",
                method_name(row.method),
                row.substeps,
                row.iterations
            );
            match &row.result {
                Ok(v) => {
                    let front: Vec<&str> = MEASURES
                        .iter()
                        .zip(&fronts)
                        .filter(|(_, f)| f.contains(&k))
                        .map(|(m, _)| m.0)
                        .collect();
                    let _ = writeln!(
                        md,
                        "{head}| {:.3} | {:.4} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | \
                         {:.2e} | {} |",
                        v.per_frame * 1e3,
                        v.strain,
                        v.rms,
                        v.max,
                        v.hausdorff,
                        v.sag_err,
                        v.energy_err,
                        v.strain_err,
                        front.join(", ")
                    );
                }
                Err(e) => {
                    let _ = writeln!(
                        md,
                        "{head}| - | - | - | - | - | - | - | - | {} |",
                        e.replace('|', "/")
                    );
                }
            }
        }
        let title = format!("{} {}x{}, {} frames", r.name, r.size.0, r.size.1, a.frames);
        let points = |f: fn(&Measured) -> f64| -> Vec<Point> {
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
        let mut links = Vec::new();
        for (key, suffix, what, axis, f) in MEASURES {
            let svg = format!("sweep_{}_{suffix}.svg", r.name);
            let against = if key == "strain" {
                String::new()
            } else {
                format!(" against {rs}x{ri} colored")
            };
            error_vs_time(
                &a.out.join(&svg),
                &format!("{title}: {what}{against}"),
                axis,
                &points(f),
                overwrite,
            )?;
            links.push(format!("[{key}]({svg})"));
        }
        let _ = writeln!(
            md,
            "\nPlots of time against each (labels: substeps x iterations): {}.\n",
            links.join(", ")
        );
    }
    if !self_results.is_empty() {
        fsutil::write_atomic(
            &a.out.join("selfcol.csv"),
            sweep_selfcol::csv(&self_results).as_bytes(),
            overwrite,
        )?;
        md.push_str(&sweep_selfcol::report(
            &a.out,
            &self_results,
            a.frames,
            overwrite,
        )?);
    }
    fsutil::write_atomic(&a.out.join("sweep.md"), md.as_bytes(), overwrite)?;
    let total: usize = results.iter().map(|r| r.rows.len()).sum();
    let failed: usize = results
        .iter()
        .flat_map(|r| &r.rows)
        .filter(|r| r.result.is_err())
        .count();
    let self_runs: usize = self_results.iter().map(|(_, r)| r.len()).sum();
    let self_note = if self_runs > 0 {
        format!(", {self_runs} self-collision runs")
    } else {
        String::new()
    };
    println!(
        "{total} runs ({failed} failed){self_note} and {} references on {device} in {:.1} s -> {}",
        results.len(),
        started.elapsed().as_secs_f64(),
        a.out.join("sweep.md").display()
    );
    Ok(())
}

/// `sweep.csv`: a row per run, every measure in a column of its own.
fn csv(results: &[SceneResult], frames: u64) -> String {
    let mut csv = String::from(
        "scene,width,height,solver,substeps,iterations,frames,ms_per_frame,max_strain,rms_error_m,\
         max_error_m,hausdorff_m,sag_error_m,energy_error_rel,peak_strain_error,peak_strain,\
         mean_height_m,mean_kinetic_energy_j,status\n",
    );
    for r in results {
        for row in &r.rows {
            let head = format!(
                "{},{},{},{},{},{},{frames}",
                r.name,
                r.size.0,
                r.size.1,
                method_name(row.method),
                row.substeps,
                row.iterations,
            );
            match &row.result {
                Ok(v) => {
                    let _ = writeln!(
                        csv,
                        "{head},{:.6},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},ok",
                        v.per_frame * 1e3,
                        v.strain,
                        v.rms,
                        v.max,
                        v.hausdorff,
                        v.sag_err,
                        v.energy_err,
                        v.strain_err,
                        v.summary.peak_strain,
                        v.summary.sag,
                        v.summary.mean_energy
                    );
                }
                Err(e) => {
                    let _ = writeln!(csv, "{head},,,,,,,,,,,,\"{}\"", e.replace('"', "'"));
                }
            }
        }
    }
    csv
}

/// `sweep.json`: the device, the reference and per scene its reference's measures and a row
/// per run.
fn json(
    results: &[SceneResult],
    frames: u64,
    reference: (u32, u32),
    device: &str,
) -> serde_json::Value {
    let scenes: Vec<serde_json::Value> = results
        .iter()
        .map(|r| {
            let (t, strain, sum) = r.reference;
            let rows: Vec<serde_json::Value> = r
                .rows
                .iter()
                .map(|row| {
                    let mut o = serde_json::json!({
                        "solver": method_name(row.method),
                        "substeps": row.substeps,
                        "iterations": row.iterations,
                    });
                    match &row.result {
                        Ok(v) => {
                            o["status"] = "ok".into();
                            o["ms_per_frame"] = (v.per_frame * 1e3).into();
                            o["max_strain"] = (v.strain as f64).into();
                            o["rms_error_m"] = v.rms.into();
                            o["max_error_m"] = v.max.into();
                            o["hausdorff_m"] = v.hausdorff.into();
                            o["sag_error_m"] = v.sag_err.into();
                            o["energy_error_rel"] = v.energy_err.into();
                            o["peak_strain_error"] = v.strain_err.into();
                            o["peak_strain"] = v.summary.peak_strain.into();
                            o["mean_height_m"] = v.summary.sag.into();
                            o["mean_kinetic_energy_j"] = v.summary.mean_energy.into();
                        }
                        Err(e) => o["status"] = e.clone().into(),
                    }
                    o
                })
                .collect();
            serde_json::json!({
                "scene": r.name,
                "width": r.size.0,
                "height": r.size.1,
                "reference": {
                    "ms_per_frame": t * 1e3,
                    "max_strain": strain as f64,
                    "peak_strain": sum.peak_strain,
                    "mean_height_m": sum.sag,
                    "mean_kinetic_energy_j": sum.mean_energy,
                },
                "runs": rows,
            })
        })
        .collect();
    serde_json::json!({
        "device": device,
        "frames": frames,
        "reference": { "substeps": reference.0, "iterations": reference.1, "solver": "colored" },
        "scenes": scenes,
    })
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
    fn hausdorff_is_the_farthest_nearest_distance_either_way() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        // The same shape with its points swapped: no distance, though every particle moved.
        let swapped = [a[1], a[0]];
        assert_eq!(hausdorff(&a, &swapped), 0.0);
        assert_eq!(position_error(&a, &swapped).1, 1.0);
        // One point far from the other set: symmetric, whichever set holds it.
        let b = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 3.0, 4.0]];
        assert_eq!(hausdorff(&a, &b), 5.0);
        assert_eq!(hausdorff(&b, &a), 5.0);
        assert_eq!(hausdorff(&a, &[]), 0.0);
        // The pruned search against brute force, on random clouds.
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [1, 2, 17, 300] {
            let a: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
            let b: Vec<[f64; 3]> = (0..n + 5).map(|_| [rnd(), rnd() * 2.0, rnd()]).collect();
            let brute = |f: &[[f64; 3]], t: &[[f64; 3]]| {
                f.iter()
                    .map(|p| {
                        t.iter()
                            .map(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>())
                            .fold(f64::INFINITY, f64::min)
                    })
                    .fold(0.0, f64::max)
                    .sqrt()
            };
            assert_eq!(hausdorff(&a, &b), brute(&a, &b).max(brute(&b, &a)), "{n}");
        }
    }

    #[test]
    fn the_reference_against_itself_has_no_error() {
        let positions = vec![[0.0, 1.0, 0.0], [0.5, 0.25, 0.1], [1.0, 1.0, 0.0]];
        let reference = Outcome {
            per_frame: 1e-3,
            max_strain: 0.05,
            summary: Summary {
                peak_strain: 0.08,
                sag: mean_height(&positions, [0.0, -9.81, 0.0]),
                mean_energy: 0.02,
            },
            positions,
            device: "test".into(),
        };
        let m = Measured::of(&reference, &reference);
        for (name, v) in [
            ("rms", m.rms),
            ("max", m.max),
            ("hausdorff", m.hausdorff),
            ("sag", m.sag_err),
            ("energy", m.energy_err),
            ("peak strain", m.strain_err),
        ] {
            assert_eq!(v, 0.0, "{name}");
        }
        // A run that sags 0.1 m lower with twice the energy and a higher peak strain.
        let mut lower = Outcome {
            positions: reference
                .positions
                .iter()
                .map(|p| [p[0], p[1] - 0.1, p[2]])
                .collect(),
            device: String::new(),
            ..reference
        };
        lower.summary.sag = mean_height(&lower.positions, [0.0, -9.81, 0.0]);
        lower.summary.mean_energy = 0.04;
        lower.summary.peak_strain = 0.1;
        let m = Measured::of(&lower, &reference);
        assert!((m.sag_err - 0.1).abs() < 1e-12 && (m.hausdorff - 0.1).abs() < 1e-12);
        assert!((m.energy_err - 1.0).abs() < 1e-12 && (m.strain_err - 0.02).abs() < 1e-12);
    }

    #[test]
    fn height_is_measured_against_gravity() {
        let p = [[1.0, 2.0, 3.0], [3.0, 4.0, 5.0]];
        assert_eq!(mean_height(&p, [0.0, -9.81, 0.0]), 3.0);
        assert_eq!(mean_height(&p, [0.0, 0.0, 2.0]), -4.0);
        assert_eq!(mean_height(&p, [0.0, 0.0, 0.0]), 3.0);
    }

    #[test]
    fn references_and_slugs_parse() {
        assert_eq!(parse_reference("64x4"), Ok((64, 4)));
        assert!(parse_reference("0x4").is_err() && parse_reference("64").is_err());
        assert_eq!(slug("my scene/1"), "my_scene_1");
        assert_eq!(dedup(vec![2, 1, 2, 3, 1]), vec![2, 1, 3]);
    }
}
