//! The segmented operations on the GPU.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::{ITEMS, SegmentOp, WG};
use crate::element::{ElemKind, Element};
use crate::scan::{ScanKind, ScanPlan, Scanner};

gpgpu_core::host_struct! {
    /// `Params` of runs.wgsl and reduce_by_key.wgsl.
    struct Params { n: u32, tiles: u32, pad0: u32, pad1: u32 }
}

const RUNS: KernelSpec<'static> = KernelSpec::new(
    "kernels/segmented/runs.wgsl",
    include_str!("wgsl/runs.wgsl"),
    "heads",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::storage("keys", None, true),
    BindingSpec::read_write::<u32>("flags"),
    BindingSpec::read::<u32>("ids"),
    BindingSpec::read::<u32>("totals"),
    BindingSpec::read_write::<u32>("starts"),
    BindingSpec::storage("unique", None, false),
    BindingSpec::read_write::<u32>("lengths"),
]);

const REDUCE: KernelSpec<'static> = KernelSpec::new(
    "kernels/segmented/reduce_by_key.wgsl",
    include_str!("wgsl/reduce_by_key.wgsl"),
    "reduce_tiles",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("p"),
    BindingSpec::read::<u32>("ids"),
    BindingSpec::storage("vals", None, true),
    BindingSpec::storage("out", None, false),
    BindingSpec::storage("pre", None, false),
    BindingSpec::storage("post", None, false),
])
// SAFETY: the scan's buffers are indexed by invocation (below 2 * WG); the loops are bounded
// (the fixup's by the tile count).
.options(unsafe { KernelOptions::DEFAULT.unchecked() });

const RUN_ENTRIES: [&str; 3] = ["heads", "scatter", "lengths_of_runs"];
const REDUCE_ENTRIES: [&str; 2] = ["reduce_tiles", "fixup"];

fn with_runs_spec<R>(entry: &str, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    f(&RUNS.entry(entry).constants(&[("WG", Value::U32(WG))]))
}

fn with_reduce_spec<R>(
    kind: ElemKind,
    op: SegmentOp,
    entry: &str,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let kind = match kind {
        ElemKind::U32 => 0,
        ElemKind::I32 => 1,
        ElemKind::F32 => 2,
    };
    f(&REDUCE
        .entry(entry)
        .defines(&[("ITEMS", Value::U32(ITEMS))])
        .constants(&[
            ("WG", Value::U32(WG)),
            ("TILE", Value::U32(WG * ITEMS)),
            ("KIND", Value::U32(kind)),
            ("OP", Value::U32(op.code())),
        ]))
}

/// Calls `f` with the spec of every segmented kernel (every entry, value type and op).
pub fn for_each_spec(mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    for e in RUN_ENTRIES {
        with_runs_spec(e, &mut f)?;
    }
    for kind in [ElemKind::U32, ElemKind::I32, ElemKind::F32] {
        for op in SegmentOp::ALL {
            for e in REDUCE_ENTRIES {
                with_reduce_spec(kind, op, e, &mut f)?;
            }
        }
    }
    Ok(())
}

/// Plans segmented operations on one Gpu.
#[derive(Debug)]
pub struct Segmenter {
    gpu: Gpu,
    scanner: Scanner,
}

struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    invocations: u64,
}

/// Prepared runs of `keys`: each run's start, key and length, and their count, on the GPU.
/// Record it into any number of submits.
pub struct RunsPlan {
    len: usize,
    _flags: Buffer<u32>,
    ids: Buffer<u32>,
    scan: ScanPlan,
    starts: Buffer<u32>,
    unique: Buffer<u32>,
    lengths: Buffer<u32>,
    passes: Vec<Pass>,
    after_scan: usize,
    _params: Buffer<Params>,
}

impl std::fmt::Debug for RunsPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunsPlan").field("len", &self.len).finish()
    }
}

fn record(rec: &mut Recorder, passes: &[Pass]) -> Result<()> {
    for p in passes {
        rec.dispatch_1d(&p.kernel, &[&p.bind], p.invocations)?;
    }
    Ok(())
}

impl RunsPlan {
    /// Records the runs into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        record(rec, &self.passes[..self.after_scan])?;
        self.scan.record(rec)?;
        record(rec, &self.passes[self.after_scan..])
    }

    /// The run count in word 0 (a scan's totals: `kernels/scan/result.wgsl`).
    pub fn totals(&self) -> &Buffer<u32> {
        self.scan.totals()
    }

    /// Each element's run number, counting from 1.
    pub fn ids(&self) -> &Buffer<u32> {
        &self.ids
    }

    /// Each run's first index (entries past the count are stale).
    pub fn starts(&self) -> &Buffer<u32> {
        &self.starts
    }

    /// Each run's key, as bits.
    pub fn unique_bits(&self) -> &Buffer<u32> {
        &self.unique
    }

    /// Each run's length.
    pub fn lengths(&self) -> &Buffer<u32> {
        &self.lengths
    }

    /// Reads the run count back.
    pub fn read_count(&self) -> Result<usize> {
        Ok(self.totals().read_blocking()?[0] as usize)
    }

    fn read_runs(&self, b: &Buffer<u32>) -> Result<Vec<u32>> {
        let count = self.read_count()?;
        let mut v = b.read_blocking()?;
        v.truncate(count);
        Ok(v)
    }

    /// Reads the runs' first indices back.
    pub fn read_starts(&self) -> Result<Vec<u32>> {
        self.read_runs(&self.starts)
    }

    /// Reads the runs' keys back.
    pub fn read_unique<K: Element>(&self) -> Result<Vec<K>> {
        Ok(self
            .read_runs(&self.unique)?
            .into_iter()
            .map(K::from_bits)
            .collect())
    }

    /// Reads the runs' lengths back.
    pub fn read_lengths(&self) -> Result<Vec<u32>> {
        self.read_runs(&self.lengths)
    }
}

/// A prepared reduce-by-key: the runs, then one value per run.
pub struct ReduceByKeyPlan<V: Element> {
    runs: RunsPlan,
    out: Buffer<V>,
    passes: Vec<Pass>,
    _keep: Vec<gpgpu_core::wgpu::Buffer>,
}

impl<V: Element> std::fmt::Debug for ReduceByKeyPlan<V> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReduceByKeyPlan")
            .field("runs", &self.runs)
            .finish()
    }
}

impl<V: Element> ReduceByKeyPlan<V> {
    /// Records the runs and the reduction into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        self.runs.record(rec)?;
        record(rec, &self.passes)
    }

    /// The runs (their keys, starts and count).
    pub fn runs(&self) -> &RunsPlan {
        &self.runs
    }

    /// One value per run (entries past the count are stale).
    pub fn values(&self) -> &Buffer<V> {
        &self.out
    }

    /// Reads the per-run values back.
    pub fn read_values(&self) -> Result<Vec<V>> {
        let count = self.runs.read_count()?;
        let mut v = self.out.read_blocking()?;
        v.truncate(count);
        Ok(v)
    }
}

impl Segmenter {
    /// A segmenter whose scans use subgroups where the adapter has them.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Ok(Self {
            gpu: gpu.clone(),
            scanner: Scanner::new(gpu)?,
        })
    }

    /// Prepares the runs of `keys`.
    pub fn runs_plan<K: Element>(&self, keys: &Buffer<K>) -> Result<RunsPlan> {
        let gpu = &self.gpu;
        let n = keys.len();
        let flags = Buffer::<u32>::zeroed(gpu, n)?;
        let ids = Buffer::<u32>::zeroed(gpu, n)?;
        let scan = self.scanner.plan(&flags, &ids, ScanKind::Inclusive)?;
        let starts = Buffer::<u32>::zeroed(gpu, n)?;
        let unique = Buffer::<u32>::zeroed(gpu, n)?;
        let lengths = Buffer::<u32>::zeroed(gpu, n)?;
        let params = Buffer::from_slice(
            gpu,
            &[Params {
                n: n as u32,
                tiles: 0,
                pad0: 0,
                pad1: 0,
            }],
        )?;
        let mut passes = Vec::new();
        if n > 0 {
            for e in RUN_ENTRIES {
                let kernel = with_runs_spec(e, |s| gpu.kernel(s))?;
                let bind = kernel.bind(&[
                    params.binding(),
                    keys.bytes_binding(),
                    flags.binding(),
                    ids.binding(),
                    scan.totals().binding(),
                    starts.binding(),
                    unique.bytes_binding(),
                    lengths.binding(),
                ])?;
                passes.push(Pass {
                    kernel,
                    bind,
                    invocations: n as u64,
                });
            }
        }
        Ok(RunsPlan {
            len: n,
            _flags: flags,
            ids,
            scan,
            starts,
            unique,
            lengths,
            after_scan: passes.len().min(1),
            passes,
            _params: params,
        })
    }

    /// Prepares a reduction of `values` over the runs of `keys`.
    pub fn reduce_by_key_plan<K: Element, V: Element>(
        &self,
        keys: &Buffer<K>,
        values: &Buffer<V>,
        op: SegmentOp,
    ) -> Result<ReduceByKeyPlan<V>> {
        let n = keys.len();
        if values.len() != n {
            return Err(Error::invalid(format!(
                "reduce by key of {n} keys with {} values",
                values.len()
            )));
        }
        let gpu = &self.gpu;
        let runs = self.runs_plan(keys)?;
        let tile = (WG * ITEMS) as usize;
        let tiles = n.div_ceil(tile);
        let out = Buffer::<V>::zeroed(gpu, n)?;
        let pre = Buffer::<u32>::zeroed(gpu, tiles)?;
        let post = Buffer::<u32>::zeroed(gpu, tiles)?;
        let params = Buffer::from_slice(
            gpu,
            &[Params {
                n: n as u32,
                tiles: tiles as u32,
                pad0: 0,
                pad1: 0,
            }],
        )?;
        let mut passes = Vec::new();
        if n > 0 {
            for (e, invocations) in [
                ("reduce_tiles", tiles as u64 * WG as u64),
                ("fixup", tiles as u64),
            ] {
                let kernel = with_reduce_spec(V::KIND, op, e, |s| gpu.kernel(s))?;
                let bind = kernel.bind(&[
                    params.binding(),
                    runs.ids().binding(),
                    values.bytes_binding(),
                    out.bytes_binding(),
                    pre.bytes_binding(),
                    post.bytes_binding(),
                ])?;
                passes.push(Pass {
                    kernel,
                    bind,
                    invocations,
                });
            }
        }
        Ok(ReduceByKeyPlan {
            runs,
            out,
            passes,
            _keep: vec![pre.raw().clone(), post.raw().clone(), params.raw().clone()],
        })
    }

    fn run(&self, f: impl FnOnce(&mut Recorder) -> Result<()>) -> Result<()> {
        let mut rec = self.gpu.recorder();
        f(&mut rec)?;
        rec.run()?;
        Ok(())
    }

    fn runs_of<K: Element>(&self, keys: &[K]) -> Result<RunsPlan> {
        let k = Buffer::from_slice(&self.gpu, keys)?;
        let plan = self.runs_plan(&k)?;
        self.run(|r| plan.record(r))?;
        Ok(plan)
    }

    /// The first index of every run of equal keys.
    pub fn segment_starts<K: Element>(&self, keys: &[K]) -> Result<Vec<u32>> {
        self.runs_of(keys)?.read_starts()
    }

    /// Each run's key (over sorted keys: the distinct keys).
    pub fn unique<K: Element>(&self, keys: &[K]) -> Result<Vec<K>> {
        self.runs_of(keys)?.read_unique()
    }

    /// Each run's key and length.
    pub fn run_length_encode<K: Element>(&self, keys: &[K]) -> Result<(Vec<K>, Vec<u32>)> {
        let plan = self.runs_of(keys)?;
        Ok((plan.read_unique()?, plan.read_lengths()?))
    }

    /// Each run's key and its values combined by `op`.
    pub fn reduce_by_key<K: Element, V: Element>(
        &self,
        keys: &[K],
        values: &[V],
        op: SegmentOp,
    ) -> Result<(Vec<K>, Vec<V>)> {
        let k = Buffer::from_slice(&self.gpu, keys)?;
        let v = Buffer::from_slice(&self.gpu, values)?;
        let plan = self.reduce_by_key_plan(&k, &v, op)?;
        self.run(|r| plan.record(r))?;
        Ok((plan.runs().read_unique()?, plan.read_values()?))
    }
}
