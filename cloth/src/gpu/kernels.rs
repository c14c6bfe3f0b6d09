//! The solver's kernels, declared once: the host twins of the WGSL structs they read, every
//! binding by name and type, and the constants a solver configuration compiles them with.
//! [`KernelConfig::for_each_spec`] hands out the very specs [`Kernels::build`] compiles, so that a
//! test validates every module under every set of constants the solver can ask for.

use gpgpu_core::{BindingSpec, Gpu, Kernel, KernelOptions, KernelSpec, Result, Value};

use super::WG;
use super::plan::{Pass, PassKind, SelfPlan, binding_of, fuses_constrain, needs, plan};
use super::shaders::{self, SHADERS};
use super::tuning::Tuning;
use crate::model::{Cloth, GpuCollider, PinOffset, SimParams, flags};
use crate::scene::SolverMethod;

gpgpu_core::host_struct! {
    /// Frame control, shared by the gate and the metrics (control.wgsl's `Control`).
    #[derive(Debug, Default)]
    pub(super) struct Control {
        /// Workgroups of `metrics_partial` per world, each leaving one partial slot.
        pub(super) n_partials: u32,
        pub(super) sleep_enabled: u32,
        /// Calm frames before the cloth sleeps.
        pub(super) sleep_frames: u32,
        /// Below this maximum speed a frame counts as calm, m/s.
        pub(super) sleep_speed: f32,
        /// The ring slot holding the last frame's metrics, which sleeping frames repeat.
        pub(super) last_slot: u32,
        /// Worlds in the buffers (1: a lone cloth); each has `n_partials` partials and
        /// `last_slot + 1` ring slots.
        pub(super) worlds: u32,
        /// Particles per world.
        pub(super) world_len: u32,
        pub(super) pad2: u32,
    }
}

gpgpu_core::host_struct! {
    /// A coloured Gauss-Seidel batch (step.wgsl's `Batch`): owner direction and class.
    #[derive(Debug, Default)]
    pub(super) struct BatchParams {
        pub(super) dir: u32,
        pub(super) cls: u32,
    }
}

/// Per-substep inputs (inputs.wgsl), group 1 of the step and frame modules; each dispatch picks
/// its substep's slot by dynamic offsets.
const INPUTS: [BindingSpec<'static>; 4] = [
    BindingSpec::uniform::<SimParams>("p"),
    BindingSpec::read::<GpuCollider>("colliders"),
    BindingSpec::read::<PinOffset>("pins"),
    BindingSpec::read::<f32>("volume_data"),
];
const DYNAMIC: &[&str] = &["p", "colliders", "pins"];

const STEP_BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read_write::<[f32; 4]>("pos_in"),
    BindingSpec::read_write::<[f32; 4]>("pos_out"),
    BindingSpec::read_write::<[f32; 4]>("prev"),
    BindingSpec::read::<[f32; 4]>("rest"),
    BindingSpec::read_write::<u32>("alive"),
    BindingSpec::read_write::<u32>("marks"),
    BindingSpec::read::<u32>("pin_group"),
    BindingSpec::read::<u32>("tether_anchor"),
    BindingSpec::read::<f32>("tether_length"),
    BindingSpec::read_write::<f32>("lambda"),
    BindingSpec::read_write::<[f32; 4]>("cell_force"),
    BindingSpec::read_write::<f32>("split"),
    BindingSpec::read::<SimParams>("worlds"),
    INPUTS[0],
    INPUTS[1],
    INPUTS[2],
    INPUTS[3],
    BindingSpec::uniform::<BatchParams>("batch"),
];

const FRAME_BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read::<[f32; 4]>("pos"),
    BindingSpec::read::<[f32; 4]>("prev"),
    BindingSpec::read::<u32>("alive"),
    BindingSpec::read_write::<[f32; 4]>("backup_pos"),
    BindingSpec::read_write::<[f32; 4]>("backup_prev"),
    BindingSpec::read_write::<u32>("backup_alive"),
    BindingSpec::read_write::<f32>("partials"),
    BindingSpec::read_write::<f32>("ring"),
    BindingSpec::read_write::<u32>("state"),
    BindingSpec::read::<u32>("frame_flags"),
    BindingSpec::uniform::<Control>("ctl"),
    BindingSpec::read::<SimParams>("worlds"),
    INPUTS[0],
    INPUTS[1],
    INPUTS[2],
    INPUTS[3],
];

const GATE_BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read_write::<u32>("state"),
    BindingSpec::read_write::<u32>("args"),
    BindingSpec::read::<u32>("args_real"),
    BindingSpec::read::<u32>("frame_flags"),
    BindingSpec::read_write::<f32>("ring"),
    BindingSpec::uniform::<Control>("ctl"),
];

// SAFETY: the step and frame kernels index their workgroup and function arrays within bounds
// by construction (span slots, the tile's ring of HALO, three constraint types) and every loop
// has a fixed trip count or one bounded by a count the host checked. They write every
// workgroup value they read, except span slots outside the cloth, whose constraints are dead
// and dropped by a select.
const OPTIONS: KernelOptions<'static> = unsafe {
    KernelOptions::DEFAULT
        .dynamic(DYNAMIC)
        .uninit_workgroup_memory()
        .unchecked()
};

const STEP: KernelSpec<'static> = KernelSpec::new("cloth/step.wgsl", shaders::STEP, "integrate")
    .lib(&SHADERS)
    .bindings(STEP_BINDINGS)
    .options(OPTIONS);

const FRAME: KernelSpec<'static> = KernelSpec::new("cloth/frame.wgsl", shaders::FRAME, "save")
    .lib(&SHADERS)
    .bindings(FRAME_BINDINGS)
    .options(OPTIONS);

/// One invocation a frame, with the layer's default options.
const GATE: KernelSpec<'static> = KernelSpec::new("cloth/gate.wgsl", shaders::GATE, "gate")
    .lib(&SHADERS)
    .bindings(GATE_BINDINGS);

/// The frame module's entry points, in build order.
const FRAME_ENTRIES: [(Role, &str); 3] = [
    (Role::Save, "save"),
    (Role::Partial, "metrics_partial"),
    (Role::Final, "metrics_final"),
];

/// What a kernel is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Pass(PassKind),
    Save,
    Partial,
    Final,
    Gate,
    SelfCollision,
}

/// What decides which kernels the GPU solver builds and the constants it builds them with:
/// the solver method and counts, the scene's features and the tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KernelConfig {
    /// Jacobi or coloured Gauss-Seidel.
    pub method: SolverMethod,
    /// Substeps per frame (the plan's buffer rotation, hence `end_frame`'s constants).
    pub substeps: u32,
    /// Constraint iterations per substep (whether the fused pass constrains).
    pub iterations: u32,
    /// The scene's [`flags`] bits.
    pub flags: u32,
    /// The fused pass's tile.
    pub tuning: Tuning,
    /// Self-collision's passes and rebuild interval (zeros when off).
    pub selfcol: SelfPlan,
    /// Several worlds share the buffers ([`crate::GpuWorlds`]): the step reads each world's
    /// parameters. Off, that path is compiled out and the substep's uniform is read as it is.
    pub worlds: bool,
}

impl KernelConfig {
    /// The configuration of `cloth`'s solver with the knobs `tuning`.
    pub fn of(cloth: &Cloth, tuning: Tuning) -> Self {
        let s = &cloth.scene().solver;
        Self {
            method: s.method,
            substeps: s.substeps,
            iterations: s.iterations,
            flags: cloth.flags(),
            tuning,
            selfcol: crate::selfcol::SelfParams::of(cloth).map_or(SelfPlan::default(), |sp| {
                SelfPlan {
                    iterations: sp.iterations,
                    rebuild: sp.rebuild,
                }
            }),
            worlds: false,
        }
    }

    /// A frame's dispatches under this configuration.
    pub(super) fn plan(&self) -> Vec<Pass> {
        plan(
            self.method,
            self.substeps,
            self.iterations,
            self.flags,
            self.selfcol,
        )
    }

    /// Calls `f` with every kernel spec the solver builds for this configuration, in the order
    /// it builds them.
    pub fn for_each_spec(&self, mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
        self.each(&self.plan(), |_, spec| f(spec))
    }

    /// Calls `f` with every kernel `plan` needs, by role.
    fn each(
        &self,
        plan: &[Pass],
        mut f: impl FnMut(Role, &KernelSpec<'_>) -> Result<()>,
    ) -> Result<()> {
        let defines = self.step_defines();
        for kind in PassKind::ALL {
            if needs(plan, self.method, kind) {
                let constants = self.step_constants(kind, plan);
                let spec = STEP
                    .entry(kind.entry())
                    .defines(&defines)
                    .constants(&constants);
                f(Role::Pass(kind), &spec)?;
            }
        }
        let constants = self.frame_constants();
        for (role, entry) in FRAME_ENTRIES {
            f(role, &FRAME.entry(entry).constants(&constants))?;
        }
        f(Role::Gate, &GATE)?;
        if self.flags & flags::SELF_COLLISION != 0 {
            // Built by the solver's `SelfGpu`; handed out here for the test that validates
            // every spec.
            super::selfcol::for_each_spec(|spec| f(Role::SelfCollision, spec))?;
        }
        Ok(())
    }

    /// `const`s, not overrides: SLOTS, made from the tile, sizes function-scope arrays, which
    /// WGSL sizes by constant expressions only.
    fn step_defines(&self) -> [(&'static str, Value); 2] {
        [
            ("TILE_W", Value::U32(self.tuning.tile_w)),
            ("TILE_H", Value::U32(self.tuning.tile_h)),
        ]
    }

    fn on(&self, bit: u32) -> Value {
        Value::Bool(self.flags & bit != 0)
    }

    /// The feature switches of step.wgsl, and what pass `kind` adds to them.
    fn step_constants(&self, kind: PassKind, plan: &[Pass]) -> Vec<(&'static str, Value)> {
        let mut c = vec![
            ("WG", Value::U32(WG)),
            ("WIND", self.on(flags::WIND)),
            ("TURBULENCE", self.on(flags::TURBULENCE)),
            ("PINS", self.on(flags::PINS)),
            ("XPBD", self.on(flags::XPBD)),
            ("STRETCH", self.on(flags::STRETCH_LIMIT)),
            ("TETHERS", self.on(flags::TETHERS)),
            ("COLLIDERS", self.on(flags::COLLIDERS)),
            ("MESH_COLLIDERS", self.on(flags::MESH_COLLIDERS)),
            ("TURNING", self.on(flags::TURNING)),
            ("WORLDS", Value::Bool(self.worlds)),
        ];
        match kind {
            PassKind::IntegrateJacobi => c.push((
                "FUSE_CONSTRAIN",
                Value::Bool(fuses_constrain(self.method, self.iterations, self.flags)),
            )),
            PassKind::EndFrame => {
                if let Some(last) = plan.last() {
                    c.push(("NORM_CUR", Value::U32(binding_of(0, last.cur, last.prev))));
                    c.push(("NORM_PREV", Value::U32(binding_of(1, last.cur, last.prev))));
                }
            }
            _ => {}
        }
        c
    }

    fn frame_constants(&self) -> [(&'static str, Value); 3] {
        [
            ("WG", Value::U32(WG)),
            ("COLLIDERS", self.on(flags::COLLIDERS)),
            ("MESH_COLLIDERS", self.on(flags::MESH_COLLIDERS)),
        ]
    }
}

/// The compiled kernels of one solver.
pub(super) struct Kernels {
    /// The passes the plan uses, in `PassKind::ALL` order; `None` where unused.
    passes: Vec<Option<Kernel>>,
    pub(super) save: Kernel,
    pub(super) partial: Kernel,
    pub(super) final_: Kernel,
    pub(super) gate: Kernel,
}

impl Kernels {
    /// Compiles (or fetches from `gpu`'s cache) the kernels `plan` needs under `cfg`.
    pub(super) fn build(gpu: &Gpu, cfg: &KernelConfig, plan: &[Pass]) -> Result<Kernels> {
        let mut passes = vec![None; PassKind::ALL.len()];
        let (mut save, mut partial, mut final_, mut gate) = (None, None, None, None);
        cfg.each(plan, |role, spec| {
            let k = Some(gpu.kernel(spec)?);
            match role {
                Role::Pass(kind) => passes[index(kind)] = k,
                Role::Save => save = k,
                Role::Partial => partial = k,
                Role::Final => final_ = k,
                Role::Gate => gate = k,
                Role::SelfCollision => {}
            }
            Ok(())
        })?;
        let built = |k: Option<Kernel>, what: &str| {
            k.ok_or_else(|| gpgpu_core::Error::invalid(format!("cloth kernel {what} not built")))
        };
        Ok(Kernels {
            passes,
            save: built(save, "save")?,
            partial: built(partial, "metrics_partial")?,
            final_: built(final_, "metrics_final")?,
            gate: built(gate, "gate")?,
        })
    }

    /// Pass `kind`'s kernel, where the plan has it.
    pub(super) fn pass(&self, kind: PassKind) -> Result<&Kernel> {
        self.passes[index(kind)].as_ref().ok_or_else(|| {
            gpgpu_core::Error::invalid(format!("cloth pass {kind:?} was not planned"))
        })
    }

    /// A step kernel, whose layout every step bind group has (they share one module's
    /// bindings).
    pub(super) fn step_layout(&self) -> Result<&Kernel> {
        self.passes
            .iter()
            .flatten()
            .next()
            .ok_or_else(|| gpgpu_core::Error::invalid("no cloth step kernel was built"))
    }
}

fn index(kind: PassKind) -> usize {
    PassKind::ALL
        .iter()
        .position(|&k| k == kind)
        .expect("every pass kind is in PassKind::ALL")
}
