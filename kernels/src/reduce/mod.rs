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
//! Special values (f32), checked against the twin on random inputs by `tests/special_values.rs`:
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
//! - A [`Buffer`](gpgpu_core::Buffer) never exceeds one storage binding; longer inputs come as several buffers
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

use gpgpu_core::{Error, Result};

use crate::element::ElemKind;

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub(crate) use gpu::subgroups_usable;
pub use gpu::{ReducePlan, Reducer, for_each_spec, upload_chunks};

/// Invocations per workgroup.
pub(crate) const WG: u32 = 256;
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

    pub(crate) fn of_bits(kind: ElemKind, bits: u32) -> Scalar {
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
    /// 4 loads, at most 8192 workgroups: on an H200 that cap made the 2^28 sums and argmax
    /// 1.4 to 4.8 times as fast as one workgroup per tile and was no slower at 2^20 and 2^24;
    /// more loads in flight (8, 16) were slower at every size (BENCHMARKS.md).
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
    pub(crate) fn tile4(&self) -> u64 {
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
