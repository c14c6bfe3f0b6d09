//! The reductions on the GPU: the passes' kernels, their plans and the result record.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::{CITEMS, CTILE, RECORD_WORDS, ReduceOp, ReduceResult, Scalar, SumMode, Tuning, WG};
use crate::element::{ElemKind, Element};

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

gpgpu_core::host_struct! {
    /// The parameters of one pass (`Params` in reduce.wgsl).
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
}

/// Both passes of every reduction, one module: the accumulator and the workgroup reduction are
/// included before it, the element kind and the op's switches are overrides.
const REDUCE: KernelSpec<'static> = KernelSpec::new(
    "kernels/reduce/reduce.wgsl",
    include_str!("wgsl/reduce.wgsl"),
    "first",
)
.lib(&crate::SHADERS)
.bindings(&[
    // The elements' raw bits, whatever their type (the accumulator decodes them).
    BindingSpec::storage("src4", None, true),
    BindingSpec::storage("src", None, true),
    BindingSpec::read_write::<[u32; 4]>("dst"),
    BindingSpec::uniform::<Params>("p"),
])
// SAFETY: the reduce kernels index their workgroup and tile arrays by lane, subgroup and tile
// slot, all below the array lengths, and every loop runs a count the host computed.
.options(unsafe { KernelOptions::DEFAULT.unchecked() });

/// Compiles and caches the reduction kernels of one Gpu.
pub struct Reducer {
    gpu: Gpu,
    subgroups: bool,
    tuning: Tuning,
    dummy: Buffer<u32>,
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
        // Bound where a pass does not read a slot, so every binding always has a buffer.
        let dummy = Buffer::<u32>::zeroed(gpu, 4)?;
        Ok(Self {
            gpu: gpu.clone(),
            subgroups,
            tuning,
            dummy,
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

    /// Calls `f` with the spec of `entry` for `s`: the one place the reduction's kernels are
    /// declared, for the reducer and for the test that validates every variant.
    fn with_spec<R>(&self, s: Spec, entry: &str, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
        with_spec(self.subgroups, self.tuning, s, entry, f)
    }

    fn kernel(&self, s: Spec, entry: &str) -> Result<gpgpu_core::Kernel> {
        self.with_spec(s, entry, |spec| self.gpu.kernel(spec))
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
                chunk.binding_range(0, n4 * 4)?.untyped()
            } else {
                self.dummy.binding()
            };
            let dst = level0.as_ref().unwrap_or(&plan.output);
            let bind =
                first.bind(&[src4, chunk.bytes_binding(), dst.binding(), params.binding()])?;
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

/// Calls `f` with the spec of `entry` for `s`: the one place the reduction's kernels are
/// declared, for the reducer and for the test that validates every variant.
fn with_spec<R>(
    subgroups: bool,
    tuning: Tuning,
    s: Spec,
    entry: &str,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let wg = if subgroups {
        "kernels/reduce/wg_subgroup.wgsl"
    } else {
        "kernels/reduce/wg_tree.wgsl"
    };
    let includes = [s.include(), wg];
    // A function array's length: WGSL takes no override there.
    let defines = [("ITEMS", Value::U32(tuning.items))];
    let constants = [
        ("WG", Value::U32(WG)),
        ("CITEMS", Value::U32(CITEMS)),
        ("ELEM", Value::U32(s.elem.code())),
        ("SQUARE", Value::Bool(s.square)),
        ("MAXIMUM", Value::Bool(s.maximum)),
        ("MEAN", Value::Bool(s.mean)),
    ];
    f(&REDUCE
        .entry(entry)
        .includes(&includes)
        .defines(&defines)
        .constants(&constants))
}

/// Calls `f` with the spec of every reduction kernel (every element type, op, mode and entry
/// point) for `subgroups` and `tuning`.
pub fn for_each_spec(
    subgroups: bool,
    tuning: Tuning,
    mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>,
) -> Result<()> {
    for elem in [ElemKind::F32, ElemKind::I32, ElemKind::U32] {
        for op in ReduceOp::ALL {
            for mode in [SumMode::Fast, SumMode::Accurate] {
                for entry in ["first", "combine"] {
                    with_spec(subgroups, tuning, Spec::new(elem, op, mode), entry, &mut f)?;
                }
            }
        }
    }
    Ok(())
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
    kernel: gpgpu_core::Kernel,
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
