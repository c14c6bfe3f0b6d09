//! Which jobs of a batch run together as the worlds of one GPU batch ([`cloth::GpuWorlds`]):
//! jobs whose cloths share a [`cloth::worlds::batch_key`] (grid size, solver, frame length,
//! compiled features) and the same `frames` and `every`, cut into batches that fit a memory
//! limit and the adapter's largest buffer. Every other job runs alone, as with `--no-batch`.

use std::collections::HashMap;
use std::path::Path;

use rayon::prelude::*;

use super::job::{self, Record};
use super::manifest::Job;
use crate::cli::cloth::backend::Backend;
use crate::cli::error::CliResult;

/// GPU bytes a particle of a batch takes at most (state, its save, XPBD multipliers, wind).
const BYTES_PER_PARTICLE: u64 = 256;
/// Bytes per particle of the largest per-particle buffer (a cell's four wind forces).
const LARGEST_PER_PARTICLE: u64 = 64;

/// The jobs of `todo` in runs: a batch of compatible jobs, or one job alone. Batches need a
/// GPU; a job whose scene does not load or build runs alone, where its error is reported.
pub fn units<'a>(
    todo: &[&'a Job],
    base: &Path,
    backends: &[Backend],
    memory_mib: u64,
) -> CliResult<Vec<Vec<&'a Job>>> {
    let Some(gpu) = backends.iter().find_map(Backend::gpu) else {
        return Ok(todo.iter().map(|&j| vec![j]).collect());
    };
    if memory_mib == 0 {
        return Err("--batch-memory must be at least 1 MiB".into());
    }
    let l = gpu.limits();
    let largest = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
    let mut units: Vec<Vec<&Job>> = Vec::new();
    // Key -> (unit being filled, worlds it may take).
    let mut open: HashMap<String, (usize, usize)> = HashMap::new();
    let keys: Vec<Option<(String, u64)>> = todo.par_iter().map(|j| key_of(j, base)).collect();
    for (&j, key) in todo.iter().zip(keys) {
        let Some((key, particles)) = key else {
            units.push(vec![j]);
            continue;
        };
        let fit = (memory_mib << 20) / (particles * BYTES_PER_PARTICLE);
        let fit = fit.min(largest / (particles * LARGEST_PER_PARTICLE)).max(1) as usize;
        match open.get(&key) {
            Some(&(u, cap)) if units[u].len() < cap => units[u].push(j),
            _ => {
                open.insert(key, (units.len(), fit));
                units.push(vec![j]);
            }
        }
    }
    Ok(units)
}

/// What a job's batch must share, and its particles; `None` where it runs alone.
fn key_of(j: &Job, base: &Path) -> Option<(String, u64)> {
    let scene = j.scene(base).ok()?;
    let cloth = cloth::Cloth::build(&scene).ok()?;
    let key = cloth::worlds::batch_key(&cloth).ok()?;
    Some((
        format!("{key} frames {} every {}", j.frames, j.every),
        cloth.len() as u64,
    ))
}

/// Runs one unit of [`units`] on `backend` into its jobs' folders of `out`.
pub fn run_unit(
    backend: &Backend,
    unit: &[&Job],
    base: &Path,
    out: &Path,
) -> CliResult<Vec<Record>> {
    let gpu = backend.gpu().filter(|_| unit.len() > 1);
    let Some(gpu) = gpu else {
        let mut v = Vec::with_capacity(unit.len());
        for j in unit {
            let dir = out.join(j.folder());
            let r = j
                .scene(base)
                .and_then(|scene| job::run(backend, j, &scene, &dir))
                .map_err(|e| format!("job {}: {e}", j.name))?;
            v.push(r);
        }
        return Ok(v);
    };
    // CLI errors are not Send: they cross the threads as text.
    let items = unit
        .par_iter()
        .map(|&j| {
            let scene = j.scene(base).map_err(|e| format!("job {}: {e}", j.name))?;
            Ok((j, scene, out.join(j.folder())))
        })
        .collect::<Result<Vec<_>, String>>()?;
    job::run_worlds(gpu, &items).map_err(|e| format!("batch of {} jobs: {e}", unit.len()).into())
}
