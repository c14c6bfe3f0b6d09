//! The GPU bake (see the module docs): rows, scan, two splats, seeds, the EDT, two finishes,
//! in one submit.

use gpgpu_core::{BindingSpec, Buffer, Gpu, Kernel, KernelSpec, Recorder, Value, wgpu};
use kernels::edt::{Edt, EdtPlan, Grid, Method, Options};
use kernels::scan::{ScanKind, ScanPlan, Scanner};

use super::{Domain, Prepared, Sdf, SdfOptions, Sign, band_radius};
use crate::{Error, Result};

gpgpu_core::host_struct! {
    /// `SdfParams` in `wgsl/common.wgsl`.
    struct Params {
        lo_x: f32,
        lo_y: f32,
        lo_z: f32,
        tris: u32,
        vox_x: f32,
        vox_y: f32,
        vox_z: f32,
        band: f32,
        nx: u32,
        ny: u32,
        nz: u32,
        voxels: u32,
    }
}

const ROWS: KernelSpec<'static> = KernelSpec::new(
    "distmap/sdf/rows.wgsl",
    include_str!("wgsl/rows.wgsl"),
    "count_rows",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<f32>("corners"),
    BindingSpec::read_write::<u32>("rows"),
]);

const SPLAT: KernelSpec<'static> = KernelSpec::new(
    "distmap/sdf/splat.wgsl",
    include_str!("wgsl/splat.wgsl"),
    "splat",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<f32>("corners"),
    BindingSpec::read::<u32>("ends"),
    BindingSpec::read_write::<u32>("dist"),
    BindingSpec::read_write::<u32>("ids"),
]);

const SEEDS: KernelSpec<'static> = KernelSpec::new(
    "distmap/sdf/seeds.wgsl",
    include_str!("wgsl/seeds.wgsl"),
    "seeds",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<u32>("dist"),
    BindingSpec::read_write::<u32>("mask"),
]);

const FINISH: KernelSpec<'static> = KernelSpec::new(
    "distmap/sdf/finish.wgsl",
    include_str!("wgsl/finish.wgsl"),
    "finish",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<f32>("corners"),
    BindingSpec::read::<[f32; 4]>("normals"),
    BindingSpec::read::<u32>("dist"),
    BindingSpec::read::<u32>("ids"),
    BindingSpec::read::<u32>("feats"),
    BindingSpec::read_write::<f32>("out"),
]);

const WINDING: KernelSpec<'static> = KernelSpec::new(
    "distmap/sdf/winding.wgsl",
    include_str!("wgsl/winding.wgsl"),
    "winding_sign",
)
.lib(&crate::SHADERS)
.constants(&[("BETA", Value::F32(super::winding::BETA))])
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<[f32; 4]>("nodes"),
    BindingSpec::read::<f32>("tris"),
    BindingSpec::read_write::<f32>("out"),
]);

/// Invocations of the splat's grid-stride loop: enough to fill a large GPU, few enough that
/// the idle ones cost nothing on a small one.
const SPLAT_GROUPS_MAX: u64 = 4096;

fn splat_spec<R>(ids: bool, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    f(&SPLAT.constants(&[("IDS", Value::Bool(ids))]))
}

fn finish_spec<R>(far: bool, signed: bool, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    f(&FINISH.constants(&[("FAR", Value::Bool(far)), ("SIGNED", Value::Bool(signed))]))
}

/// Calls `f` with the spec of every kernel of the bake.
pub fn for_each_spec(
    mut f: impl FnMut(&KernelSpec<'_>) -> gpgpu_core::Result<()>,
) -> gpgpu_core::Result<()> {
    f(&ROWS)?;
    f(&SEEDS)?;
    f(&WINDING)?;
    for ids in [false, true] {
        splat_spec(ids, &mut f)?;
    }
    for far in [false, true] {
        for signed in [false, true] {
            finish_spec(far, signed, &mut f)?;
        }
    }
    Ok(())
}

/// Bakes mesh distance fields on a GPU; holds the compiled passes, the EDT and the scan.
pub struct SdfBaker {
    gpu: Gpu,
    edt: Edt,
    scanner: Scanner,
    rows: Kernel,
    splat: [Kernel; 2],
    seeds: Kernel,
    winding: Kernel,
}

impl SdfBaker {
    /// A baker on `gpu`.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        // The band's EDT without the envelopes' brute-force first try: the seeds are a shell
        // about the surface, and far from it a brute force costs a probe per voxel of distance.
        // Its envelopes live in global memory: a shell's lines hold few, far-apart sites, and
        // workgroup memory sized for them leaves too few workgroups resident.
        let edt = Edt::new(gpu)?;
        let tuning = kernels::edt::Tuning {
            brute: 0,
            force_global: true,
            ..edt.tuning()
        };
        Ok(SdfBaker {
            gpu: gpu.clone(),
            edt: edt.with_tuning(tuning),
            scanner: Scanner::new(gpu)?,
            rows: gpu.kernel(&ROWS)?,
            splat: [
                splat_spec(false, |s| gpu.kernel(s))?,
                splat_spec(true, |s| gpu.kernel(s))?,
            ],
            seeds: gpu.kernel(&SEEDS)?,
            winding: gpu.kernel(&WINDING)?,
        })
    }

    /// The buffers and passes of a bake of `mesh` on `domain`; record it as often as wanted.
    pub fn plan(&self, mesh: &Prepared, domain: &Domain, opts: &SdfOptions) -> Result<SdfPlan> {
        SdfPlan::new(self, mesh, domain, opts)
    }

    /// Bakes and reads the field back.
    pub fn bake(&self, mesh: &Prepared, domain: &Domain, opts: &SdfOptions) -> Result<Sdf> {
        let plan = self.plan(mesh, domain, opts)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        plan.read()
    }
}

/// One bake, ready to record: scopes `band`, `edt`, `finish` and, with the winding number
/// sign, `sign`.
pub struct SdfPlan {
    domain: Domain,
    band: f32,
    far_bound: f32,
    tris: u32,
    dist: Buffer<u32>,
    ids: Buffer<u32>,
    out: Buffer<f32>,
    scan: ScanPlan,
    edt: EdtPlan,
    kernels: [Kernel; 6],
    groups: [wgpu::BindGroup; 6],
    splat_groups: u64,
    winding: Option<WindingPass>,
    _buffers: Held,
}

/// The winding number sign pass, its bind group and the buffers it binds (nodes, triangles).
type WindingPass = (Kernel, wgpu::BindGroup, Buffer<[f32; 4]>, Buffer<f32>);

/// Buffers the bind groups use and the plan only keeps alive: the parameters, the corners,
/// the normals, the row counts and their scan.
type Held = (
    Buffer<Params>,
    Buffer<f32>,
    Buffer<[f32; 4]>,
    Buffer<u32>,
    Buffer<u32>,
);

impl SdfPlan {
    fn new(b: &SdfBaker, mesh: &Prepared, domain: &Domain, opts: &SdfOptions) -> Result<Self> {
        let gpu = &b.gpu;
        let band = band_radius(domain, opts)?;
        let voxels = domain.len();
        let max = Buffer::<f32>::max_len(gpu);
        if voxels > max {
            return Err(Error::invalid(format!(
                "{} x {} x {} = {voxels} voxels: this adapter's buffers hold at most {max}",
                domain.dims[0], domain.dims[1], domain.dims[2]
            )));
        }
        let tris = mesh.corners.len();
        if tris == 0 || 9 * tris > max || 7 * tris > Buffer::<[f32; 4]>::max_len(gpu) {
            return Err(Error::invalid(format!(
                "{tris} triangles: at least one and at most {} on this adapter",
                (max / 9).min(Buffer::<[f32; 4]>::max_len(gpu) / 7)
            )));
        }
        // A vertex in the box puts its triangle within half a voxel diagonal of a voxel centre,
        // so the band (over a diagonal) is not empty and every far voxel has a band voxel.
        let (lo, hi) = (glam::Vec3::from(domain.lo), glam::Vec3::from(domain.hi));
        if !mesh
            .corners
            .iter()
            .flatten()
            .any(|v| v.cmpge(lo).all() && v.cmple(hi).all())
        {
            return Err(Error::invalid(
                "no vertex of the mesh lies in the box: the field would have no surface",
            ));
        }
        let v = domain.voxel();
        // The splat takes a voxel a few ulps of the box beyond the band too: f32 distances
        // computed with other rounding (another GPU's fused multiply-adds, the twin) put a voxel
        // the exact arithmetic has on the band's edge on either side of it.
        let scale = (0..3)
            .map(|k| domain.hi[k].abs().max(domain.lo[k].abs()))
            .fold(0f32, f32::max);
        let splat_band = band + 8.0 * f32::EPSILON * scale;
        let params = Buffer::from_slice(
            gpu,
            &[Params {
                lo_x: domain.lo[0],
                lo_y: domain.lo[1],
                lo_z: domain.lo[2],
                tris: tris as u32,
                vox_x: v.x,
                vox_y: v.y,
                vox_z: v.z,
                band: splat_band,
                nx: domain.dims[0] as u32,
                ny: domain.dims[1] as u32,
                nz: domain.dims[2] as u32,
                voxels: voxels as u32,
            }],
        )?;
        let corners: Vec<f32> = mesh
            .corners
            .iter()
            .flat_map(|c| c.iter().flat_map(|p| p.to_array()))
            .collect();
        let corners = Buffer::from_slice_labelled(gpu, "sdf corners", &corners)?;
        let normals: Vec<[f32; 4]> = mesh
            .normals
            .iter()
            .flat_map(|n| n.iter().map(|v| [v.x, v.y, v.z, 0.0]))
            .collect();
        let normals = Buffer::from_slice_labelled(gpu, "sdf normals", &normals)?;
        let rows = Buffer::<u32>::zeroed_labelled(gpu, "sdf rows", tris)?;
        let ends = Buffer::<u32>::zeroed_labelled(gpu, "sdf row ends", tris)?;
        let dist = Buffer::<u32>::zeroed_labelled(gpu, "sdf band distances", voxels)?;
        let ids = Buffer::<u32>::zeroed_labelled(gpu, "sdf band triangles", voxels)?;
        let out = Buffer::<f32>::zeroed_labelled(gpu, "sdf values", voxels)?;
        let scan = b.scanner.plan(&rows, &ends, ScanKind::Inclusive)?;
        let grid = Grid::new3(domain.dims[0], domain.dims[1], domain.dims[2]);
        let edt_opts = Options {
            sampling: v.to_array(),
            ..Options::default()
        };
        let edt = b.edt.plan(grid, Method::Exact, &edt_opts)?;
        let signed = opts.sign == Sign::Pseudonormal;
        let fin = [false, true].map(|far| finish_spec(far, signed, |s| gpu.kernel(s)));
        let [fin_band, fin_far] = fin;
        let (fin_band, fin_far) = (fin_band?, fin_far?);
        let groups = [
            b.rows
                .bind(&[params.binding(), corners.binding(), rows.binding()])?,
            b.splat[0].bind(&[
                params.binding(),
                corners.binding(),
                ends.binding(),
                dist.binding(),
                ids.binding(),
            ])?,
            b.splat[1].bind(&[
                params.binding(),
                corners.binding(),
                ends.binding(),
                dist.binding(),
                ids.binding(),
            ])?,
            b.seeds.bind(&[
                params.binding(),
                dist.binding(),
                edt.mask_buffer().binding(),
            ])?,
            fin_band.bind(&[
                params.binding(),
                corners.binding(),
                normals.binding(),
                dist.binding(),
                ids.binding(),
                edt.features().binding(),
                out.binding(),
            ])?,
            fin_far.bind(&[
                params.binding(),
                corners.binding(),
                normals.binding(),
                dist.binding(),
                ids.binding(),
                edt.features().binding(),
                out.binding(),
            ])?,
        ];
        let winding = if opts.sign == Sign::Winding {
            let tree = super::winding::WindingTree::new(&mesh.corners);
            if tree.depth() + 1 > super::winding::STACK {
                return Err(Error::invalid(format!(
                    "the winding number hierarchy of {tris} triangles is {} levels deep, past \
                     the GPU traversal's {}",
                    tree.depth(),
                    super::winding::STACK - 1
                )));
            }
            let most = gpu.limits().max_compute_workgroups_per_dimension as usize;
            if let Some(&n) = domain
                .dims
                .iter()
                .find(|&&n| n.div_ceil(super::winding::BLOCK) > most)
            {
                return Err(Error::invalid(format!(
                    "{n} voxels along an axis is more than the winding number pass covers on \
                     this adapter ({} in blocks of {})",
                    most * super::winding::BLOCK,
                    super::winding::BLOCK
                )));
            }
            let nodes = Buffer::from_slice_labelled(gpu, "sdf winding nodes", &tree.gpu_nodes())?;
            let wt =
                Buffer::from_slice_labelled(gpu, "sdf winding triangles", &tree.gpu_triangles())?;
            let bind = b.winding.bind(&[
                params.binding(),
                nodes.binding(),
                wt.binding(),
                out.binding(),
            ])?;
            Some((b.winding.clone(), bind, nodes, wt))
        } else {
            None
        };
        let wg = b.splat[0].workgroup_len() as u64;
        let splat_groups = ((tris as u64 * 16).div_ceil(wg)).clamp(1, SPLAT_GROUPS_MAX);
        Ok(SdfPlan {
            domain: *domain,
            band,
            far_bound: v.length(),
            tris: tris as u32,
            dist,
            ids,
            out,
            scan,
            edt,
            kernels: [
                b.rows.clone(),
                b.splat[0].clone(),
                b.splat[1].clone(),
                b.seeds.clone(),
                fin_band,
                fin_far,
            ],
            groups,
            splat_groups,
            winding,
            _buffers: (params, corners, normals, rows, ends),
        })
    }

    /// Records the bake.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        let k = &self.kernels;
        let g = &self.groups;
        let voxels = self.domain.len() as u64;
        rec.scope("band", |r| {
            r.clear(&self.dist);
            r.clear(&self.ids);
            r.dispatch_1d(&k[0], &[&g[0]], self.tris as u64)?;
            self.scan.record(r)?;
            r.dispatch(&k[1], &[&g[1]], [self.splat_groups as u32, 1, 1])?;
            r.dispatch(&k[2], &[&g[2]], [self.splat_groups as u32, 1, 1])?;
            r.dispatch_1d(&k[3], &[&g[3]], voxels.div_ceil(4))
        })?;
        rec.scope("edt", |r| self.edt.record(r))?;
        rec.scope("finish", |r| {
            r.dispatch_1d(&k[4], &[&g[4]], voxels)?;
            r.dispatch_1d(&k[5], &[&g[5]], voxels)
        })?;
        if let Some((k, g, _, _)) = &self.winding {
            let b = super::winding::BLOCK;
            let [nx, ny, nz] = self.domain.dims.map(|n| n.div_ceil(b) as u32);
            rec.scope("sign", |r| r.dispatch(k, &[g], [nx, ny, nz]))?;
        }
        Ok(())
    }

    /// Reads the field back.
    pub fn read(&self) -> Result<Sdf> {
        Ok(Sdf {
            domain: self.domain,
            values: self.out.read_blocking()?,
            band: self.band,
            far_bound: self.far_bound,
        })
    }

    /// Band voxels (those with an exact distance), read back: for reports.
    pub fn band_voxels(&self) -> Result<usize> {
        Ok(self
            .dist
            .read_blocking()?
            .iter()
            .filter(|&&d| d != 0)
            .count())
    }

    /// The plan's band radius and far-field bound, mesh units.
    pub fn bounds(&self) -> (f32, f32) {
        (self.band, self.far_bound)
    }

    /// The triangle ids of the band, for tests (`u32::MAX` outside it).
    pub fn band_ids(&self) -> Result<Vec<u32>> {
        Ok(self.ids.read_blocking()?.iter().map(|&i| !i).collect())
    }
}
