//! The self-collision part of `gpgpu cloth sweep`: for each scene that turns self-collision
//! on, its settings (thickness, rebuild interval, passes) against the two errors the invariant
//! and the stretch limit give, intersecting triangle pairs and strain.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use cloth::{Scene, Solver};
use gpgpu::plot::{Point, error_vs_time};
use gpgpu_core::fsutil::Overwrite;

use super::backend::Backend;
use crate::cli::error::CliResult;

/// The self-collision settings a sweep tries.
pub struct Grid {
    /// Thickness as multiples of the scene's reach (above 1).
    pub thickness: Vec<f32>,
    pub rebuild: Vec<u32>,
    pub iterations: Vec<u32>,
}

impl Grid {
    /// Runs per self-collision scene.
    pub fn runs(&self) -> usize {
        self.thickness.len() * self.rebuild.len() * self.iterations.len()
    }

    /// Refuses a thickness the scenes would refuse, before anything runs.
    pub fn check(&self) -> CliResult {
        if let Some(t) = self
            .thickness
            .iter()
            .find(|t| !(t.is_finite() && **t > 1.0))
        {
            return Err(format!(
                "--self-thickness {t}: a thickness is a multiple of the reach above 1 (see the \
                 README's self-collision section)"
            )
            .into());
        }
        Ok(())
    }
}

/// One run's measurements.
pub struct Measured {
    /// Thickness, m.
    pub h: f32,
    pub factor: f32,
    pub rebuild: u32,
    pub iterations: u32,
    /// Wall time per frame, s (median over 10-frame batches), or the failure.
    pub result: Result<Found, String>,
}

pub struct Found {
    pub per_frame: f64,
    /// The most intersecting pairs at a checked frame (every frame on the CPU twin, each
    /// batch's last on the GPU).
    pub intersections: u64,
    /// The largest strain over all frames.
    pub peak_strain: f32,
    /// The smallest distance between non-neighbours over the checked frames, m.
    pub min_distance: f64,
}

fn simulate(backend: &Backend, scene: &Scene, frames: u64) -> CliResult<Result<Found, String>> {
    let mut solver: Box<dyn Solver> = backend.solver(scene)?;
    let mut metrics = Vec::new();
    let mut samples = Vec::new();
    while solver.frame() < frames {
        let n = (frames - solver.frame()).min(10);
        let t = Instant::now();
        if let Err(e) = solver.step_frames(n as u32, &mut metrics) {
            return Ok(Err(e.to_string()));
        }
        samples.push(t.elapsed() / n as u32);
    }
    Ok(Ok(Found {
        per_frame: gpgpu_core::stats::median(&samples).as_secs_f64(),
        intersections: metrics
            .iter()
            .filter_map(|m| m.intersections)
            .max()
            .unwrap_or(0),
        peak_strain: metrics.iter().map(|m| m.max_strain()).fold(0.0, f32::max),
        min_distance: metrics
            .iter()
            .filter_map(|m| m.min_distance)
            .fold(f64::INFINITY, f64::min),
    }))
}

/// Every setting of `grid` on `base` (a scene with self-collision), `frames` frames each.
pub fn sweep(
    backend: &Backend,
    base: &Scene,
    grid: &Grid,
    frames: u64,
    mut progress: impl FnMut(&str),
) -> CliResult<Vec<Measured>> {
    let (Some(sc), Some(limit)) = (&base.self_collision, base.constraints.stretch_limit) else {
        return Ok(Vec::new());
    };
    let reach = base.cloth.contact_reach(limit);
    let mut out = Vec::new();
    for &factor in &grid.thickness {
        for &rebuild in &grid.rebuild {
            for &iterations in &grid.iterations {
                let mut s = base.clone();
                let h = factor * reach;
                s.self_collision = Some(cloth::scene::SelfCollisionSpec {
                    thickness: Some(h),
                    rebuild,
                    iterations,
                    ..sc.clone()
                });
                progress(&format!(
                    "{factor}x reach, rebuild {rebuild}, {iterations} passes"
                ));
                let result = match s.validate() {
                    Ok(()) => simulate(backend, &s, frames)?,
                    Err(e) => Err(e.to_string()),
                };
                out.push(Measured {
                    h,
                    factor,
                    rebuild,
                    iterations,
                    result,
                });
            }
        }
    }
    Ok(out)
}

/// `selfcol.csv`'s header and rows.
pub fn csv(results: &[(String, Vec<Measured>)]) -> String {
    let mut s = String::from(
        "scene,thickness_m,thickness_reach,rebuild,iterations,ms_per_frame,intersections,\
         peak_strain,min_distance,error\n",
    );
    for (name, rows) in results {
        for r in rows {
            let head = format!("{name},{},{},{},{}", r.h, r.factor, r.rebuild, r.iterations);
            let _ = match &r.result {
                Ok(f) => writeln!(
                    s,
                    "{head},{:.4},{},{:e},{:e},",
                    f.per_frame * 1e3,
                    f.intersections,
                    f.peak_strain,
                    f.min_distance
                ),
                Err(e) => writeln!(s, "{head},,,,,\"{}\"", e.replace('"', "'")),
            };
        }
    }
    s
}

/// The markdown section and one plot per scene (peak strain against time; labels: thickness
/// factor x passes, series: rebuild interval).
pub fn report(
    out: &Path,
    results: &[(String, Vec<Measured>)],
    frames: u64,
    overwrite: Overwrite,
) -> CliResult<String> {
    let mut md = String::new();
    if results.is_empty() {
        return Ok(md);
    }
    let _ = writeln!(
        md,
        "# Self-collision: run time against intersections and strain\n\n\
         Each scene with self-collision, at its own solver settings, {frames} frames per run: \
         the thickness (as a multiple of the reach, the distance within which two particles \
         of intersecting triangles lie), the substeps between broadphase rebuilds and the \
         push-out passes per substep. **Intersections**: the most intersecting triangle pairs \
         at a checked frame (every frame on the CPU twin, each 10-frame batch's last on the \
         GPU); **peak strain**: the largest over all frames; **closest**: the smallest \
         distance between non-neighbours (m).\n"
    );
    for (name, rows) in results {
        let _ = writeln!(
            md,
            "## {name}\n\n| thickness (m) | x reach | rebuild | passes | ms/frame | \
             intersections | peak strain | closest (m) |\n|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        let mut points = Vec::new();
        for r in rows {
            let head = format!(
                "| {:.4} | {} | {} | {} ",
                r.h, r.factor, r.rebuild, r.iterations
            );
            match &r.result {
                Ok(f) => {
                    let _ = writeln!(
                        md,
                        "{head}| {:.3} | {} | {:.4} | {:.4} |",
                        f.per_frame * 1e3,
                        f.intersections,
                        f.peak_strain,
                        f.min_distance
                    );
                    points.push(Point {
                        series: format!("rebuild {}", r.rebuild),
                        label: format!("{}x{}", r.factor, r.iterations),
                        time: f.per_frame,
                        error: f.peak_strain as f64,
                    });
                }
                Err(e) => {
                    let _ = writeln!(md, "{head}| - | - | - | {} |", e.replace('|', "/"));
                }
            }
        }
        let svg = format!("selfcol_{name}_strain.svg");
        error_vs_time(
            &out.join(&svg),
            &format!("{name}: self-collision settings, {frames} frames"),
            "peak strain",
            &points,
            overwrite,
        )?;
        let _ = writeln!(
            md,
            "\nPeak strain against time (labels: thickness factor x passes): [plot]({svg}).\n"
        );
    }
    Ok(md)
}
