//! `gpgpu cloth batch collect DIR`: the `summary.csv` of a batch folder, from whichever jobs
//! have finished there, by any shard; and the `batch.json` that says which jobs a folder is for.

use std::path::{Path, PathBuf};

use clap::Args;
use gpgpu_core::fsutil::{self, Overwrite};
use serde::{Deserialize, Serialize};

use super::job::{self, Record, Status};
use super::manifest::Job;
use crate::cli::error::CliResult;

/// The file of a batch folder that lists its jobs.
pub const BATCH: &str = "batch.json";

/// What `batch.json` holds: every job of the manifest, in its order (all shards').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Batch {
    pub jobs: Vec<Job>,
}

/// Arguments of `gpgpu cloth batch collect`.
#[derive(Args)]
pub struct CollectArgs {
    /// The batch folder (the --out of `gpgpu cloth batch`; shards' folders copied into one).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Where to write the table (DIR/summary.csv by default, replaced).
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
}

/// Reads `DIR/batch.json`, if the folder has one.
pub fn read_batch(dir: &Path) -> CliResult<Option<Batch>> {
    job::read_json(&dir.join(BATCH), "a batch file")
}

/// Counts of a collected batch.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    pub jobs: usize,
    pub done: usize,
    pub failed: usize,
    pub missing: usize,
}

/// The finished jobs' records in manifest order, the counts, and the names of up to ten jobs
/// not finished yet.
pub fn gather(dir: &Path, batch: &Batch) -> CliResult<(Vec<Record>, Counts, Vec<String>)> {
    let mut records = Vec::new();
    let mut counts = Counts {
        jobs: batch.jobs.len(),
        ..Counts::default()
    };
    let mut missing = Vec::new();
    for j in &batch.jobs {
        match job::read_record(&dir.join(j.folder()))? {
            // A folder of an older manifest's job of the same name is not this job's.
            Some(r) if r.job == *j => {
                match r.status {
                    Status::Done => counts.done += 1,
                    Status::Failed => counts.failed += 1,
                }
                records.push(r);
            }
            _ => {
                counts.missing += 1;
                if missing.len() < 10 {
                    missing.push(j.name.clone());
                }
            }
        }
    }
    Ok((records, counts, missing))
}

const HEADER: &str = "name,status,nan,device,particles,frames,frames_run,wall_s,ms_per_frame,\
max_strain,max_strain_frame,final_strain,frames_over_limit,max_penetration_mm,kinetic_energy,\
scene,size,substeps,iterations,solver,every,format,scene_keys,error";

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt<T: ToString>(v: &Option<T>) -> String {
    v.as_ref().map(T::to_string).unwrap_or_default()
}

/// The table: a header, then a row per record.
pub fn csv(records: &[Record]) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in records {
        let j = &r.job;
        let keys = if j.keys.is_empty() {
            String::new()
        } else {
            serde_json::to_string(&j.keys).unwrap_or_default()
        };
        let row = [
            field(&j.name),
            match r.status {
                Status::Done => "done".into(),
                Status::Failed => "failed".into(),
            },
            u8::from(r.nan).to_string(),
            field(&r.device),
            r.particles.to_string(),
            j.frames.to_string(),
            r.frames_run.to_string(),
            format!("{:.3}", r.wall_s),
            format!("{:.4}", r.ms_per_frame),
            format!("{:e}", r.max_strain),
            r.max_strain_frame.to_string(),
            format!("{:e}", r.final_strain),
            r.frames_over_limit.to_string(),
            format!("{:.4}", r.max_penetration * 1e3),
            format!("{:e}", r.kinetic_energy),
            field(&j.scene),
            field(&opt(&j.size)),
            opt(&j.substeps),
            opt(&j.iterations),
            opt(&j.solver),
            j.every.to_string(),
            j.format.clone(),
            field(&keys),
            field(&opt(&r.error)),
        ];
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Writes `summary.csv` of `dir` (or `out`) and says what it holds.
pub fn write_summary(
    dir: &Path,
    batch: &Batch,
    out: Option<&Path>,
    force: bool,
) -> CliResult<(Counts, Vec<String>)> {
    let (records, counts, missing) = gather(dir, batch)?;
    let (path, overwrite) = match out {
        Some(p) => (p.to_path_buf(), Overwrite::forced(force)),
        // The folder's own table is derived from the jobs' records: it is always replaced.
        None => (dir.join("summary.csv"), Overwrite::Replace),
    };
    fsutil::write_atomic(&path, csv(&records).as_bytes(), overwrite)
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok((counts, missing))
}

/// One line of counts, and the first jobs still to run.
pub fn describe(c: &Counts, missing: &[String]) -> String {
    let mut s = format!(
        "{} jobs: {} done, {} failed, {} not finished",
        c.jobs, c.done, c.failed, c.missing
    );
    if !missing.is_empty() {
        s.push_str(&format!(
            " ({}{})",
            missing.join(", "),
            if c.missing > missing.len() {
                ", ..."
            } else {
                ""
            }
        ));
    }
    s
}

/// Runs `gpgpu cloth batch collect`.
pub fn run(a: CollectArgs) -> CliResult {
    let batch = read_batch(&a.dir)?.ok_or_else(|| {
        format!(
            "{}: no {BATCH}: not the folder of a `gpgpu cloth batch` run",
            a.dir.display()
        )
    })?;
    let (counts, missing) = write_summary(&a.dir, &batch, a.out.as_deref(), a.force)?;
    let path = a.out.unwrap_or_else(|| a.dir.join("summary.csv"));
    println!("{}", describe(&counts, &missing));
    println!("wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_quoted_only_when_they_must_be() {
        assert_eq!(field("a"), "a");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"x\""), "\"say \"\"x\"\"\"");
    }
}
