//! The GPU solver: the CPU twin's passes as WGSL compute kernels on gpgpu-core.
//!
//! Everything a frame needs runs on the GPU without a readback: a one-invocation gate decides
//! whether the frame runs (sleeping, or halted after a non-finite frame) and writes the indirect
//! dispatch arguments of every pass; the state is saved so a bad frame can be undone; the
//! substeps run with their small inputs (parameters, colliders, pins) picked from per-substep
//! slots by dynamic offsets; the metrics are reduced on the GPU and update the sleep counter.
//! Many frames go into one submit, and their metrics come back together.
//!
//! Passes a scene does not use are neither dispatched nor compiled: the frame's passes are
//! planned once from the scene (`plan`), only their kernels are built, and wind, turbulence,
//! pins, XPBD, tethers and colliders are WGSL `override` switches inside them.
//!
//! Positions live in three buffers. Between frames the first holds the current positions and the
//! second the previous ones; the Jacobi solver's first pass reads both and writes the third
//! (integration, the first iteration and, where nothing comes between, collisions, in one pass),
//! so the roles rotate and a plain substep of the built-in scenes is a single dispatch.
//!
//! The code follows the parts of a solver: `shaders` registers the WGSL ([`SHADERS`]), `plan`
//! orders a frame's dispatches, `kernels` declares and builds the kernels (and
//! [`KernelConfig::for_each_spec`] hands out their specs, for the test that validates them),
//! `buffers` makes the buffers and bind groups, `worlds` steps several cloths stacked in one
//! set of buffers ([`GpuWorlds`], [`crate::worlds`]), and this module records frames and reads
//! their metrics back.

pub(crate) mod buffers;
mod kernels;
mod plan;
mod selfcol;
pub(crate) mod shaders;
mod tuning;
mod worlds;

use gpgpu_core::{Gpu, Recorder};

use buffers::{
    ARG_CELLS, ARG_ONE, ARG_PARTIALS, ARG_PARTICLES, ARG_TILES, Buffers, Groups, WorldSetup, fold,
};
pub use kernels::KernelConfig;
use kernels::Kernels;
pub use plan::SelfPlan;
use plan::{Pass, PassKind, group_index};
pub use shaders::SHADERS;
pub use tuning::Tuning;
pub use worlds::{GpuWorlds, WorldFrames};

use crate::cpu::likely_cause;
use crate::error::{Error, Result};
use crate::metrics::{FrameMetrics, StrainStats, measure};
use crate::model::{Cloth, flags};
use crate::scene::{Scene, SolverMethod};
use crate::solver::Solver;

/// Invocations per workgroup of the per-particle passes.
const WG: u32 = 64;
/// Workgroup of the metric reductions (fixed in frame.wgsl).
const MWG: usize = 256;
/// Floats per metrics slot (layout in frame.wgsl).
const SLOT: usize = 16;
/// Frames recorded into one submit at most.
pub const MAX_FRAMES_PER_SUBMIT: u32 = 32;

const FLAG_AWAKE: u32 = 1;
const FLAG_SCRIPTED: u32 = 2;
const ST_SLOT: usize = 0;
const ST_FAILED: usize = 3;

/// Steps a [`Cloth`] on the GPU; the [`Solver`] the CPU twin is compared against.
pub struct GpuSolver {
    gpu: Gpu,
    cloth: Cloth,
    synced: bool,
    k: Kernels,
    b: Buffers,
    g: Groups,
    plan: Vec<Pass>,
    cap: u32,
    prepared: u32,
    recorded: u32,
    frame: u64,
    skipped: u64,
    sleeping: bool,
    wake_requested: bool,
    initial_constraints: u64,
    last: FrameMetrics,
    /// Self-collision's kernels and buffers, where the scene turns it on.
    selfcol: Option<selfcol::SelfGpu>,
}

impl GpuSolver {
    /// Validates the scene, builds the cloth and uploads it (knobs from `GPGPU_CLOTH_TUNING`).
    pub fn new(gpu: &Gpu, scene: &Scene) -> Result<GpuSolver> {
        Self::from_cloth(gpu, Cloth::build(scene)?)
    }

    /// Uploads an already built cloth (so CPU and GPU can start from the same state).
    pub fn from_cloth(gpu: &Gpu, cloth: Cloth) -> Result<GpuSolver> {
        Self::with_tuning(gpu, cloth, Tuning::from_env()?)
    }

    /// Uploads `cloth`'s state at the end of frame `frame` and continues the run from there
    /// (awake), e.g. a CPU twin's state, so a test can hand the GPU a run's interesting part.
    pub fn resume(gpu: &Gpu, cloth: Cloth, frame: u64) -> Result<GpuSolver> {
        let mut s = Self::from_cloth(gpu, cloth)?;
        s.frame = frame;
        Ok(s)
    }

    /// Uploads a built cloth, with the given knobs.
    pub fn with_tuning(gpu: &Gpu, cloth: Cloth, tuning: Tuning) -> Result<GpuSolver> {
        Self::build(gpu, cloth, tuning).map_err(Error::from)
    }

    fn build(gpu: &Gpu, cloth: Cloth, tuning: Tuning) -> gpgpu_core::Result<GpuSolver> {
        let worlds = WorldSetup::lone(&cloth);
        Self::build_worlds(gpu, cloth, tuning, worlds)
    }

    /// Uploads `cloth`, which holds the worlds `worlds` describes (one: a lone cloth).
    fn build_worlds(
        gpu: &Gpu,
        cloth: Cloth,
        tuning: Tuning,
        worlds: WorldSetup,
    ) -> gpgpu_core::Result<GpuSolver> {
        if cloth.splits() {
            return Err(gpgpu_core::Error::invalid(format!(
                "scene `{}` tears a cloth with cells, and only the CPU twin splits the particles \
                 along a crack: the GPU solver does not run tearing scenes (run it on the CPU)",
                cloth.scene().name
            )));
        }
        tuning.check(gpu)?;
        cloth
            .check_buffers()
            .map_err(|e| gpgpu_core::Error::invalid(e.to_string()))?;
        let mut cfg = KernelConfig::of(&cloth, tuning);
        cfg.worlds = worlds.params.len() > 1;
        let plan = cfg.plan();
        let k = Kernels::build(gpu, &cfg, &plan)?;
        let cap = MAX_FRAMES_PER_SUBMIT;
        let b = Buffers::new(gpu, &cloth, tuning, cap, &worlds)?;
        let g = Groups::new(&k, &b)?;
        let selfcol = match crate::selfcol::SelfParams::of(&cloth) {
            Some(sp) => Some(selfcol::SelfGpu::new(gpu, &sp, &b.state)?),
            None => None,
        };

        // The initial metrics seed the slot a sleeping frame repeats (several worlds never
        // sleep, and each world's are its own).
        let initial_constraints = cloth.alive_count().iter().sum();
        let last = if worlds.count() == 1 {
            let h_sub = cloth.substep_len();
            let last = measure(
                &cloth,
                &cloth.links(),
                &cloth.colliders_at(0.0, h_sub),
                h_sub,
            );
            b.frame.ring.write(
                cap as usize * SLOT,
                &metrics_slot(&last, initial_constraints),
            )?;
            last
        } else {
            FrameMetrics::default()
        };

        let solver = GpuSolver {
            gpu: gpu.clone(),
            cloth,
            synced: true,
            k,
            b,
            g,
            plan,
            cap,
            prepared: 0,
            recorded: 0,
            frame: 0,
            skipped: 0,
            sleeping: false,
            wake_requested: false,
            initial_constraints,
            last,
            selfcol,
        };
        if cfg.flags & flags::TEARING == 0 && cfg.method == SolverMethod::Jacobi {
            solver.split_counts_once()?;
        }
        Ok(solver)
    }

    /// Makes the split counts once, where the topology never changes (no tearing).
    fn split_counts_once(&self) -> gpgpu_core::Result<()> {
        self.write_inputs(0, 1)?;
        let mut rec = self.gpu.recorder();
        let groups = fold(
            &self.gpu,
            &self.cloth,
            (self.cloth.len() as u64).div_ceil(WG as u64),
        )?;
        rec.dispatch_with_offsets(
            self.k.pass(PassKind::Split)?,
            &[
                &self.g.step[group_index(0, 1)],
                &self.g.input,
                &self.g.batch[0],
            ],
            &self.b.inputs.offsets(0),
            groups,
        )?;
        rec.run()?;
        Ok(())
    }

    /// Writes the substep inputs of `frames` frames starting at frame `first_frame`.
    fn write_inputs(&self, first_frame: u64, frames: u32) -> gpgpu_core::Result<()> {
        let substeps = self.cloth.scene().solver.substeps;
        let dt = self.cloth.scene().solver.dt;
        self.b.inputs.write((frames * substeps) as usize, |slot| {
            let (f, sub) = (slot as u32 / substeps, slot as u32 % substeps);
            let t = (first_frame + f as u64) as f64 * dt;
            self.cloth.substep_inputs(t, sub)
        })
    }

    /// Records frames `start..start + frames` of the prepared batch (inputs already written).
    fn record(&self, rec: &mut Recorder, start: u32, frames: u32) -> gpgpu_core::Result<()> {
        let substeps = self.cloth.scene().solver.substeps;
        let args = &self.b.dispatch.args;
        for fr in start..start + frames {
            rec.dispatch(&self.k.gate, &[&self.g.gate], [1, 1, 1])?;
            let first = self.b.inputs.offsets((fr * substeps) as u64);
            let frame_groups = [&self.g.frame, &self.g.input];
            rec.dispatch_indirect_with_offsets(
                &self.k.save,
                &frame_groups,
                &first,
                args,
                ARG_PARTICLES,
            )?;
            for pass in &self.plan {
                if selfcol::entry(pass.kind).is_some() {
                    let sc = self.selfcol.as_ref().ok_or_else(|| {
                        gpgpu_core::Error::invalid("self-collision planned but not built")
                    })?;
                    sc.record(rec, pass.kind, pass.cur, pass.prev, args, ARG_PARTICLES)?;
                    continue;
                }
                let arg = match pass.kind {
                    PassKind::Wind => ARG_CELLS,
                    PassKind::IntegrateJacobi => ARG_TILES,
                    _ => ARG_PARTICLES,
                };
                rec.dispatch_indirect_with_offsets(
                    self.k.pass(pass.kind)?,
                    &[
                        &self.g.step[group_index(pass.cur, pass.prev)],
                        &self.g.input,
                        &self.g.batch[pass.batch],
                    ],
                    &self.b.inputs.offsets((fr * substeps + pass.sub) as u64),
                    args,
                    arg,
                )?;
            }
            let last = self.b.inputs.offsets((fr * substeps + substeps - 1) as u64);
            rec.dispatch_indirect_with_offsets(
                &self.k.partial,
                &frame_groups,
                &last,
                args,
                ARG_PARTIALS,
            )?;
            rec.dispatch_indirect_with_offsets(
                &self.k.final_,
                &frame_groups,
                &last,
                args,
                ARG_ONE,
            )?;
        }
        Ok(())
    }

    /// Records the next `frames` of the frames [`GpuSolver::prepare`]d into a caller's
    /// recorder, reading nothing back (for benchmarks: the metrics stay on the GPU, and the
    /// solver's frame counter does not move).
    pub fn record_frames(&mut self, rec: &mut Recorder, frames: u32) -> Result<()> {
        if self.recorded + frames > self.prepared {
            return Err(Error::InvalidArgument(format!(
                "{} frames prepared, {} recorded, {frames} more asked",
                self.prepared, self.recorded
            )));
        }
        self.record(rec, self.recorded, frames)?;
        self.recorded += frames;
        self.synced = false;
        Ok(())
    }

    /// Writes the inputs of the next `frames` frames (at most [`MAX_FRAMES_PER_SUBMIT`]) and
    /// resets the per-submit slot counter, for [`GpuSolver::record_frames`].
    pub fn prepare(&mut self, frames: u32) -> Result<()> {
        if frames > self.cap {
            return Err(Error::InvalidArgument(format!(
                "at most {} frames per submit",
                self.cap
            )));
        }
        let first = self.frame;
        self.prepare_at(first, frames).map_err(Error::from)
    }

    fn prepare_at(&mut self, first: u64, frames: u32) -> gpgpu_core::Result<()> {
        self.write_inputs(first, frames)?;
        let dt = self.cloth.scene().solver.dt;
        let mut ff = vec![0u32; frames as usize];
        for (k, fl) in ff.iter_mut().enumerate() {
            let t0 = (first + k as u64) as f64 * dt;
            if self.cloth.scripted_activity(t0, t0 + dt) {
                *fl |= FLAG_SCRIPTED | FLAG_AWAKE;
            }
        }
        if self.wake_requested {
            if let Some(f0) = ff.first_mut() {
                *f0 |= FLAG_AWAKE;
            }
            self.wake_requested = false;
        }
        self.b.frame.frame_flags.write(0, &ff)?;
        self.b.frame.state.write(ST_SLOT, &[0])?;
        self.prepared = frames;
        self.recorded = 0;
        Ok(())
    }

    fn batch(&mut self, frames: u32, out: &mut Vec<FrameMetrics>) -> Result<()> {
        self.prepare_at(self.frame, frames)?;
        let mut rec = self.gpu.recorder();
        self.record(&mut rec, 0, frames)?;
        rec.run()?;
        self.synced = false;
        let ring = self.b.frame.ring.read_blocking()?;
        let state = self.b.frame.state.read_blocking()?;
        let dt = self.cloth.scene().solver.dt;
        for k in 0..frames as usize {
            let s = &ring[k * SLOT..(k + 1) * SLOT];
            let frame = self.frame + 1;
            let stepped = s[14] > 0.5;
            let nan = s[12] as u64;
            if stepped && nan > 0 {
                self.restore()?;
                return Err(Error::NonFinite {
                    frame,
                    time: frame as f64 * dt,
                    count: nan,
                    cause: likely_cause(self.cloth.scene()),
                });
            }
            let m = slot_metrics(s, frame, frame as f64 * dt, self.initial_constraints);
            if m.sleeping {
                self.skipped += 1;
            }
            self.frame = frame;
            self.last = m.clone();
            out.push(m);
        }
        self.sleeping = state[2] != 0;
        if self.selfcol.is_some() && frames > 0 {
            // The checker runs on the host, at the batch's last frame (with `gpgpu cloth`, at
            // every frame it writes).
            let report = crate::selfcol::check_cloth(Solver::sync(self)?);
            self.last.set_check(report);
            if let Some(m) = out.last_mut() {
                m.set_check(report);
            }
        }
        Ok(())
    }

    /// Puts back the state saved at the start of the failed frame and clears the halt.
    fn restore(&mut self) -> gpgpu_core::Result<()> {
        let mut rec = self.gpu.recorder();
        let (f, s) = (&self.b.frame, &self.b.state);
        rec.copy(&f.backup_pos, &s.pos[0])?;
        rec.copy(&f.backup_prev, &s.pos[1])?;
        rec.copy(&f.backup_alive, &s.alive)?;
        rec.run()?;
        self.b.frame.state.write(ST_FAILED, &[0])?;
        self.synced = false;
        Ok(())
    }

    /// The Gpu this solver runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The current positions (`vec4<f32>`: xyz local, w inverse mass) between frames, on the
    /// GPU: what a renderer draws without reading them back.
    pub fn positions(&self) -> &gpgpu_core::Buffer<[f32; 4]> {
        &self.b.state.pos[0]
    }
}

/// A metrics slot for `m` (what the GPU writes), to seed the slot sleeping frames repeat.
fn metrics_slot(m: &FrameMetrics, alive: u64) -> [f32; SLOT] {
    let mut s = [0.0; SLOT];
    for t in 0..3 {
        s[t] = m.strain[t].max;
        // Means are carried as sum / count; a count of one keeps the mean.
        s[3 + t] = m.strain[t].mean;
        s[6 + t] = 1.0;
    }
    s[9] = m.kinetic_energy as f32;
    s[10] = m.max_speed;
    s[11] = m.max_penetration;
    s[12] = m.nan_count as f32;
    s[15] = alive as f32;
    s
}

fn slot_metrics(s: &[f32], frame: u64, time: f64, initial: u64) -> FrameMetrics {
    let mut strain = [StrainStats::default(); 3];
    for (t, st) in strain.iter_mut().enumerate() {
        *st = StrainStats {
            max: s[t],
            mean: if s[6 + t] > 0.0 {
                s[3 + t] / s[6 + t]
            } else {
                0.0
            },
        };
    }
    FrameMetrics {
        frame,
        time,
        strain,
        kinetic_energy: s[9] as f64,
        max_speed: s[10],
        max_penetration: s[11],
        nan_count: s[12] as u64,
        broken: initial.saturating_sub(s[15] as u64),
        sleeping: s[13] > 0.5,
        ..FrameMetrics::default()
    }
}

impl Solver for GpuSolver {
    fn device(&self) -> String {
        let i = self.gpu.info();
        format!("{} ({})", i.name, i.backend)
    }

    fn step_frames(&mut self, n: u32, out: &mut Vec<FrameMetrics>) -> Result<()> {
        let mut left = n;
        while left > 0 {
            let k = left.min(self.cap);
            self.batch(k, out)?;
            left -= k;
        }
        Ok(())
    }

    fn sync(&mut self) -> Result<&Cloth> {
        if !self.synced {
            let s = &self.b.state;
            self.cloth.pos = s.pos[0].read_blocking()?;
            self.cloth.prev = s.pos[1].read_blocking()?;
            self.cloth.alive = s.alive.read_blocking()?;
            self.synced = true;
        }
        Ok(&self.cloth)
    }

    fn frame(&self) -> u64 {
        self.frame
    }
    fn time(&self) -> f64 {
        self.frame as f64 * self.cloth.scene().solver.dt
    }
    fn is_sleeping(&self) -> bool {
        self.sleeping
    }
    fn skipped_frames(&self) -> u64 {
        self.skipped
    }
    fn wake(&mut self) {
        self.wake_requested = true;
    }

    fn set_wind(&mut self, velocity: [f32; 3]) -> Result<()> {
        if velocity.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "wind velocity {velocity:?} is not finite"
            )));
        }
        if self.cloth.sheet_rows != self.cloth.height {
            return Err(Error::InvalidArgument(
                "wind does not work with several sheets yet (the wind pass would blow on the \
                 cells between them)"
                    .into(),
            ));
        }
        if let Some(w) = &mut self.cloth.wind {
            // Substep inputs are made on the host each frame: the new wind takes effect at once.
            w.velocity = velocity;
            self.wake();
            return Ok(());
        }
        // No wind compiled in: rebuild the pipelines with it, keeping the state and counters.
        let mut cpu = crate::CpuSolver::from_cloth(self.sync()?.clone())?;
        cpu.set_wind(velocity)?;
        let mut next = GpuSolver::from_cloth(&self.gpu, cpu.cloth().clone())?;
        next.frame = self.frame;
        next.skipped = self.skipped;
        next.initial_constraints = self.initial_constraints;
        next.last = self.last.clone();
        next.wake_requested = true;
        *self = next;
        Ok(())
    }
}
