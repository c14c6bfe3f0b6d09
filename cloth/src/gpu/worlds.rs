//! Batched worlds on the GPU: one [`GpuSolver`] over the stacked worlds of [`crate::worlds`],
//! whose frame reductions and non-finite checks are per world, and the host side that reads
//! each world's metrics and state out of the shared buffers.

use gpgpu_core::Gpu;

use super::buffers::WorldSetup;
use super::{GpuSolver, SLOT, Tuning, slot_metrics};
use crate::cpu::likely_cause;
use crate::error::{Error, Result};
use crate::metrics::FrameMetrics;
use crate::model::Cloth;

/// What one world did in a [`GpuWorlds::step_frames`] call: its frames' metrics, and the error
/// that stopped it (then the metrics end at its last good frame, as a lone solver's do).
#[derive(Debug, Default)]
pub struct WorldFrames {
    pub metrics: Vec<FrameMetrics>,
    pub error: Option<Error>,
}

/// Per-world bookkeeping on the host.
struct World {
    /// Its own cloth (its scene, origin and settings), whose state [`GpuWorlds::sync`] fills.
    cloth: Cloth,
    initial_constraints: u64,
    /// Frames completed; it stops moving once the world fails.
    frame: u64,
    failed: bool,
}

/// B independent cloths advanced together: every dispatch of a frame runs all of them. Each
/// world's frames and metrics are those of a [`GpuSolver`] of that world alone; a world that
/// goes non-finite is stopped (its state stays that of its last good frame) and reported, and
/// the others go on.
pub struct GpuWorlds {
    solver: GpuSolver,
    worlds: Vec<World>,
    /// Particles per world.
    n: usize,
    synced: bool,
}

impl GpuWorlds {
    /// Stacks `worlds` (built cloths that share one [`crate::worlds::batch_key`]) and uploads
    /// them, with the knobs from `GPGPU_CLOTH_TUNING`.
    pub fn new(gpu: &Gpu, worlds: Vec<Cloth>) -> Result<GpuWorlds> {
        Self::with_tuning(gpu, worlds, Tuning::from_env()?)
    }

    /// As [`GpuWorlds::new`], with the given knobs.
    pub fn with_tuning(gpu: &Gpu, worlds: Vec<Cloth>, tuning: Tuning) -> Result<GpuWorlds> {
        let stack = crate::worlds::stack(&worlds)?;
        let n = worlds[0].len();
        let setup = WorldSetup {
            params: stack.params,
            fixed: Some(stack.inputs),
        };
        let solver = GpuSolver::build_worlds(gpu, stack.cloth, tuning, setup)?;
        let worlds = worlds
            .into_iter()
            .map(|cloth| World {
                initial_constraints: cloth.alive_count().iter().sum(),
                cloth,
                frame: 0,
                failed: false,
            })
            .collect();
        Ok(GpuWorlds {
            solver,
            worlds,
            n,
            synced: true,
        })
    }

    /// Worlds in the batch.
    pub fn len(&self) -> usize {
        self.worlds.len()
    }

    /// Always false: a batch has at least one world.
    pub fn is_empty(&self) -> bool {
        self.worlds.is_empty()
    }

    /// Frames world `w` completed (the batch's, or where it failed).
    pub fn frame(&self, w: usize) -> u64 {
        self.worlds[w].frame
    }

    /// Whether world `w` went non-finite.
    pub fn failed(&self, w: usize) -> bool {
        self.worlds[w].failed
    }

    /// The solver that steps the stacked worlds, for benchmarks: its
    /// [`GpuSolver::prepare`] and [`GpuSolver::record_frames`] time a batch's frames without
    /// reading anything back (the worlds' frame counters do not move).
    pub fn stepper(&mut self) -> &mut GpuSolver {
        &mut self.solver
    }

    /// The adapter, in words.
    pub fn device(&self) -> String {
        crate::Solver::device(&self.solver)
    }

    /// Advances every world that has not failed by `n` frames; one entry per world.
    pub fn step_frames(&mut self, n: u32) -> Result<Vec<WorldFrames>> {
        let mut out: Vec<WorldFrames> = (0..self.worlds.len())
            .map(|_| WorldFrames::default())
            .collect();
        let mut left = n;
        while left > 0 {
            let k = left.min(self.solver.cap);
            self.chunk(k, &mut out)?;
            left -= k;
        }
        Ok(out)
    }

    fn chunk(&mut self, frames: u32, out: &mut [WorldFrames]) -> Result<()> {
        let s = &mut self.solver;
        s.prepare_at(s.frame, frames)?;
        let mut rec = s.gpu.recorder();
        s.record(&mut rec, 0, frames)?;
        rec.run()?;
        self.synced = false;
        let ring = s.b.frame.ring.read_blocking()?;
        let dt = s.cloth.scene().solver.dt;
        let per_world = (s.cap as usize + 1) * SLOT;
        for (w, (world, o)) in self.worlds.iter_mut().zip(out.iter_mut()).enumerate() {
            if world.failed {
                continue;
            }
            for k in 0..frames as usize {
                let at = w * per_world + k * SLOT;
                let sl = &ring[at..at + SLOT];
                let frame = world.frame + 1;
                let nan = sl[12] as u64;
                if sl[14] > 0.5 && nan > 0 {
                    world.failed = true;
                    o.error = Some(Error::NonFinite {
                        frame,
                        time: frame as f64 * dt,
                        count: nan,
                        cause: likely_cause(world.cloth.scene()),
                    });
                    break;
                }
                let m = slot_metrics(sl, frame, frame as f64 * dt, world.initial_constraints);
                world.frame = frame;
                o.metrics.push(m);
            }
        }
        s.frame += frames as u64;
        Ok(())
    }

    /// World `w`'s cloth with its current state (a failed world's: its last good frame's),
    /// reading the batch's state back once for all worlds ([`GpuWorlds::sync_all`]).
    pub fn sync(&mut self, w: usize) -> Result<&Cloth> {
        self.sync_all()?;
        Ok(&self.worlds[w].cloth)
    }

    /// World `w`'s cloth as of the last sync (its state then; no readback).
    pub fn cloth(&self, w: usize) -> &Cloth {
        &self.worlds[w].cloth
    }

    /// Reads every world's state back, where a frame ran since the last time.
    pub fn sync_all(&mut self) -> Result<()> {
        if self.synced {
            return Ok(());
        }
        let st = &self.solver.b.state;
        let fr = &self.solver.b.frame;
        let pos = st.pos[0].read_blocking()?;
        let prev = st.pos[1].read_blocking()?;
        let alive = st.alive.read_blocking()?;
        // A failed world's state is the save made at the start of the frame it failed in (the
        // save skips it from then on).
        let saved = if self.worlds.iter().any(|x| x.failed) {
            Some((
                fr.backup_pos.read_blocking()?,
                fr.backup_prev.read_blocking()?,
                fr.backup_alive.read_blocking()?,
            ))
        } else {
            None
        };
        let n = self.n;
        for (k, world) in self.worlds.iter_mut().enumerate() {
            let r = k * n..(k + 1) * n;
            let (p, q, a) = match (&saved, world.failed) {
                (Some((p, q, a)), true) => (p, q, a),
                _ => (&pos, &prev, &alive),
            };
            world.cloth.pos.copy_from_slice(&p[r.clone()]);
            world.cloth.prev.copy_from_slice(&q[r.clone()]);
            world.cloth.alive.copy_from_slice(&a[r]);
        }
        self.synced = true;
        Ok(())
    }
}
