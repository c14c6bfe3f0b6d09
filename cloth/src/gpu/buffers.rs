//! The solver's buffers, by what they hold: the cloth's state, the per-substep input slots, the
//! frame's save, metrics and control, and the indirect dispatch arguments.

use gpgpu_core::{Binding, Buffer, Gpu, Kernel, Result, fold_groups, wgpu};

use super::kernels::{BatchParams, Control, Kernels};
use super::tuning::Tuning;
use super::{MWG, SLOT, WG};
use crate::model::{Cloth, DIRS, GpuCollider, NONE, PinOffset, SimParams, SubstepInputs, flags};

/// Folds `groups` workgroups of a pass over `cloth` into a grid within the adapter's
/// per-dimension limit.
pub(super) fn fold(gpu: &Gpu, cloth: &Cloth, groups: u64) -> Result<[u32; 3]> {
    let max_dim = gpu.limits().max_compute_workgroups_per_dimension;
    fold_groups(groups, max_dim).ok_or_else(|| gpgpu_core::Error::LimitExceeded {
        limit: "max_compute_workgroups_per_dimension",
        what: format!("cloth of {} x {} particles", cloth.width, cloth.height),
        requested: groups,
        max: (max_dim as u64).pow(3),
    })
}

/// Cells of the grid (quads between four particles), which the wind pass runs over.
fn cells(cloth: &Cloth) -> usize {
    let (w, h) = (cloth.width as usize, cloth.height as usize);
    if w >= 2 && h >= 2 {
        (w - 1) * (h - 1)
    } else {
        0
    }
}

/// Workgroups of `metrics_partial` per world, each reducing `MWG` of its particles to one
/// partial slot.
fn partials(cloth: &Cloth, worlds: u32) -> usize {
    (cloth.len() / worlds as usize).div_ceil(MWG)
}

/// What the buffers hold besides the cloth: one world (a lone cloth), or several stacked along
/// the rows ([`crate::worlds`]), each with its parameters, and then inputs that no substep
/// changes.
pub(super) struct WorldSetup {
    /// Each world's parameters (for a lone cloth one entry, unread: its are the substep's).
    pub(super) params: Vec<SimParams>,
    /// The inputs of every substep, where they never change (several worlds): written once
    /// to a single slot that every dispatch reads.
    pub(super) fixed: Option<SubstepInputs>,
}

impl WorldSetup {
    /// A lone cloth.
    pub(super) fn lone(cloth: &Cloth) -> Self {
        Self {
            params: vec![cloth.substep_inputs(0.0, 0).params],
            fixed: None,
        }
    }

    /// Worlds in the buffers.
    pub(super) fn count(&self) -> u32 {
        self.params.len() as u32
    }
}

/// The cloth's per-particle buffers, bound to the step module's group 0.
pub(super) struct State {
    /// Current positions (w: inverse mass), previous positions, and a third for the rotation.
    pub(super) pos: [Buffer<[f32; 4]>; 3],
    pub(super) rest: Buffer<[f32; 4]>,
    pub(super) alive: Buffer<u32>,
    pub(super) marks: Buffer<u32>,
    pub(super) pin_group: Buffer<u32>,
    pub(super) tether_anchor: Buffer<u32>,
    pub(super) tether_length: Buffer<f32>,
    pub(super) lambda: Buffer<f32>,
    pub(super) cell_force: Buffer<[f32; 4]>,
    pub(super) split: Buffer<f32>,
    /// Per-world parameters ([`WorldSetup::params`]).
    pub(super) worlds: Buffer<SimParams>,
}

impl State {
    fn new(gpu: &Gpu, cloth: &Cloth, worlds: &WorldSetup) -> Result<Self> {
        let n = cloth.len();
        let f = cloth.flags();
        // The Verlet step gives a particle in no pin group its inverse mass as pos.w; doing it
        // up front lets the GPU read it there (an edited cloth may have other values).
        let mut cur = cloth.pos.clone();
        for ((p, r), &g) in cur.iter_mut().zip(&cloth.rest).zip(&cloth.pin_group) {
            if g == NONE {
                p[3] = r[3];
            }
        }
        // Unused buffers still need one element to be bindable.
        let lambda_len = if f & flags::XPBD != 0 { n * DIRS } else { 1 };
        let cell_len = if f & flags::WIND != 0 {
            (cells(cloth) * 4).max(1)
        } else {
            1
        };
        Ok(Self {
            pos: [
                Buffer::from_slice(gpu, &cur)?,
                Buffer::from_slice(gpu, &cloth.prev)?,
                Buffer::zeroed(gpu, n)?,
            ],
            rest: Buffer::from_slice(gpu, &cloth.rest)?,
            alive: Buffer::from_slice(gpu, &cloth.alive)?,
            marks: Buffer::zeroed(gpu, n)?,
            pin_group: Buffer::from_slice(gpu, &cloth.pin_group)?,
            tether_anchor: Buffer::from_slice(gpu, &cloth.tether_anchor)?,
            tether_length: Buffer::from_slice(gpu, &cloth.tether_length)?,
            lambda: Buffer::zeroed(gpu, lambda_len)?,
            cell_force: Buffer::zeroed(gpu, cell_len)?,
            split: Buffer::from_slice(gpu, &vec![1.0; n])?,
            worlds: Buffer::from_slice(gpu, &worlds.params)?,
        })
    }
}

/// One per-substep input: a slot per substep of a submit, `stride` bytes apart (a multiple of
/// the dynamic-offset alignment), each holding `window` bytes the kernels read.
///
/// The buffer is bytes, bound untyped: a stride that meets the alignment is not in general a
/// multiple of the element's size (208-byte `SimParams`, 192-byte colliders), so the buffer is no
/// array of them. The kernel specs name the element types, and the kernels check them against
/// the WGSL structs when they are created.
pub(crate) struct Slots {
    pub(crate) buf: Buffer<u32>,
    stride: u64,
    window: u64,
}

impl Slots {
    pub(crate) fn new(gpu: &Gpu, window: u64, align: u64, slots: u64) -> Result<Self> {
        let stride = window.div_ceil(align) * align;
        Ok(Self {
            buf: Buffer::zeroed(gpu, (stride * slots / 4) as usize)?,
            stride,
            window,
        })
    }

    /// Slot 0's window; each dispatch moves it to its substep's slot by a dynamic offset.
    pub(crate) fn binding(&self) -> Result<Binding<'_>> {
        self.buf.bytes_binding_window(0, self.window)
    }

    /// The dynamic offset of slot `slot`, bytes.
    pub(crate) fn offset(&self, slot: u64) -> u32 {
        (slot * self.stride) as u32
    }

    /// Zeroed host words for the first `slots` slots (a stride is a multiple of 16 bytes).
    pub(crate) fn staging(&self, slots: usize) -> Vec<u32> {
        vec![0; slots * self.stride as usize / 4]
    }

    /// Copies `bytes` to the start of slot `slot` of `staging`.
    pub(crate) fn put(&self, staging: &mut [u32], slot: usize, bytes: &[u8]) {
        let at = slot * self.stride as usize;
        bytemuck::cast_slice_mut::<u32, u8>(staging)[at..at + bytes.len()].copy_from_slice(bytes);
    }
}

/// The per-substep inputs (inputs.wgsl), bound to group 1 of the step and frame modules.
pub(super) struct Inputs {
    params: Slots,
    colliders: Slots,
    pins: Slots,
    /// The mesh colliders' fields ([`Cloth::volume_data`]), written once.
    volumes: Buffer<f32>,
    /// One slot, written once, for every substep ([`WorldSetup::fixed`]).
    fixed: bool,
}

impl Inputs {
    fn new(gpu: &Gpu, cloth: &Cloth, cap: u32, worlds: &WorldSetup) -> Result<Self> {
        let slots = match worlds.fixed {
            Some(_) => 1,
            None => cap as u64 * cloth.scene().solver.substeps as u64,
        };
        let l = gpu.limits();
        let align = (l
            .min_uniform_buffer_offset_alignment
            .max(l.min_storage_buffer_offset_alignment) as u64)
            .max(16);
        let up = |bytes: usize| (bytes as u64).div_ceil(align) * align;
        let (nc, np) = match &worlds.fixed {
            Some(f) => (f.colliders.len(), f.pin_offsets.len()),
            None => (cloth.colliders.len(), cloth.pins.len()),
        };
        let colliders = nc.max(1) * size_of::<GpuCollider>();
        let pins = np.max(1) * size_of::<PinOffset>();
        let mut inputs = Self {
            params: Slots::new(gpu, size_of::<SimParams>() as u64, align, slots)?,
            // The collider and pin windows span their whole slot (the step kernels bound the
            // colliders by `p.collider_count`, the pin groups by the window's `arrayLength`).
            colliders: Slots::new(gpu, up(colliders), align, slots)?,
            pins: Slots::new(gpu, up(pins), align, slots)?,
            volumes: volume_buffer(gpu, cloth)?,
            fixed: false,
        };
        if let Some(f) = &worlds.fixed {
            inputs.write(1, |_| f.clone())?;
            inputs.fixed = true;
        }
        Ok(inputs)
    }

    /// The dynamic offsets of substep slot `slot`, in binding order (slot 0's for fixed
    /// inputs).
    pub(super) fn offsets(&self, slot: u64) -> [u32; 3] {
        let slot = if self.fixed { 0 } else { slot };
        [
            self.params.offset(slot),
            self.colliders.offset(slot),
            self.pins.offset(slot),
        ]
    }

    /// Uploads the inputs of the first `slots` slots, slot `k`'s made by `inputs(k)`.
    pub(super) fn write(
        &self,
        slots: usize,
        mut inputs: impl FnMut(usize) -> SubstepInputs,
    ) -> Result<()> {
        if self.fixed {
            return Ok(());
        }
        let mut params = self.params.staging(slots);
        let mut colliders = self.colliders.staging(slots);
        let mut pins = self.pins.staging(slots);
        for k in 0..slots {
            let inp = inputs(k);
            self.params
                .put(&mut params, k, bytemuck::bytes_of(&inp.params));
            self.colliders
                .put(&mut colliders, k, bytemuck::cast_slice(&inp.colliders));
            self.pins
                .put(&mut pins, k, bytemuck::cast_slice(&inp.pin_offsets));
        }
        self.params.buf.write(0, &params)?;
        self.colliders.buf.write(0, &colliders)?;
        self.pins.buf.write(0, &pins)?;
        Ok(())
    }
}

/// The fields in one binding, refused with the numbers where they do not fit the device's.
fn volume_buffer(gpu: &Gpu, cloth: &Cloth) -> Result<Buffer<f32>> {
    let data = cloth.volume_data();
    let bytes = std::mem::size_of_val(data) as u64;
    let limit = gpu.limits().max_storage_buffer_binding_size;
    if bytes > limit {
        return Err(gpgpu_core::Error::invalid(format!(
            "the mesh colliders' fields hold {} voxels ({bytes} bytes), more than one binding of \
             this adapter holds ({limit} bytes): lower their resolution",
            data.len()
        )));
    }
    Buffer::from_slice(gpu, data)
}

/// What the frame kernels keep: the state saved at a frame's start, the metrics and their ring,
/// and the frame control.
pub(super) struct Frame {
    pub(super) backup_pos: Buffer<[f32; 4]>,
    pub(super) backup_prev: Buffer<[f32; 4]>,
    pub(super) backup_alive: Buffer<u32>,
    pub(super) partials: Buffer<f32>,
    /// A metrics slot per frame of a submit, and one more holding the last frame's.
    pub(super) ring: Buffer<f32>,
    /// Control words (control.wgsl's `ST_*`).
    pub(super) state: Buffer<u32>,
    /// Per frame of a submit: `FLAG_AWAKE`, `FLAG_SCRIPTED`.
    pub(super) frame_flags: Buffer<u32>,
    pub(super) ctl: Buffer<Control>,
}

impl Frame {
    fn new(gpu: &Gpu, cloth: &Cloth, cap: u32, worlds: u32) -> Result<Self> {
        let sleep = cloth.scene().sleep.as_ref();
        let ctl = Control {
            n_partials: partials(cloth, worlds) as u32,
            sleep_enabled: sleep.is_some() as u32,
            sleep_frames: sleep.map_or(u32::MAX, |s| s.frames),
            sleep_speed: sleep.map_or(0.0, |s| s.speed),
            last_slot: cap,
            worlds,
            world_len: (cloth.len() / worlds as usize) as u32,
            ..Control::default()
        };
        let worlds = worlds as usize;
        Ok(Self {
            backup_pos: Buffer::from_slice(gpu, &cloth.pos)?,
            backup_prev: Buffer::from_slice(gpu, &cloth.prev)?,
            backup_alive: Buffer::from_slice(gpu, &cloth.alive)?,
            partials: Buffer::zeroed(gpu, partials(cloth, worlds as u32) * worlds * SLOT)?,
            ring: Buffer::zeroed(gpu, (cap as usize + 1) * SLOT * worlds)?,
            state: Buffer::zeroed(gpu, 8 + worlds)?,
            frame_flags: Buffer::zeroed(gpu, cap as usize)?,
            ctl: Buffer::from_slice(gpu, &[ctl])?,
        })
    }
}

/// Indirect-argument triples in [`Dispatch::args`], by what the passes run over.
pub(super) const ARG_PARTICLES: usize = 0;
pub(super) const ARG_CELLS: usize = 3;
pub(super) const ARG_PARTIALS: usize = 6;
pub(super) const ARG_ONE: usize = 9;
pub(super) const ARG_TILES: usize = 12;

/// What the passes dispatch over: the indirect arguments the gate writes each frame (the real
/// ones, or zeros where the frame does not run), and the coloured batches' parameters.
pub(super) struct Dispatch {
    pub(super) args: Buffer<u32>,
    pub(super) args_real: Buffer<u32>,
    pub(super) batches: Vec<Buffer<BatchParams>>,
}

impl Dispatch {
    fn new(gpu: &Gpu, cloth: &Cloth, tuning: Tuning, worlds: u32) -> Result<Self> {
        let (w, h) = (cloth.width as usize, cloth.height as usize);
        let tiles =
            w.div_ceil(tuning.tile_w as usize) as u64 * h.div_ceil(tuning.tile_h as usize) as u64;
        let mut real = Vec::with_capacity(15);
        real.extend(fold(gpu, cloth, (cloth.len() as u64).div_ceil(WG as u64))?);
        real.extend(fold(gpu, cloth, (cells(cloth) as u64).div_ceil(WG as u64))?);
        let worlds64 = worlds as u64;
        real.extend(fold(gpu, cloth, partials(cloth, worlds) as u64 * worlds64)?);
        real.extend(fold(gpu, cloth, worlds64)?);
        real.extend(fold(gpu, cloth, tiles)?);
        let batches = crate::cpu::kernels::BATCHES
            .iter()
            .map(|&(d, cls)| Buffer::from_slice(gpu, &[BatchParams { dir: d as u32, cls }]))
            .collect::<Result<_>>()?;
        Ok(Self {
            args: Buffer::zeroed(gpu, real.len())?,
            args_real: Buffer::from_slice(gpu, &real)?,
            batches,
        })
    }
}

/// Every buffer of a solver.
pub(super) struct Buffers {
    pub(super) state: State,
    pub(super) inputs: Inputs,
    pub(super) frame: Frame,
    pub(super) dispatch: Dispatch,
}

impl Buffers {
    /// Uploads `cloth` (holding the worlds of `worlds`) and makes the buffers for submits of up
    /// to `cap` frames.
    pub(super) fn new(
        gpu: &Gpu,
        cloth: &Cloth,
        tuning: Tuning,
        cap: u32,
        worlds: &WorldSetup,
    ) -> Result<Self> {
        let n = worlds.count();
        Ok(Self {
            state: State::new(gpu, cloth, worlds)?,
            inputs: Inputs::new(gpu, cloth, cap, worlds)?,
            frame: Frame::new(gpu, cloth, cap, n)?,
            dispatch: Dispatch::new(gpu, cloth, tuning, n)?,
        })
    }
}

/// The bind groups of a solver's kernels.
pub(super) struct Groups {
    /// Step group 0 for every role of the three position buffers, by
    /// [`super::plan::group_index`].
    pub(super) step: Vec<wgpu::BindGroup>,
    /// The per-substep inputs (group 1 of the step and the frame kernels).
    pub(super) input: wgpu::BindGroup,
    /// Step group 2, by coloured batch.
    pub(super) batch: Vec<wgpu::BindGroup>,
    pub(super) frame: wgpu::BindGroup,
    pub(super) gate: wgpu::BindGroup,
}

impl Groups {
    /// Binds `b` to the kernels `k`.
    pub(super) fn new(k: &Kernels, b: &Buffers) -> Result<Self> {
        let step = k.step_layout()?;
        Ok(Self {
            step: step_groups(step, &b.state)?,
            input: step.bind_named(&[
                ("p", b.inputs.params.binding()?),
                ("colliders", b.inputs.colliders.binding()?),
                ("pins", b.inputs.pins.binding()?),
                ("volume_data", b.inputs.volumes.binding()),
            ])?,
            batch: b
                .dispatch
                .batches
                .iter()
                .map(|p| step.bind_named(&[("batch", p.binding())]))
                .collect::<Result<_>>()?,
            frame: frame_group(&k.save, &b.state, &b.frame)?,
            gate: k.gate.bind_named(&[
                ("state", b.frame.state.binding()),
                ("args", b.dispatch.args.binding()),
                ("args_real", b.dispatch.args_real.binding()),
                ("frame_flags", b.frame.frame_flags.binding()),
                ("ring", b.frame.ring.binding()),
                ("ctl", b.frame.ctl.binding()),
            ])?,
        })
    }
}

/// Step group 0 for each (current, previous) pair of position buffers; the third is `pos_out`.
fn step_groups(step: &Kernel, s: &State) -> Result<Vec<wgpu::BindGroup>> {
    let mut groups = Vec::with_capacity(6);
    for cur in 0..3 {
        for prev in (0..3).filter(|&p| p != cur) {
            debug_assert_eq!(super::plan::group_index(cur, prev), groups.len());
            groups.push(step.bind_named(&[
                ("pos_in", s.pos[cur].binding()),
                ("pos_out", s.pos[3 - cur - prev].binding()),
                ("prev", s.pos[prev].binding()),
                ("rest", s.rest.binding()),
                ("alive", s.alive.binding()),
                ("marks", s.marks.binding()),
                ("pin_group", s.pin_group.binding()),
                ("tether_anchor", s.tether_anchor.binding()),
                ("tether_length", s.tether_length.binding()),
                ("lambda", s.lambda.binding()),
                ("cell_force", s.cell_force.binding()),
                ("split", s.split.binding()),
                ("worlds", s.worlds.binding()),
            ])?);
        }
    }
    Ok(groups)
}

/// The frame module's group 0: it reads the state where a frame starts and ends (buffers 0 and
/// 1).
fn frame_group(save: &Kernel, s: &State, f: &Frame) -> Result<wgpu::BindGroup> {
    save.bind_named(&[
        ("pos", s.pos[0].binding()),
        ("prev", s.pos[1].binding()),
        ("alive", s.alive.binding()),
        ("backup_pos", f.backup_pos.binding()),
        ("backup_prev", f.backup_prev.binding()),
        ("backup_alive", f.backup_alive.binding()),
        ("partials", f.partials.binding()),
        ("ring", f.ring.binding()),
        ("state", f.state.binding()),
        ("frame_flags", f.frame_flags.binding()),
        ("ctl", f.ctl.binding()),
        ("worlds", s.worlds.binding()),
    ])
}
