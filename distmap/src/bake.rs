//! Baking: height map -> voxel mask -> EDT -> normalised, clamped, quantised distance map, on
//! the GPU ([`Baker`]) or the CPU ([`bake_cpu`]), with the same arithmetic on both.

use std::time::{Duration, Instant};

use gpgpu_core::{BindingSpec, Buffer, Gpu, Kernel, KernelSpec, Recorder, Timings, Value, wgpu};
use kernels::edt::{self, Edt, EdtPlan, Grid, Method};

use crate::map::{DistanceMap, Geometry, MapFormat, SHRINK};
use crate::voxel::voxelize;
use crate::{Error, HeightMap, Result};

/// How to bake.
#[derive(Debug, Clone, PartialEq)]
pub struct BakeOptions {
    /// Slices along z (`D`); the demo used 16.
    pub depth: usize,
    /// The ratio of a height step (one slice) to a texel's width: 1 gives cubic voxels. A
    /// shallow relief takes a smaller value rather than more slices.
    pub bump_depth: f32,
    /// Bottom slices that are solid whatever the height (the demo's solid floor).
    pub floor: usize,
    /// Periodic in x and y, for tiling textures.
    pub wrap: bool,
    /// The distance transform: exact (default), a jump-flooding variant, or Danielsson (CPU).
    pub method: Method,
    /// The storage format (values are rounded down into it).
    pub format: MapFormat,
    /// Subtract [`Geometry::trilinear_bound`], so that filtered samples never overestimate.
    pub conservative: bool,
}

impl Default for BakeOptions {
    fn default() -> Self {
        Self {
            depth: 16,
            bump_depth: 1.0,
            floor: 0,
            wrap: false,
            method: Method::Exact,
            format: MapFormat::R8,
            conservative: false,
        }
    }
}

impl BakeOptions {
    /// The slab of a bake of `height`.
    pub fn geometry(&self, height: &HeightMap) -> Result<Geometry> {
        let g = Geometry {
            width: height.width(),
            height: height.height(),
            depth: self.depth,
            slice: self.bump_depth,
            wrap: self.wrap,
        };
        g.check()?;
        if self.floor > self.depth {
            return Err(Error::invalid(format!(
                "a floor of {} slices does not fit a depth of {}",
                self.floor, self.depth
            )));
        }
        let voxels = g.len() as u128;
        if voxels >= 1 << 31 {
            return Err(Error::invalid(format!(
                "{}x{}x{} = {voxels} voxels; at most 2^31 - 1",
                g.width, g.height, g.depth
            )));
        }
        Ok(g)
    }

    /// The distance-transform options of a bake on `geometry`.
    pub fn edt_options(&self, geometry: &Geometry) -> edt::Options {
        edt::Options {
            sampling: geometry.sampling(),
            wrap: [self.wrap, self.wrap, false],
            signed: false,
            max_distance: Some(geometry.slab_depth()),
        }
    }
}

/// Where a bake ran.
#[derive(Debug, Clone, PartialEq)]
pub enum Device {
    /// The CPU twin, on this many threads.
    Cpu {
        /// Rayon threads.
        threads: usize,
    },
    /// A GPU adapter.
    Gpu {
        /// The adapter's name and backend.
        adapter: String,
    },
}

/// A baked map with what it cost.
#[derive(Debug, Clone)]
pub struct Baked {
    /// The stored map (values as the texture will return them).
    pub map: DistanceMap,
    /// The normalised, clamped distances before the conservative subtraction and quantisation.
    pub raw: Vec<f32>,
    /// The transform used.
    pub method: Method,
    /// Where it ran.
    pub device: Device,
    /// GPU time of the bake's passes (voxelize, transform, finish), where it ran on a GPU.
    pub gpu_time: Option<Duration>,
    /// Per-pass timings, where it ran on a GPU.
    pub timings: Option<Timings>,
    /// Wall time of the whole bake, uploads and readbacks included.
    pub wall: Duration,
}

/// The normalisation shared by CPU and GPU (`wgsl/finish.wgsl`): `raw` is the distance clamped
/// at the slab depth over the slab depth; the stored value also subtracts the trilinear bound
/// in conservative mode. Formats then round down ([`MapFormat::encode`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Finish {
    l: f32,
    inv_l: f32,
    bound: f32,
    conservative: bool,
}

impl Finish {
    pub(crate) fn new(g: &Geometry, conservative: bool) -> Self {
        let l = g.slab_depth();
        Self {
            l,
            inv_l: (1.0 / l as f64) as f32,
            bound: g.trilinear_bound(),
            conservative,
        }
    }

    pub(crate) fn raw(&self, d: f32) -> f32 {
        (d.min(self.l) * self.inv_l).min(1.0)
    }

    pub(crate) fn value(&self, d: f32) -> f32 {
        let d = d.min(self.l);
        let v = if self.conservative {
            (d * SHRINK - self.bound).max(0.0) * self.inv_l
        } else {
            d * self.inv_l
        };
        v.clamp(0.0, 1.0)
    }
}

/// Bakes on the CPU twin: [`voxelize`], then `kernels::edt::cpu` (exact, jump flooding or the
/// demo's Danielsson sweep), then the same normalisation and rounding as the GPU.
pub fn bake_cpu(height: &HeightMap, opts: &BakeOptions) -> Result<Baked> {
    let t0 = Instant::now();
    let g = opts.geometry(height)?;
    let mask = voxelize(height, &g, opts.floor)?;
    let t = edt::cpu::run(&mask, opts.method, &opts.edt_options(&g))?;
    let fin = Finish::new(&g, opts.conservative);
    let raw: Vec<f32> = t.dist.iter().map(|&d| fin.raw(d)).collect();
    let mut bytes = Vec::with_capacity(t.dist.len() * opts.format.bytes());
    for &d in &t.dist {
        opts.format.encode(fin.value(d), &mut bytes);
    }
    let map = DistanceMap::from_encoded(g, opts.format, opts.conservative, &bytes)?;
    Ok(Baked {
        map,
        raw,
        method: opts.method,
        device: Device::Cpu {
            threads: rayon::current_num_threads(),
        },
        gpu_time: None,
        timings: None,
        wall: t0.elapsed(),
    })
}

gpgpu_core::host_struct! {
    /// `Params` in `wgsl/voxelize.wgsl`.
    struct VoxParams {
        w: u32,
        h: u32,
        d: u32,
        floor: u32,
        words: u32,
        depth: f32,
        pad: [u32; 2],
    }
}

gpgpu_core::host_struct! {
    /// `Params` in `wgsl/finish.wgsl`.
    struct FinParams {
        n: u32,
        words: u32,
        l: f32,
        inv_l: f32,
        bound: f32,
        pad: [u32; 3],
    }
}

/// Height map to a packed occupancy mask, one bit a voxel (the EDT's seeds).
const VOXELIZE: KernelSpec<'static> = KernelSpec::new(
    "distmap/voxelize.wgsl",
    include_str!("wgsl/voxelize.wgsl"),
    "voxelize",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::read::<f32>("heights"),
    BindingSpec::read_write::<u32>("mask"),
    BindingSpec::uniform::<VoxParams>("p"),
]);

/// Distances to the stored format (and the raw f32 distances).
const FINISH: KernelSpec<'static> = KernelSpec::new(
    "distmap/finish.wgsl",
    include_str!("wgsl/finish.wgsl"),
    "finish",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::read::<f32>("dist"),
    BindingSpec::read_write::<u32>("stored"),
    BindingSpec::read_write::<f32>("raw"),
    BindingSpec::uniform::<FinParams>("p"),
]);

/// Calls `f` with the finish pass's spec for `format` and `conservative`.
fn finish_spec<R>(
    format: MapFormat,
    conservative: bool,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let code = match format {
        MapFormat::R8 => 0,
        MapFormat::R16 => 1,
        MapFormat::R16F => 2,
        MapFormat::R32F => 3,
    };
    f(&FINISH.constants(&[
        ("FORMAT", Value::U32(code)),
        ("CONSERVATIVE", Value::Bool(conservative)),
    ]))
}

/// Calls `f` with the spec of every kernel of the bake (every format, conservative or not).
pub fn for_each_spec(
    mut f: impl FnMut(&KernelSpec<'_>) -> gpgpu_core::Result<()>,
) -> gpgpu_core::Result<()> {
    f(&VOXELIZE)?;
    for format in [
        MapFormat::R8,
        MapFormat::R16,
        MapFormat::R16F,
        MapFormat::R32F,
    ] {
        for conservative in [false, true] {
            finish_spec(format, conservative, &mut f)?;
        }
    }
    Ok(())
}

/// The GPU baker: compiles the voxelize pass once and holds the EDT.
pub struct Baker {
    gpu: Gpu,
    edt: Edt,
    voxelize: Kernel,
}

impl Baker {
    /// A baker on `gpu`.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        let voxelize = gpu.kernel(&VOXELIZE)?;
        Ok(Self {
            gpu: gpu.clone(),
            edt: Edt::new(gpu)?,
            voxelize,
        })
    }

    /// The Gpu.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Buffers and passes of a bake of a `width x height` map with `opts`; record it as often
    /// as wanted (for timing), upload heights with [`BakePlan::upload`].
    pub fn plan(&self, width: usize, height: usize, opts: &BakeOptions) -> Result<BakePlan> {
        let probe = HeightMap::pattern(crate::Pattern::Flat(0.0), width, height)?;
        let g = opts.geometry(&probe)?;
        if opts.method == Method::Danielsson {
            return Err(Error::invalid(
                "the Danielsson sweep runs on the CPU only (bake it with --cpu)",
            ));
        }
        BakePlan::new(self, g, opts)
    }

    /// Bakes `height` on the GPU and reads the map back.
    pub fn bake(&self, height: &HeightMap, opts: &BakeOptions) -> Result<Baked> {
        let t0 = Instant::now();
        let plan = self.plan(height.width(), height.height(), opts)?;
        plan.upload(height)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        let timings = rec.run()?;
        let (map, raw) = plan.read()?;
        Ok(Baked {
            map,
            raw,
            method: opts.method,
            device: Device::Gpu {
                adapter: format!("{} ({})", self.gpu.info().name, self.gpu.info().backend),
            },
            gpu_time: Some(timings.total()),
            timings: Some(timings),
            wall: t0.elapsed(),
        })
    }
}

/// One bake on one slab, ready to record: heights, mask, EDT plan, output buffers.
pub struct BakePlan {
    gpu: Gpu,
    geometry: Geometry,
    format: MapFormat,
    conservative: bool,
    heights: Buffer<f32>,
    edt: EdtPlan,
    stored: Buffer<u32>,
    raw: Buffer<f32>,
    voxelize: Kernel,
    finish: Kernel,
    vox_bg: wgpu::BindGroup,
    fin_bg: wgpu::BindGroup,
    _params: (Buffer<VoxParams>, Buffer<FinParams>),
    words: (u32, u32),
}

impl BakePlan {
    fn new(baker: &Baker, g: Geometry, opts: &BakeOptions) -> Result<Self> {
        let gpu = &baker.gpu;
        let grid = Grid::new3(g.width, g.height, g.depth);
        let edt = baker.edt.plan(grid, opts.method, &opts.edt_options(&g))?;
        let n = g.len();
        let heights = Buffer::<f32>::zeroed(gpu, g.width * g.height)?;
        let per_word = 4 / opts.format.bytes();
        let words = (n.div_ceil(4) as u32, n.div_ceil(per_word) as u32);
        let stored = Buffer::<u32>::zeroed(gpu, words.1 as usize)?;
        let raw = Buffer::<f32>::zeroed(gpu, n)?;
        let vp = Buffer::from_slice(
            gpu,
            &[VoxParams {
                w: g.width as u32,
                h: g.height as u32,
                d: g.depth as u32,
                floor: opts.floor as u32,
                words: words.0,
                depth: g.depth as f32,
                pad: [0; 2],
            }],
        )?;
        let fin = Finish::new(&g, opts.conservative);
        let fp = Buffer::from_slice(
            gpu,
            &[FinParams {
                n: n as u32,
                words: words.1,
                l: fin.l,
                inv_l: fin.inv_l,
                bound: fin.bound,
                pad: [0; 3],
            }],
        )?;
        let finish = finish_spec(opts.format, opts.conservative, |s| gpu.kernel(s))?;
        let vox_bg =
            baker
                .voxelize
                .bind(&[heights.binding(), edt.mask_buffer().binding(), vp.binding()])?;
        let fin_bg = finish.bind(&[
            edt.distances().binding(),
            stored.binding(),
            raw.binding(),
            fp.binding(),
        ])?;
        Ok(Self {
            gpu: gpu.clone(),
            geometry: g,
            format: opts.format,
            conservative: opts.conservative,
            heights,
            edt,
            stored,
            raw,
            voxelize: baker.voxelize.clone(),
            finish,
            vox_bg,
            fin_bg,
            _params: (vp, fp),
            words,
        })
    }

    /// Uploads the heights (the map must have the plan's width and height).
    pub fn upload(&self, height: &HeightMap) -> Result<()> {
        if (height.width(), height.height()) != (self.geometry.width, self.geometry.height) {
            return Err(Error::invalid(format!(
                "height map {}x{} uploaded to a plan for {}x{}",
                height.width(),
                height.height(),
                self.geometry.width,
                self.geometry.height
            )));
        }
        Ok(self.heights.write(0, height.data())?)
    }

    /// Records the bake: scopes `voxelize`, `edt` and `finish`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        rec.scope("voxelize", |r| {
            r.dispatch_1d(&self.voxelize, &[&self.vox_bg], self.words.0 as u64)
        })?;
        rec.scope("edt", |r| self.edt.record(r))?;
        rec.scope("finish", |r| {
            r.dispatch_1d(&self.finish, &[&self.fin_bg], self.words.1 as u64)
        })?;
        Ok(())
    }

    /// Reads the stored map and the raw normalised distances back.
    pub fn read(&self) -> Result<(DistanceMap, Vec<f32>)> {
        let words = self.stored.read_blocking()?;
        let n = self.geometry.len();
        let bytes: &[u8] = bytemuck::cast_slice(&words);
        let map = DistanceMap::from_encoded(
            self.geometry,
            self.format,
            self.conservative,
            &bytes[..n * self.format.bytes()],
        )?;
        Ok((map, self.raw.read_blocking()?))
    }

    /// The slab.
    pub fn geometry(&self) -> Geometry {
        self.geometry
    }
    /// GPU memory the plan holds, in bytes.
    pub fn gpu_bytes(&self) -> u64 {
        self.edt.gpu_bytes() + 4 * (self.heights.len() + self.stored.len() + self.raw.len()) as u64
    }
    /// The Gpu.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }
}
