//! `gpgpu cloth batch MANIFEST --out DIR`: every job of a manifest (or of one shard of it), each
//! into its own folder of DIR, resumable; `gpgpu cloth batch collect DIR` merges the summaries.
//!
//! DIR holds `batch.json` (the manifest's jobs, all shards'), a folder per job ([`job`]) and
//! `summary.csv` ([`collect`]). A rerun skips the jobs whose folder holds a finished record of
//! the same job, and redoes unfinished ones; `--force` redoes them all.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Args, Subcommand, ValueEnum};
use gpgpu_core::fsutil::{self, Overwrite};

use super::backend::Backend;
use crate::cli::error::CliResult;
use crate::cli::progress;

pub mod collect;
pub mod group;
pub mod job;
pub mod manifest;
pub mod shard;

use collect::{BATCH, Batch};
use job::{Record, Status};
use manifest::Job;
use shard::Shard;

/// Arguments of `gpgpu cloth batch`: a run, or the `collect` subcommand.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct BatchArgs {
    #[command(subcommand)]
    sub: Option<BatchCmd>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand)]
enum BatchCmd {
    /// Write DIR/summary.csv from the jobs finished in DIR (by any shards).
    Collect(collect::CollectArgs),
}

/// Which adapters run the jobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Devices {
    /// The one adapter the layer picks (GPGPU_ADAPTER, WGPU_BACKEND).
    Default,
    /// Every adapter found, each taking the next job when it is free.
    All,
}

/// Arguments of a batch run.
#[derive(Args)]
struct RunArgs {
    /// The jobs: JSON lines (.jsonl, a job a line) or TOML (.toml, [[job]] and [[sweep]]).
    #[arg(value_name = "MANIFEST", required = true)]
    manifest: Option<PathBuf>,
    /// The batch folder: a folder per job, batch.json, summary.csv.
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Run only the K-th of N parts of the manifest (default: from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX when set, else all of it).
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Adapters to run on.
    #[arg(long, value_enum, default_value = "default", conflicts_with = "cpu")]
    devices: Devices,
    /// Run the CPU twin instead of the GPU solver (one job at a time).
    #[arg(long)]
    cpu: bool,
    /// Run the jobs one at a time, not as batched worlds.
    #[arg(long)]
    no_batch: bool,
    /// GPU memory a batch of worlds may take, MiB (batches of compatible jobs are cut to it).
    #[arg(long, value_name = "MIB", default_value_t = 1024)]
    batch_memory: u64,
    /// Redo every job of the shard, finished or not, and take DIR over from another manifest.
    #[arg(long)]
    force: bool,
    /// Redo the jobs that failed last time (the finished ones are still skipped).
    #[arg(long)]
    retry_failed: bool,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    /// A JSON line on stdout per finished job and one for the batch, instead of the text.
    #[arg(long)]
    json: bool,
}

/// Runs `gpgpu cloth batch` (or its collect).
pub fn run(a: BatchArgs) -> CliResult {
    match a.sub {
        Some(BatchCmd::Collect(c)) => collect::run(c),
        None => run_batch(a.run),
    }
}

fn run_batch(a: RunArgs) -> CliResult {
    let started = Instant::now();
    let manifest = a.manifest.clone().ok_or("MANIFEST is required")?;
    let out = a.out.clone().ok_or("--out DIR is required")?;
    let jobs = manifest::read(&manifest)?;
    let base = manifest::base_of(&manifest);
    let (shard, from) = match a.shard {
        Some(s) => (s, "--shard"),
        None => match Shard::from_env(|k| std::env::var(k).ok())? {
            Some(found) => found,
            None => (Shard::ALL, "all of the manifest"),
        },
    };
    let batch = prepare(&out, &jobs, a.force)?;

    // What this shard runs: every job of it, less those finished before (checked before any
    // job runs, so that a conflict is found at once, not hours in).
    let mut todo = Vec::new();
    let mut skipped = 0usize;
    for (i, j) in jobs.iter().enumerate() {
        if !shard.has(i) {
            continue;
        }
        let dir = out.join(j.folder());
        if !a.force {
            if let Some(old) = job::read_job(&dir)?
                && old != *j
            {
                return Err(format!(
                    "{}: was run for other parameters than job {:?} of {} has now; pass \
                     --force to redo it, or write the batch to another --out",
                    dir.display(),
                    j.name,
                    manifest.display()
                )
                .into());
            }
            if let Some(r) = job::read_record(&dir)?
                && r.job == *j
                && (r.status == Status::Done || !a.retry_failed)
            {
                skipped += 1;
                continue;
            }
        }
        todo.push(j);
    }
    let in_shard = todo.len() + skipped;
    if !a.json {
        eprintln!(
            "shard {shard} ({from}): {in_shard} of {} jobs; {skipped} already done, {} to run",
            jobs.len(),
            todo.len()
        );
    }

    let backends: Vec<Backend> = open_backends(a.cpu, a.devices)?;
    let pb = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        progress::bar(todo.len() as u64, "jobs")
    };
    let units = if a.cpu || a.no_batch {
        todo.iter().map(|&j| vec![j]).collect()
    } else {
        group::units(&todo, &base, &backends, a.batch_memory)?
    };
    if !a.json && !a.quiet {
        let batched: Vec<usize> = units.iter().map(Vec::len).filter(|&n| n > 1).collect();
        let alone = units.len() - batched.len();
        if !batched.is_empty() {
            eprintln!(
                "{} jobs in {} batches of worlds (largest {}), {alone} alone",
                batched.iter().sum::<usize>(),
                batched.len(),
                batched.iter().max().unwrap_or(&0)
            );
        }
    }
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Record>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let done = AtomicUsize::new(0);
    let report = |r: &Record| {
        let n = done.fetch_add(1, Ordering::SeqCst) + 1;
        let secs = started.elapsed().as_secs_f64();
        let rate = n as f64 / secs.max(1e-9);
        pb.inc(1);
        pb.set_message(format!("{rate:.2} jobs/s; {}", r.job.name));
        if a.json {
            let line = serde_json::json!({
                "event": "job",
                "name": r.job.name,
                "status": r.status,
                "nan": r.nan,
                "error": r.error,
                "device": r.device,
                "wall_s": r.wall_s,
                "done": n,
                "total": todo.len(),
                "jobs_per_s": rate,
                "eta_s": (todo.len() - n) as f64 / rate,
            });
            pb.suspend(|| println!("{line}"));
        }
    };
    let worker = |backend: &Backend| {
        loop {
            let i = next.fetch_add(1, Ordering::SeqCst);
            let Some(unit) = units.get(i) else { break };
            if failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                break;
            }
            let r = group::run_unit(backend, unit, &base, &out);
            match r {
                Ok(rs) => {
                    for r in rs {
                        report(&r);
                        if let Ok(mut v) = results.lock() {
                            v.push(r);
                        }
                    }
                }
                // Only a folder that cannot be written stops the batch.
                Err(e) => {
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e.to_string());
                    }
                    break;
                }
            }
        }
    };
    if backends.len() == 1 {
        worker(&backends[0]);
    } else {
        std::thread::scope(|s| {
            for b in &backends {
                s.spawn(|| worker(b));
            }
        });
    }
    pb.finish_and_clear();

    let (counts, missing) = collect::write_summary(&out, &batch, None, true)?;
    let results = results.into_inner().unwrap_or_default();
    let failed: Vec<&Record> = results
        .iter()
        .filter(|r| r.status == Status::Failed)
        .collect();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "event": "batch",
                "shard": shard.to_string(),
                "ran": results.len(),
                "failed": failed.len(),
                "skipped": skipped,
                "jobs": counts.jobs,
                "done_in_dir": counts.done,
                "failed_in_dir": counts.failed,
                "not_finished_in_dir": counts.missing,
                "wall_s": started.elapsed().as_secs_f64(),
            })
        );
    } else {
        let secs = started.elapsed().as_secs_f64();
        println!(
            "shard {shard}: ran {} jobs in {secs:.1} s ({:.2} jobs/s) on {}, {} failed; \
             skipped {skipped} already done",
            results.len(),
            results.len() as f64 / secs.max(1e-9),
            backends
                .iter()
                .map(Backend::describe)
                .collect::<Vec<_>>()
                .join(" + "),
            failed.len()
        );
        println!(
            "{}: {}",
            out.display(),
            collect::describe(&counts, &missing)
        );
        println!("wrote {}", out.join("summary.csv").display());
    }
    if let Some(f) = failure.into_inner().ok().flatten() {
        return Err(f.into());
    }
    if !failed.is_empty() {
        let names: Vec<String> = failed
            .iter()
            .take(10)
            .map(|r| {
                format!(
                    "{} ({})",
                    r.job.name,
                    r.error.as_deref().unwrap_or("failed")
                )
            })
            .collect();
        return Err(format!(
            "{} jobs failed: {}{}; each folder's summary.json says more (--retry-failed redoes them)",
            failed.len(),
            names.join("; "),
            if failed.len() > 10 { "; ..." } else { "" }
        )
        .into());
    }
    Ok(())
}

/// Makes DIR the folder of this manifest's batch: a new or empty folder, or one that already
/// holds this very job list (another shard's, or an earlier run's); another manifest's only
/// with `force`.
fn prepare(out: &Path, jobs: &[Job], force: bool) -> CliResult<Batch> {
    if out.exists() && !out.is_dir() {
        return Err(format!("{} exists and is not a folder", out.display()).into());
    }
    let batch = Batch {
        jobs: jobs.to_vec(),
    };
    match collect::read_batch(out)? {
        Some(old) if old == batch => return Ok(batch),
        Some(_) if !force => {
            return Err(format!(
                "{} holds a batch of another manifest (its {BATCH} lists other jobs); pass \
                 --force to take it over, or write to another --out",
                out.display()
            )
            .into());
        }
        Some(_) => {}
        None if !force && out.is_dir() => {
            let mut entries =
                std::fs::read_dir(out).map_err(|e| format!("{}: {e}", out.display()))?;
            if entries.next().is_some() {
                return Err(format!(
                    "{} is not empty and not a batch folder; pass --force to write into it",
                    out.display()
                )
                .into());
            }
        }
        None => {}
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let bytes = serde_json::to_vec(&batch).map_err(|e| e.to_string())?;
    let p = out.join(BATCH);
    fsutil::write_atomic(&p, &bytes, Overwrite::Replace)
        .map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    Ok(batch)
}

/// The solvers' makers: the CPU twin, the adapter the layer picks, or one per adapter found.
fn open_backends(cpu: bool, devices: Devices) -> CliResult<Vec<Backend>> {
    if cpu || devices == Devices::Default {
        return Ok(vec![Backend::new(cpu)?]);
    }
    let opts = gpgpu_core::GpuOptions::from_env()?;
    let adapters = gpgpu_core::Gpu::enumerate(&opts)?;
    let mut v = Vec::new();
    for a in &adapters {
        let one = gpgpu_core::GpuOptions {
            adapter: Some(a.name.clone()),
            backends: Some(gpgpu_core::parse_backends(&a.backend)?),
        };
        match gpgpu_core::Gpu::with_options(&one) {
            Ok(gpu) => v.push(Backend::on(gpu)),
            Err(e) => eprintln!("note: adapter {} ({}) did not open: {e}", a.name, a.backend),
        }
    }
    if v.is_empty() {
        return Err("--devices all: no adapter opened".into());
    }
    Ok(v)
}
