//! The histograms on the GPU.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::{Bins, GROUPS, Histogram, MAX_REPS, WG};
use crate::element::{ElemKind, Element};

gpgpu_core::host_struct! {
    /// `Params` in histogram.wgsl.
    struct Params {
        n: u32,
        n4: u32,
        bins: u32,
        reps: u32,
        kind: u32,
        lo: f32,
        hi: f32,
        scale: f32,
        groups: u32,
        pad0: u32,
        pad1: u32,
        pad2: u32,
    }
}

const HISTOGRAM: KernelSpec<'static> = KernelSpec::new(
    "kernels/histogram/histogram.wgsl",
    include_str!("wgsl/histogram.wgsl"),
    "histogram",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::storage("src", None, true),
    BindingSpec::storage("src4", None, true),
    BindingSpec::read_write::<u32>("out"),
])
// SAFETY: bins index the copies below bins * reps <= SH words; the loops are bounded.
.options(unsafe { KernelOptions::DEFAULT.uninit_workgroup_memory().unchecked() });

/// Calls `f` with the histogram kernel's spec for `sh` words of workgroup bins.
fn with_spec<R>(sh: u32, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    let constants = [("WG", Value::U32(WG)), ("SH", Value::U32(sh))];
    f(&HISTOGRAM.constants(&constants))
}

/// Calls `f` with the spec of every histogram kernel for `sh` words of workgroup bins.
pub fn for_each_spec(sh: u32, f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    with_spec(sh, f)
}

/// Builds histograms on one Gpu.
#[derive(Debug)]
pub struct Histogrammer {
    gpu: Gpu,
    // Words of workgroup memory for the copies of the bins.
    sh: u32,
    dummy: Buffer<u32>,
}

/// A prepared histogram; record it into any number of submits. Each run counts afresh.
#[derive(Debug)]
pub struct HistogramPlan {
    kernel: gpgpu_core::Kernel,
    bind: Option<gpgpu_core::wgpu::BindGroup>,
    groups: u64,
    counts: Buffer<u32>,
    _params: Buffer<Params>,
}

impl HistogramPlan {
    /// Records the histogram into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        rec.clear(&self.counts);
        if let Some(b) = &self.bind {
            rec.dispatch_1d(&self.kernel, &[b], self.groups * WG as u64)?;
        }
        Ok(())
    }

    /// The counts on the GPU: one word per bin, then below, above and NaN.
    pub fn counts(&self) -> &Buffer<u32> {
        &self.counts
    }

    /// Reads the counts back (after the recorder holding this plan ran).
    pub fn read(&self) -> Result<Histogram> {
        Ok(Histogram::from_words(self.counts.read_blocking()?))
    }
}

impl Histogrammer {
    /// A histogrammer using as much workgroup memory for its bins as the adapter has, up to 32 KiB.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        let limit = gpu.limits().max_compute_workgroup_storage_size / 4;
        Self::with_shared_words(gpu, limit.saturating_sub(16).min(8192))
    }

    /// A histogrammer whose workgroups hold `words` words of bins (0: global atomics alone).
    pub fn with_shared_words(gpu: &Gpu, words: u32) -> Result<Self> {
        Ok(Self {
            gpu: gpu.clone(),
            sh: words.max(1),
            dummy: Buffer::zeroed(gpu, 4)?,
        })
    }

    /// Copies of the bins a workgroup keeps for `bins` bins (0: global atomics).
    pub fn copies(&self, bins: u32) -> u32 {
        let r = (self.sh / bins.max(1)).min(MAX_REPS);
        if r == 0 { 0 } else { 1 << r.ilog2() }
    }

    /// Prepares a histogram of `values` (u32 or f32, as `bins` says).
    pub fn plan<T: Element>(&self, values: &Buffer<T>, bins: Bins) -> Result<HistogramPlan> {
        bins.check()?;
        let kind = match (T::KIND, bins) {
            (ElemKind::U32, Bins::U32 { .. }) => 0,
            (ElemKind::F32, Bins::F32 { .. }) => 1,
            (k, b) => {
                return Err(Error::invalid(format!(
                    "histogram: {k:?} values cannot be counted into {b:?}"
                )));
            }
        };
        let gpu = &self.gpu;
        let n = values.len();
        let nb = bins.len();
        let counts = Buffer::<u32>::zeroed_labelled(gpu, "histogram counts", nb as usize + 3)?;
        let n4 = n / 4;
        let groups = (n4 as u64).div_ceil(WG as u64 * 4).clamp(1, GROUPS);
        let (lo, hi) = match bins {
            Bins::F32 { lo, hi, .. } => (lo, hi),
            Bins::U32 { .. } => (0.0, 0.0),
        };
        let params = Buffer::from_slice(
            gpu,
            &[Params {
                n: n as u32,
                n4: n4 as u32,
                bins: nb,
                reps: self.copies(nb),
                kind,
                lo,
                hi,
                scale: bins.scale(),
                groups: groups as u32,
                pad0: 0,
                pad1: 0,
                pad2: 0,
            }],
        )?;
        let kernel = with_spec(self.sh, |s| gpu.kernel(s))?;
        let bind = if n == 0 {
            None
        } else {
            let src4 = if n4 > 0 {
                values.bytes_binding_window(0, 16 * n4 as u64)?
            } else {
                self.dummy.bytes_binding()
            };
            Some(kernel.bind(&[
                params.binding(),
                values.bytes_binding(),
                src4,
                counts.binding(),
            ])?)
        };
        Ok(HistogramPlan {
            kernel,
            bind,
            groups,
            counts,
            _params: params,
        })
    }

    fn run(&self, plan: &HistogramPlan) -> Result<Histogram> {
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        plan.read()
    }

    /// Counts `values` into `bins` bins (values `>= bins` as `above`).
    pub fn histogram_u32(&self, values: &[u32], bins: u32) -> Result<Histogram> {
        let b = Buffer::from_slice(&self.gpu, values)?;
        self.run(&self.plan(&b, Bins::U32 { bins })?)
    }

    /// Counts `values` over `[lo, hi)` into `bins` equal bins.
    pub fn histogram_f32(&self, values: &[f32], bins: u32, lo: f32, hi: f32) -> Result<Histogram> {
        let b = Buffer::from_slice(&self.gpu, values)?;
        self.run(&self.plan(&b, Bins::F32 { bins, lo, hi })?)
    }
}
