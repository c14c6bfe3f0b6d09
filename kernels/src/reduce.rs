//! Reductions: sum, min, max, argmin, argmax, mean and sum of squares over f32, i32 and u32.
//!
//! Passes of per-workgroup partials, no atomics: the first pass reads the input as vec4s (the tail
//! of `len % 4` as scalars), each later pass combines up to 2048 partials per workgroup, and the
//! pass left with one workgroup writes a small result record that can stay on the GPU. Within a
//! workgroup partials meet through subgroup shuffles where the adapter has them, through a
//! workgroup-memory tree otherwise. Every reduction order is fixed, so results repeat bit for bit
//! on one adapter.
//!
//! - f32 sums come in two [`SumMode`]s: `Fast` (an f32 tree) and `Accurate` (pairs of f32 carried by
//!   TwoSum at every step, about 48 significant bits; returned as f64).
//! - Integer sums and sums of squares are exact (96-bit accumulators), whatever the mode.
//! - min, max, argmin and argmax are exact; f32 ones order by IEEE 754 totalOrder (as
//!   [`f32::total_cmp`]: -0.0 < +0.0, NaNs beyond the infinities); arg ops return the first index of
//!   the extreme.
//! - An empty input is an error: most of these ops have no value there.
//!
//! Special values (f32), checked against the twin on random inputs by `tests/hardening_props.rs`:
//!
//! - min, max, argmin, argmax are bit-exact: NaN payloads and the sign of zero come back as they
//!   went in. A NaN with the sign bit clear is larger than `+inf` and one with it set smaller than
//!   `-inf`, so `max` of an input holding a (positive) NaN is that NaN.
//! - Sums, means and sums of squares follow IEEE 754 in any order: a NaN in the input gives NaN,
//!   infinities of both signs give NaN, infinities of one sign give that infinity. Finite inputs
//!   whose partial sums can overflow (a sum of magnitudes past `f32::MAX`) may give an infinity or
//!   NaN, as any f32 summation order can; below that the result is finite and within the mode's
//!   bound. A sum of zeros is `+0.0` whatever their signs.
//! - Denormal inputs and partial sums may be flushed to zero by the adapter (WGSL allows it;
//!   the CPU twin keeps them), which moves a sum by at most `n * 2^-126`.
//! - Integers have no special values: sums are exact, extremes bit-exact.
//!
//! Shader compilers may treat float arithmetic as real arithmetic. Mesa's (lavapipe here) does:
//! SPIR-V from naga carries no NoContraction decorations, so NIR folds TwoSum's `(a + b) - a` to
//! `b` (its error term to 0) and splits `fma` into a multiply and an add. The Accurate kernels
//! therefore pass the intermediate values TwoSum and Dekker's TwoProduct depend on through an xor
//! with a zero the compiler cannot see (a uniform), which no algebraic rewrite can see through;
//! the tests check the compensation on the adapter they run on (they fail without it).
//! - A [`Buffer`] never exceeds one storage binding; longer inputs come as several buffers
//!   ([`Reducer::reduce_chunks`]) or as a slice that [`Reducer::reduce_slice`] uploads in
//!   binding-sized chunks. Indices are 32-bit, so an input holds at most `u32::MAX` elements.
//!
//! ```no_run
//! use gpgpu_core::{Buffer, Gpu};
//! use kernels::reduce::{ReduceOp, Reducer, SumMode};
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let reducer = Reducer::new(&gpu)?;
//! let x = Buffer::from_slice(&gpu, &[3.0f32, -1.0, 2.0])?;
//! assert_eq!(reducer.sum_f32(&x, SumMode::Accurate)?, 4.0);
//! assert_eq!(reducer.reduce(&x, ReduceOp::ArgMin)?.index, Some(1));
//! # Ok(()) }
//! ```

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use bytemuck::{Pod, Zeroable};
use gpgpu_core::{Buffer, Error, Gpu, Kernel, KernelDesc, KernelOptions, Recorder, Result};

use crate::element::{ElemKind, Element};

/// Invocations per workgroup.
const WG: u32 = 256;
/// Partials per invocation in the later passes.
const CITEMS: u32 = 8;
/// Partials one later-pass workgroup combines.
const CTILE: u64 = (WG * CITEMS) as u64;
/// Words of the result record.
pub const RECORD_WORDS: usize = 8;

/// What to reduce to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ReduceOp {
    /// Sum of the elements.
    Sum,
    /// Smallest element.
    Min,
    /// Largest element.
    Max,
    /// Index (and value) of the first smallest element.
    ArgMin,
    /// Index (and value) of the first largest element.
    ArgMax,
    /// Sum divided by the element count.
    Mean,
    /// Sum of the squares.
    SumSq,
}

impl ReduceOp {
    /// Every op.
    pub const ALL: [ReduceOp; 7] = [
        ReduceOp::Sum,
        ReduceOp::Min,
        ReduceOp::Max,
        ReduceOp::ArgMin,
        ReduceOp::ArgMax,
        ReduceOp::Mean,
        ReduceOp::SumSq,
    ];

    /// The op's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            ReduceOp::Sum => "sum",
            ReduceOp::Min => "min",
            ReduceOp::Max => "max",
            ReduceOp::ArgMin => "argmin",
            ReduceOp::ArgMax => "argmax",
            ReduceOp::Mean => "mean",
            ReduceOp::SumSq => "sumsq",
        }
    }

    /// Whether the result carries an index.
    pub fn has_index(self) -> bool {
        matches!(self, ReduceOp::ArgMin | ReduceOp::ArgMax)
    }

    /// Whether [`SumMode`] matters (for f32 input).
    pub fn is_sum(self) -> bool {
        matches!(self, ReduceOp::Sum | ReduceOp::Mean | ReduceOp::SumSq)
    }
}

impl std::fmt::Display for ReduceOp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ReduceOp {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ReduceOp::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "unknown reduce op {s:?} (sum, min, max, argmin, argmax, mean, sumsq)"
                ))
            })
    }
}

/// How f32 sums (and means and sums of squares) are accumulated. Integer sums are always exact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub enum SumMode {
    /// An f32 tree: relative error about `log2(n) * 2^-24` of the sum of magnitudes.
    #[default]
    Fast,
    /// Compensated: (hi, lo) pairs of f32 joined by TwoSum at every step, returned as f64; relative
    /// error about `log2(n) * 2^-47` of the sum of magnitudes.
    Accurate,
}

impl SumMode {
    /// The mode's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            SumMode::Fast => "fast",
            SumMode::Accurate => "accurate",
        }
    }
}

/// A reduction's value.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Scalar {
    /// f32 min/max/argmin/argmax, and Fast f32 sums.
    F32(f32),
    /// i32 min/max/argmin/argmax.
    I32(i32),
    /// u32 min/max/argmin/argmax.
    U32(u32),
    /// Accurate f32 sums, and every mean.
    F64(f64),
    /// Integer sums and sums of squares, exact.
    Int(i128),
}

impl Scalar {
    /// The value as f64 (rounded for integers past 2^53).
    pub fn as_f64(self) -> f64 {
        match self {
            Scalar::F32(v) => v as f64,
            Scalar::I32(v) => v as f64,
            Scalar::U32(v) => v as f64,
            Scalar::F64(v) => v,
            Scalar::Int(v) => v as f64,
        }
    }

    fn of_bits(kind: ElemKind, bits: u32) -> Scalar {
        match kind {
            ElemKind::F32 => Scalar::F32(f32::from_bits(bits)),
            ElemKind::I32 => Scalar::I32(bits as i32),
            ElemKind::U32 => Scalar::U32(bits),
        }
    }
}

impl std::fmt::Display for Scalar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Scalar::F32(v) => write!(f, "{v:?}"),
            Scalar::I32(v) => write!(f, "{v}"),
            Scalar::U32(v) => write!(f, "{v}"),
            Scalar::F64(v) => write!(f, "{v:?}"),
            Scalar::Int(v) => write!(f, "{v}"),
        }
    }
}

/// The outcome of a reduction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReduceResult {
    /// The op.
    pub op: ReduceOp,
    /// The sum mode used (only meaningful for f32 sums).
    pub mode: SumMode,
    /// The input's element type.
    pub elem: ElemKind,
    /// Elements reduced.
    pub len: u64,
    /// The value (for arg ops, the extreme's value).
    pub value: Scalar,
    /// For argmin/argmax: index of the first extreme.
    pub index: Option<u64>,
}

/// How the accumulator of one (element type, op, mode) works; selects the WGSL accumulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum AccKind {
    FSum,
    DfSum,
    Key,
    ArgKey,
    ISum,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Spec {
    elem: ElemKind,
    acc: AccKind,
    square: bool,
    maximum: bool,
    mean: bool,
}

impl Spec {
    fn new(elem: ElemKind, op: ReduceOp, mode: SumMode) -> Spec {
        let acc = match (op, elem) {
            (ReduceOp::Min | ReduceOp::Max, _) => AccKind::Key,
            (ReduceOp::ArgMin | ReduceOp::ArgMax, _) => AccKind::ArgKey,
            (_, ElemKind::F32) if mode == SumMode::Accurate => AccKind::DfSum,
            (_, ElemKind::F32) => AccKind::FSum,
            _ => AccKind::ISum,
        };
        Spec {
            elem,
            acc,
            square: op == ReduceOp::SumSq,
            maximum: matches!(op, ReduceOp::Max | ReduceOp::ArgMax),
            mean: op == ReduceOp::Mean,
        }
    }

    fn include(self) -> &'static str {
        match self.acc {
            AccKind::FSum => "kernels/reduce/acc_fsum.wgsl",
            AccKind::DfSum => "kernels/reduce/acc_dfsum.wgsl",
            AccKind::Key => "kernels/reduce/acc_key.wgsl",
            AccKind::ArgKey => "kernels/reduce/acc_argkey.wgsl",
            AccKind::ISum => "kernels/reduce/acc_isum.wgsl",
        }
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Params {
    n: u32,
    n4: u32,
    base: u32,
    out_at: u32,
    count: u32,
    write_result: u32,
    groups: u32,
    zero: u32,
}

/// Knobs of the first pass. `GPGPU_REDUCE_TUNING` (see [`Tuning::parse`]) sets them without a
/// rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// vec4 loads an invocation issues per tile before it adds any of them (1 to 32): the
    /// loads in flight that hide memory latency.
    pub items: u32,
    /// The most first-pass workgroups per input chunk; each then strides over the tiles
    /// `g, g + groups, ...`. 0: one workgroup per tile.
    pub max_groups: u32,
}

impl Default for Tuning {
    /// 4 loads, at most 8192 workgroups: on an H200 (BENCHMARKS.md, run 7) that cap cut the
    /// 2^28 sums and argmax to 0.27-0.41 ms (Fast batched 1.29 -> 0.27 ms, Accurate 1.96 ->
    /// 0.41 ms, argmax 0.58 -> 0.40 ms) against one workgroup per tile, and was no slower at
    /// 2^20 and 2^24; more loads in flight (8, 16) were slower at every size.
    fn default() -> Self {
        Self {
            items: 4,
            max_groups: 8192,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_REDUCE_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        crate::tuning::from_env()
    }

    /// The defaults, overridden by a comma list of `items=N` (1 to 32) and `groups=N`.
    pub fn parse(spec: &str) -> Result<Self> {
        crate::tuning::parse(spec)
    }

    /// vec4s one first-pass tile holds.
    fn tile4(&self) -> u64 {
        (WG * self.items) as u64
    }
}

impl crate::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_REDUCE_TUNING";
    const WHAT: &'static str = "reduce tuning";
    const EXPECTED: &'static str = "items=N (1 to 32) or groups=N";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "items" if crate::tuning::ITEMS.contains(&v) => self.items = v,
            "groups" => self.max_groups = v,
            _ => return false,
        }
        true
    }
}

/// Compiles and caches the reduction kernels of one Gpu.
pub struct Reducer {
    gpu: Gpu,
    subgroups: bool,
    tuning: Tuning,
    dummy: Buffer<u32>,
    kernels: Mutex<HashMap<(Spec, &'static str), Kernel>>,
}

impl std::fmt::Debug for Reducer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reducer")
            .field("subgroups", &self.subgroups)
            .field("tuning", &self.tuning)
            .finish()
    }
}

/// Whether the kernels can use subgroup operations on `gpu`: the feature, and subgroup sizes that
/// divide the workgroup.
pub(crate) fn subgroups_usable(gpu: &Gpu, wg: u32) -> bool {
    match gpu.info().subgroup_size {
        Some((lo, hi)) if gpu.info().has_subgroups() => {
            // A subgroup of one combines nothing; wg_subgroup.wgsl copes with one anyway,
            // where an adapter reports more than it runs.
            lo >= 2 && lo.is_power_of_two() && hi.is_power_of_two() && hi <= wg
        }
        _ => false,
    }
}

impl Reducer {
    /// A reducer using subgroup operations where the adapter has them, tuned by
    /// [`Tuning::from_env`].
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Self::build(gpu, subgroups_usable(gpu, WG), Tuning::from_env()?)
    }

    /// A reducer with these knobs.
    pub fn with_tuning(gpu: &Gpu, tuning: Tuning) -> Result<Self> {
        Self::build(gpu, subgroups_usable(gpu, WG), tuning)
    }

    /// A reducer that uses the workgroup-memory tree even where subgroups exist (for comparison
    /// and tests).
    pub fn without_subgroups(gpu: &Gpu) -> Result<Self> {
        Self::build(gpu, false, Tuning::from_env()?)
    }

    fn build(gpu: &Gpu, subgroups: bool, tuning: Tuning) -> Result<Self> {
        if !crate::tuning::ITEMS.contains(&tuning.items) {
            return Err(Error::invalid(format!(
                "reduce tuning: {} vec4 loads per invocation is out of range: 1 to 32",
                tuning.items
            )));
        }
        crate::register_includes(gpu);
        // Bound where a pass does not read a slot, so every binding always has a buffer.
        let dummy = Buffer::<u32>::zeroed(gpu, 4)?;
        Ok(Self {
            gpu: gpu.clone(),
            subgroups,
            tuning,
            dummy,
            kernels: Mutex::new(HashMap::new()),
        })
    }

    /// Its knobs.
    pub fn tuning(&self) -> Tuning {
        self.tuning
    }

    /// Whether this reducer's kernels use subgroup operations.
    pub fn uses_subgroups(&self) -> bool {
        self.subgroups
    }

    /// The Gpu it runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    fn source(&self, s: Spec) -> String {
        let mut src = String::new();
        let _ = writeln!(src, "const WG: u32 = {WG}u;");
        let _ = writeln!(src, "const ITEMS: u32 = {}u;", self.tuning.items);
        let _ = writeln!(src, "const CITEMS: u32 = {CITEMS}u;");
        let _ = writeln!(src, "const ELEM: u32 = {}u;", s.elem.code());
        let _ = writeln!(src, "const SQUARE: bool = {};", s.square);
        let _ = writeln!(src, "const MAXIMUM: bool = {};", s.maximum);
        let _ = writeln!(src, "const MEAN: bool = {};", s.mean);
        let _ = writeln!(src, "#include \"{}\"", s.include());
        let wg = if self.subgroups {
            "kernels/reduce/wg_subgroup.wgsl"
        } else {
            "kernels/reduce/wg_tree.wgsl"
        };
        let _ = writeln!(src, "#include \"{wg}\"");
        src.push_str("#include \"kernels/reduce.wgsl\"\n");
        src
    }

    fn kernel(&self, s: Spec, entry: &'static str) -> Result<Kernel> {
        if let Some(k) = self
            .kernels
            .lock()
            .ok()
            .and_then(|m| m.get(&(s, entry)).cloned())
        {
            return Ok(k);
        }
        let src = self.source(s);
        // SAFETY: the reduce kernels index their workgroup and tile arrays by lane, subgroup and tile
        // slot, all below the array lengths, and every loop runs a count the host computed.
        let opts = unsafe { KernelOptions::default().unchecked() };
        let k = self.gpu.kernel_opts(
            &KernelDesc {
                label: "reduce",
                source: &src,
                entry,
                constants: &[],
            },
            &opts,
        )?;
        if let Ok(mut m) = self.kernels.lock() {
            m.insert((s, entry), k.clone());
        }
        Ok(k)
    }

    /// Prepares a reduction of `input` (buffers, bind groups, parameters), to record once or many
    /// times.
    pub fn plan<T: Element>(
        &self,
        input: &Buffer<T>,
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReducePlan> {
        self.plan_chunks(&[input], op, mode)
    }

    /// Prepares a reduction over the concatenation of `chunks`, as if they were one input.
    pub fn plan_chunks<T: Element>(
        &self,
        chunks: &[&Buffer<T>],
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReducePlan> {
        let len: u64 = chunks.iter().map(|c| c.len() as u64).sum();
        if len == 0 {
            return Err(Error::invalid(format!(
                "{op} over an empty input: there is nothing to reduce"
            )));
        }
        if len > u32::MAX as u64 {
            return Err(Error::invalid(format!(
                "{op} over {len} elements: indices are 32-bit, so at most {} elements",
                u32::MAX
            )));
        }
        let spec = Spec::new(T::KIND, op, mode);
        let first = self.kernel(spec, "first")?;
        let combine = self.kernel(spec, "combine")?;
        let gpu = &self.gpu;
        let output = Buffer::<u32>::zeroed(gpu, RECORD_WORDS)?;

        let parts: Vec<(&Buffer<T>, u64, u64)> = {
            let mut base = 0u64;
            let mut v = Vec::new();
            for c in chunks.iter().filter(|c| !c.is_empty()) {
                let tiles = ((c.len() / 4) as u64).div_ceil(self.tuning.tile4()).max(1);
                let groups = match self.tuning.max_groups {
                    0 => tiles,
                    g => tiles.min(g as u64),
                };
                v.push((*c, base, groups));
                base += c.len() as u64;
            }
            v
        };
        let partials: u64 = parts.iter().map(|p| p.2).sum();
        let mut plan = ReducePlan {
            passes: Vec::new(),
            output,
            op,
            mode,
            elem: T::KIND,
            len,
            _partials: Vec::new(),
            _params: Vec::new(),
        };
        let level0 = if partials > 1 {
            Some(Buffer::<u32>::zeroed(gpu, (partials * 4) as usize)?)
        } else {
            None
        };

        let mut out_at = 0u64;
        for (chunk, base, groups) in &parts {
            let n4 = chunk.len() / 4;
            let params = Buffer::from_slice(
                gpu,
                &[Params {
                    n: chunk.len() as u32,
                    n4: n4 as u32,
                    base: *base as u32,
                    out_at: out_at as u32,
                    count: len as u32,
                    write_result: level0.is_none() as u32,
                    groups: *groups as u32,
                    zero: 0,
                }],
            )?;
            let src4 = if n4 > 0 {
                chunk.binding_range(0, n4 * 4)?
            } else {
                self.dummy.binding()
            };
            let dst = level0.as_ref().unwrap_or(&plan.output);
            let bind = first.bind(&[src4, chunk.binding(), dst.binding(), params.binding()])?;
            plan.passes.push(Pass {
                kernel: first.clone(),
                bind,
                groups: *groups,
            });
            plan._params.push(params);
            out_at += groups;
        }

        let mut n = partials;
        let mut src = level0;
        while let Some(s) = src.take() {
            let groups = n.div_ceil(CTILE);
            let next = if groups > 1 {
                Some(Buffer::<u32>::zeroed(gpu, (groups * 4) as usize)?)
            } else {
                None
            };
            let params = Buffer::from_slice(
                gpu,
                &[Params {
                    n: n as u32,
                    n4: 0,
                    base: 0,
                    out_at: 0,
                    count: len as u32,
                    write_result: next.is_none() as u32,
                    groups: groups as u32,
                    zero: 0,
                }],
            )?;
            let dst = next.as_ref().unwrap_or(&plan.output);
            let bind = combine.bind(&[
                s.binding(),
                self.dummy.binding(),
                dst.binding(),
                params.binding(),
            ])?;
            plan.passes.push(Pass {
                kernel: combine.clone(),
                bind,
                groups,
            });
            plan._params.push(params);
            plan._partials.push(s);
            n = groups;
            src = next;
        }
        Ok(plan)
    }

    /// Records a reduction of `input` into `rec`; the result stays on the GPU in the returned
    /// plan's [`ReducePlan::output`] until read.
    pub fn reduce_to_buffer<T: Element>(
        &self,
        rec: &mut Recorder,
        input: &Buffer<T>,
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReducePlan> {
        let plan = self.plan(input, op, mode)?;
        plan.record(rec)?;
        Ok(plan)
    }

    /// Reduces `input` (f32 sums in [`SumMode::Fast`]), blocking until the result is back.
    pub fn reduce<T: Element>(&self, input: &Buffer<T>, op: ReduceOp) -> Result<ReduceResult> {
        self.reduce_with(input, op, SumMode::Fast)
    }

    /// Reduces `input` with an explicit sum mode, blocking until the result is back.
    pub fn reduce_with<T: Element>(
        &self,
        input: &Buffer<T>,
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReduceResult> {
        self.reduce_chunks(&[input], op, mode)
    }

    /// Reduces the concatenation of `chunks`, blocking until the result is back.
    pub fn reduce_chunks<T: Element>(
        &self,
        chunks: &[&Buffer<T>],
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReduceResult> {
        let plan = self.plan_chunks(chunks, op, mode)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        plan.read()
    }

    /// Uploads `data` (in chunks of at most one storage binding each) and reduces it.
    pub fn reduce_slice<T: Element>(
        &self,
        data: &[T],
        op: ReduceOp,
        mode: SumMode,
    ) -> Result<ReduceResult> {
        let bufs = upload_chunks(&self.gpu, data)?;
        let refs: Vec<&Buffer<T>> = bufs.iter().collect();
        self.reduce_chunks(&refs, op, mode)
    }

    /// The sum of an f32 buffer as f64.
    pub fn sum_f32(&self, input: &Buffer<f32>, mode: SumMode) -> Result<f64> {
        Ok(self.reduce_with(input, ReduceOp::Sum, mode)?.value.as_f64())
    }
}

/// Uploads `data` into as few buffers as one storage binding each allows; every chunk but the last
/// holds a multiple of 4 elements, so vec4 loads cover all of it.
pub fn upload_chunks<T: Element>(gpu: &Gpu, data: &[T]) -> Result<Vec<Buffer<T>>> {
    let max = Buffer::<T>::max_len(gpu) / 4 * 4;
    if max == 0 {
        return Err(Error::invalid(
            "the adapter's storage bindings cannot hold 4 elements",
        ));
    }
    if data.is_empty() {
        return Ok(vec![Buffer::from_slice(gpu, data)?]);
    }
    data.chunks(max)
        .map(|c| Buffer::from_slice(gpu, c))
        .collect()
}

struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    groups: u64,
}

/// A prepared reduction: record it into any number of submits; the last recorded one's result is
/// in [`ReducePlan::output`].
pub struct ReducePlan {
    passes: Vec<Pass>,
    output: Buffer<u32>,
    op: ReduceOp,
    mode: SumMode,
    elem: ElemKind,
    len: u64,
    _partials: Vec<Buffer<u32>>,
    _params: Vec<Buffer<Params>>,
}

impl std::fmt::Debug for ReducePlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReducePlan")
            .field("op", &self.op)
            .field("mode", &self.mode)
            .field("elem", &self.elem)
            .field("len", &self.len)
            .field("passes", &self.passes.len())
            .finish()
    }
}

impl ReducePlan {
    /// Records the passes into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        for p in &self.passes {
            rec.dispatch_1d(&p.kernel, &[&p.bind], p.groups * WG as u64)?;
        }
        Ok(())
    }

    /// Dispatches per record: the first pass (one per chunk) and the combining passes.
    pub fn pass_count(&self) -> usize {
        self.passes.len()
    }

    /// Elements reduced.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Always false: empty inputs are refused when planning.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The result record, 8 u32 words, for kernels that consume it without a readback:
    ///
    /// - word 0: the value's bits: for min, max, argmin and argmax in the element type; for sum,
    ///   mean and sum of squares an f32 (rounded from the exact or compensated accumulator),
    /// - word 1: the index for argmin and argmax,
    /// - word 2: the element count,
    /// - words 4..8: the raw accumulator (Accurate f32 sums: hi, lo as f32; integer sums: a 96-bit
    ///   two's complement integer, least significant word first).
    pub fn output(&self) -> &Buffer<u32> {
        &self.output
    }

    /// Reads the result back (after the recorder holding this plan ran).
    pub fn read(&self) -> Result<ReduceResult> {
        let w = self.output.read_blocking()?;
        decode(&w, self.op, self.mode, self.elem, self.len)
    }
}

/// Turns a result record into a [`ReduceResult`].
fn decode(
    w: &[u32],
    op: ReduceOp,
    mode: SumMode,
    elem: ElemKind,
    len: u64,
) -> Result<ReduceResult> {
    if w.len() < RECORD_WORDS {
        return Err(Error::invalid(format!(
            "result record of {} words, {RECORD_WORDS} expected",
            w.len()
        )));
    }
    let spec = Spec::new(elem, op, mode);
    let n = len as f64;
    let scale = |v: f64| if spec.mean { v / n } else { v };
    let (value, index) = match spec.acc {
        AccKind::FSum => {
            let s = f32::from_bits(w[4]);
            (
                if spec.mean {
                    Scalar::F64(s as f64 / n)
                } else {
                    Scalar::F32(s)
                },
                None,
            )
        }
        AccKind::DfSum => {
            let (hi, lo) = (f32::from_bits(w[4]) as f64, f32::from_bits(w[5]) as f64);
            // Past f32's range hi is infinite and lo NaN (inf - inf): the sum is hi.
            let v = if hi.is_finite() { hi + lo } else { hi };
            (Scalar::F64(scale(v)), None)
        }
        AccKind::Key => (Scalar::of_bits(elem, w[0]), None),
        AccKind::ArgKey => (Scalar::of_bits(elem, w[0]), Some(w[1] as u64)),
        AccKind::ISum => {
            let raw = w[4] as u128 | (w[5] as u128) << 32 | (w[6] as u128) << 64;
            let signed = elem == ElemKind::I32 && !spec.square;
            let v = if signed && (w[6] >> 31) == 1 {
                raw as i128 - (1i128 << 96)
            } else {
                raw as i128
            };
            (
                if spec.mean {
                    Scalar::F64(v as f64 / n)
                } else {
                    Scalar::Int(v)
                },
                None,
            )
        }
    };
    Ok(ReduceResult {
        op,
        mode,
        elem,
        len,
        value,
        index,
    })
}

/// The CPU twin: the same ops with the same results, over slices (rayon for long ones).
pub mod cpu {
    use rayon::prelude::*;

    use super::{ReduceOp, ReduceResult, Scalar, SumMode};
    use crate::element::{ElemKind, Element};
    use gpgpu_core::{Error, Result};

    /// Elements per rayon task.
    const CHUNK: usize = 1 << 14;

    /// Reduces `data` like the GPU does. `Fast` f32 sums use f32 arithmetic (in another order than
    /// the GPU, so the last bits differ); `Accurate` ones are exact sums rounded to f64.
    pub fn reduce<T: Element>(data: &[T], op: ReduceOp, mode: SumMode) -> Result<ReduceResult> {
        if data.is_empty() {
            return Err(Error::invalid(format!(
                "{op} over an empty input: there is nothing to reduce"
            )));
        }
        let len = data.len() as u64;
        let n = len as f64;
        let (value, index) = match op {
            ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
                let max = matches!(op, ReduceOp::Max | ReduceOp::ArgMax);
                let (i, v) = extreme(data, max);
                let s = scalar_of(v);
                (s, op.has_index().then_some(i as u64))
            }
            ReduceOp::Sum | ReduceOp::Mean | ReduceOp::SumSq => {
                let square = op == ReduceOp::SumSq;
                let mean = op == ReduceOp::Mean;
                match T::KIND {
                    ElemKind::F32 => {
                        let xs: &[f32] = bytemuck::cast_slice(data);
                        let v = match mode {
                            SumMode::Fast => {
                                let s = sum_fast_f32(xs, square);
                                if mean {
                                    Scalar::F64(s as f64 / n)
                                } else {
                                    Scalar::F32(s)
                                }
                            }
                            SumMode::Accurate => {
                                let s = if square {
                                    sumsq_exact_f32(xs)
                                } else {
                                    sum_exact_f32(xs)
                                };
                                Scalar::F64(if mean { s / n } else { s })
                            }
                        };
                        (v, None)
                    }
                    _ => {
                        let s = sum_int(data, square);
                        (
                            if mean {
                                Scalar::F64(s as f64 / n)
                            } else {
                                Scalar::Int(s)
                            },
                            None,
                        )
                    }
                }
            }
        };
        Ok(ReduceResult {
            op,
            mode,
            elem: T::KIND,
            len,
            value,
            index,
        })
    }

    fn scalar_of<T: Element>(v: T) -> Scalar {
        match T::KIND {
            ElemKind::F32 => Scalar::F32(f32::from_bits(v.to_bits())),
            ElemKind::I32 => Scalar::I32(v.to_bits() as i32),
            ElemKind::U32 => Scalar::U32(v.to_bits()),
        }
    }

    /// The order the GPU uses: totalOrder keys for f32, plain order for integers.
    pub fn key<T: Element>(v: T) -> u32 {
        let b = v.to_bits();
        match T::KIND {
            ElemKind::F32 => {
                if b >> 31 == 1 {
                    !b
                } else {
                    b | 0x8000_0000
                }
            }
            ElemKind::I32 => b ^ 0x8000_0000,
            ElemKind::U32 => b,
        }
    }

    /// (index, value) of the first smallest (or largest) element of a non-empty slice.
    fn extreme<T: Element>(data: &[T], max: bool) -> (usize, T) {
        let better = |a: (usize, u32), b: (usize, u32)| {
            let take_b = if max { b.1 > a.1 } else { b.1 < a.1 };
            if take_b || (b.1 == a.1 && b.0 < a.0) {
                b
            } else {
                a
            }
        };
        let best = data
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                chunk
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (c * CHUNK + i, key(*v)))
                    .reduce(better)
                    .unwrap_or((usize::MAX, 0))
            })
            .reduce(|| (usize::MAX, if max { 0 } else { u32::MAX }), better);
        (best.0, data[best.0])
    }

    /// Sum (or sum of squares) in f32: sequential within chunks, chunk sums added pairwise.
    pub fn sum_fast_f32(xs: &[f32], square: bool) -> f32 {
        let mut parts: Vec<f32> = xs
            .par_chunks(CHUNK)
            .map(|c| {
                c.iter()
                    .fold(0.0f32, |s, &x| if square { s + x * x } else { s + x })
            })
            .collect();
        while parts.len() > 1 {
            parts = parts.chunks(2).map(|p| p.iter().sum()).collect();
        }
        parts.first().copied().unwrap_or(0.0)
    }

    /// Exact integer sum (or sum of squares): fits i128 for any slice a u32 index can address.
    pub fn sum_int<T: Element>(data: &[T], square: bool) -> i128 {
        data.par_chunks(CHUNK)
            .map(|c| {
                c.iter()
                    .map(|v| {
                        let x = int_value(*v);
                        if square { x * x } else { x }
                    })
                    .sum::<i128>()
            })
            .sum()
    }

    fn int_value<T: Element>(v: T) -> i128 {
        match T::KIND {
            ElemKind::I32 => v.to_bits() as i32 as i128,
            _ => v.to_bits() as i128,
        }
    }

    /// The exact sum of `xs` rounded to the nearest f64 (within an ulp): the oracle for
    /// [`SumMode::Accurate`]. NaN if any input is NaN or infinities of both signs meet.
    pub fn sum_exact_f32(xs: &[f32]) -> f64 {
        exact(xs, |x| split(x).map(|(m, e)| (m as i128, e)))
    }

    /// The exact sum of the squares of `xs`, rounded to f64.
    pub fn sumsq_exact_f32(xs: &[f32]) -> f64 {
        exact(xs, |x| {
            let x = x.abs();
            split(x)
                .map(|(m, e)| ((m as i128) * (m as i128), 2 * e))
                .map_err(|_| x * x)
        })
    }

    /// A finite f32 as m * 2^e with |m| < 2^24, or the non-finite value itself.
    fn split(x: f32) -> std::result::Result<(i64, i32), f32> {
        if !x.is_finite() {
            return Err(x);
        }
        let b = x.to_bits();
        let exp = ((b >> 23) & 0xff) as i32;
        let frac = (b & 0x7f_ffff) as i64;
        let (m, e) = if exp == 0 {
            (frac, -149)
        } else {
            (frac | 0x80_0000, exp - 150)
        };
        Ok((if b >> 31 == 1 { -m } else { m }, e))
    }

    const EMIN: i32 = -300;
    const BUCKETS: usize = 520;
    const LIMBS: usize = 12;

    /// Exact summation: terms m * 2^e go into per-exponent i128 buckets, which are then added into
    /// one 768-bit integer and rounded once.
    fn exact(
        xs: &[f32],
        term: impl Fn(f32) -> std::result::Result<(i128, i32), f32> + Sync,
    ) -> f64 {
        let (buckets, special) = xs
            .par_chunks(CHUNK)
            .map(|c| {
                let mut b = vec![0i128; BUCKETS];
                let mut special: Option<f32> = None;
                for &x in c {
                    match term(x) {
                        Ok((m, e)) => b[(e - EMIN) as usize] += m,
                        Err(v) => special = Some(special.map_or(v, |s| s + v)),
                    }
                }
                (b, special)
            })
            .reduce(
                || (vec![0i128; BUCKETS], None),
                |(mut a, sa), (b, sb)| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    let s = match (sa, sb) {
                        (Some(p), Some(q)) => Some(p + q),
                        (p, q) => p.or(q),
                    };
                    (a, s)
                },
            );
        if let Some(s) = special {
            return s as f64;
        }
        let mut acc = [0u64; LIMBS];
        for (k, &v) in buckets.iter().enumerate() {
            add_shifted(&mut acc, v, k);
        }
        to_f64(acc, EMIN)
    }

    /// acc += v * 2^shift, two's complement over the whole width.
    fn add_shifted(acc: &mut [u64; LIMBS], v: i128, shift: usize) {
        if v == 0 {
            return;
        }
        let fill = if v < 0 { u64::MAX } else { 0 };
        let u = v as u128;
        let (lo, hi) = (u as u64, (u >> 64) as u64);
        let (q, r) = (shift / 64, (shift % 64) as u32);
        let parts = if r == 0 {
            [lo, hi, fill]
        } else {
            [
                lo << r,
                (hi << r) | (lo >> (64 - r)),
                (fill << r) | (hi >> (64 - r)),
            ]
        };
        let mut carry = 0u128;
        for (i, limb) in acc.iter_mut().enumerate().skip(q) {
            let add = parts.get(i - q).copied().unwrap_or(fill);
            let s = *limb as u128 + add as u128 + carry;
            *limb = s as u64;
            carry = s >> 64;
        }
    }

    /// The integer in `acc` times 2^scale, rounded to f64.
    fn to_f64(mut acc: [u64; LIMBS], scale: i32) -> f64 {
        let negative = acc[LIMBS - 1] >> 63 == 1;
        if negative {
            let mut carry = 1u128;
            for limb in acc.iter_mut() {
                let s = (!*limb) as u128 + carry;
                *limb = s as u64;
                carry = s >> 64;
            }
        }
        let Some(top) = (0..LIMBS).rev().find(|&i| acc[i] != 0) else {
            return 0.0;
        };
        let low = top.saturating_sub(1);
        let mut m = if top == 0 {
            acc[0] as u128
        } else {
            (acc[top] as u128) << 64 | acc[low] as u128
        };
        // A sticky bit for everything below keeps the one rounding correct.
        if acc[..low].iter().any(|&l| l != 0) {
            m |= 1;
        }
        let v = m as f64 * pow2(64 * low as i32 + scale);
        if negative { -v } else { v }
    }

    fn pow2(e: i32) -> f64 {
        // Two steps, so that neither factor leaves f64's normal range for the exponents used here.
        let half = e / 2;
        f64::from_bits(((half + 1023) as u64) << 52)
            * f64::from_bits((((e - half) + 1023) as u64) << 52)
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::bench;
    use crate::testutil::{gpu, rng};

    const SIZES: &[usize] = &[
        1,
        2,
        3,
        4,
        5,
        7,
        8,
        255,
        256,
        257,
        1023,
        1025,
        4095,
        4096,
        4097,
        8191,
        65_537,
        (1 << 20) + 3,
    ];

    fn reducers() -> Vec<Reducer> {
        let g = gpu();
        let mut v = vec![Reducer::without_subgroups(g).unwrap()];
        if subgroups_usable(g, WG) {
            v.push(Reducer::new(g).unwrap());
        }
        // Few workgroups striding over tiles of an odd number of loads, the last one cut short;
        // and one workgroup per tile, with no cap.
        for spec in ["items=3,groups=5", "groups=0"] {
            v.push(Reducer::with_tuning(g, Tuning::parse(spec).unwrap()).unwrap());
        }
        v
    }

    #[test]
    fn tuning_parses_and_refuses_what_it_cannot_run() {
        assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
        let t = Tuning::parse(" items=8 , groups=4096").unwrap();
        assert_eq!((t.items, t.max_groups), (8, 4096));
        for bad in ["items=0", "items=33", "groups=-1", "depth=2", "items"] {
            let e = Tuning::parse(bad).unwrap_err().to_string();
            assert!(e.contains("reduce tuning"), "{bad}: {e}");
        }
        let t = Tuning {
            items: 0,
            max_groups: 0,
        };
        assert!(Reducer::with_tuning(gpu(), t).is_err());
    }

    /// Sum of |x| (or x^2): the scale error bounds of f32 sums are relative to.
    fn magnitude(xs: &[f32], square: bool) -> f64 {
        xs.iter()
            .map(|&x| {
                if square {
                    (x as f64) * (x as f64)
                } else {
                    (x as f64).abs()
                }
            })
            .sum()
    }

    /// Checks one GPU result against the twin: exact for everything but f32 sums, which must be
    /// within `units * 2^-24` (Fast) or `units * 2^-47` (Accurate) of the exact sum, relative to
    /// the sum of magnitudes.
    fn check<T: Element>(
        r: &Reducer,
        chunks: &[&Buffer<T>],
        data: &[T],
        op: ReduceOp,
        mode: SumMode,
        what: &str,
    ) {
        let g = r
            .reduce_chunks(chunks, op, mode)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        let c = cpu::reduce(data, op, mode).unwrap();
        assert_eq!(
            (g.op, g.elem, g.len, g.index),
            (c.op, c.elem, c.len, c.index),
            "{what}"
        );
        if T::KIND == ElemKind::F32 && op.is_sum() {
            let xs: &[f32] = bytemuck::cast_slice(data);
            let square = op == ReduceOp::SumSq;
            let exact = if square {
                cpu::sumsq_exact_f32(xs)
            } else {
                cpu::sum_exact_f32(xs)
            };
            let div = if op == ReduceOp::Mean {
                xs.len() as f64
            } else {
                1.0
            };
            let units = 64.0;
            let ulp = if mode == SumMode::Fast {
                (-24f64).exp2()
            } else {
                (-47f64).exp2()
            };
            let tol = units * ulp * magnitude(xs, square) / div;
            for (who, v) in [("gpu", g.value.as_f64()), ("cpu twin", c.value.as_f64())] {
                let err = (v - exact / div).abs();
                assert!(
                    err <= tol,
                    "{what}: {who} {v} vs exact {}: error {err:e} > {tol:e}",
                    exact / div
                );
            }
            match mode {
                SumMode::Fast if op != ReduceOp::Mean => {
                    assert!(matches!(g.value, Scalar::F32(_)), "{what}")
                }
                _ => assert!(matches!(g.value, Scalar::F64(_)), "{what}"),
            }
        } else {
            // Bit-level equality: f32 min/max keep -0.0 and NaN payloads.
            let bits = |s: Scalar| match s {
                Scalar::F32(v) => format!("f32 {:#x}", v.to_bits()),
                other => format!("{other:?}"),
            };
            assert_eq!(bits(g.value), bits(c.value), "{what}");
        }
    }

    fn sweep<T: Element>(make: impl Fn(&mut rand::rngs::StdRng) -> T, seed: u64) {
        let mut rg = rng(seed);
        for r in reducers() {
            for &n in SIZES {
                let data: Vec<T> = (0..n).map(|_| make(&mut rg)).collect();
                let buf = Buffer::from_slice(gpu(), &data).unwrap();
                for op in ReduceOp::ALL {
                    let modes: &[SumMode] = if T::KIND == ElemKind::F32 && op.is_sum() {
                        &[SumMode::Fast, SumMode::Accurate]
                    } else {
                        &[SumMode::Fast]
                    };
                    for &mode in modes {
                        let what = format!(
                            "{:?} {op} {mode:?} n={n} subgroups={} {:?}",
                            T::KIND,
                            r.uses_subgroups(),
                            r.tuning()
                        );
                        check(&r, &[&buf], &data, op, mode, &what);
                    }
                }
            }
        }
    }

    #[test]
    fn f32_ops_match_the_twin_at_every_size() {
        // Mixed signs and scales, with repeated values so that arg ops see ties.
        sweep(
            |r| {
                if r.random_bool(0.1) {
                    0.5
                } else {
                    (r.random::<f32>() - 0.5) * 1000.0
                }
            },
            1,
        );
    }

    #[test]
    fn i32_ops_match_the_twin_at_every_size() {
        sweep(
            |r| {
                if r.random_bool(0.1) {
                    7
                } else {
                    r.random::<i32>()
                }
            },
            2,
        );
    }

    #[test]
    fn u32_ops_match_the_twin_at_every_size() {
        sweep(
            |r| {
                if r.random_bool(0.1) {
                    7
                } else {
                    r.random::<u32>()
                }
            },
            3,
        );
    }

    #[test]
    fn chunks_of_odd_lengths_reduce_as_one_input() {
        let g = gpu();
        let mut rg = rng(4);
        let lens = [5usize, 1, 3, 4097, 0, 10_000, 2];
        let data: Vec<f32> = (0..lens.iter().sum::<usize>())
            .map(|_| rg.random::<f32>() * 2.0 - 1.0)
            .collect();
        let mut at = 0;
        let bufs: Vec<Buffer<f32>> = lens
            .iter()
            .map(|&l| {
                at += l;
                Buffer::from_slice(g, &data[at - l..at]).unwrap()
            })
            .collect();
        let refs: Vec<&Buffer<f32>> = bufs.iter().collect();
        let ints: Vec<i32> = data.iter().map(|&x| (x * 1e9) as i32).collect();
        let mut at = 0;
        let ibufs: Vec<Buffer<i32>> = lens
            .iter()
            .map(|&l| {
                at += l;
                Buffer::from_slice(g, &ints[at - l..at]).unwrap()
            })
            .collect();
        let irefs: Vec<&Buffer<i32>> = ibufs.iter().collect();
        for r in reducers() {
            for op in ReduceOp::ALL {
                for mode in [SumMode::Fast, SumMode::Accurate] {
                    check(
                        &r,
                        &refs,
                        &data,
                        op,
                        mode,
                        &format!("f32 chunks {op} {mode:?}"),
                    );
                }
                check(
                    &r,
                    &irefs,
                    &ints,
                    op,
                    SumMode::Fast,
                    &format!("i32 chunks {op}"),
                );
            }
        }
    }

    #[test]
    fn input_past_one_binding_is_split_not_refused() {
        let g = gpu();
        let max = Buffer::<f32>::max_len(g);
        // Just past the binding where that is small (lavapipe: 2^25 f32); elsewhere the same size,
        // split by hand at 2^25 so the multi-chunk path still runs.
        let n = max.min(1 << 25) + 1001;
        let mut data = bench::synthetic_f32(n, 9);
        let split = n - 1001;
        data[split + 17] = 2.0;
        data[split + 500] = 2.0;
        data[3] = -1.0;
        let r = Reducer::new(g).unwrap();
        let results: Vec<ReduceResult> = if max < n {
            assert!(upload_chunks(g, &data).unwrap().len() >= 2);
            [
                (ReduceOp::Sum, SumMode::Accurate),
                (ReduceOp::ArgMax, SumMode::Fast),
                (ReduceOp::ArgMin, SumMode::Fast),
            ]
            .iter()
            .map(|&(op, mode)| r.reduce_slice(&data, op, mode).unwrap())
            .collect()
        } else {
            let a = Buffer::from_slice(g, &data[..split]).unwrap();
            let b = Buffer::from_slice(g, &data[split..]).unwrap();
            [
                (ReduceOp::Sum, SumMode::Accurate),
                (ReduceOp::ArgMax, SumMode::Fast),
                (ReduceOp::ArgMin, SumMode::Fast),
            ]
            .iter()
            .map(|&(op, mode)| r.reduce_chunks(&[&a, &b], op, mode).unwrap())
            .collect()
        };
        let exact = cpu::sum_exact_f32(&data);
        let sum = results[0].value.as_f64();
        assert!(((sum - exact) / exact).abs() <= 1e-12, "{sum} vs {exact}");
        assert_eq!(results[0].len, n as u64);
        assert_eq!(
            (results[1].value, results[1].index),
            (Scalar::F32(2.0), Some(split as u64 + 17))
        );
        assert_eq!(
            (results[2].value, results[2].index),
            (Scalar::F32(-1.0), Some(3))
        );
    }

    #[test]
    fn fast_and_accurate_meet_their_bounds_on_2_pow_24_uniform_values() {
        let g = gpu();
        let mut rg = rng(5);
        let data: Vec<f32> = (0..1 << 24).map(|_| rg.random::<f32>()).collect();
        let exact = cpu::sum_exact_f32(&data);
        let buf = Buffer::from_slice(g, &data).unwrap();
        for r in reducers() {
            let fast = r.sum_f32(&buf, SumMode::Fast).unwrap();
            let acc = r.sum_f32(&buf, SumMode::Accurate).unwrap();
            let (ef, ea) = (
                ((fast - exact) / exact).abs(),
                ((acc - exact) / exact).abs(),
            );
            assert!(
                ef <= 1e-6,
                "fast: {fast} vs {exact}: {ef:e} (subgroups={})",
                r.uses_subgroups()
            );
            assert!(
                ea <= 1e-12,
                "accurate: {acc} vs {exact}: {ea:e} (subgroups={})",
                r.uses_subgroups()
            );
        }
    }

    /// Values of +-1e8 in cancelling pairs among small ones, shuffled: the condition number
    /// sum|x| / |sum x| is about 2e8.
    fn ill_conditioned(n_small: usize, seed: u64) -> Vec<f32> {
        let mut rg = rng(seed);
        let mut v: Vec<f32> = (0..n_small).map(|_| rg.random::<f32>()).collect();
        for _ in 0..n_small / 2 {
            v.push(1e8);
            v.push(-1e8);
        }
        for i in (1..v.len()).rev() {
            v.swap(i, rg.random_range(0..=i));
        }
        v
    }

    #[test]
    fn compensation_survives_the_compiler_on_ill_conditioned_input() {
        let g = gpu();
        let data = ill_conditioned(1 << 20, 6);
        let exact = cpu::sum_exact_f32(&data);
        let cond = magnitude(&data, false) / exact.abs();
        assert!(cond >= 1e8, "condition number {cond:e}");
        let buf = Buffer::from_slice(g, &data).unwrap();
        for r in reducers() {
            let acc = r.sum_f32(&buf, SumMode::Accurate).unwrap();
            let fast = r.sum_f32(&buf, SumMode::Fast).unwrap();
            let (ea, ef) = (
                ((acc - exact) / exact).abs(),
                ((fast - exact) / exact).abs(),
            );
            assert!(
                ea <= 1e-6,
                "accurate {acc} vs {exact}: {ea:e} (subgroups={})",
                r.uses_subgroups()
            );
            // The input is hard: plain f32 fails on it, so the compensation is what passes.
            assert!(
                ef > 1e-6,
                "fast {fast} vs {exact}: {ef:e}: the input is not ill-conditioned enough"
            );
        }
    }

    #[test]
    fn twosum_recovers_what_rounding_drops_within_and_across_workgroups() {
        let g = gpu();
        for r in reducers() {
            // Within one invocation: 1 vanishes next to 1e8 in f32.
            let b = Buffer::from_slice(g, &[1e8f32, 1.0, -1e8]).unwrap();
            assert_eq!(r.sum_f32(&b, SumMode::Accurate).unwrap(), 1.0);
            // Across vec4 lanes, workgroups and passes (past 4096 * 2048 elements the partials
            // take two combining passes); Fast loses 1 next to 1e8 in invocation 0, and 0.25 next
            // to -1e8 in the second combining workgroup.
            let mut v = vec![0.0f32; 4096 * 2048 + 3 * 4096 + 8];
            let last = v.len() - 1;
            v[0] = 1e8;
            v[1] = 1.0;
            v[4096 * 2048 + 1] = 0.25;
            v[last] = -1e8;
            let b = Buffer::from_slice(g, &v).unwrap();
            assert_eq!(
                r.sum_f32(&b, SumMode::Accurate).unwrap(),
                1.25,
                "subgroups={}",
                r.uses_subgroups()
            );
            assert_eq!(r.sum_f32(&b, SumMode::Fast).unwrap(), 0.0);
            // In the scalar tail, which invocation 0 adds after its vec4s.
            let mut v = vec![0.0f32; 4099];
            v[0] = 1e8;
            v[4097] = 0.5;
            v[4098] = -1e8;
            let b = Buffer::from_slice(g, &v).unwrap();
            assert_eq!(r.sum_f32(&b, SumMode::Accurate).unwrap(), 0.5);
            assert_eq!(r.sum_f32(&b, SumMode::Fast).unwrap(), 0.0);
            // Squares: 2^-13 squared is lost against 1.
            let b = Buffer::from_slice(g, &[1.0f32, (-13f32).exp2()]).unwrap();
            let s = r
                .reduce_with(&b, ReduceOp::SumSq, SumMode::Accurate)
                .unwrap()
                .value
                .as_f64();
            assert_eq!(s, 1.0 + (-26f64).exp2());
        }
    }

    #[test]
    fn results_repeat_bit_for_bit() {
        let g = gpu();
        let data = ill_conditioned(300_000, 7);
        let buf = Buffer::from_slice(g, &data).unwrap();
        for r in reducers() {
            for (op, mode) in [
                (ReduceOp::Sum, SumMode::Fast),
                (ReduceOp::Sum, SumMode::Accurate),
                (ReduceOp::SumSq, SumMode::Fast),
            ] {
                let runs: Vec<u64> = (0..3)
                    .map(|_| {
                        r.reduce_with(&buf, op, mode)
                            .unwrap()
                            .value
                            .as_f64()
                            .to_bits()
                    })
                    .collect();
                assert!(
                    runs.windows(2).all(|w| w[0] == w[1]),
                    "{op} {mode:?}: {runs:x?}"
                );
            }
        }
    }

    #[test]
    fn empty_input_is_a_clear_error() {
        let g = gpu();
        let r = Reducer::new(g).unwrap();
        let b = Buffer::<f32>::zeroed(g, 0).unwrap();
        for op in ReduceOp::ALL {
            let e = r.reduce(&b, op).unwrap_err().to_string();
            assert!(e.contains("empty"), "{e}");
            assert!(cpu::reduce::<f32>(&[], op, SumMode::Fast).is_err());
        }
    }

    #[test]
    fn f32_extremes_follow_total_order() {
        let g = gpu();
        let nan = f32::from_bits(0x7fc0_0001);
        let data = [
            1.0f32,
            -0.0,
            0.0,
            nan,
            f32::NEG_INFINITY,
            3.0,
            f32::NEG_INFINITY,
        ];
        let b = Buffer::from_slice(g, &data).unwrap();
        for r in reducers() {
            let get = |op| r.reduce(&b, op).unwrap();
            assert_eq!(get(ReduceOp::ArgMin).index, Some(4));
            assert_eq!(get(ReduceOp::ArgMax).index, Some(3));
            assert!(
                matches!(get(ReduceOp::Max).value, Scalar::F32(v) if v.to_bits() == nan.to_bits())
            );
            let zeros = Buffer::from_slice(g, &[0.0f32, -0.0, 0.0]).unwrap();
            let m = r.reduce(&zeros, ReduceOp::ArgMin).unwrap();
            assert_eq!(m.index, Some(1));
            assert!(matches!(m.value, Scalar::F32(v) if v.to_bits() == (-0.0f32).to_bits()));
        }
    }

    #[test]
    fn integer_sums_are_exact_past_64_bits() {
        let g = gpu();
        let r = Reducer::new(g).unwrap();
        let big = Buffer::from_slice(g, &vec![u32::MAX; 300]).unwrap();
        let want = 300 * (u32::MAX as i128).pow(2);
        assert!(want > u64::MAX as i128);
        assert_eq!(
            r.reduce(&big, ReduceOp::SumSq).unwrap().value,
            Scalar::Int(want)
        );
        let neg = Buffer::from_slice(g, &vec![i32::MIN; 5000]).unwrap();
        assert_eq!(
            r.reduce(&neg, ReduceOp::Sum).unwrap().value,
            Scalar::Int(5000 * i32::MIN as i128)
        );
        assert_eq!(
            r.reduce(&neg, ReduceOp::SumSq).unwrap().value,
            Scalar::Int(5000 * (i32::MIN as i128).pow(2))
        );
        assert_eq!(
            r.reduce(&neg, ReduceOp::Mean).unwrap().value,
            Scalar::F64(i32::MIN as f64)
        );
    }

    #[test]
    fn result_feeds_another_kernel_in_the_same_submit() {
        let g = gpu();
        let r = Reducer::new(g).unwrap();
        let mut rg = rng(8);
        let data: Vec<f32> = (0..100_001).map(|_| rg.random::<f32>() * 10.0).collect();
        let x = Buffer::from_slice(g, &data).unwrap();
        let y = Buffer::<f32>::zeroed(g, data.len()).unwrap();
        let center = g
            .kernel(
                "center.wgsl",
                "#include \"gpgpu/index.wgsl\"
                 @group(0) @binding(0) var<storage, read> x: array<f32>;
                 @group(0) @binding(1) var<storage, read> rec: array<u32, 8>;
                 @group(0) @binding(2) var<storage, read_write> y: array<f32>;
                 @compute @workgroup_size(64)
                 fn main(@builtin(workgroup_id) w: vec3<u32>, @builtin(num_workgroups) n: vec3<u32>,
                         @builtin(local_invocation_index) l: u32) {
                     let i = gpgpu_linear_index(w, n, l, 64u);
                     if i < arrayLength(&x) { y[i] = x[i] - bitcast<f32>(rec[0]); }
                 }",
                "main",
            )
            .unwrap();
        let mut rec = g.recorder();
        let plan = r
            .reduce_to_buffer(&mut rec, &x, ReduceOp::Mean, SumMode::Accurate)
            .unwrap();
        let bind = center
            .bind(&[x.binding(), plan.output().binding(), y.binding()])
            .unwrap();
        rec.dispatch_1d(&center, &[&bind], data.len() as u64)
            .unwrap();
        rec.run().unwrap();
        let mean = plan.read().unwrap().value.as_f64();
        let exact = cpu::sum_exact_f32(&data) / data.len() as f64;
        assert!((mean - exact).abs() <= 1e-12 * exact);
        let out = y.read_blocking().unwrap();
        let m32 = f32::from_bits(plan.output().read_blocking().unwrap()[0]);
        assert!((m32 as f64 - exact).abs() <= 1e-6 * exact);
        for (i, (&o, &xi)) in out.iter().zip(&data).enumerate() {
            assert_eq!(o, xi - m32, "element {i}");
        }
        assert_eq!(plan.output().read_blocking().unwrap()[2], data.len() as u32);
    }

    #[test]
    fn exact_oracle_is_exact() {
        assert_eq!(cpu::sum_exact_f32(&[1e8, 1.0, -1e8]), 1.0);
        assert_eq!(
            cpu::sum_exact_f32(&[f32::MAX, f32::MAX, -f32::MAX]),
            f32::MAX as f64
        );
        let tiny = f32::from_bits(1);
        assert_eq!(
            cpu::sum_exact_f32(&[tiny, 1.0, -1.0, tiny]),
            2.0 * tiny as f64
        );
        assert!(cpu::sum_exact_f32(&[f32::INFINITY, f32::NEG_INFINITY]).is_nan());
        assert_eq!(cpu::sum_exact_f32(&[f32::INFINITY, 1.0]), f64::INFINITY);
        // Multiples of 2^-24 in [0, 1): an i128 fixed-point sum is exact too.
        let mut rg = rng(10);
        let xs: Vec<f32> = (0..200_000).map(|_| rg.random::<f32>() - 0.5).collect();
        let fixed: i128 = xs
            .iter()
            .map(|&x| (x as f64 * (1u64 << 25) as f64) as i128)
            .sum();
        assert_eq!(cpu::sum_exact_f32(&xs), fixed as f64 / (1u64 << 25) as f64);
        let sq: i128 = xs
            .iter()
            .map(|&x| ((x as f64 * (1u64 << 25) as f64) as i128).pow(2))
            .sum();
        assert_eq!(cpu::sumsq_exact_f32(&xs), sq as f64 / (1u64 << 50) as f64);
        assert_eq!(cpu::sum_exact_f32(&[-3.5, 1.25]), -2.25);
    }
}
