//! The mesh cloth's GPU solver: [`super::passes`] as the WGSL kernels of `wgsl/mesh.wgsl`,
//! one submit per frame. Each dispatch picks its substep's inputs (parameters, colliders, pin
//! offsets) and its items (a colour's constraints, or every particle) from slots by dynamic
//! offsets, as the grid solver does.

use gpgpu_core::{BindingSpec, Buffer, Gpu, Kernel, KernelOptions, KernelSpec, Value};

use super::cpu::{MeshSolver, check_finite};
use super::metrics::{MeshFrameMetrics, measure};
use super::model::{Bend, Edge, MeshCloth, MeshParams};
use super::scene::MeshScene;
use crate::error::Result;
use crate::gpu::SHADERS;
use crate::gpu::buffers::Slots;
use crate::gpu::shaders::MESH;
use crate::model::{GpuCollider, PinOffset};
use crate::scene::SolverMethod;

/// Invocations per workgroup.
const WG: u32 = 64;

gpgpu_core::host_struct! {
    /// The items of one dispatch (mesh.wgsl's `Range`).
    #[derive(Debug, Default)]
    pub struct RangeParams {
        pub first: u32,
        pub count: u32,
        /// 1 in a substep's first iteration: its lambdas count as 0.
        pub fresh: u32,
        pub pad0: u32,
    }
}

const BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read_write::<[f32; 4]>("pos"),
    BindingSpec::read_write::<[f32; 4]>("pos_out"),
    BindingSpec::read_write::<[f32; 4]>("prev"),
    BindingSpec::read::<[f32; 4]>("rest"),
    BindingSpec::read::<u32>("pin_group"),
    BindingSpec::read::<Edge>("edges"),
    BindingSpec::read::<Bend>("bends"),
    BindingSpec::read::<u32>("edge_adj_start"),
    BindingSpec::read::<[u32; 2]>("edge_adj"),
    BindingSpec::read::<u32>("bend_adj_start"),
    BindingSpec::read::<u32>("bend_adj"),
    BindingSpec::read::<f32>("split"),
    BindingSpec::read_write::<f32>("lambda_e"),
    BindingSpec::read_write::<f32>("lambda_b"),
    BindingSpec::uniform::<MeshParams>("p"),
    BindingSpec::read::<GpuCollider>("colliders"),
    BindingSpec::read::<PinOffset>("pins"),
    BindingSpec::uniform::<RangeParams>("sel"),
];

const DYNAMIC: &[&str] = &["p", "colliders", "pins", "sel"];

/// The entry points, one kernel each, in the order the solver builds them.
pub const ENTRIES: [&str; 5] = [
    "integrate",
    "stretch_colour",
    "bend_colour",
    "jacobi",
    "collide",
];

#[derive(Clone, Copy)]
enum Pass {
    Integrate = 0,
    Stretch = 1,
    Bend = 2,
    Jacobi = 3,
    Collide = 4,
}

/// Every kernel spec of the mesh solver (one per entry point), for the solver and for the test
/// that validates them without a GPU.
pub fn for_each_spec(mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    for entry in ENTRIES {
        f(&spec(entry))?;
    }
    Ok(())
}

const CONSTANTS: &[(&str, Value)] = &[("WG", Value::U32(WG))];

fn spec(entry: &'static str) -> KernelSpec<'static> {
    KernelSpec::new("cloth/mesh.wgsl", MESH, entry)
        .lib(&SHADERS)
        .constants(CONSTANTS)
        .bindings(BINDINGS)
        .options(KernelOptions::DEFAULT.dynamic(DYNAMIC))
}

/// The GPU solver of a mesh cloth.
pub struct MeshGpuSolver {
    gpu: Gpu,
    cloth: MeshCloth,
    kernels: Vec<Kernel>,
    pos: Buffer<[f32; 4]>,
    pos_out: Buffer<[f32; 4]>,
    prev: Buffer<[f32; 4]>,
    params: Slots,
    colliders: Slots,
    pins: Slots,
    ranges: Slots,
    state: gpgpu_core::wgpu::BindGroup,
    inputs: gpgpu_core::wgpu::BindGroup,
    frame: u64,
    /// Whether `cloth` holds the GPU's current state.
    synced: bool,
    /// The last frame's GPU time, where the adapter has timestamps.
    last_gpu_time: Option<std::time::Duration>,
}

/// A buffer of at least one element (wgpu binds no empty buffer).
fn nonempty<T: bytemuck::Pod + Default + gpgpu_core::GpuType>(
    gpu: &Gpu,
    label: &str,
    v: &[T],
) -> Result<Buffer<T>> {
    if v.is_empty() {
        Ok(Buffer::from_slice_labelled(gpu, label, &[T::default()])?)
    } else {
        Ok(Buffer::from_slice_labelled(gpu, label, v)?)
    }
}

impl MeshGpuSolver {
    /// Builds the scene's cloth and a GPU solver for it.
    pub fn new(gpu: &Gpu, scene: &MeshScene) -> Result<MeshGpuSolver> {
        MeshGpuSolver::from_cloth(gpu, MeshCloth::build(scene)?)
    }

    /// A GPU solver for a built cloth.
    pub fn from_cloth(gpu: &Gpu, cloth: MeshCloth) -> Result<MeshGpuSolver> {
        let kernels = ENTRIES
            .iter()
            .map(|e| gpu.kernel(&spec(e)))
            .collect::<gpgpu_core::Result<Vec<_>>>()?;
        let c = &cloth.constraints;
        let pos = Buffer::from_slice_labelled(gpu, "mesh pos", &cloth.pos)?;
        let pos_out = Buffer::from_slice_labelled(gpu, "mesh pos_out", &cloth.pos)?;
        let prev = Buffer::from_slice_labelled(gpu, "mesh prev", &cloth.prev)?;
        let rest = Buffer::from_slice_labelled(gpu, "mesh rest", &cloth.rest)?;
        let pin_group = Buffer::from_slice_labelled(gpu, "mesh pin_group", &cloth.pin_group)?;
        let edges = nonempty(gpu, "mesh edges", &c.edges)?;
        let bends = nonempty(gpu, "mesh bends", &c.bends)?;
        let edge_adj_start = Buffer::from_slice_labelled(gpu, "edge_adj_start", &c.edge_adj_start)?;
        let edge_adj = nonempty(gpu, "edge_adj", &c.edge_adj)?;
        let bend_adj_start = Buffer::from_slice_labelled(gpu, "bend_adj_start", &c.bend_adj_start)?;
        let bend_adj = nonempty(gpu, "bend_adj", &c.bend_adj)?;
        let split = Buffer::from_slice_labelled(gpu, "split", &c.split)?;
        let lambda_e: Buffer<f32> =
            Buffer::zeroed_labelled(gpu, "lambda_e", c.edge_adj.len().max(c.edges.len()).max(1))?;
        let lambda_b: Buffer<f32> =
            Buffer::zeroed_labelled(gpu, "lambda_b", c.bend_adj.len().max(c.bends.len()).max(1))?;

        let l = gpu.limits();
        let align = (l
            .min_uniform_buffer_offset_alignment
            .max(l.min_storage_buffer_offset_alignment) as u64)
            .max(16);
        let up = |bytes: usize| (bytes as u64).div_ceil(align) * align;
        let substeps = cloth.scene.solver.substeps as u64;
        let params = Slots::new(gpu, size_of::<MeshParams>() as u64, align, substeps)?;
        let colliders = Slots::new(
            gpu,
            up(cloth.colliders.len().max(1) * size_of::<GpuCollider>()),
            align,
            substeps,
        )?;
        let pins = Slots::new(
            gpu,
            up(cloth.pins.len().max(1) * size_of::<PinOffset>()),
            align,
            substeps,
        )?;
        // Slot 0: every particle; then each stretch colour, then each bending colour; the
        // same again for a substep's first iteration (`fresh`), so that no pass clears the
        // lambdas.
        let mut items = vec![[0, cloth.len() as u32]];
        items.extend(c.edge_colours.iter().copied());
        items.extend(c.bend_colours.iter().copied());
        let slots = 2 * items.len();
        let ranges = Slots::new(gpu, size_of::<RangeParams>() as u64, align, slots as u64)?;
        let mut staging = ranges.staging(slots);
        for (k, r) in items.iter().chain(&items).enumerate() {
            let rp = RangeParams {
                first: r[0],
                count: r[1],
                fresh: (k >= items.len()) as u32,
                pad0: 0,
            };
            ranges.put(&mut staging, k, bytemuck::bytes_of(&rp));
        }
        ranges.buf.write(0, &staging)?;

        let k0 = &kernels[0];
        let state = k0.bind_group(
            0,
            &[
                pos.binding(),
                pos_out.binding(),
                prev.binding(),
                rest.binding(),
                pin_group.binding(),
                edges.binding(),
                bends.binding(),
                edge_adj_start.binding(),
                edge_adj.binding(),
                bend_adj_start.binding(),
                bend_adj.binding(),
                split.binding(),
                lambda_e.binding(),
                lambda_b.binding(),
            ],
        )?;
        let inputs = k0.bind_group(
            1,
            &[
                params.binding()?,
                colliders.binding()?,
                pins.binding()?,
                ranges.binding()?,
            ],
        )?;
        Ok(MeshGpuSolver {
            gpu: gpu.clone(),
            kernels,
            pos,
            pos_out,
            prev,
            params,
            colliders,
            pins,
            ranges,
            state,
            inputs,
            frame: 0,
            synced: true,
            last_gpu_time: None,
            cloth,
        })
    }

    /// Uploads the substep inputs of the frame starting at `t`.
    fn write_inputs(&self, t: f64) -> Result<()> {
        let n = self.cloth.scene.solver.substeps as usize;
        let (mut p, mut c, mut q) = (
            self.params.staging(n),
            self.colliders.staging(n),
            self.pins.staging(n),
        );
        for s in 0..n {
            let inp = self.cloth.substep_inputs(t, s as u32);
            self.params.put(&mut p, s, bytemuck::bytes_of(&inp.params));
            self.colliders
                .put(&mut c, s, bytemuck::cast_slice(&inp.colliders));
            self.pins
                .put(&mut q, s, bytemuck::cast_slice(&inp.pin_offsets));
        }
        self.params.buf.write(0, &p)?;
        self.colliders.buf.write(0, &c)?;
        self.pins.buf.write(0, &q)?;
        Ok(())
    }

    /// Records the dispatch of `pass` on substep `s` over the items of range slot `r`.
    fn dispatch(
        &self,
        rec: &mut gpgpu_core::Recorder,
        pass: Pass,
        s: u64,
        r: u64,
        count: u32,
    ) -> Result<()> {
        let offsets = [
            self.params.offset(s),
            self.colliders.offset(s),
            self.pins.offset(s),
            self.ranges.offset(r),
        ];
        let k = &self.kernels[pass as usize];
        let groups = (count as u64).div_ceil(WG as u64);
        let max = self.gpu.limits().max_compute_workgroups_per_dimension;
        let grid = gpgpu_core::fold_groups(groups, max).ok_or_else(|| {
            gpgpu_core::Error::invalid(format!("{count} items are too many for one dispatch"))
        })?;
        rec.dispatch_with_offsets(k, &[&self.state, &self.inputs], &offsets, grid)?;
        Ok(())
    }

    /// Records one frame's substeps.
    fn record_frame(&self, rec: &mut gpgpu_core::Recorder) -> Result<()> {
        let c = &self.cloth.constraints;
        let n = self.cloth.len() as u32;
        let sc = &self.cloth.scene;
        let ne = c.edge_colours.len() as u64;
        // The range slots of the first iteration follow the others'.
        let first = 1 + ne + c.bend_colours.len() as u64;
        for s in 0..sc.solver.substeps as u64 {
            self.dispatch(rec, Pass::Integrate, s, 0, n)?;
            for it in 0..sc.solver.iterations {
                let base = if it == 0 { first } else { 0 };
                match sc.solver.method {
                    SolverMethod::Colored => {
                        for (k, r) in c.edge_colours.iter().enumerate() {
                            self.dispatch(rec, Pass::Stretch, s, base + 1 + k as u64, r[1])?;
                        }
                        for (k, r) in c.bend_colours.iter().enumerate() {
                            self.dispatch(rec, Pass::Bend, s, base + 1 + ne + k as u64, r[1])?;
                        }
                    }
                    SolverMethod::Jacobi => {
                        self.dispatch(rec, Pass::Jacobi, s, base, n)?;
                        rec.copy(&self.pos_out, &self.pos)?;
                    }
                }
            }
            if !self.cloth.colliders.is_empty() {
                self.dispatch(rec, Pass::Collide, s, 0, n)?;
            }
        }
        Ok(())
    }

    /// Reads the GPU's state into the host copy.
    fn read_back(&mut self) -> Result<()> {
        if !self.synced {
            self.cloth.pos = self.pos.read_blocking()?;
            self.cloth.prev = self.prev.read_blocking()?;
            self.synced = true;
        }
        Ok(())
    }
}

impl MeshSolver for MeshGpuSolver {
    fn device(&self) -> String {
        let i = self.gpu.info();
        format!("{} ({})", i.name, i.backend)
    }

    fn step_frame(&mut self) -> Result<MeshFrameMetrics> {
        self.read_back()?;
        let (pos, prev) = (self.cloth.pos.clone(), self.cloth.prev.clone());
        let t = self.time();
        self.write_inputs(t)?;
        let mut rec = self.gpu.recorder();
        rec.begin_scope("mesh frame")?;
        self.record_frame(&mut rec)?;
        rec.end_scope()?;
        self.last_gpu_time = rec.run()?.get("mesh frame");
        self.synced = false;
        self.read_back()?;
        let time = t + self.cloth.scene.solver.dt;
        if let Err(e) = check_finite(&self.cloth, self.frame + 1, time) {
            self.pos.write(0, &pos)?;
            self.prev.write(0, &prev)?;
            self.cloth.pos = pos;
            self.cloth.prev = prev;
            return Err(e);
        }
        self.frame += 1;
        Ok(measure(&self.cloth, self.frame, time))
    }

    fn sync(&mut self) -> Result<&MeshCloth> {
        self.read_back()?;
        Ok(&self.cloth)
    }

    fn frame(&self) -> u64 {
        self.frame
    }

    fn scene(&self) -> &MeshScene {
        &self.cloth.scene
    }

    fn gpu_time(&self) -> Option<std::time::Duration> {
        self.last_gpu_time
    }
}
