//! The GPU transforms: plans of passes recorded into a [`Recorder`], and timing helpers.
//!
//! Exact: a nearest-seed scan along the first axis (z, else y, else x), then one lower-envelope
//! pass per remaining axis, each a workgroup of K lines x TPL bands in workgroup memory (see
//! `wgsl/envelope.wgsl`); lines too long for workgroup memory use the same code with values and
//! stacks in global memory. Every pass moves one `u32` per element (the packed feature code),
//! and only the last one writes distances. Jump flooding: one pass per step, the first reading
//! the mask. Signed transforms run twice (seeds = zero, then nonzero elements).
//!
//! `timing::time_passes` gives the GPU time of each dispatch; [`Tuning`] (or
//! `GPGPU_EDT_TUNING`) changes band sizes, workgroup memory and the split search without a
//! rebuild.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::geo::Geo;
use super::{Grid, JfaVariant, Mask, Method, Options, Transform, Tuning, jfa_steps};

/// The bindings every pass shares (`common.wgsl`).
macro_rules! common_bindings {
    ($($more:expr),*) => {
        &[
            BindingSpec::uniform::<Params>("P"),
            BindingSpec::read::<u32>("mask"),
            BindingSpec::read::<f32>("tables"),
            BindingSpec::read_write::<u32>("out_feat"),
            BindingSpec::read_write::<f32>("dist"),
            $($more),*
        ]
    };
}

// Every workgroup value is written before it is read (the envelope's arrays are filled pass by
// pass), so the kernels skip the zeroing of workgroup memory.
// SAFETY: the transforms index their workgroup arrays by line, band and envelope node, each
// below the counts the arrays are sized for (`Geo` and the tuning fix both), and every loop
// walks a line, a band, an envelope or a tap list of bounded length.
const OPTIONS: KernelOptions<'static> =
    unsafe { KernelOptions::DEFAULT.uninit_workgroup_memory().unchecked() };

/// The exact transform's first pass: each element's nearest seed along one line.
const NEAREST: KernelSpec<'static> = KernelSpec::new(
    "kernels/edt/nearest1d.wgsl",
    include_str!("wgsl/nearest1d.wgsl"),
    "summarize",
)
.lib(&crate::SHADERS)
.includes(&["gpgpu/index.wgsl", "kernels/edt/common.wgsl"])
.bindings(common_bindings!(
    BindingSpec::read_write::<u32>("summ"),
    BindingSpec::read_write::<u32>("temp")
))
.options(OPTIONS);

/// The exact transform's later passes: lower envelopes of parabolas along one axis, with the
/// envelope in workgroup memory (`env_shared.wgsl`) or, for long lines, in global memory.
const ENVELOPE: KernelSpec<'static> = KernelSpec::new(
    "kernels/edt/envelope.wgsl",
    include_str!("wgsl/envelope.wgsl"),
    "envelope",
)
.lib(&crate::SHADERS)
.options(OPTIONS);
const ENVELOPE_SHARED: &[BindingSpec<'static>] =
    common_bindings!(BindingSpec::read::<u32>("in_feat"));
const ENVELOPE_GLOBAL: &[BindingSpec<'static>] = common_bindings!(
    BindingSpec::read::<u32>("in_feat"),
    BindingSpec::read_write::<u32>("scratch")
);

/// A jump-flooding pass, one element an invocation.
const JFA: KernelSpec<'static> = KernelSpec::new(
    "kernels/edt/jfa.wgsl",
    include_str!("wgsl/jfa.wgsl"),
    "jfa_pass",
)
.lib(&crate::SHADERS)
.includes(&["gpgpu/index.wgsl", "kernels/edt/common.wgsl"])
.bindings(common_bindings!(BindingSpec::read::<u32>("in_feat")))
.options(OPTIONS);

/// A jump-flooding pass, four elements of a row an invocation, through vec4 views of the
/// features and distances.
const JFA4: KernelSpec<'static> = KernelSpec::new(
    "kernels/edt/jfa4.wgsl",
    include_str!("wgsl/jfa4.wgsl"),
    "jfa_pass4",
)
.lib(&crate::SHADERS)
.includes(&["gpgpu/index.wgsl", "kernels/edt/common.wgsl"])
.bindings(common_bindings!(
    BindingSpec::read::<[u32; 4]>("in_feat4"),
    BindingSpec::read_write::<[u32; 4]>("out_feat4"),
    BindingSpec::read_write::<[f32; 4]>("dist4")
))
.options(OPTIONS);

const AXES: [&str; 3] = ["x", "y", "z"];

const F_LAST: u32 = 1;
const F_NEG: u32 = 2;
const F_SEED_NZ: u32 = 4;
const F_CLAMP: u32 = 16;
const F_BACK: u32 = 32;

gpgpu_core::host_struct! {
/// `Params` in `wgsl/common.wgsl`.
#[derive(Debug, Default)]
struct Params {
    w: u32,
    h: u32,
    d: u32,
    n: u32,
    bx: u32,
    by: u32,
    bz: u32,
    axis: u32,
    stride: u32,
    nlines: u32,
    band: u32,
    nbands: u32,
    wrap: u32,
    flags: u32,
    step: u32,
    leaves: u32,
    l2: u32,
    tx: u32,
    ty: u32,
    tz: u32,
    scale: f32,
    maxd: f32,
    waxis: f32,
    inf: f32,
    taxis: u32,
    kx: u32,
    ky: u32,
    kz: u32,
    /// Jump flooding's row order (`jfa4.wgsl`): residue stride (0: the natural order) and log2
    /// of the blocks a class along y (in blocks of the workgroup's rows), then the same along z
    /// (blocks of one plane).
    ry: u32,
    jy: u32,
    rz: u32,
    jz: u32,
}
}

/// `x` rounded up to a multiple of 32, plus one: a stride that spreads lines over the banks.
fn bank_stride(x: u32) -> u32 {
    x.next_multiple_of(32) + 1
}

/// Shape of one envelope pass's workgroups, and the padded per-line strides of its workgroup
/// memory (in words; see `wgsl/env_shared.wgsl`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct EnvShape {
    tpl: u32,
    band: u32,
    k: u32,
    global: bool,
    vstride: u32,
    sstride: u32,
    cstride: u32,
    nodes: u32,
}

impl EnvShape {
    fn new(n: u32, wrap: bool, tuning: &Tuning, limit_bytes: u32) -> Self {
        let target = tuning.band.max(2);
        let tpl = n.div_ceil(target).next_power_of_two().clamp(1, 256);
        let band = n.div_ceil(tpl).max(2).next_multiple_of(2);
        let cap = (tpl * band).next_power_of_two();
        let vstride = bank_stride(cap + cap / 32);
        let sstride = bank_stride(cap / 2 + cap / 32);
        let cstride = tpl + 1;
        // Tree nodes in heap order: a power of two of leaves, 3 * TPL of them where images wrap.
        let nodes = if wrap { 4 * tpl } else { tpl } + 1;
        // Counts per band; splits, search bounds and first winning probes per tree node.
        let small = 4 * cstride + 12 * nodes;
        let per_line = 4 * (vstride + sstride) + small;
        let global = tuning.force_global
            || per_line > limit_bytes
            || per_line > tuning.global_bytes
            || n > u16::MAX as u32;
        let per_line = if global { small } else { per_line };
        let budget = tuning.workgroup_bytes.min(limit_bytes).max(per_line);
        let k = (256 / tpl).min(budget / per_line).clamp(1, 64);
        Self {
            tpl,
            band,
            k,
            global,
            vstride,
            sstride,
            cstride,
            nodes,
        }
    }

    fn workgroup(&self) -> u32 {
        self.k * self.tpl
    }
}

/// The GPU distance transforms on one [`Gpu`].
#[derive(Clone)]
pub struct Edt {
    gpu: Gpu,
    tuning: Tuning,
}

impl Edt {
    /// Makes the transforms' shaders known to `gpu` (they compile on first use), tuned by
    /// [`Tuning::from_env`].
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Ok(Self {
            gpu: gpu.clone(),
            tuning: Tuning::from_env()?,
        })
    }

    /// The knobs in use.
    pub fn tuning(&self) -> Tuning {
        self.tuning
    }

    /// The same transforms with other knobs.
    pub fn with_tuning(mut self, tuning: Tuning) -> Self {
        self.tuning = tuning;
        self
    }

    /// The Gpu.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Runs `method` on `mask` and reads the result back (Danielsson is CPU only).
    pub fn run(&self, mask: &Mask, method: Method, opts: &Options) -> Result<Transform> {
        let plan = self.plan(mask.grid(), method, opts)?;
        plan.upload(mask)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        let mut t = plan.read()?;
        t.shape = mask.shape().to_vec();
        Ok(t)
    }

    /// The exact EDT and feature transform.
    pub fn exact(&self, mask: &Mask, opts: &Options) -> Result<Transform> {
        self.run(mask, Method::Exact, opts)
    }

    /// Jump flooding.
    pub fn jfa(&self, mask: &Mask, variant: JfaVariant, opts: &Options) -> Result<Transform> {
        self.run(mask, Method::Jfa(variant), opts)
    }

    /// Allocates the buffers and bind groups of `method` on `grid`; record it as often as wanted.
    pub fn plan(&self, grid: Grid, method: Method, opts: &Options) -> Result<EdtPlan> {
        if method == Method::Danielsson {
            return Err(Error::invalid(
                "the Danielsson sweep is sequential and runs on the CPU only (kernels::edt::cpu::danielsson)",
            ));
        }
        let geo = Geo::new(grid, opts)?;
        EdtPlan::new(self, grid, geo, method, opts)
    }

    /// The overrides every pass shares: the metric (integer or table-summed f32), the periodic
    /// axes, and the code's bit layout.
    pub(super) fn common(geo: &Geo) -> [(&'static str, Value); 4] {
        let wrap: u32 = (0..3).map(|a| (geo.wrap[a] as u32) << a).sum();
        [
            ("FLOAT", Value::Bool(geo.float)),
            ("WRAP", Value::U32(wrap)),
            ("BY", Value::U32(geo.bits[1])),
            ("BZ", Value::U32(geo.bits[2])),
        ]
    }

    fn nearest_kernels(&self, geo: &Geo) -> Result<(Kernel, Kernel)> {
        let c = Self::common(geo);
        let spec = NEAREST.constants(&c);
        Ok((
            self.gpu.kernel(&spec)?,
            self.gpu.kernel(&spec.entry("fill"))?,
        ))
    }

    fn envelope_kernel(&self, geo: &Geo, s: &EnvShape) -> Result<Kernel> {
        envelope_spec(&self.tuning, geo, s, |spec| self.gpu.kernel(spec))
    }

    /// The kernel of a jump-flooding pass of step `step` and how it covers the grid: quads of
    /// four elements where the width allows (`jfa4.wgsl`), else one element an invocation.
    fn jfa_kernel(&self, geo: &Geo, from_mask: bool, step: u32) -> Result<JfaKernel> {
        let mut k = None;
        let layout = jfa_spec(&self.tuning, geo, from_mask, step, |spec| {
            k = Some(self.gpu.kernel(spec));
        })?;
        let kernel = k.expect("jfa_spec calls its closure")?;
        Ok(JfaKernel {
            kernel,
            cover: layout.cover,
            order: layout.order,
            views: layout.views,
        })
    }
}

/// Calls `f` with the envelope pass's spec for `geo` and `s`.
fn envelope_spec<R>(
    tuning: &Tuning,
    geo: &Geo,
    s: &EnvShape,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let mut c = Edt::common(geo).to_vec();
    let brute = if geo.n[2] > 1 {
        tuning.brute
    } else {
        tuning.brute_2d
    };
    c.extend([
        ("PARALLEL", Value::Bool(tuning.parallel_splits)),
        ("BRUTE", Value::U32(brute)),
        ("K", Value::U32(s.k)),
        ("TPL", Value::U32(s.tpl)),
        ("WG", Value::U32(s.workgroup())),
        ("VSTRIDE", Value::U32(s.vstride)),
        ("SSTRIDE", Value::U32(s.sstride)),
        ("CSTRIDE", Value::U32(s.cstride)),
        ("NODES", Value::U32(s.nodes)),
    ]);
    let (includes, bindings): (&[&str], _) = if s.global {
        (
            &[
                "gpgpu/index.wgsl",
                "kernels/edt/common.wgsl",
                "kernels/edt/env_global.wgsl",
            ],
            ENVELOPE_GLOBAL,
        )
    } else {
        (
            &[
                "gpgpu/index.wgsl",
                "kernels/edt/common.wgsl",
                "kernels/edt/env_shared.wgsl",
            ],
            ENVELOPE_SHARED,
        )
    };
    f(&ENVELOPE.includes(includes).bindings(bindings).constants(&c))
}

/// Calls `f` with the spec of a jump-flooding pass and returns how the pass covers the grid.
fn jfa_spec(
    tuning: &Tuning,
    geo: &Geo,
    from_mask: bool,
    step: u32,
    f: impl FnOnce(&KernelSpec<'_>),
) -> Result<JfaLayout> {
    let mut c = Edt::common(geo).to_vec();
    c.extend([
        ("FROM_MASK", Value::Bool(from_mask)),
        ("RX", Value::I32((geo.n[0] > 1) as i32)),
        ("RY", Value::I32((geo.n[1] > 1) as i32)),
        ("RZ", Value::I32((geo.n[2] > 1) as i32)),
    ]);
    if tuning.quads && geo.n[0] % 4 == 0 {
        let small = if step % 4 == 0 { 0 } else { step };
        debug_assert!(small <= 2, "jump-flooding steps are powers of two");
        // "No seed yet" as a seed at x = FAR_X, y = z = 0, outside the grid: with integer
        // squared distances and no wrap it is farther than any seed in the grid and its
        // squared distance fits u32 (axes of at most MAX_AXIS = 16384: (60000 - 16383)^2
        // exceeds 3 * 16383^2, and 60000^2 + 2 * 16383^2 < 2^32), so a candidate needs no
        // test for "no seed". The code must fit 16 + BY + BZ bits.
        let far = !geo.float
            && !geo.wrap.iter().any(|&w| w)
            && geo.bits[1] + geo.bits[2] <= 16
            && geo.n.iter().all(|&n| n as usize <= super::MAX_AXIS);
        let [wgx, wgy] = match tuning.jfa_workgroup {
            [Some(x), Some(y)] => [x, y],
            [Some(x), None] => [x, 256 / x],
            [None, Some(y)] => [256 / y, y],
            [None, None] if geo.n[2] > 1 => [16, 16],
            [None, None] => [256, 1],
        };
        if wgx * wgy > 256 {
            return Err(Error::invalid(format!(
                "edt tuning: a jump-flooding workgroup of {wgx}x{wgy} quads has more than 256 invocations"
            )));
        }
        c.extend([
            ("SMALL", Value::U32(small)),
            ("USE_FAR", Value::Bool(far)),
            ("WGX", Value::U32(wgx)),
            ("WGY", Value::U32(wgy)),
        ]);
        f(&JFA4.constants(&c));
        // Residue classes of the step along y (in blocks of the workgroup's rows) and z,
        // with a power of two of blocks a class so that the shader splits a block index
        // with a mask and a shift.
        let order = |n: u32, block: u32, row_bytes: u64| -> (u32, u32, u32) {
            let r = step / block;
            if small == 0
                && r >= 2
                && step < n
                && 2 * step as u64 * row_bytes > tuning.jfa_rows_span as u64
            {
                let j = n.div_ceil(block).div_ceil(r).next_power_of_two();
                (r, j.trailing_zeros(), r * j * block)
            } else {
                (0, 0, n)
            }
        };
        let row = 4 * geo.n[0] as u64;
        let (ry, jy, gy) = order(geo.n[1], wgy, row);
        let (rz, jz, gz) = order(geo.n[2], 1, row * geo.n[1] as u64);
        return Ok(JfaLayout {
            cover: Cover::Grid([geo.n[0] / 4, gy, gz]),
            order: [ry, jy, rz, jz],
            views: true,
        });
    }
    f(&JFA.constants(&c));
    Ok(JfaLayout {
        cover: Cover::Grid(geo.n),
        order: [0; 4],
        views: false,
    })
}

/// Calls `f` with the spec of every kernel `method` uses on `grid` with `opts` under `tuning`,
/// on an adapter with `shared` bytes of workgroup memory (the kernels a plan would compile), for
/// the test that validates every variant.
pub fn for_each_spec(
    tuning: &Tuning,
    shared: u32,
    grid: Grid,
    method: Method,
    opts: &Options,
    mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>,
) -> Result<()> {
    let geo = Geo::new(grid, opts)?;
    let mut res = Ok(());
    let mut keep = |r: Result<()>| {
        if res.is_ok() {
            res = r;
        }
    };
    match method {
        Method::Exact => {
            let c = Edt::common(&geo);
            keep(f(&NEAREST.constants(&c)));
            keep(f(&NEAREST.constants(&c).entry("fill")));
            for &a in geo.passes().iter().skip(1) {
                let s = EnvShape::new(geo.n[a], geo.wrap[a], tuning, shared);
                keep(envelope_spec(tuning, &geo, &s, &mut f));
            }
        }
        Method::Jfa(variant) => {
            for (i, &k) in jfa_steps(grid, opts, variant).iter().enumerate() {
                jfa_spec(tuning, &geo, i == 0, k, |s| keep(f(s)))?;
            }
        }
        Method::Danielsson => {}
    }
    res
}

/// How a jump-flooding pass covers the grid and orders its rows.
struct JfaLayout {
    cover: Cover,
    order: [u32; 4],
    views: bool,
}

/// A jump-flooding pass's kernel, its cover, its row order (`Params::ry, jy, rz, jz`) and whether
/// it takes the vector views of its outputs (bindings 6 and 7).
struct JfaKernel {
    kernel: Kernel,
    cover: Cover,
    order: [u32; 4],
    views: bool,
}

/// How a pass covers its work: a 1D run of invocations, or one invocation per grid element.
#[derive(Debug, Clone, Copy)]
enum Cover {
    Linear(u64),
    Grid([u32; 3]),
}

pub(super) struct Step {
    pub(super) name: String,
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    cover: Cover,
}

impl Step {
    pub(super) fn record(&self, rec: &mut Recorder) -> Result<()> {
        match self.cover {
            Cover::Linear(n) => rec.dispatch_1d(&self.kernel, &[&self.bind], n),
            Cover::Grid(g) => rec.dispatch_grid(&self.kernel, &[&self.bind], g),
        }
    }
}

/// Bindings 5 and up of each kind of pass.
enum Bind {
    Nearest {
        summ: usize,
    },
    Envelope {
        input: usize,
        scratch: Option<usize>,
    },
    Jfa {
        input: usize,
        views: bool,
    },
}

/// A pass before its bind group exists.
struct Pending {
    name: String,
    param: usize,
    kernel: Kernel,
    bind: Bind,
    out: usize,
    cover: Cover,
}

/// One transform on one grid, ready to record: buffers, bind groups and passes.
pub struct EdtPlan {
    gpu: Gpu,
    grid: Grid,
    mask: Buffer<u32>,
    /// The ping-pong pair, and for signed transforms the buffer the two runs' results meet in.
    feats: Vec<Buffer<u32>>,
    result: usize,
    dist: Buffer<f32>,
    // Kept alive for the bind groups, and counted in `gpu_bytes`.
    _scratch: Vec<Buffer<u32>>,
    _tables: Buffer<f32>,
    _params: Vec<Buffer<Params>>,
    bytes: u64,
    passes_per_run: usize,
    steps: Vec<Step>,
}

impl EdtPlan {
    fn new(edt: &Edt, grid: Grid, geo: Geo, method: Method, opts: &Options) -> Result<Self> {
        let gpu = &edt.gpu;
        let len = geo.len();
        let mask = Buffer::<u32>::zeroed(gpu, len.div_ceil(4))?;
        // A signed transform's second run must not overwrite the first run's result while it
        // ping-pongs: both runs' last passes write a third buffer.
        let feats = (0..if opts.signed { 3 } else { 2 })
            .map(|_| Buffer::<u32>::zeroed(gpu, len))
            .collect::<Result<Vec<_>>>()?;
        let dist = Buffer::<f32>::zeroed(gpu, len)?;
        let tables = if geo.float {
            Buffer::from_slice(gpu, &geo.tables)?
        } else {
            Buffer::from_slice(gpu, &[0.0f32])?
        };
        let base = Params {
            w: geo.n[0],
            h: geo.n[1],
            d: geo.n[2],
            bx: geo.bits[0],
            by: geo.bits[1],
            bz: geo.bits[2],
            wrap: (0..3).map(|a| (geo.wrap[a] as u32) << a).sum(),
            tx: geo.toff[0],
            ty: geo.toff[1],
            tz: geo.toff[2],
            scale: geo.scale,
            maxd: geo.clamp.unwrap_or(f32::INFINITY),
            waxis: 1.0,
            inf: f32::INFINITY,
            ..Default::default()
        };
        let clamp = if geo.clamp.is_some() { F_CLAMP } else { 0 };
        let shared = gpu.limits().max_compute_workgroup_storage_size;

        let mut params: Vec<Buffer<Params>> = Vec::new();
        let mut scratch: Vec<Buffer<u32>> = Vec::new();
        let mut pending: Vec<Pending> = Vec::new();
        let mut passes_per_run = 0;
        let runs: &[bool] = if opts.signed {
            &[false, true]
        } else {
            &[false]
        };
        for &seed_nz in runs {
            let run = if seed_nz { "inside: " } else { "" };
            let run_flags = if seed_nz { F_SEED_NZ } else { 0 };
            let last_flags = F_LAST | clamp | if seed_nz { F_NEG } else { 0 };
            let out_of = |i: usize, last: bool| if last && opts.signed { 2 } else { i % 2 };
            match method {
                Method::Exact => {
                    let axes = geo.passes();
                    passes_per_run = axes.len();
                    for (i, &a) in axes.iter().enumerate() {
                        let last = i + 1 == axes.len();
                        let n = geo.n[a];
                        let stride = [1, geo.n[0], geo.n[0] * geo.n[1]][a];
                        let nlines = len as u32 / n;
                        let flags = run_flags | if last { last_flags } else { 0 };
                        let waxis = if geo.float { geo.weight[a] } else { 1.0 };
                        let p = Params {
                            n,
                            axis: a as u32,
                            stride,
                            nlines,
                            flags,
                            waxis,
                            taxis: geo.toff[a],
                            ..base
                        };
                        if i == 0 {
                            let band = edt.tuning.scan_band.max(1);
                            let nbands = n.div_ceil(band);
                            scratch.push(Buffer::<u32>::zeroed(
                                gpu,
                                2 * nbands as usize * nlines as usize,
                            )?);
                            let summ = scratch.len() - 1;
                            params.push(Buffer::from_slice(gpu, &[Params { band, nbands, ..p }])?);
                            let (ks, kf) = edt.nearest_kernels(&geo)?;
                            for (what, kernel) in [("summarize", ks), ("fill", kf)] {
                                pending.push(Pending {
                                    name: format!("{run}scan {} {what}", AXES[a]),
                                    param: params.len() - 1,
                                    kernel,
                                    bind: Bind::Nearest { summ },
                                    out: out_of(i, last),
                                    cover: Cover::Linear(nlines as u64 * nbands as u64),
                                });
                            }
                        } else {
                            let s = EnvShape::new(n, geo.wrap[a], &edt.tuning, shared);
                            let leaves = s.tpl * if geo.wrap[a] { 3 } else { 1 };
                            let sc = if s.global {
                                scratch.push(Buffer::<u32>::zeroed(gpu, len)?);
                                Some(scratch.len() - 1)
                            } else {
                                None
                            };
                            params.push(Buffer::from_slice(
                                gpu,
                                &[Params {
                                    band: s.band,
                                    nbands: s.tpl,
                                    leaves,
                                    l2: leaves.next_power_of_two(),
                                    ..p
                                }],
                            )?);
                            pending.push(Pending {
                                name: format!(
                                    "{run}envelope {} ({} lines x {} bands{})",
                                    AXES[a],
                                    s.k,
                                    s.tpl,
                                    if s.global { ", global" } else { "" }
                                ),
                                param: params.len() - 1,
                                kernel: edt.envelope_kernel(&geo, &s)?,
                                bind: Bind::Envelope {
                                    input: (i + 1) % 2,
                                    scratch: sc,
                                },
                                out: out_of(i, last),
                                cover: Cover::Linear(
                                    nlines.div_ceil(s.k) as u64 * s.workgroup() as u64,
                                ),
                            });
                        }
                    }
                }
                Method::Jfa(variant) => {
                    let ks = jfa_steps(grid, opts, variant);
                    passes_per_run = ks.len();
                    // Whether the pass before ran in the natural order, and backwards.
                    let mut prev = (false, false);
                    for (i, &k) in ks.iter().enumerate() {
                        let last = i + 1 == ks.len();
                        let jk = edt.jfa_kernel(&geo, i == 0, k)?;
                        let [ry, jy, rz, jz] = jk.order;
                        // A pass after one that ran forwards in the natural order runs
                        // backwards; one in residue order always forwards (its last rows
                        // are spread over the grid). Only the quads' kernel (the one with
                        // vector views, `jfa4.wgsl`) reads F_BACK.
                        let natural = jk.views && ry == 0 && rz == 0;
                        let back = edt.tuning.jfa_back && natural && prev == (true, false);
                        prev = (natural, back);
                        let flags = run_flags
                            | if last { last_flags } else { 0 }
                            | if back { F_BACK } else { 0 };
                        params.push(Buffer::from_slice(
                            gpu,
                            &[Params {
                                step: k,
                                flags,
                                kx: k % geo.n[0],
                                ky: k % geo.n[1],
                                kz: k % geo.n[2],
                                ry,
                                jy,
                                rz,
                                jz,
                                ..base
                            }],
                        )?);
                        pending.push(Pending {
                            name: format!("{run}jfa step {k}"),
                            param: params.len() - 1,
                            kernel: jk.kernel,
                            // The first pass reads the mask; its input binding is a stand-in.
                            bind: Bind::Jfa {
                                input: (i + 1) % 2,
                                views: jk.views,
                            },
                            out: out_of(i, last),
                            cover: jk.cover,
                        });
                    }
                }
                Method::Danielsson => {
                    return Err(Error::invalid("the Danielsson sweep runs on the CPU only"));
                }
            }
        }

        let mut steps = Vec::with_capacity(pending.len());
        for p in &pending {
            let (b5, b6) = match p.bind {
                // The scan stashes each element's next seed in the buffer the next pass writes.
                Bind::Nearest { summ } => (scratch[summ].binding(), Some(feats[1].binding())),
                Bind::Envelope { input, scratch: sc } => {
                    (feats[input].binding(), sc.map(|s| scratch[s].binding()))
                }
                Bind::Jfa { input, .. } => (feats[input].binding(), None),
            };
            let mut b = vec![
                params[p.param].binding(),
                mask.binding(),
                tables.binding(),
                feats[p.out].binding(),
                dist.binding(),
                b5,
            ];
            b.extend(b6);
            if let Bind::Jfa { views: true, .. } = p.bind {
                b.push(feats[p.out].binding());
                b.push(dist.binding());
            }
            steps.push(Step {
                name: p.name.clone(),
                kernel: p.kernel.clone(),
                bind: p.kernel.bind(&b)?,
                cover: p.cover,
            });
        }
        let result = pending.last().map_or(0, |p| p.out);
        let bytes = mask.size_bytes()
            + dist.size_bytes()
            + tables.size_bytes()
            + feats.iter().map(|b| b.size_bytes()).sum::<u64>()
            + scratch.iter().map(|b| b.size_bytes()).sum::<u64>()
            + params.iter().map(|b| b.size_bytes()).sum::<u64>();
        Ok(Self {
            gpu: gpu.clone(),
            grid,
            mask,
            feats,
            result,
            dist,
            _scratch: scratch,
            _tables: tables,
            _params: params,
            bytes,
            passes_per_run,
            steps,
        })
    }

    /// Uploads `mask` (which must be on the plan's grid).
    pub fn upload(&self, mask: &Mask) -> Result<()> {
        if mask.grid() != self.grid {
            return Err(Error::invalid(format!(
                "mask grid {:?} differs from the plan's {:?}",
                mask.grid(),
                self.grid
            )));
        }
        self.mask.write(0, &mask.packed_words())
    }

    /// The mask buffer: element `i` is byte `i % 4` (little-endian) of word `i / 4`, nonzero =
    /// foreground. Kernels may fill it directly instead of [`EdtPlan::upload`].
    pub fn mask_buffer(&self) -> &Buffer<u32> {
        &self.mask
    }

    /// Records the transform into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        for s in &self.steps {
            s.record(rec)?;
        }
        Ok(())
    }

    /// Records the transform with each pass in a timing scope of its own, named after the pass
    /// (`"jfa step 1024"`, `"envelope y (...)"`): where a run's time goes. Scopes do not nest, so
    /// call it outside one.
    pub fn record_passes(&self, rec: &mut Recorder) -> Result<()> {
        for s in &self.steps {
            rec.scope(&s.name, |r| s.record(r))?;
        }
        Ok(())
    }

    /// Linear index of each element's nearest seed ([`super::NONE`] for none), after a recorded run.
    pub fn features(&self) -> &Buffer<u32> {
        &self.feats[self.result]
    }

    /// Distances, after a recorded run.
    pub fn distances(&self) -> &Buffer<f32> {
        &self.dist
    }

    /// Reads the result back.
    pub fn read(&self) -> Result<Transform> {
        let dist = self.dist.read_blocking()?;
        let features = self.features().read_blocking()?;
        Ok(Transform {
            shape: self.grid.shape(),
            grid: self.grid,
            dist,
            features,
        })
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }
    /// Passes of one run (axes of the exact transform, steps of jump flooding).
    pub fn passes_per_run(&self) -> usize {
        self.passes_per_run
    }
    /// Dispatches one recording makes.
    pub fn dispatches(&self) -> usize {
        self.steps.len()
    }
    /// Names of the dispatches, in order.
    pub fn dispatch_names(&self) -> Vec<String> {
        self.steps.iter().map(|s| s.name.clone()).collect()
    }
    /// GPU memory the plan holds, in bytes.
    pub fn gpu_bytes(&self) -> u64 {
        self.bytes
    }
    /// The Gpu.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }
    /// The dispatches, in order.
    pub(super) fn steps(&self) -> &[Step] {
        &self.steps
    }
}
