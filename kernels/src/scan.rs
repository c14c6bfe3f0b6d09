//! Prefix sums (exclusive and inclusive) over f32, i32 and u32, and stream compaction.
//!
//! Tiles of 256 x [`Tuning::items`] elements (2048 by default), scanned two ways:
//!
//! - **Reduce-then-scan** (the default). Per-tile sums, a recursive scan of those sums into
//!   per-tile carries, then a pass that scans every tile and adds its carry: the input is read
//!   twice and written once, and the additions come in a fixed tree order, so f32 results repeat
//!   bit for bit on one adapter (they differ in the last bits from a sequential CPU sum).
//! - **One chained pass with decoupled look-back** (Merrill and Garland, 2016), for i32, u32 and
//!   compaction with `lookback=1` in [`Tuning`]: each tile publishes its sum, then adds up its
//!   predecessors' published sums, [`Tuning::window`] x 256 at a time, back to the first
//!   published prefix. The input is read once and written once. Which sums a tile finds
//!   published depends on timing, harmless for integer sums (they associate) but not for f32's,
//!   which never take this path. Tiles are numbered in the order their workgroups start, so a
//!   tile waits only on tiles that are running, and a tile that waits past [`Tuning::spins`]
//!   polls sums its predecessor's elements itself: no hang on adapters without forward-progress
//!   guarantees either. It is not the default because on an H100 it measured slower (runs 10 and
//!   11 in `BENCHMARKS.md`: 2^28 u32 in 2.9 ms against 2.4 ms): the look-back, not the memory
//!   traffic, bounds it there.
//!
//! Integer sums wrap (as `wrapping_add`).
//!
//! Special values (f32): each output is the sum of its prefix, so it is NaN from the first NaN
//! on, and from the first point where the prefix holds infinities of both signs; an infinity
//! stays from where it enters (exclusive scans: from the element after it). A finite prefix
//! whose magnitudes cannot overflow is finite and within the tree's rounding of the exact sum.
//! Denormals may be flushed to zero by the adapter; zero prefixes may come out as either `+0.0`
//! or `-0.0`. `tests/hardening_props.rs` checks this against the twin on random inputs.
//!
//! Compaction turns u32 flags (non-zero = set) into the indices of the set elements, in order,
//! their count, and indirect-dispatch arguments `[ceil(count / group_size), 1, 1]` (folded into
//! 2D past the per-dimension limit) written on the GPU, so that later work runs only over the set
//! elements without a readback:
//!
//! ```no_run
//! use gpgpu_core::{Buffer, Gpu};
//! use kernels::scan::Scanner;
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let scanner = Scanner::new(&gpu)?;
//! let flags = Buffer::from_slice(&gpu, &[0u32, 1, 1, 0, 1])?;
//! let c = scanner.compact(&flags, 64)?;
//! assert_eq!(c.read_indices()?, vec![1, 2, 4]);
//! assert_eq!(c.read_args()?, [1, 1, 1]);
//! # Ok(()) }
//! ```

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use bytemuck::{Pod, Zeroable};
use gpgpu_core::{Buffer, Error, Gpu, Kernel, KernelDesc, KernelOptions, Recorder, Result};

use crate::element::{ElemKind, Element};

const WG: u32 = 256;

const INCLUSIVE: u32 = 1;
const CARRY: u32 = 2;
const TOTAL: u32 = 4;
const PREDICATE: u32 = 8;
const COMPACT: u32 = 16;

/// Which prefix sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ScanKind {
    /// `out[i] = x[0] + ... + x[i-1]` (`out[0] = 0`).
    Exclusive,
    /// `out[i] = x[0] + ... + x[i]`.
    Inclusive,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Params {
    n: u32,
    flags: u32,
    group_size: u32,
    max_dim: u32,
    groups: u32,
    n4: u32,
    pad: [u32; 2],
}

/// Compiles and caches the scan kernels of one Gpu.
pub struct Scanner {
    gpu: Gpu,
    subgroups: bool,
    tuning: Tuning,
    dummy_read: Buffer<u32>,
    dummy_write: Buffer<u32>,
    dummy_status: Buffer<u32>,
    // Stands in for the vec4 view of an input of fewer than four elements.
    dummy_vec4: Buffer<u32>,
    kernels: Mutex<HashMap<(ElemKind, &'static str), Kernel>>,
}

impl std::fmt::Debug for Scanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scanner")
            .field("subgroups", &self.subgroups)
            .field("tuning", &self.tuning)
            .finish()
    }
}

/// Knobs of the scan. `GPGPU_SCAN_TUNING=items=N,lookback=0|1,spins=N,window=N` sets them
/// without a rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Consecutive elements each invocation scans (1 to 32): a tile is 256 times this, staged in
    /// workgroup memory.
    pub items: u32,
    /// Integer scans and compaction in one chained pass with decoupled look-back (else
    /// reduce-then-scan, as f32 always is).
    pub lookback: bool,
    /// Polls a waiting tile repeats while its nearest predecessor is unpublished, before it sums
    /// that tile's elements itself (0 to 65536; 0: at the first unpublished poll).
    pub spins: u32,
    /// Predecessor tiles each invocation reads per look-back window (1 to 8): a window is 256
    /// times this (H100, run 11: 1 is fastest; 4 and 8 cost more per window than they save).
    pub window: u32,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            items: 8,
            lookback: false,
            spins: 256,
            window: 1,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_SCAN_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        crate::tuning::from_env()
    }

    /// The defaults, overridden by a comma list of `items=N` (1 to 32).
    pub fn parse(spec: &str) -> Result<Self> {
        crate::tuning::parse(spec)
    }

    /// Elements one workgroup scans.
    pub fn tile(&self) -> u64 {
        (WG * self.items) as u64
    }
}

/// Workgroup memory of the downsweep: the tile padded one word in 32 (`wgsl/scan.wgsl`), and the
/// workgroup scan's own array (`wg_part` with subgroups, `wg_scan` of twice the size without).
fn workgroup_bytes(tuning: Tuning, subgroups: bool) -> u64 {
    let tile = tuning.tile();
    let scan = if subgroups { WG } else { 2 * WG } as u64;
    4 * (tile + tile / 32 + scan)
}

impl crate::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_SCAN_TUNING";
    const WHAT: &'static str = "scan tuning";
    const EXPECTED: &'static str =
        "items=N (1 to 32), lookback=0|1, spins=N (0 to 65536) or window=N (1 to 8)";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "items" if crate::tuning::ITEMS.contains(&v) => self.items = v,
            "lookback" if v <= 1 => self.lookback = v == 1,
            "spins" if v <= 65536 => self.spins = v,
            "window" if (1..=8).contains(&v) => self.window = v,
            _ => return false,
        }
        true
    }
}

struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    groups: u64,
}

/// A prepared scan; record it into any number of submits.
pub struct ScanPlan {
    passes: Vec<Pass>,
    // The chained scan's tile states, zeroed before every run.
    status: Option<Buffer<u32>>,
    totals: Buffer<u32>,
    len: usize,
    // Level buffers and parameters the bind groups use, held for clarity of ownership.
    _keep: Vec<gpgpu_core::wgpu::Buffer>,
}

impl std::fmt::Debug for ScanPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScanPlan")
            .field("len", &self.len)
            .field("passes", &self.passes.len())
            .finish()
    }
}

impl ScanPlan {
    /// Records the passes into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        if let Some(s) = &self.status {
            rec.clear(s);
        }
        for p in &self.passes {
            rec.dispatch_1d(&p.kernel, &[&p.bind], p.groups * WG as u64)?;
        }
        Ok(())
    }

    /// Dispatches per record.
    pub fn pass_count(&self) -> usize {
        self.passes.len()
    }

    /// Whether this plan is the chained scan with decoupled look-back (one pass).
    pub fn is_chained(&self) -> bool {
        self.status.is_some()
    }

    /// Four words: the bits of the grand total (in the element type), then (for compaction) the
    /// indirect-dispatch arguments.
    pub fn totals(&self) -> &Buffer<u32> {
        &self.totals
    }

    /// Reads the grand total back (after the recorder holding this plan ran).
    pub fn read_total<T: Element>(&self) -> Result<T> {
        Ok(T::from_bits(self.totals.read_blocking()?[0]))
    }
}

impl Scanner {
    /// A scanner using subgroup operations where the adapter has them.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Self::build(
            gpu,
            crate::reduce::subgroups_usable(gpu, WG),
            Tuning::from_env()?,
        )
    }

    /// A scanner with these knobs.
    pub fn with_tuning(gpu: &Gpu, tuning: Tuning) -> Result<Self> {
        Self::build(gpu, crate::reduce::subgroups_usable(gpu, WG), tuning)
    }

    /// A scanner that uses workgroup memory only, even where subgroups exist.
    pub fn without_subgroups(gpu: &Gpu) -> Result<Self> {
        Self::build(gpu, false, Tuning::from_env()?)
    }

    fn build(gpu: &Gpu, subgroups: bool, tuning: Tuning) -> Result<Self> {
        if !crate::tuning::ITEMS.contains(&tuning.items) {
            return Err(Error::invalid(format!(
                "scan tuning: {} elements per invocation is out of range: 1 to 32",
                tuning.items
            )));
        }
        let bytes = workgroup_bytes(tuning, subgroups);
        let limit = gpu.limits().max_compute_workgroup_storage_size as u64;
        if bytes > limit {
            return Err(Error::invalid(format!(
                "scan tuning: items={} stages {bytes} bytes of workgroup memory a tile, past this adapter's max_compute_workgroup_storage_size of {limit}",
                tuning.items
            )));
        }
        crate::register_includes(gpu);
        Ok(Self {
            gpu: gpu.clone(),
            subgroups,
            tuning,
            dummy_read: Buffer::zeroed(gpu, 4)?,
            dummy_write: Buffer::zeroed(gpu, 4)?,
            dummy_status: Buffer::zeroed(gpu, 4)?,
            dummy_vec4: Buffer::zeroed(gpu, 4)?,
            kernels: Mutex::new(HashMap::new()),
        })
    }

    /// Its knobs.
    pub fn tuning(&self) -> Tuning {
        self.tuning
    }

    /// Whether this scanner's kernels use subgroup operations.
    pub fn uses_subgroups(&self) -> bool {
        self.subgroups
    }

    fn kernel(&self, elem: ElemKind, entry: &'static str) -> Result<Kernel> {
        if let Some(k) = self
            .kernels
            .lock()
            .ok()
            .and_then(|m| m.get(&(elem, entry)).cloned())
        {
            return Ok(k);
        }
        let mut src = String::new();
        let _ = writeln!(src, "alias E = {};", elem.wgsl());
        let _ = writeln!(src, "const WG: u32 = {WG}u;");
        let _ = writeln!(src, "const ITEMS: u32 = {}u;", self.tuning.items);
        let _ = writeln!(src, "const SPINS: u32 = {}u;", self.tuning.spins);
        let _ = writeln!(src, "const LOOK: u32 = {}u;", self.tuning.window);
        let wg = if self.subgroups {
            "kernels/scan/wg_subgroup.wgsl"
        } else {
            "kernels/scan/wg_tree.wgsl"
        };
        let _ = writeln!(src, "#include \"{wg}\"");
        src.push_str("#include \"kernels/scan.wgsl\"\n");
        // SAFETY: the scan kernels index their tile and workgroup arrays by lane, subgroup and tile slot,
        // below the array lengths; every loop runs a fixed count or, in the look-back, gives up
        // after SPINS polls (the fallback that cannot deadlock).
        let opts = unsafe { KernelOptions::default().unchecked() };
        let k = self.gpu.kernel_opts(
            &KernelDesc {
                label: "scan",
                source: &src,
                entry,
                constants: &[],
            },
            &opts,
        )?;
        if let Ok(mut m) = self.kernels.lock() {
            m.insert((elem, entry), k.clone());
        }
        Ok(k)
    }

    /// Prepares a scan of `input` into `output` (same length, another buffer).
    pub fn plan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
    ) -> Result<ScanPlan> {
        self.build_plan(input, output, kind, None)
    }

    /// Scans `input` into `output`, blocking until done.
    pub fn scan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
    ) -> Result<()> {
        let plan = self.plan(input, output, kind)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        Ok(())
    }

    /// Uploads `data`, scans it and reads the result back.
    pub fn scan_slice<T: Element>(&self, data: &[T], kind: ScanKind) -> Result<Vec<T>> {
        let input = Buffer::from_slice(&self.gpu, data)?;
        let output = Buffer::<T>::zeroed(&self.gpu, data.len())?;
        self.scan(&input, &output, kind)?;
        output.read_blocking()
    }

    /// Prepares a compaction of `flags` whose indirect arguments suit kernels of `group_size`
    /// invocations per workgroup.
    pub fn compact_plan(&self, flags: &Buffer<u32>, group_size: u32) -> Result<Compaction> {
        if group_size == 0 {
            return Err(Error::invalid("compaction: group_size must be at least 1"));
        }
        let indices = Buffer::<u32>::zeroed(&self.gpu, flags.len())?;
        let plan = self.build_plan(flags, &indices, ScanKind::Exclusive, Some(group_size))?;
        Ok(Compaction {
            plan,
            indices,
            group_size,
        })
    }

    /// Compacts `flags`, blocking until done.
    pub fn compact(&self, flags: &Buffer<u32>, group_size: u32) -> Result<Compaction> {
        let c = self.compact_plan(flags, group_size)?;
        let mut rec = self.gpu.recorder();
        c.record(&mut rec)?;
        rec.run()?;
        Ok(c)
    }

    fn build_plan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
        compact: Option<u32>,
    ) -> Result<ScanPlan> {
        let n = input.len();
        if output.len() != n {
            return Err(Error::invalid(format!(
                "scan of {n} elements into a buffer of {}",
                output.len()
            )));
        }
        if input.raw() == output.raw() {
            return Err(Error::invalid(
                "scan input and output must be different buffers",
            ));
        }
        let tile = self.tuning.tile();
        if n as u64 > u32::MAX as u64 - tile {
            return Err(Error::invalid(format!(
                "scan of {n} elements: at most {} (32-bit indices)",
                u32::MAX as u64 - tile
            )));
        }
        let gpu = &self.gpu;
        let totals = Buffer::from_slice(gpu, &[0u32, 0, 1, 1])?;
        if n == 0 {
            return Ok(ScanPlan {
                passes: Vec::new(),
                status: None,
                totals,
                len: n,
                _keep: Vec::new(),
            });
        }
        let max_dim = gpu.limits().max_compute_workgroups_per_dimension;
        let pred = if compact.is_some() { PREDICATE } else { 0 };
        let last_flags = pred
            | if compact.is_some() { COMPACT } else { 0 }
            | if kind == ScanKind::Inclusive {
                INCLUSIVE
            } else {
                0
            };
        let groups = (n as u64).div_ceil(tile);
        let chained = self.tuning.lookback && T::KIND != ElemKind::F32 && groups > 1;
        let status = if chained {
            Some(Buffer::<u32>::zeroed(gpu, 1 + 2 * groups as usize)?)
        } else {
            None
        };

        let mut lens = vec![n as u64];
        while let Some(&last) = lens.last().filter(|&&l| l > tile) {
            lens.push(last.div_ceil(tile));
        }
        let top = if chained { 0 } else { lens.len() - 1 };
        // Level l >= 1 holds the tile sums of level l - 1 (sums[l - 1]) and their exclusive scan
        // (prefix[l - 1]).
        let mut sums = Vec::new();
        let mut prefix = Vec::new();
        for &l in &lens[1..=top] {
            sums.push(Buffer::<T>::zeroed(gpu, l as usize)?);
            prefix.push(Buffer::<T>::zeroed(gpu, l as usize)?);
        }
        let mut passes = Vec::new();
        let mut keep = Vec::new();
        let mut push = |kernel: &Kernel,
                        src: &Buffer<T>,
                        dst: &Buffer<T>,
                        carry: Option<&Buffer<T>>,
                        flags: u32,
                        n: u64|
         -> Result<()> {
            let groups = n.div_ceil(tile).max(1);
            // Whole vec4s of src; the vec4 view covers those only (a binding of fewer than 16
            // bytes would not validate).
            let n4 = n / 4;
            let params = Buffer::from_slice(
                gpu,
                &[Params {
                    n: n as u32,
                    flags,
                    group_size: if flags & TOTAL != 0 {
                        compact.unwrap_or(0)
                    } else {
                        0
                    },
                    max_dim,
                    groups: groups as u32,
                    n4: n4 as u32,
                    pad: [0; 2],
                }],
            )?;
            let carry = carry
                .map(|c| c.binding())
                .unwrap_or_else(|| self.dummy_read.binding());
            let out = if flags & TOTAL != 0 {
                &totals
            } else {
                &self.dummy_write
            };
            let src4 = if n4 > 0 {
                src.binding_range(0, 4 * n4 as usize)?
            } else {
                self.dummy_vec4.binding()
            };
            let bind = kernel.bind(&[
                src.binding(),
                dst.binding(),
                carry,
                out.binding(),
                params.binding(),
                status.as_ref().unwrap_or(&self.dummy_status).binding(),
                src4,
            ])?;
            passes.push(Pass {
                kernel: kernel.clone(),
                bind,
                groups,
            });
            keep.push(params.raw().clone());
            Ok(())
        };

        if chained {
            let k = self.kernel(T::KIND, "chained")?;
            push(&k, input, output, None, last_flags | TOTAL, lens[0])?;
        } else {
            let reduce = self.kernel(T::KIND, "reduce_blocks")?;
            let down = self.kernel(T::KIND, "downsweep")?;
            for l in 0..top {
                let src = if l == 0 { input } else { &sums[l - 1] };
                push(
                    &reduce,
                    src,
                    &sums[l],
                    None,
                    if l == 0 { pred } else { 0 },
                    lens[l],
                )?;
            }
            if top == 0 {
                push(&down, input, output, None, last_flags | TOTAL, lens[0])?;
            } else {
                push(
                    &down,
                    &sums[top - 1],
                    &prefix[top - 1],
                    None,
                    TOTAL,
                    lens[top],
                )?;
                for l in (1..top).rev() {
                    push(
                        &down,
                        &sums[l - 1],
                        &prefix[l - 1],
                        Some(&prefix[l]),
                        CARRY,
                        lens[l],
                    )?;
                }
                push(
                    &down,
                    input,
                    output,
                    Some(&prefix[0]),
                    last_flags | CARRY,
                    lens[0],
                )?;
            }
        }
        keep.extend(sums.iter().chain(&prefix).map(|b| b.raw().clone()));
        Ok(ScanPlan {
            passes,
            status,
            totals,
            len: n,
            _keep: keep,
        })
    }
}

/// A prepared compaction: the indices of the set flags, their count, and indirect arguments.
pub struct Compaction {
    plan: ScanPlan,
    indices: Buffer<u32>,
    group_size: u32,
}

impl std::fmt::Debug for Compaction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Compaction")
            .field("len", &self.plan.len)
            .field("group_size", &self.group_size)
            .finish()
    }
}

impl Compaction {
    /// Where the indirect arguments start in [`Compaction::totals`].
    pub const ARGS_OFFSET: usize = 1;

    /// Records the compaction into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        self.plan.record(rec)
    }

    /// The indices of the set flags, ascending; entries past the count are stale.
    pub fn indices(&self) -> &Buffer<u32> {
        &self.indices
    }

    /// Four words: the count, then the indirect-dispatch arguments `[x, y, z]` (at
    /// [`Compaction::ARGS_OFFSET`]). Bind it to read the count in a kernel.
    pub fn totals(&self) -> &Buffer<u32> {
        self.plan.totals()
    }

    /// Dispatches per record.
    pub fn pass_count(&self) -> usize {
        self.plan.pass_count()
    }

    /// The workgroup size the indirect arguments were computed for.
    pub fn group_size(&self) -> u32 {
        self.group_size
    }

    /// Records `kernel` dispatched over the set elements only, with the arguments the GPU wrote.
    /// The kernel recovers its element with `gpgpu_linear_index` and must check it against the
    /// count (the grid may be folded into 2D and its last workgroup is partial).
    pub fn dispatch(
        &self,
        rec: &mut Recorder,
        kernel: &Kernel,
        bind_groups: &[&gpgpu_core::wgpu::BindGroup],
    ) -> Result<()> {
        if kernel.workgroup_len() != self.group_size {
            return Err(Error::invalid(format!(
                "{}: workgroups of {} invocations, but the arguments were computed for {}",
                kernel.label(),
                kernel.workgroup_len(),
                self.group_size
            )));
        }
        rec.dispatch_indirect(kernel, bind_groups, self.totals(), Self::ARGS_OFFSET)
    }

    /// Reads the count back.
    pub fn read_count(&self) -> Result<u32> {
        Ok(self.totals().read_blocking()?[0])
    }

    /// Reads the indirect arguments back.
    pub fn read_args(&self) -> Result<[u32; 3]> {
        let t = self.totals().read_blocking()?;
        Ok([t[1], t[2], t[3]])
    }

    /// Reads the indices of the set flags back.
    pub fn read_indices(&self) -> Result<Vec<u32>> {
        let count = self.read_count()? as usize;
        let mut v = self.indices.read_blocking()?;
        v.truncate(count);
        Ok(v)
    }
}

/// The CPU twin.
pub mod cpu {
    use rayon::prelude::*;

    use super::ScanKind;
    use crate::element::Element;

    /// Below this, one thread scans faster than rayon can split the work.
    const PAR_MIN: usize = 1 << 16;

    /// The prefix sum of `data` (integer sums wrap). Long inputs are scanned in parallel chunks,
    /// so f32 results are rounded in another order than a sequential sum (and the GPU's).
    pub fn scan<T: Element>(data: &[T], kind: ScanKind) -> Vec<T> {
        let mut out = vec![T::ZERO; data.len()];
        if data.len() < PAR_MIN {
            scan_into(data, &mut out, T::ZERO, kind);
            return out;
        }
        let chunk = data
            .len()
            .div_ceil(rayon::current_num_threads() * 4)
            .max(PAR_MIN / 4);
        let sums: Vec<T> = data
            .par_chunks(chunk)
            .map(|c| c.iter().fold(T::ZERO, |s, &x| s.gpu_add(x)))
            .collect();
        let mut carries = Vec::with_capacity(sums.len());
        let mut acc = T::ZERO;
        for s in sums {
            carries.push(acc);
            acc = acc.gpu_add(s);
        }
        out.par_chunks_mut(chunk)
            .zip(data.par_chunks(chunk))
            .zip(carries)
            .for_each(|((o, d), c)| scan_into(d, o, c, kind));
        out
    }

    fn scan_into<T: Element>(data: &[T], out: &mut [T], carry: T, kind: ScanKind) {
        let mut acc = carry;
        for (o, &x) in out.iter_mut().zip(data) {
            match kind {
                ScanKind::Exclusive => {
                    *o = acc;
                    acc = acc.gpu_add(x);
                }
                ScanKind::Inclusive => {
                    acc = acc.gpu_add(x);
                    *o = acc;
                }
            }
        }
    }

    /// The indices of the non-zero flags, ascending.
    pub fn compact(flags: &[u32]) -> Vec<u32> {
        flags
            .iter()
            .enumerate()
            .filter(|(_, f)| **f != 0)
            .map(|(i, _)| i as u32)
            .collect()
    }

    /// The indirect arguments for `count` invocations in workgroups of `group_size`, folded into
    /// 2D past `max_dim` groups per dimension.
    pub fn indirect_args(count: u32, group_size: u32, max_dim: u32) -> [u32; 3] {
        let groups = count.div_ceil(group_size.max(1));
        if groups <= max_dim {
            return [groups, 1, 1];
        }
        let y = groups.div_ceil(max_dim);
        [groups.div_ceil(y), y, 1]
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::testutil::{gpu, rng};

    /// Sizes around one tile, two levels, and (the last) three levels of tile sums.
    const SIZES: &[usize] = &[
        1,
        2,
        3,
        255,
        256,
        257,
        2047,
        2048,
        2049,
        4097,
        100_003,
        2048 * 2048 + 1,
    ];

    fn scanners() -> Vec<Scanner> {
        let g = gpu();
        let mut v = vec![Scanner::without_subgroups(g).unwrap()];
        if crate::reduce::subgroups_usable(g, WG) {
            v.push(Scanner::new(g).unwrap());
        }
        // Tiles of an odd number of elements per invocation: deeper levels, odd strides.
        v.push(Scanner::with_tuning(g, Tuning::parse("items=3").unwrap()).unwrap());
        v
    }

    #[test]
    fn tuning_parses_and_refuses_what_it_cannot_run() {
        assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
        assert_eq!(Tuning::parse("items=16").unwrap().items, 16);
        let t = Tuning::parse("lookback=1,spins=7,window=2").unwrap();
        assert!(t.lookback && t.spins == 7 && t.window == 2);
        assert_eq!(t.items, Tuning::default().items);
        for bad in [
            "items=0",
            "items=33",
            "groups=4",
            "items",
            "lookback=2",
            "spins=65537",
            "window=0",
            "window=9",
        ] {
            let e = Tuning::parse(bad).unwrap_err().to_string();
            assert!(e.contains("scan tuning"), "{bad}: {e}");
        }
        let items = |items| Tuning {
            items,
            ..Tuning::default()
        };
        assert!(Scanner::with_tuning(gpu(), items(0)).is_err());
        // The most elements per invocation whose downsweep fits this adapter's workgroup memory
        // compiles and scans (the check counts every workgroup array, so the pipeline does not
        // fail later); one more is refused up front, naming the limit.
        let limit = gpu().limits().max_compute_workgroup_storage_size as u64;
        let fits = |i| workgroup_bytes(items(i), false) <= limit;
        let most = crate::tuning::ITEMS
            .rev()
            .find(|&i| fits(i))
            .expect("items=1 fits");
        // (llvmpipe's GL compiles a shader of that size for minutes: there the check alone.)
        if !gpu().info().backend.eq_ignore_ascii_case("gl") {
            let s = Scanner::build(gpu(), false, items(most)).unwrap();
            let data: Vec<u32> = (0..70_000u32).map(|i| i % 7).collect();
            let got = s.scan_slice(&data, ScanKind::Exclusive).unwrap();
            assert_eq!(got, cpu::scan(&data, ScanKind::Exclusive), "items={most}");
        }
        if most < 32 {
            let e = Scanner::build(gpu(), false, items(most + 1)).unwrap_err();
            assert!(
                e.to_string().contains("max_compute_workgroup_storage_size"),
                "{e}"
            );
        }
    }

    fn sweep_int<T: Element>(make: impl Fn(&mut rand::rngs::StdRng) -> T, seed: u64) {
        let mut rg = rng(seed);
        for s in scanners() {
            for &n in SIZES {
                let data: Vec<T> = (0..n).map(|_| make(&mut rg)).collect();
                for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                    let got = s.scan_slice(&data, kind).unwrap();
                    let want = cpu::scan(&data, kind);
                    if let Some(i) = (0..n).find(|&i| got[i] != want[i]) {
                        panic!(
                            "{:?} {kind:?} n={n} subgroups={} {:?}: element {i}: {:?} vs {:?}",
                            T::KIND,
                            s.uses_subgroups(),
                            s.tuning(),
                            got[i],
                            want[i]
                        );
                    }
                }
            }
        }
    }

    /// The chained scan against reduce-then-scan and the twin, with its fallback forced: with no
    /// polls a tile sums every predecessor it finds unpublished; with one, most waits end so.
    #[test]
    fn chained_scan_and_its_fallback_match_reduce_then_scan() {
        let g = gpu();
        let mut rg = rng(9);
        let two_level = Scanner::new(g).unwrap();
        for spec in [
            "lookback=1",
            "lookback=1,spins=0",
            "lookback=1,items=1,spins=1,window=1",
            "lookback=1,items=3,spins=0,window=8",
        ] {
            let s = Scanner::with_tuning(g, Tuning::parse(spec).unwrap()).unwrap();
            for n in [2049usize, 70_001, 300_007] {
                let data: Vec<u32> = (0..n).map(|_| rg.random()).collect();
                let input = Buffer::from_slice(g, &data).unwrap();
                let output = Buffer::<u32>::zeroed(g, n).unwrap();
                for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                    let plan = s.plan(&input, &output, kind).unwrap();
                    assert!(plan.is_chained() && plan.pass_count() == 1, "{spec}");
                    // Twice through one plan: the tile states are cleared between runs.
                    for _ in 0..2 {
                        let mut rec = g.recorder();
                        plan.record(&mut rec).unwrap();
                        rec.run().unwrap();
                        let got = output.read_blocking().unwrap();
                        assert_eq!(got, cpu::scan(&data, kind), "{spec:?} n={n} {kind:?}");
                        let total = data.iter().fold(0u32, |a, &b| a.wrapping_add(b));
                        assert_eq!(plan.read_total::<u32>().unwrap(), total);
                    }
                    let other = two_level.scan_slice(&data, kind).unwrap();
                    assert_eq!(other, cpu::scan(&data, kind), "reduce-then-scan n={n}");
                }
                let flags: Vec<u32> = (0..n).map(|i| (data[i] % 3 == 0) as u32).collect();
                let fb = Buffer::from_slice(g, &flags).unwrap();
                let c = s.compact(&fb, 64).unwrap();
                assert_eq!(
                    c.read_indices().unwrap(),
                    cpu::compact(&flags),
                    "{spec:?} n={n}"
                );
            }
        }
        // f32 keeps its fixed order of additions: never chained; integers only when asked.
        let f = Buffer::from_slice(g, &vec![1.0f32; 5000]).unwrap();
        let o = Buffer::<f32>::zeroed(g, 5000).unwrap();
        let chained = Scanner::with_tuning(g, Tuning::parse("lookback=1").unwrap()).unwrap();
        assert!(
            !chained
                .plan(&f, &o, ScanKind::Inclusive)
                .unwrap()
                .is_chained()
        );
        let u = Buffer::from_slice(g, &vec![1u32; 5000]).unwrap();
        let v = Buffer::<u32>::zeroed(g, 5000).unwrap();
        let plan = two_level.plan(&u, &v, ScanKind::Inclusive).unwrap();
        assert!(!plan.is_chained() && plan.pass_count() == 3);
    }

    #[test]
    fn u32_scans_are_exact_and_wrap() {
        sweep_int(|r| r.random::<u32>(), 1);
    }

    #[test]
    fn i32_scans_are_exact_and_wrap() {
        sweep_int(|r| r.random::<i32>(), 2);
    }

    #[test]
    fn f32_scans_are_within_the_tree_error_bound() {
        let mut rg = rng(3);
        for s in scanners() {
            for &n in SIZES {
                let data: Vec<f32> = (0..n).map(|_| rg.random::<f32>() * 2.0 - 0.5).collect();
                for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                    let got = s.scan_slice(&data, kind).unwrap();
                    let twin = cpu::scan(&data, kind);
                    // Exact prefixes in f64 (these sums of f32 have few enough bits), and the scale
                    // of the rounding: the prefix of magnitudes times the tree depth.
                    let (mut exact, mut mag) = (0.0f64, 0.0f64);
                    for i in 0..n {
                        if kind == ScanKind::Inclusive {
                            exact += data[i] as f64;
                            mag += data[i].abs() as f64;
                        }
                        // The GPU adds along trees (depth under 64); the twin sequentially within
                        // chunks, so its bound grows with the index.
                        let u = (-24f64).exp2();
                        for (who, v, tol) in [
                            ("gpu", got[i], 64.0 * u * mag),
                            ("cpu twin", twin[i], (i + 2) as f64 * u * mag),
                        ] {
                            assert!(
                                (v as f64 - exact).abs() <= tol,
                                "{kind:?} n={n} subgroups={} {:?} element {i}: {who} {v} vs {exact}",
                                s.uses_subgroups(),
                                s.tuning()
                            );
                        }
                        if kind == ScanKind::Exclusive {
                            exact += data[i] as f64;
                            mag += data[i].abs() as f64;
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn f32_scans_repeat_bit_for_bit() {
        let data = crate::bench::synthetic_f32(300_001, 4);
        for s in scanners() {
            let a = s.scan_slice(&data, ScanKind::Inclusive).unwrap();
            let b = s.scan_slice(&data, ScanKind::Inclusive).unwrap();
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    #[test]
    fn total_is_the_grand_sum() {
        let g = gpu();
        let s = Scanner::new(g).unwrap();
        for n in [1usize, 2048, 5000, 2048 * 2048 + 7] {
            let data: Vec<u32> = (0..n as u32).map(|i| i % 13).collect();
            let input = Buffer::from_slice(g, &data).unwrap();
            let output = Buffer::<u32>::zeroed(g, n).unwrap();
            let plan = s.plan(&input, &output, ScanKind::Exclusive).unwrap();
            let mut rec = g.recorder();
            plan.record(&mut rec).unwrap();
            rec.run().unwrap();
            assert_eq!(
                plan.read_total::<u32>().unwrap(),
                data.iter().sum::<u32>(),
                "n={n}"
            );
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        let g = gpu();
        let s = Scanner::new(g).unwrap();
        let a = Buffer::<u32>::zeroed(g, 10).unwrap();
        let b = Buffer::<u32>::zeroed(g, 11).unwrap();
        assert!(
            s.plan(&a, &b, ScanKind::Exclusive)
                .unwrap_err()
                .to_string()
                .contains("11")
        );
        assert!(
            s.plan(&a, &a, ScanKind::Exclusive)
                .unwrap_err()
                .to_string()
                .contains("different")
        );
        assert!(s.compact_plan(&a, 0).is_err());
        assert!(
            s.scan_slice::<f32>(&[], ScanKind::Inclusive)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn compaction_matches_the_twin() {
        let g = gpu();
        let max_dim = g.limits().max_compute_workgroups_per_dimension;
        let mut rg = rng(5);
        for s in scanners() {
            for &n in &[0usize, 1, 2, 257, 2049, 100_003, 2048 * 2048 + 1] {
                for density in [0.0, 0.01, 0.5, 1.0] {
                    // Any non-zero flag counts as set.
                    let flags: Vec<u32> = (0..n)
                        .map(|_| {
                            if rg.random_bool(density) {
                                rg.random_range(1..=u32::MAX)
                            } else {
                                0
                            }
                        })
                        .collect();
                    let buf = Buffer::from_slice(g, &flags).unwrap();
                    let c = s.compact(&buf, 64).unwrap();
                    let want = cpu::compact(&flags);
                    let what = format!(
                        "n={n} density={density} subgroups={} {:?}",
                        s.uses_subgroups(),
                        s.tuning()
                    );
                    assert_eq!(c.read_count().unwrap() as usize, want.len(), "{what}");
                    assert_eq!(c.read_indices().unwrap(), want, "{what}");
                    assert_eq!(
                        c.read_args().unwrap(),
                        cpu::indirect_args(want.len() as u32, 64, max_dim),
                        "{what}"
                    );
                }
            }
        }
    }

    /// Dispatches a kernel over the compacted elements with the GPU-written arguments: it must touch
    /// every set element once and nothing else, with exactly ceil(count / 64) workgroups (folded
    /// into 2D when `group` is small enough to pass the per-dimension limit).
    fn indirect_touches_exactly_the_set_elements(flags: &[u32], group: u32) {
        let g = gpu();
        let s = Scanner::new(g).unwrap();
        let fb = Buffer::from_slice(g, flags).unwrap();
        let c = s.compact_plan(&fb, group).unwrap();
        let touched = Buffer::<u32>::zeroed(g, flags.len()).unwrap();
        let launched = Buffer::<u32>::zeroed(g, 1).unwrap();
        let src = format!(
            "#include \"gpgpu/index.wgsl\"
             struct Totals {{ count: u32, x: u32, y: u32, z: u32 }}
             @group(0) @binding(0) var<storage, read> idx: array<u32>;
             @group(0) @binding(1) var<storage, read> totals: Totals;
             @group(0) @binding(2) var<storage, read_write> touched: array<u32>;
             @group(0) @binding(3) var<storage, read_write> launched: atomic<u32>;
             @compute @workgroup_size({group})
             fn main(@builtin(workgroup_id) w: vec3<u32>, @builtin(num_workgroups) n: vec3<u32>,
                     @builtin(local_invocation_index) l: u32) {{
                 atomicAdd(&launched, 1u);
                 let i = gpgpu_linear_index(w, n, l, {group}u);
                 if i < totals.count {{ touched[idx[i]] += 1u; }}
             }}"
        );
        let k = g.kernel("touch.wgsl", &src, "main").unwrap();
        let bind = k
            .bind(&[
                c.indices().binding(),
                c.totals().binding(),
                touched.binding(),
                launched.binding(),
            ])
            .unwrap();
        let mut rec = g.recorder();
        c.record(&mut rec).unwrap();
        c.dispatch(&mut rec, &k, &[&bind]).unwrap();
        rec.run().unwrap();
        let t = touched.read_blocking().unwrap();
        for (i, (&f, &t)) in flags.iter().zip(&t).enumerate() {
            assert_eq!(t, (f != 0) as u32, "element {i} (flag {f})");
        }
        let count = flags.iter().filter(|&&f| f != 0).count() as u32;
        let args = c.read_args().unwrap();
        assert_eq!(
            args,
            cpu::indirect_args(
                count,
                group,
                g.limits().max_compute_workgroups_per_dimension
            )
        );
        assert!(args[0] as u64 * args[1] as u64 * args[2] as u64 >= count.div_ceil(group) as u64);
        assert_eq!(
            launched.read_blocking().unwrap()[0],
            args[0] * args[1] * args[2] * group
        );
    }

    #[test]
    fn indirect_dispatch_touches_exactly_the_set_elements() {
        let mut rg = rng(6);
        let flags: Vec<u32> = (0..50_001).map(|_| rg.random_bool(0.3) as u32).collect();
        indirect_touches_exactly_the_set_elements(&flags, 64);
    }

    #[test]
    fn indirect_arguments_fold_past_the_dimension_limit() {
        let max = gpu().limits().max_compute_workgroups_per_dimension as usize;
        let mut flags = vec![1u32; max + 1000];
        flags[7] = 0;
        indirect_touches_exactly_the_set_elements(&flags, 1);
    }

    #[test]
    fn compaction_result_can_be_bound_by_a_kernel_of_the_wrong_size_only_with_an_error() {
        let g = gpu();
        let s = Scanner::new(g).unwrap();
        let fb = Buffer::from_slice(g, &[1u32, 0, 1]).unwrap();
        let c = s.compact_plan(&fb, 128).unwrap();
        let k = g
            .kernel("k", "@compute @workgroup_size(64) fn main() {}", "main")
            .unwrap();
        let mut rec = g.recorder();
        assert!(
            c.dispatch(&mut rec, &k, &[])
                .unwrap_err()
                .to_string()
                .contains("128")
        );
    }
}
