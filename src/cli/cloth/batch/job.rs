//! One job of a batch, run into its own folder: `job.json` (what it is) first, then its mesh
//! frames, `stats.csv` and `scene.toml`, and `summary.json` (what came of it) last, so that a
//! folder with a `summary.json` holds a finished job.

use std::path::Path;
use std::time::Instant;

use clap::ValueEnum;
use cloth::{FrameMetrics, Mesh, Scene, StatsWriter};
use gpgpu_core::fsutil::{self, Overwrite};
use serde::{Deserialize, Serialize};

use super::manifest::Job;
use crate::cli::cloth::backend::Backend;
use crate::cli::cloth::run::{FormatArg, Outputs, remove_old_frames};
use crate::cli::error::CliResult;

/// The file of a job's folder that says it finished.
pub const SUMMARY: &str = "summary.json";
/// The file of a job's folder that says what it runs.
pub const JOB: &str = "job.json";

/// How a job ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every frame ran.
    Done,
    /// It stopped early: a non-finite state, or an error.
    Failed,
}

/// What a job's `summary.json` holds, and a row of `summary.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Record {
    pub job: Job,
    pub status: Status,
    /// The state became non-finite (the run stopped at the last good frame).
    pub nan: bool,
    pub error: Option<String>,
    pub device: String,
    /// Particles in use at the start (every sheet's).
    pub particles: u64,
    /// Frames completed, of `job.frames`.
    pub frames_run: u64,
    /// Wall time of the job, s, and of its stepping per frame, ms.
    pub wall_s: f64,
    pub ms_per_frame: f64,
    pub max_strain: f32,
    pub max_strain_frame: u64,
    pub final_strain: f32,
    /// Frames that ended over the scene's stretch limit (0 without one).
    pub frames_over_limit: u64,
    /// Largest penetration of a collider over the run, m.
    pub max_penetration: f32,
    /// At the end, J.
    pub kinetic_energy: f64,
}

/// What the job writes of the cloth (the manifest has checked `format`).
fn outputs(job: &Job) -> CliResult<Outputs> {
    let f = FormatArg::from_str(&job.format, false)
        .map_err(|e| format!("job {}: format {:?}: {e}", job.name, job.format))?;
    Ok(Outputs::new(&[f]))
}

/// Frames per `step_frames` call at most: frames are written between calls.
const MAX_BATCH: u64 = 60;

/// Runs `job` (its scene already built) into `dir`, replacing what an unfinished earlier run of
/// the same job left there. Errors of the run itself are in the record; only a folder that
/// cannot be written is an `Err`.
pub fn run(backend: &Backend, job: &Job, scene: &Scene, dir: &Path) -> CliResult<Record> {
    let started = Instant::now();
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| -> CliResult {
        let p = dir.join(name);
        fsutil::write_atomic(&p, bytes, Overwrite::Replace)
            .map_err(|e| format!("{}: cannot write: {e}", p.display()).into())
    };
    let json = serde_json::to_vec_pretty(job).map_err(|e| e.to_string())?;
    write(JOB, &json)?;
    remove_old_frames(dir)?;
    write("scene.toml", scene.to_toml()?.as_bytes())?;
    let outputs = outputs(job)?;
    let mut rec = Record {
        job: job.clone(),
        status: Status::Done,
        nan: false,
        error: None,
        device: String::new(),
        particles: 0,
        frames_run: 0,
        wall_s: 0.0,
        ms_per_frame: 0.0,
        max_strain: 0.0,
        max_strain_frame: 0,
        final_strain: 0.0,
        frames_over_limit: 0,
        max_penetration: 0.0,
        kinetic_energy: 0.0,
    };
    let mut stats = StatsWriter::create(dir.join("stats.csv"), Overwrite::Replace)?;
    let outcome = simulate(backend, job, scene, dir, &outputs, &mut stats, &mut rec);
    stats.finish()?;
    if let Err(e) = outcome {
        rec.status = Status::Failed;
        rec.nan = matches!(e, Failure::NonFinite(_));
        rec.error = Some(e.to_string());
    }
    rec.wall_s = started.elapsed().as_secs_f64();
    let json = serde_json::to_vec_pretty(&rec).map_err(|e| e.to_string())?;
    write(SUMMARY, &json)?;
    Ok(rec)
}

enum Failure {
    NonFinite(String),
    Other(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::NonFinite(s) | Failure::Other(s) => f.write_str(s),
        }
    }
}

fn simulate(
    backend: &Backend,
    job: &Job,
    scene: &Scene,
    dir: &Path,
    outputs: &Outputs,
    stats: &mut StatsWriter,
    rec: &mut Record,
) -> Result<(), Failure> {
    let other = |e: &dyn std::fmt::Display| Failure::Other(e.to_string());
    let mut solver = backend.solver(scene).map_err(|e| other(&e))?;
    rec.device = solver.device();
    let cloth0 = solver.sync().map_err(|e| other(&e))?;
    rec.particles = cloth0.particles().len() as u64;
    let mut usd = outputs.usd(scene, cloth0).map_err(|e| other(&e))?;
    let limit = scene.constraints.stretch_limit;
    let mut batch: Vec<FrameMetrics> = Vec::new();
    let mut stepping = std::time::Duration::ZERO;
    let mut failure = None;
    let mut last_written = None;
    while solver.frame() < job.frames {
        let f = solver.frame();
        let next = ((f / job.every + 1) * job.every)
            .min(f + MAX_BATCH)
            .min(job.frames);
        batch.clear();
        let t = Instant::now();
        let r = solver.step_frames((next - f) as u32, &mut batch);
        stepping += t.elapsed();
        for m in &batch {
            stats.push(m).map_err(|e| other(&e))?;
            if m.max_strain() > rec.max_strain || rec.frames_run == 0 {
                rec.max_strain = m.max_strain();
                rec.max_strain_frame = m.frame;
            }
            rec.max_penetration = rec.max_penetration.max(m.max_penetration);
            if limit.is_some_and(|l| m.over_stretch_limit(l)) {
                rec.frames_over_limit += 1;
            }
            rec.final_strain = m.max_strain();
            rec.kinetic_energy = m.kinetic_energy;
            rec.frames_run = m.frame;
        }
        if let Err(e) = r {
            failure = Some(match e {
                cloth::Error::NonFinite { .. } => Failure::NonFinite(e.to_string()),
                e => Failure::Other(e.to_string()),
            });
            break;
        }
        let f = solver.frame();
        if f % job.every == 0 || f == job.frames {
            let mesh = Mesh::from_cloth(solver.sync().map_err(|e| other(&e))?);
            outputs
                .frame(dir, f, &mesh, usd.as_mut(), Overwrite::Replace)
                .map_err(|e| other(&e))?;
            last_written = Some(f);
        }
    }
    rec.frames_run = solver.frame();
    if rec.frames_run > 0 {
        rec.ms_per_frame = stepping.as_secs_f64() * 1e3 / rec.frames_run as f64;
    }
    // A run that stopped early keeps its last good state as a frame too.
    if last_written != Some(rec.frames_run)
        && let Ok(c) = solver.sync()
    {
        let mesh = Mesh::from_cloth(c);
        outputs
            .frame(dir, rec.frames_run, &mesh, usd.as_mut(), Overwrite::Replace)
            .map_err(|e| other(&e))?;
    }
    Outputs::finish(usd.as_ref(), dir, Overwrite::Replace).map_err(|e| other(&e))?;
    match failure {
        Some(f) => Err(f),
        None => Ok(()),
    }
}

/// The record in a job folder, if the job finished there.
pub fn read_record(dir: &Path) -> CliResult<Option<Record>> {
    read_json(&dir.join(SUMMARY), "a job summary")
}

/// The job a folder was started for, if any.
pub fn read_job(dir: &Path) -> CliResult<Option<Job>> {
    read_json(&dir.join(JOB), "a job file")
}

/// The JSON file at `path` as a `T` (`what` names it in errors), or `None` where there is none.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> CliResult<Option<T>> {
    match std::fs::read(path) {
        Ok(bytes) => serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| format!("{}: not {what}: {e}", path.display()).into()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: cannot read: {e}", path.display()).into()),
    }
}
