//! One job of a batch, run into its own folder: `job.json` (what it is) first, then its mesh
//! frames, `stats.csv` and `scene.toml`, and `summary.json` (what came of it) last, so that a
//! folder with a `summary.json` holds a finished job.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::ValueEnum;
use cloth::usd::UsdAnimation;
use cloth::{FrameMetrics, Mesh, Scene, StatsWriter};
use gpgpu_core::fsutil::{self, Overwrite};
use rayon::prelude::*;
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

/// A job's folder while it runs: its stats file, its record so far and what it has written.
/// The lone runner and the batched one ([`run_worlds`]) feed it the same way, so that a job's
/// folder is the same whichever ran it.
struct Open {
    dir: PathBuf,
    outputs: Outputs,
    /// The run as one USD file, with `format = "usd"` ([`Open::begin`]).
    usd: Option<UsdAnimation>,
    limit: Option<f32>,
    started: Instant,
    stats: StatsWriter,
    rec: Record,
    stepping: Duration,
    failure: Option<Failure>,
    last_written: Option<u64>,
}

impl Open {
    /// Writes `job.json`, clears frames an unfinished earlier run left, writes `scene.toml` and
    /// opens `stats.csv`, replacing what an earlier run of the same job left.
    fn start(job: &Job, scene: &Scene, dir: &Path, started: Instant) -> CliResult<Open> {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let json = serde_json::to_vec_pretty(job).map_err(|e| e.to_string())?;
        write(dir, JOB, &json)?;
        remove_old_frames(dir)?;
        write(dir, "scene.toml", scene.to_toml()?.as_bytes())?;
        let rec = Record {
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
        Ok(Open {
            dir: dir.to_path_buf(),
            outputs: outputs(job)?,
            usd: None,
            limit: scene.constraints.stretch_limit,
            started,
            stats: StatsWriter::create(dir.join("stats.csv"), Overwrite::Replace)?,
            rec,
            stepping: Duration::ZERO,
            failure: None,
            last_written: None,
        })
    }

    /// The cloth at its start, once it is built: the USD file's first sample.
    fn begin(&mut self, scene: &Scene, cloth: &cloth::Cloth) -> Result<(), Failure> {
        self.usd = self.outputs.usd(scene, cloth).map_err(|e| other(&e))?;
        Ok(())
    }

    /// Takes in the metrics of frames just stepped.
    fn absorb(&mut self, metrics: &[FrameMetrics]) -> Result<(), Failure> {
        let rec = &mut self.rec;
        for m in metrics {
            self.stats.push(m).map_err(|e| other(&e))?;
            if m.max_strain() > rec.max_strain || rec.frames_run == 0 {
                rec.max_strain = m.max_strain();
                rec.max_strain_frame = m.frame;
            }
            rec.max_penetration = rec.max_penetration.max(m.max_penetration);
            if self.limit.is_some_and(|l| m.over_stretch_limit(l)) {
                rec.frames_over_limit += 1;
            }
            rec.final_strain = m.max_strain();
            rec.kinetic_energy = m.kinetic_energy;
            rec.frames_run = m.frame;
        }
        Ok(())
    }

    /// Records the error that stopped the run.
    fn fail(&mut self, e: cloth::Error) {
        self.failure = Some(match e {
            cloth::Error::NonFinite { .. } => Failure::NonFinite(e.to_string()),
            e => Failure::Other(e.to_string()),
        });
    }

    /// Writes the mesh of frame `f`.
    fn write_frame(&mut self, f: u64, cloth: &cloth::Cloth) -> Result<(), Failure> {
        let mesh = Mesh::from_cloth(cloth);
        self.outputs
            .frame(&self.dir, f, &mesh, self.usd.as_mut(), Overwrite::Replace)
            .map_err(|e| other(&e))?;
        self.last_written = Some(f);
        Ok(())
    }

    /// The end of the run at frame `frames_run`, `cloth` its last good state: that state as a
    /// frame too where the run stopped early.
    fn end(&mut self, frames_run: u64, cloth: Option<&cloth::Cloth>) -> Result<(), Failure> {
        self.rec.frames_run = frames_run;
        if frames_run > 0 {
            self.rec.ms_per_frame = self.stepping.as_secs_f64() * 1e3 / frames_run as f64;
        }
        if self.last_written != Some(frames_run)
            && let Some(c) = cloth
        {
            self.write_frame(frames_run, c)?;
        }
        Outputs::finish(self.usd.as_ref(), &self.dir, Overwrite::Replace).map_err(|e| other(&e))?;
        match self.failure.take() {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }

    /// Closes `stats.csv`, takes in how the run ended and writes `summary.json`.
    fn finish(mut self, outcome: Result<(), Failure>) -> CliResult<Record> {
        self.stats.finish()?;
        if let Err(e) = outcome {
            self.rec.status = Status::Failed;
            self.rec.nan = matches!(e, Failure::NonFinite(_));
            self.rec.error = Some(e.to_string());
        }
        self.rec.wall_s = self.started.elapsed().as_secs_f64();
        let json = serde_json::to_vec_pretty(&self.rec).map_err(|e| e.to_string())?;
        write(&self.dir, SUMMARY, &json)?;
        Ok(self.rec)
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> CliResult {
    let p = dir.join(name);
    fsutil::write_atomic(&p, bytes, Overwrite::Replace)
        .map_err(|e| format!("{}: cannot write: {e}", p.display()).into())
}

/// Runs `job` (its scene already built) into `dir`, replacing what an unfinished earlier run of
/// the same job left there. Errors of the run itself are in the record; only a folder that
/// cannot be written is an `Err`.
pub fn run(backend: &Backend, job: &Job, scene: &Scene, dir: &Path) -> CliResult<Record> {
    let mut open = Open::start(job, scene, dir, Instant::now())?;
    let outcome = simulate(backend, job, scene, &mut open);
    open.finish(outcome)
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

fn other(e: &dyn std::fmt::Display) -> Failure {
    Failure::Other(e.to_string())
}

/// The frame the stepping from frame `f` stops at: the next written frame, at most
/// [`MAX_BATCH`] on.
fn next_stop(job: &Job, f: u64) -> u64 {
    ((f / job.every + 1) * job.every)
        .min(f + MAX_BATCH)
        .min(job.frames)
}

fn simulate(backend: &Backend, job: &Job, scene: &Scene, open: &mut Open) -> Result<(), Failure> {
    let mut solver = backend.solver(scene).map_err(|e| other(&e))?;
    open.rec.device = solver.device();
    let cloth0 = solver.sync().map_err(|e| other(&e))?;
    open.rec.particles = cloth0.particles().len() as u64;
    open.begin(scene, cloth0)?;
    let mut batch: Vec<FrameMetrics> = Vec::new();
    while solver.frame() < job.frames {
        let f = solver.frame();
        let next = next_stop(job, f);
        batch.clear();
        let t = Instant::now();
        let r = solver.step_frames((next - f) as u32, &mut batch);
        open.stepping += t.elapsed();
        open.absorb(&batch)?;
        if let Err(e) = r {
            open.fail(e);
            break;
        }
        let f = solver.frame();
        if f % job.every == 0 || f == job.frames {
            open.write_frame(f, solver.sync().map_err(|e| other(&e))?)?;
        }
    }
    let frames = solver.frame();
    let last = solver.sync().ok();
    open.end(frames, last)
}

/// Runs `jobs` (compatible: one [`cloth::worlds::batch_key`], the same frames and `every`) as
/// worlds of one batch on `gpu`, each into its folder as [`run`] would write it. A world that
/// fails stops alone; only a folder that cannot be written is an `Err`. The folders are
/// written in parallel (thousands of small files, each synced to disk).
pub fn run_worlds(
    gpu: &gpgpu_core::Gpu,
    jobs: &[(&Job, Scene, PathBuf)],
) -> CliResult<Vec<Record>> {
    let started = Instant::now();
    // CLI errors are not Send: they cross the threads as text.
    let mut open = jobs
        .par_iter()
        .map(|(job, scene, dir)| Open::start(job, scene, dir, started).map_err(|e| e.to_string()))
        .collect::<Result<Vec<Open>, String>>()?;
    let outcome = simulate_worlds(gpu, jobs, &mut open);
    Ok(open
        .into_par_iter()
        .zip(outcome)
        .map(|(o, r)| o.finish(r).map_err(|e| e.to_string()))
        .collect::<Result<Vec<Record>, String>>()?)
}

fn simulate_worlds(
    gpu: &gpgpu_core::Gpu,
    jobs: &[(&Job, Scene, PathBuf)],
    open: &mut [Open],
) -> Vec<Result<(), Failure>> {
    let fail_all = |e: &dyn std::fmt::Display| (0..jobs.len()).map(|_| Err(other(e))).collect();
    let cloths = match jobs
        .par_iter()
        .map(|(_, scene, _)| cloth::Cloth::build(scene))
        .collect::<cloth::Result<Vec<_>>>()
    {
        Ok(c) => c,
        Err(e) => return fail_all(&e),
    };
    for ((o, c), (_, scene, _)) in open.iter_mut().zip(&cloths).zip(jobs) {
        o.rec.particles = c.particles().len() as u64;
        if let Err(e) = o.begin(scene, c) {
            return fail_all(&e);
        }
    }
    let mut worlds = match cloth::GpuWorlds::new(gpu, cloths) {
        Ok(w) => w,
        Err(e) => return fail_all(&e),
    };
    let device = worlds.device();
    for o in open.iter_mut() {
        o.rec.device = device.clone();
    }
    let mut done: Vec<Option<Result<(), Failure>>> = (0..jobs.len()).map(|_| None).collect();
    let job = jobs[0].0;
    let mut f = 0;
    while f < job.frames && done.iter().any(Option::is_none) {
        let next = next_stop(job, f);
        let t = Instant::now();
        let stepped = worlds.step_frames((next - f) as u32);
        let took = t.elapsed();
        f = next;
        let writes = f % job.every == 0 || f == job.frames;
        let steps = match stepped.and_then(|s| {
            if writes || s.iter().any(|w| w.error.is_some()) {
                worlds.sync_all()?;
            }
            Ok(s)
        }) {
            Ok(s) => s,
            Err(e) => {
                for d in done.iter_mut().filter(|d| d.is_none()) {
                    *d = Some(Err(other(&e)));
                }
                break;
            }
        };
        let worlds = &worlds;
        open.par_iter_mut()
            .zip(steps)
            .zip(done.par_iter_mut())
            .enumerate()
            .for_each(|(w, ((o, step), d))| {
                if d.is_some() {
                    return;
                }
                o.stepping += took;
                let mut r = o.absorb(&step.metrics);
                if r.is_ok() {
                    if let Some(e) = step.error {
                        o.fail(e);
                        *d = Some(o.end(worlds.frame(w), Some(worlds.cloth(w))));
                        return;
                    }
                    if writes {
                        r = o.write_frame(f, worlds.cloth(w));
                    }
                }
                if r.is_err() {
                    *d = Some(r);
                }
            });
    }
    let synced = worlds.sync_all();
    let worlds = &worlds;
    open.par_iter_mut()
        .zip(done)
        .enumerate()
        .map(|(w, (o, d))| match d {
            Some(r) => r,
            None => {
                let c = synced.as_ref().ok().map(|_| worlds.cloth(w));
                o.end(worlds.frame(w), c)
            }
        })
        .collect()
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
