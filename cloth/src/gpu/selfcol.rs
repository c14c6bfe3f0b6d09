//! The self-collision passes on the GPU (`selfcol.wgsl`), mirroring [`crate::selfcol`]: their
//! kernels, the grid ([`kernels::hash`]) over the binned positions, and their bind groups.

use ::kernels::hash::{GridBuilder, GridPlan, HashGridParams};
use gpgpu_core::{
    BindingSpec, Buffer, Gpu, Kernel, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::WG;
use super::buffers::State;
use super::plan::{PassKind, group_index};
use super::shaders::{self, SHADERS};
use crate::selfcol::SelfParams;

const BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read_write::<[f32; 4]>("pos_in"),
    BindingSpec::read_write::<[f32; 4]>("pos_out"),
    BindingSpec::read_write::<[f32; 4]>("prev"),
    BindingSpec::read::<[f32; 4]>("rest"),
    BindingSpec::read_write::<[f32; 4]>("built"),
    BindingSpec::uniform::<SelfParams>("sp"),
    BindingSpec::uniform::<HashGridParams>("grid"),
    BindingSpec::read::<[u32; 2]>("hash_ranges"),
    BindingSpec::read::<u32>("hash_order"),
];

// SAFETY: every index is a particle below `sp.n` (the buffers' length), a grid entry from the
// include (below the table's size) or a sorted slot of a range the grid build wrote (below n);
// the loops run over 27 cells and such ranges.
const OPTIONS: KernelOptions<'static> = unsafe { KernelOptions::DEFAULT.unchecked() };

const SPEC: KernelSpec<'static> =
    KernelSpec::new("cloth/selfcol.wgsl", shaders::SELFCOL, "self_collide")
        .lib(&SHADERS)
        .bindings(BINDINGS)
        .options(OPTIONS);

/// The entry point of a self-collision pass.
pub(super) fn entry(kind: PassKind) -> Option<&'static str> {
    Some(match kind {
        PassKind::SelfClamp => "self_clamp",
        PassKind::SelfBin => "self_bin",
        PassKind::SelfCollide => "self_collide",
        PassKind::SelfFriction => "self_collide_friction",
        _ => return None,
    })
}

/// Calls `f` with the spec of every self-collision kernel.
pub(super) fn for_each_spec(mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    for kind in PassKind::SELF {
        let e = entry(kind).expect("a self-collision pass");
        f(&SPEC.entry(e).constants(&[("WG", Value::U32(WG))]))?;
    }
    Ok(())
}

/// The self-collision kernels, buffers and groups of one solver.
pub(super) struct SelfGpu {
    kernels: Vec<Kernel>,
    /// Group 0 for every role of the three position buffers, by [`group_index`].
    groups: Vec<gpgpu_core::wgpu::BindGroup>,
    grid: GridPlan,
    _built: Buffer<[f32; 4]>,
    _params: Buffer<SelfParams>,
}

impl SelfGpu {
    pub(super) fn new(gpu: &Gpu, sp: &SelfParams, state: &State) -> Result<SelfGpu> {
        let mut kernels = Vec::new();
        for_each_spec(|spec| {
            kernels.push(gpu.kernel(spec)?);
            Ok(())
        })?;
        let n = state.pos[0].len();
        let built = Buffer::<[f32; 4]>::zeroed(gpu, n)?;
        let params = Buffer::from_slice(gpu, std::slice::from_ref(sp))?;
        let grid = GridBuilder::new(gpu)?.plan(&built, &sp.grid_spec())?;
        let mut groups = Vec::with_capacity(6);
        for cur in 0..3 {
            for prev in (0..3).filter(|&p| p != cur) {
                debug_assert_eq!(group_index(cur, prev), groups.len());
                groups.push(kernels[0].bind_named(&[
                    ("pos_in", state.pos[cur].binding()),
                    ("pos_out", state.pos[3 - cur - prev].binding()),
                    ("prev", state.pos[prev].binding()),
                    ("rest", state.rest.binding()),
                    ("built", built.binding()),
                    ("sp", params.binding()),
                    ("grid", grid.params().binding()),
                    ("hash_ranges", grid.ranges().binding()),
                    ("hash_order", grid.order().binding()),
                ])?);
            }
        }
        Ok(SelfGpu {
            kernels,
            groups,
            grid,
            _built: built,
            _params: params,
        })
    }

    /// Records pass `kind` with the position roles `cur`, `prev`, dispatched by the gate's
    /// per-particle arguments; the bin pass also records the grid's build after it.
    pub(super) fn record(
        &self,
        rec: &mut Recorder,
        kind: PassKind,
        cur: usize,
        prev: usize,
        args: &Buffer<u32>,
        arg: usize,
    ) -> Result<()> {
        let k = PassKind::SELF
            .iter()
            .position(|&s| s == kind)
            .ok_or_else(|| {
                gpgpu_core::Error::invalid(format!("{kind:?} is no self-collision pass"))
            })?;
        rec.dispatch_indirect(
            &self.kernels[k],
            &[&self.groups[group_index(cur, prev)]],
            args,
            arg,
        )?;
        if kind == PassKind::SelfBin {
            self.grid.record(rec)?;
        }
        Ok(())
    }
}
