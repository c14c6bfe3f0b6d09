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

use gpgpu_core::{Buffer, Gpu, Kernel, KernelDesc, KernelOptions, Recorder, fold_groups};

use crate::cpu::likely_cause;
use crate::error::{Error, Result};
use crate::metrics::{FrameMetrics, StrainStats, measure};
use crate::model::{Cloth, DIRS, GpuCollider, SimParams, flags};
use crate::scene::{Scene, SolverMethod};
use crate::solver::Solver;

const TYPES: &str = include_str!("wgsl/types.wgsl");
const INPUTS: &str = include_str!("wgsl/inputs.wgsl");
const CONTROL: &str = include_str!("wgsl/control.wgsl");
const STEP: &str = include_str!("wgsl/step.wgsl");
const FRAME: &str = include_str!("wgsl/frame.wgsl");
const GATE: &str = include_str!("wgsl/gate.wgsl");

/// Invocations per workgroup of the per-particle passes.
const WG: u32 = 64;
/// Workgroup of the metric reductions (fixed in frame.wgsl).
const MWG: usize = 256;
/// Floats per metrics slot (layout in frame.wgsl).
const SLOT: usize = 16;
/// Frames recorded into one submit at most.
pub const MAX_FRAMES_PER_SUBMIT: u32 = 32;

/// Indirect-argument triples in `args`.
const ARG_PARTICLES: usize = 0;
const ARG_CELLS: usize = 3;
const ARG_PARTIALS: usize = 6;
const ARG_ONE: usize = 9;
const ARG_TILES: usize = 12;

/// Knobs of the GPU solver. `GPGPU_CLOTH_TUNING` (see [`Tuning::parse`]) sets them without a
/// rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Width of the fused pass's tile of particles (`TILE_W` in step.wgsl): a workgroup
    /// predicts its tile and a two-particle ring around it once, in workgroup memory.
    pub tile_w: u32,
    /// Height of that tile.
    pub tile_h: u32,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            tile_w: 16,
            tile_h: 8,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_CLOTH_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        gpgpu_core::tuning::from_env().map_err(Error::from)
    }

    /// The defaults, overridden by a comma list of `tile_w=N` and `tile_h=N` (1 to 64 each).
    pub fn parse(spec: &str) -> Result<Self> {
        gpgpu_core::tuning::parse(spec).map_err(Error::from)
    }

    /// Checks the tile against the adapter's workgroup limits.
    fn check(&self, gpu: &Gpu) -> gpgpu_core::Result<()> {
        let l = gpu.limits();
        let n = self.tile_w * self.tile_h;
        if n > l.max_compute_invocations_per_workgroup
            || self.tile_w > l.max_compute_workgroup_size_x
        {
            return Err(gpgpu_core::Error::invalid(format!(
                "cloth tuning: a {} x {} tile is {n} invocations a workgroup; this adapter allows {} ({} along x)",
                self.tile_w,
                self.tile_h,
                l.max_compute_invocations_per_workgroup,
                l.max_compute_workgroup_size_x
            )));
        }
        Ok(())
    }
}

impl gpgpu_core::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_CLOTH_TUNING";
    const WHAT: &'static str = "cloth tuning";
    const EXPECTED: &'static str = "tile_w=N or tile_h=N (1 to 64)";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "tile_w" if (1..=64).contains(&v) => self.tile_w = v,
            "tile_h" if (1..=64).contains(&v) => self.tile_h = v,
            _ => return false,
        }
        true
    }
}

const FLAG_AWAKE: u32 = 1;
const FLAG_SCRIPTED: u32 = 2;
const ST_SLOT: usize = 0;
const ST_FAILED: usize = 3;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Control {
    n_partials: u32,
    sleep_enabled: u32,
    sleep_frames: u32,
    sleep_speed: f32,
    last_slot: u32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct BatchParams {
    dir: u32,
    class: u32,
}

/// The per-particle (or per-cell) passes of a substep, each a `step.wgsl` entry point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PassKind {
    Wind,
    Integrate,
    IntegrateJacobi,
    Split,
    Jacobi,
    Colored,
    Stretch,
    Constrain,
    TearMark,
    TearApply,
    EndFrame,
}

impl PassKind {
    const ALL: [PassKind; 11] = [
        PassKind::Wind,
        PassKind::Integrate,
        PassKind::IntegrateJacobi,
        PassKind::Split,
        PassKind::Jacobi,
        PassKind::Colored,
        PassKind::Stretch,
        PassKind::Constrain,
        PassKind::TearMark,
        PassKind::TearApply,
        PassKind::EndFrame,
    ];

    fn entry(self) -> &'static str {
        match self {
            PassKind::Wind => "wind_cells",
            PassKind::Integrate => "integrate",
            PassKind::IntegrateJacobi => "integrate_jacobi",
            PassKind::Split => "split_counts",
            PassKind::Jacobi => "jacobi",
            PassKind::Colored => "colored",
            PassKind::Stretch => "stretch_clamp",
            PassKind::Constrain => "constrain",
            PassKind::TearMark => "tear_mark",
            PassKind::TearApply => "tear_apply",
            PassKind::EndFrame => "end_frame",
        }
    }
}

/// One dispatch of a frame: its pass, substep, batch (coloured Gauss-Seidel) and which of the
/// three position buffers hold the current and the previous positions (`pos_in` and `prev`;
/// `pos_out` is the third).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Pass {
    kind: PassKind,
    sub: u32,
    batch: usize,
    cur: usize,
    prev: usize,
}

/// The frame's dispatches, in order, for a solver configuration and scene feature `flags`.
/// Ends with the state back in buffers 0 (current) and 1 (previous).
fn plan(method: SolverMethod, substeps: u32, iterations: u32, f: u32) -> Vec<Pass> {
    let on = |bit: u32| f & bit != 0;
    let (mut cur, mut prev) = (0, 1);
    let mut passes = Vec::new();
    for sub in 0..substeps {
        let mut push = |kind, batch, cur, prev| {
            passes.push(Pass {
                kind,
                sub,
                batch,
                cur,
                prev,
            })
        };
        // A pass that writes pos_out makes it current; the old current buffer is then free.
        let free = |cur: usize, prev: usize| 3 - cur - prev;
        if on(flags::WIND) {
            push(PassKind::Wind, 0, cur, prev);
        }
        match method {
            SolverMethod::Jacobi => {
                if on(flags::TEARING) {
                    // Split counts depend on the topology only, which the last tear changed.
                    push(PassKind::Split, 0, cur, prev);
                }
                push(PassKind::IntegrateJacobi, 0, cur, prev);
                (cur, prev) = (free(cur, prev), cur);
                for _ in 1..iterations {
                    push(PassKind::Jacobi, 0, cur, prev);
                    cur = free(cur, prev);
                }
            }
            SolverMethod::Colored => {
                push(PassKind::Integrate, 0, cur, prev);
                for _ in 0..iterations {
                    for b in 0..crate::cpu::kernels::BATCHES.len() {
                        push(PassKind::Colored, b, cur, prev);
                        cur = free(cur, prev);
                    }
                }
            }
        }
        if on(flags::STRETCH_LIMIT) {
            push(PassKind::Stretch, 0, cur, prev);
            cur = free(cur, prev);
        }
        if on(flags::TETHERS | flags::COLLIDERS) && !fuses_constrain(method, iterations, f) {
            push(PassKind::Constrain, 0, cur, prev);
            cur = free(cur, prev);
        }
        if on(flags::TEARING) {
            push(PassKind::TearMark, 0, cur, prev);
            push(PassKind::TearApply, 0, cur, prev);
        }
    }
    if (cur, prev) != (0, 1) {
        passes.push(Pass {
            kind: PassKind::EndFrame,
            sub: substeps.saturating_sub(1),
            batch: 0,
            cur,
            prev,
        });
    }
    passes
}

/// Whether integrate_jacobi also applies tethers and collisions: where no other pass comes
/// between the first iteration and them.
fn fuses_constrain(method: SolverMethod, iterations: u32, f: u32) -> bool {
    method == SolverMethod::Jacobi
        && iterations == 1
        && f & flags::STRETCH_LIMIT == 0
        && f & (flags::TETHERS | flags::COLLIDERS) != 0
}

/// Index of the step bind group whose `pos_in` is buffer `cur` and `prev` buffer `prev`.
fn group_index(cur: usize, prev: usize) -> usize {
    cur * 2 + if prev > cur { prev - 1 } else { prev }
}

/// The binding (0 `pos_in`, 1 `pos_out`, 2 `prev`) that holds position buffer `buffer`.
fn binding_of(buffer: usize, cur: usize, prev: usize) -> f64 {
    if buffer == cur {
        0.0
    } else if buffer == prev {
        2.0
    } else {
        1.0
    }
}

struct Kernels {
    /// The passes the plan uses, in `PassKind::ALL` order; `None` where unused.
    passes: Vec<Option<Kernel>>,
    save: Kernel,
    partial: Kernel,
    final_: Kernel,
    gate: Kernel,
}

struct Buffers {
    /// Current positions (w: inverse mass), previous positions, and a third for the rotation.
    pos: [Buffer<[f32; 4]>; 3],
    alive: Buffer<u32>,
    backup_pos: Buffer<[f32; 4]>,
    backup_prev: Buffer<[f32; 4]>,
    backup_alive: Buffer<u32>,
    params: Buffer<u32>,
    colliders: Buffer<u32>,
    pins: Buffer<u32>,
    ring: Buffer<f32>,
    state: Buffer<u32>,
    frame_flags: Buffer<u32>,
    args: Buffer<u32>,
    // Bound only through the bind groups, kept alive here.
    _rest: Vec<Buffer<[f32; 4]>>,
    _u32s: Vec<Buffer<u32>>,
    _f32s: Vec<Buffer<f32>>,
    _uniforms: Vec<Buffer<BatchParams>>,
    _ctl: Buffer<Control>,
}

/// Byte strides of the per-substep slots (multiples of the dynamic-offset alignment).
#[derive(Clone, Copy)]
struct Strides {
    params: u64,
    colliders: u64,
    pins: u64,
}

/// Steps a [`Cloth`] on the GPU; the [`Solver`] the CPU twin is compared against.
pub struct GpuSolver {
    gpu: Gpu,
    cloth: Cloth,
    synced: bool,
    k: Kernels,
    b: Buffers,
    plan: Vec<Pass>,
    /// Bound position buffers by [`group_index`].
    step_groups: Vec<wgpu::BindGroup>,
    input_group: wgpu::BindGroup,
    batch_groups: Vec<wgpu::BindGroup>,
    frame_group: wgpu::BindGroup,
    gate_group: wgpu::BindGroup,
    strides: Strides,
    cap: u32,
    prepared: u32,
    recorded: u32,
    frame: u64,
    skipped: u64,
    sleeping: bool,
    wake_requested: bool,
    initial_constraints: u64,
    last: FrameMetrics,
}

use gpgpu_core::wgpu;

fn align_up(v: u64, a: u64) -> u64 {
    v.div_ceil(a) * a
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

    /// Uploads a built cloth, with the given knobs.
    pub fn with_tuning(gpu: &Gpu, cloth: Cloth, tuning: Tuning) -> Result<GpuSolver> {
        Self::build(gpu, cloth, tuning).map_err(Error::from)
    }

    fn build(gpu: &Gpu, cloth: Cloth, tuning: Tuning) -> gpgpu_core::Result<GpuSolver> {
        tuning.check(gpu)?;
        cloth
            .check_buffers()
            .map_err(|e| gpgpu_core::Error::invalid(e.to_string()))?;
        gpu.register_include("cloth/types.wgsl", TYPES);
        gpu.register_include("cloth/inputs.wgsl", INPUTS);
        gpu.register_include("cloth/control.wgsl", CONTROL);
        let f = cloth.flags();
        let on = |bit: u32| if f & bit != 0 { 1.0 } else { 0.0 };
        let sc = cloth.scene();
        let (method, iterations) = (sc.solver.method, sc.solver.iterations);
        let plan = plan(method, sc.solver.substeps, iterations, f);
        let step_consts = [
            ("WG", WG as f64),
            ("WIND", on(flags::WIND)),
            ("TURBULENCE", on(flags::TURBULENCE)),
            ("PINS", on(flags::PINS)),
            ("XPBD", on(flags::XPBD)),
            ("STRETCH", on(flags::STRETCH_LIMIT)),
            ("TETHERS", on(flags::TETHERS)),
            ("COLLIDERS", on(flags::COLLIDERS)),
        ];
        let frame_consts = [("WG", WG as f64), ("COLLIDERS", on(flags::COLLIDERS))];
        let dynamic = [(1, 0), (1, 1), (1, 2)];
        // SAFETY: the cloth's kernels index their workgroup and function arrays within bounds
        // by construction (span slots, the tile's ring of HALO, three constraint types) and
        // every loop has a fixed trip count or one bounded by a count the host checked.
        // They write every workgroup value they read, except span slots outside the cloth,
        // whose constraints are dead and dropped by a select.
        let opts = unsafe {
            KernelOptions::default()
                .dynamic(&dynamic)
                .uninit_workgroup_memory()
                .unchecked()
        };
        let kernel = |label, source, entry, constants: &[(&str, f64)]| {
            gpu.kernel_opts(
                &KernelDesc {
                    label,
                    source,
                    entry,
                    constants,
                },
                &opts,
            )
        };
        // On the file's first line (a comment), so compile errors keep step.wgsl's line numbers.
        let step_src = format!(
            "const TILE_W: u32 = {}u; const TILE_H: u32 = {}u; {STEP}",
            tuning.tile_w, tuning.tile_h
        );
        let step = |kind: PassKind| {
            let mut consts = step_consts.to_vec();
            match kind {
                PassKind::IntegrateJacobi => consts.push((
                    "FUSE_CONSTRAIN",
                    if fuses_constrain(method, iterations, f) {
                        1.0
                    } else {
                        0.0
                    },
                )),
                PassKind::EndFrame => {
                    if let Some(last) = plan.last() {
                        consts.push(("NORM_CUR", binding_of(0, last.cur, last.prev)));
                        consts.push(("NORM_PREV", binding_of(1, last.cur, last.prev)));
                    }
                }
                _ => {}
            }
            kernel("cloth/step.wgsl", &step_src, kind.entry(), &consts)
        };
        // Split counts are made once up front where the topology cannot change.
        let needed = |kind: PassKind| {
            plan.iter().any(|p| p.kind == kind)
                || (kind == PassKind::Split && method == SolverMethod::Jacobi)
        };
        let mut passes = Vec::with_capacity(PassKind::ALL.len());
        for kind in PassKind::ALL {
            passes.push(if needed(kind) {
                Some(step(kind)?)
            } else {
                None
            });
        }
        // The bind groups' layout: any step kernel's, since they share one module's bindings.
        let layout_kernel = match passes.iter().flatten().next() {
            Some(k) => k.clone(),
            None => step(PassKind::Integrate)?,
        };
        let k = Kernels {
            passes,
            save: kernel("cloth/frame.wgsl", FRAME, "save", &frame_consts)?,
            partial: kernel("cloth/frame.wgsl", FRAME, "metrics_partial", &frame_consts)?,
            final_: kernel("cloth/frame.wgsl", FRAME, "metrics_final", &frame_consts)?,
            gate: gpu.kernel("cloth/gate.wgsl", GATE, "gate")?,
        };

        let n = cloth.len();
        let (w, h) = (cloth.width as usize, cloth.height as usize);
        let cells = if w >= 2 && h >= 2 {
            (w - 1) * (h - 1)
        } else {
            0
        };
        let substeps = cloth.scene().solver.substeps as u64;
        let cap = MAX_FRAMES_PER_SUBMIT;
        let slots = cap as u64 * substeps;
        let l = gpu.limits();
        let align = (l
            .min_uniform_buffer_offset_alignment
            .max(l.min_storage_buffer_offset_alignment) as u64)
            .max(16);
        let strides = Strides {
            params: align_up(size_of::<SimParams>() as u64, align),
            colliders: align_up(
                (cloth.colliders.len().max(1) * size_of::<GpuCollider>()) as u64,
                align,
            ),
            pins: align_up((cloth.pins.len().max(1) * 16) as u64, align),
        };
        let words = |stride: u64| (stride * slots / 4) as usize;
        let partials = n.div_ceil(MWG);

        // The Verlet step gives a particle in no pin group its inverse mass as pos.w; doing it
        // up front lets the GPU read it there (an edited cloth may have other values).
        let mut cur = cloth.pos.clone();
        for ((p, r), &g) in cur.iter_mut().zip(&cloth.rest).zip(&cloth.pin_group) {
            if g == crate::model::NONE {
                p[3] = r[3];
            }
        }
        let pos = [
            Buffer::from_slice(gpu, &cur)?,
            Buffer::from_slice(gpu, &cloth.prev)?,
            Buffer::<[f32; 4]>::zeroed(gpu, n)?,
        ];
        let rest = Buffer::from_slice(gpu, &cloth.rest)?;
        let alive = Buffer::from_slice(gpu, &cloth.alive)?;
        let marks = Buffer::<u32>::zeroed(gpu, n)?;
        let pin_group = Buffer::from_slice(gpu, &cloth.pin_group)?;
        let tether_anchor = Buffer::from_slice(gpu, &cloth.tether_anchor)?;
        let tether_length = Buffer::from_slice(gpu, &cloth.tether_length)?;
        // Unused buffers still need one element to be bindable.
        let lambda = Buffer::<f32>::zeroed(gpu, if f & flags::XPBD != 0 { n * DIRS } else { 1 })?;
        let cell_force = Buffer::<[f32; 4]>::zeroed(
            gpu,
            if f & flags::WIND != 0 {
                (cells * 4).max(1)
            } else {
                1
            },
        )?;
        let split = Buffer::<f32>::from_slice(gpu, &vec![1.0; n])?;
        let params = Buffer::<u32>::zeroed(gpu, words(strides.params))?;
        let colliders = Buffer::<u32>::zeroed(gpu, words(strides.colliders))?;
        let pins = Buffer::<u32>::zeroed(gpu, words(strides.pins))?;
        let backup_pos = Buffer::from_slice(gpu, &cloth.pos)?;
        let backup_prev = Buffer::from_slice(gpu, &cloth.prev)?;
        let backup_alive = Buffer::from_slice(gpu, &cloth.alive)?;
        let partial_buf = Buffer::<f32>::zeroed(gpu, partials * SLOT)?;
        let ring = Buffer::<f32>::zeroed(gpu, (cap as usize + 1) * SLOT)?;
        let state = Buffer::<u32>::zeroed(gpu, 8)?;
        let frame_flags = Buffer::<u32>::zeroed(gpu, cap as usize)?;
        let sleep = cloth.scene().sleep.clone();
        let ctl = Buffer::from_slice(
            gpu,
            &[Control {
                n_partials: partials as u32,
                sleep_enabled: sleep.is_some() as u32,
                sleep_frames: sleep.as_ref().map_or(u32::MAX, |s| s.frames),
                sleep_speed: sleep.as_ref().map_or(0.0, |s| s.speed),
                last_slot: cap,
                _pad: [0; 3],
            }],
        )?;
        let max_dim = l.max_compute_workgroups_per_dimension;
        let fold = |groups: u64| {
            fold_groups(groups, max_dim).ok_or_else(|| gpgpu_core::Error::LimitExceeded {
                limit: "max_compute_workgroups_per_dimension",
                what: format!("cloth of {w} x {h} particles"),
                requested: groups,
                max: (max_dim as u64).pow(3),
            })
        };
        let mut real = Vec::with_capacity(15);
        real.extend(fold((n as u64).div_ceil(WG as u64))?);
        real.extend(fold((cells as u64).div_ceil(WG as u64))?);
        real.extend(fold(partials as u64)?);
        real.extend([1, 1, 1]);
        let tiles =
            w.div_ceil(tuning.tile_w as usize) as u64 * h.div_ceil(tuning.tile_h as usize) as u64;
        real.extend(fold(tiles)?);
        let args_real = Buffer::from_slice(gpu, &real)?;
        let args = Buffer::<u32>::zeroed(gpu, real.len())?;
        let batch_bufs: Vec<Buffer<BatchParams>> = crate::cpu::kernels::BATCHES
            .iter()
            .map(|&(d, class)| {
                Buffer::from_slice(
                    gpu,
                    &[BatchParams {
                        dir: d as u32,
                        class,
                    }],
                )
            })
            .collect::<gpgpu_core::Result<_>>()?;

        let mut step_groups = Vec::with_capacity(6);
        for cur in 0..3 {
            for prev in (0..3).filter(|&p| p != cur) {
                debug_assert_eq!(group_index(cur, prev), step_groups.len());
                step_groups.push(layout_kernel.bind(&[
                    pos[cur].binding(),
                    pos[3 - cur - prev].binding(),
                    pos[prev].binding(),
                    rest.binding(),
                    alive.binding(),
                    marks.binding(),
                    pin_group.binding(),
                    tether_anchor.binding(),
                    tether_length.binding(),
                    lambda.binding(),
                    cell_force.binding(),
                    split.binding(),
                ])?);
            }
        }
        let input_group = layout_kernel.bind_group(
            1,
            &[
                params.binding_bytes(0, size_of::<SimParams>() as u64)?,
                colliders.binding_bytes(0, strides.colliders)?,
                pins.binding_bytes(0, strides.pins)?,
            ],
        )?;
        let batch_groups = batch_bufs
            .iter()
            .map(|b| layout_kernel.bind_group(2, &[b.binding()]))
            .collect::<gpgpu_core::Result<Vec<_>>>()?;
        let frame_group = k.save.bind(&[
            pos[0].binding(),
            pos[1].binding(),
            alive.binding(),
            backup_pos.binding(),
            backup_prev.binding(),
            backup_alive.binding(),
            partial_buf.binding(),
            ring.binding(),
            state.binding(),
            frame_flags.binding(),
            ctl.binding(),
        ])?;
        let gate_group = k.gate.bind(&[
            state.binding(),
            args.binding(),
            args_real.binding(),
            frame_flags.binding(),
            ring.binding(),
            ctl.binding(),
        ])?;

        // The initial metrics seed the slot a sleeping frame repeats.
        let h_sub = cloth.substep_len();
        let last = measure(&cloth, &cloth.colliders_at(0.0, h_sub), h_sub);
        ring.write(
            cap as usize * SLOT,
            &metrics_slot(&last, cloth.alive_count().iter().sum()),
        )?;

        let initial_constraints = cloth.alive_count().iter().sum();
        let mut solver = GpuSolver {
            gpu: gpu.clone(),
            cloth,
            synced: true,
            k,
            b: Buffers {
                pos,
                alive,
                backup_pos,
                backup_prev,
                backup_alive,
                params,
                colliders,
                pins,
                ring,
                state,
                frame_flags,
                args,
                _rest: vec![rest, cell_force],
                _u32s: vec![marks, pin_group, tether_anchor, args_real],
                _f32s: vec![tether_length, lambda, split, partial_buf],
                _uniforms: batch_bufs,
                _ctl: ctl,
            },
            plan,
            step_groups,
            input_group,
            batch_groups,
            frame_group,
            gate_group,
            strides,
            cap,
            prepared: 0,
            recorded: 0,
            frame: 0,
            skipped: 0,
            sleeping: false,
            wake_requested: false,
            initial_constraints,
            last,
        };
        if f & flags::TEARING == 0 && method == SolverMethod::Jacobi {
            // Without tearing the topology never changes: the split counts are made once.
            solver.write_inputs(0, 1)?;
            let mut rec = gpu.recorder();
            let off = solver.offsets(0);
            let direct = fold((n as u64).div_ceil(WG as u64))?;
            rec.dispatch_with_offsets(
                solver.kernel(PassKind::Split)?,
                &[
                    &solver.step_groups[group_index(0, 1)],
                    &solver.input_group,
                    &solver.batch_groups[0],
                ],
                &off,
                direct,
            )?;
            rec.run()?;
        }
        Ok(solver)
    }

    fn kernel(&self, kind: PassKind) -> gpgpu_core::Result<&Kernel> {
        let at = PassKind::ALL.iter().position(|&k| k == kind);
        at.and_then(|i| self.k.passes[i].as_ref()).ok_or_else(|| {
            gpgpu_core::Error::invalid(format!("cloth pass {kind:?} was not planned"))
        })
    }

    /// Dynamic offsets (bytes) of substep slot `slot`.
    fn offsets(&self, slot: u64) -> [u32; 3] {
        let s = &self.strides;
        [
            (slot * s.params) as u32,
            (slot * s.colliders) as u32,
            (slot * s.pins) as u32,
        ]
    }

    /// Writes the substep inputs of `frames` frames starting at the current frame.
    fn write_inputs(&mut self, first_frame: u64, frames: u32) -> gpgpu_core::Result<()> {
        let substeps = self.cloth.scene().solver.substeps;
        let dt = self.cloth.scene().solver.dt;
        let s = self.strides;
        let slots = (frames * substeps) as usize;
        let mut params = vec![0u8; slots * s.params as usize];
        let mut colliders = vec![0u8; slots * s.colliders as usize];
        let mut pins = vec![0u8; slots * s.pins as usize];
        for f in 0..frames {
            let t = (first_frame + f as u64) as f64 * dt;
            for sub in 0..substeps {
                let slot = (f * substeps + sub) as usize;
                let inp = self.cloth.substep_inputs(t, sub);
                let at = slot * s.params as usize;
                params[at..at + size_of::<SimParams>()]
                    .copy_from_slice(bytemuck::bytes_of(&inp.params));
                let cb: &[u8] = bytemuck::cast_slice(&inp.colliders);
                let at = slot * s.colliders as usize;
                colliders[at..at + cb.len()].copy_from_slice(cb);
                let pb: &[u8] = bytemuck::cast_slice(&inp.pin_offsets);
                let at = slot * s.pins as usize;
                pins[at..at + pb.len()].copy_from_slice(pb);
            }
        }
        self.b.params.write(0, bytemuck::cast_slice(&params))?;
        self.b
            .colliders
            .write(0, bytemuck::cast_slice(&colliders))?;
        self.b.pins.write(0, bytemuck::cast_slice(&pins))?;
        Ok(())
    }

    /// Records frames `start..start + frames` of the prepared batch (inputs already written).
    fn record(&self, rec: &mut Recorder, start: u32, frames: u32) -> gpgpu_core::Result<()> {
        let substeps = self.cloth.scene().solver.substeps;
        let args = &self.b.args;
        for fr in start..start + frames {
            rec.dispatch(&self.k.gate, &[&self.gate_group], [1, 1, 1])?;
            let first = self.offsets((fr * substeps) as u64);
            let frame_groups = [&self.frame_group, &self.input_group];
            rec.dispatch_indirect_with_offsets(
                &self.k.save,
                &frame_groups,
                &first,
                args,
                ARG_PARTICLES,
            )?;
            for pass in &self.plan {
                let arg = match pass.kind {
                    PassKind::Wind => ARG_CELLS,
                    PassKind::IntegrateJacobi => ARG_TILES,
                    _ => ARG_PARTICLES,
                };
                rec.dispatch_indirect_with_offsets(
                    self.kernel(pass.kind)?,
                    &[
                        &self.step_groups[group_index(pass.cur, pass.prev)],
                        &self.input_group,
                        &self.batch_groups[pass.batch],
                    ],
                    &self.offsets((fr * substeps + pass.sub) as u64),
                    args,
                    arg,
                )?;
            }
            let last = self.offsets((fr * substeps + substeps - 1) as u64);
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
        self.b.frame_flags.write(0, &ff)?;
        self.b.state.write(ST_SLOT, &[0])?;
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
        let ring = self.b.ring.read_blocking()?;
        let state = self.b.state.read_blocking()?;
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
        Ok(())
    }

    /// Puts back the state saved at the start of the failed frame and clears the halt.
    fn restore(&mut self) -> gpgpu_core::Result<()> {
        let mut rec = self.gpu.recorder();
        rec.copy(&self.b.backup_pos, &self.b.pos[0])?;
        rec.copy(&self.b.backup_prev, &self.b.pos[1])?;
        rec.copy(&self.b.backup_alive, &self.b.alive)?;
        rec.run()?;
        self.b.state.write(ST_FAILED, &[0])?;
        self.synced = false;
        Ok(())
    }

    /// The Gpu this solver runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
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
            self.cloth.pos = self.b.pos[0].read_blocking()?;
            self.cloth.prev = self.b.pos[1].read_blocking()?;
            self.cloth.alive = self.b.alive.read_blocking()?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Replays a plan's buffer roles: every pass must find the state the one before left.
    fn end_state(passes: &[Pass]) -> (usize, usize) {
        let (mut cur, mut prev) = (0, 1);
        for p in passes {
            assert_eq!((p.cur, p.prev), (cur, prev), "{p:?}");
            match p.kind {
                PassKind::IntegrateJacobi => (cur, prev) = (3 - cur - prev, cur),
                PassKind::Jacobi | PassKind::Colored | PassKind::Stretch | PassKind::Constrain => {
                    cur = 3 - cur - prev
                }
                PassKind::EndFrame => (cur, prev) = (0, 1),
                _ => {}
            }
        }
        (cur, prev)
    }

    #[test]
    fn a_plain_substep_is_one_pass_and_every_plan_ends_in_place() {
        let drape = flags::COLLIDERS;
        let p = plan(SolverMethod::Jacobi, 30, 1, drape);
        assert_eq!(p.len(), 30);
        assert!(p.iter().all(|p| p.kind == PassKind::IntegrateJacobi));
        assert!(fuses_constrain(SolverMethod::Jacobi, 1, drape));
        assert!(!fuses_constrain(SolverMethod::Jacobi, 2, drape));
        assert!(!fuses_constrain(
            SolverMethod::Jacobi,
            1,
            drape | flags::STRETCH_LIMIT
        ));

        // The layouts a frame can end in: Jacobi substeps rotate all three buffers or trade the
        // first two, coloured ones keep `prev` in place ((0, 2) cannot occur).
        let mut ends = std::collections::HashSet::new();
        for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
            for substeps in 1..=4 {
                for iterations in 1..=3 {
                    for f in [
                        0,
                        drape,
                        flags::STRETCH_LIMIT | flags::TEARING | flags::WIND,
                    ] {
                        let p = plan(method, substeps, iterations, f);
                        assert_eq!(end_state(&p), (0, 1));
                        let last = p.last().unwrap();
                        if last.kind == PassKind::EndFrame {
                            ends.insert((last.cur, last.prev));
                        }
                    }
                }
            }
        }
        let want = [(2, 0), (1, 2), (1, 0), (2, 1)];
        assert_eq!(ends, want.into_iter().collect(), "{ends:?}");
        for (cur, prev) in [(0, 1), (1, 0), (2, 1)] {
            assert_eq!(binding_of(cur, cur, prev), 0.0);
            assert_eq!(binding_of(prev, cur, prev), 2.0);
            assert_eq!(binding_of(3 - cur - prev, cur, prev), 1.0);
        }
        let idx: std::collections::HashSet<_> = (0..3)
            .flat_map(|c| {
                (0..3)
                    .filter(move |&p| p != c)
                    .map(move |p| group_index(c, p))
            })
            .collect();
        assert_eq!(idx, (0..6).collect());
    }
}
