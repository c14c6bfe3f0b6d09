//! Reductions of 64-bit input (f64, i64, u64: NumPy's default dtypes) through the 32-bit
//! kernels, with no 64-bit arithmetic on the GPU (WGSL has none without `SHADER_F64`, and
//! no 64-bit integers at all).
//!
//! - min, max, argmin and argmax are exact: each element becomes a 64-bit order key (f64:
//!   IEEE 754 totalOrder, as [`f64::total_cmp`] and the f32 kernels; i64: the sign bit
//!   flipped), split in two u32 words. One arg-reduction of the high words finds the extreme
//!   high word and its first index; one of the low words, the elements that do not share that
//!   high word replaced by the neutral value, finds the first extreme among those that do.
//! - i64 and u64 sums are exact: `2^32 * sum(hi) + sum(lo)` of the signed (i64) or unsigned
//!   high words and the unsigned low words, each an exact 96-bit sum. Means are that sum over
//!   the count, rounded once. Sums of squares are exact where every value fits 32 bits
//!   (int32 for i64, uint32 for u64), and refused otherwise, naming the first index that does
//!   not: a square of a 64-bit value is past the 96-bit accumulators.
//! - f64 sums (means, sums of squares: the squares formed in f64 first) are scaled by a power
//!   of two so the largest magnitude is below 1, split into `hi = f32(x)` and
//!   `lo = f32(x - hi)` (48 significant bits of each value, exactly), and the two halves summed
//!   by the [`SumMode::Accurate`] kernels. The result's error is at most about
//!   [`f64_sum_bound`]`(n)` of the sum of magnitudes: `(log2(2n) + 1) * 2^-47`, 4e-13 at 2^20
//!   values, against a sum in f64's own `n * 2^-53`. NaN, and infinities of both signs, give
//!   NaN; infinities of one sign that infinity (as IEEE 754 in any order), decided before the
//!   GPU runs.
//!
//! The splitting is a pass over the input on the CPU (the reductions are the GPU's); the
//! twins ([`cpu_f64`], [`cpu_i64`], [`cpu_u64`]) give what the GPU path must match.

use gpgpu_core::{Error, Result};

use super::{ReduceOp, Reducer, SumMode};

/// A 64-bit reduction's value.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum WideValue {
    /// An f64 extreme, sum, mean or sum of squares.
    F64(f64),
    /// An i64 extreme.
    I64(i64),
    /// A u64 extreme.
    U64(u64),
    /// An integer sum or sum of squares, exact.
    Int(i128),
}

impl WideValue {
    /// The value as f64 (rounded for integers past 2^53).
    pub fn as_f64(self) -> f64 {
        match self {
            WideValue::F64(v) => v,
            WideValue::I64(v) => v as f64,
            WideValue::U64(v) => v as f64,
            WideValue::Int(v) => v as f64,
        }
    }
}

impl std::fmt::Display for WideValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WideValue::F64(v) => write!(f, "{v:?}"),
            WideValue::I64(v) => write!(f, "{v}"),
            WideValue::U64(v) => write!(f, "{v}"),
            WideValue::Int(v) => write!(f, "{v}"),
        }
    }
}

/// The outcome of a 64-bit reduction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WideResult {
    /// The op.
    pub op: ReduceOp,
    /// Elements reduced.
    pub len: u64,
    /// The value (for arg ops, the extreme's value).
    pub value: WideValue,
    /// For argmin/argmax: index of the first extreme.
    pub index: Option<u64>,
    /// For f64 sums, means and sums of squares: the bound on the error relative to the sum
    /// (mean) of magnitudes ([`f64_sum_bound`]); `None` where the value is exact.
    pub bound: Option<f64>,
}

/// The bound on an f64 sum's error through the split halves, relative to the sum of
/// magnitudes, for `n` values: `(log2(2n) + 1) * 2^-47` (the Accurate kernels' `log2(n)` levels
/// of compensated sums, a level for adding the two halves, and the 2^-48 the split drops).
pub fn f64_sum_bound(n: u64) -> f64 {
    ((2.0 * n.max(1) as f64).log2() + 1.0) * 2f64.powi(-47)
}

fn empty(len: usize) -> Result<()> {
    if len == 0 {
        return Err(Error::invalid("cannot reduce an empty input"));
    }
    if len > u32::MAX as usize {
        return Err(Error::invalid(format!(
            "{len} elements: indices are 32-bit, so an input holds at most {}",
            u32::MAX
        )));
    }
    Ok(())
}

/// The f64 order key: IEEE 754 totalOrder as an unsigned integer order.
fn f64_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

/// The index of the first smallest (`max` false) or largest key, through two 32-bit
/// arg-reductions.
fn arg_keys(r: &Reducer, keys: &[u64], max: bool) -> Result<usize> {
    let op = if max {
        ReduceOp::ArgMax
    } else {
        ReduceOp::ArgMin
    };
    let hi: Vec<u32> = keys.iter().map(|&k| (k >> 32) as u32).collect();
    let first = index_of(r.reduce_slice(&hi, op, SumMode::Fast)?.index)?;
    let top = hi[first];
    // Elements of another high word cannot win; the neutral value can only tie.
    let neutral = if max { 0 } else { u32::MAX };
    let lo: Vec<u32> = keys
        .iter()
        .zip(&hi)
        .map(|(&k, &h)| if h == top { k as u32 } else { neutral })
        .collect();
    let i = index_of(r.reduce_slice(&lo, op, SumMode::Fast)?.index)?;
    // Found a stand-in: every element of the top high word holds the neutral low word, so
    // the first of them is the first extreme.
    Ok(if hi[i] == top { i } else { first })
}

fn index_of(i: Option<u64>) -> Result<usize> {
    i.map(|i| i as usize)
        .ok_or_else(|| Error::invalid("an arg-reduction returned no index"))
}

/// The exact sum of `hi * 2^32 + lo` over all elements, from the two word sums.
fn word_sums<H: crate::Element>(r: &Reducer, hi: &[H], lo: &[u32]) -> Result<i128> {
    let h = int_of(r.reduce_slice(hi, ReduceOp::Sum, SumMode::Fast)?.value)?;
    let l = int_of(r.reduce_slice(lo, ReduceOp::Sum, SumMode::Fast)?.value)?;
    Ok((h << 32) + l)
}

fn int_of(s: super::Scalar) -> Result<i128> {
    match s {
        super::Scalar::Int(v) => Ok(v),
        other => Err(Error::invalid(format!(
            "an integer sum came back as {other}, not an exact integer"
        ))),
    }
}

fn result(op: ReduceOp, len: usize, value: WideValue, index: Option<usize>) -> WideResult {
    WideResult {
        op,
        len: len as u64,
        value,
        index: index.map(|i| i as u64),
        bound: None,
    }
}

/// Reduces i64 input on the GPU (see the module docs for what is exact).
pub fn reduce_i64(r: &Reducer, x: &[i64], op: ReduceOp) -> Result<WideResult> {
    empty(x.len())?;
    match op {
        ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
            let keys: Vec<u64> = x.iter().map(|&v| (v as u64) ^ (1 << 63)).collect();
            let i = arg_keys(r, &keys, matches!(op, ReduceOp::Max | ReduceOp::ArgMax))?;
            Ok(result(
                op,
                x.len(),
                WideValue::I64(x[i]),
                op.has_index().then_some(i),
            ))
        }
        ReduceOp::Sum | ReduceOp::Mean => {
            let hi: Vec<i32> = x.iter().map(|&v| (v >> 32) as i32).collect();
            let lo: Vec<u32> = x.iter().map(|&v| v as u32).collect();
            let s = word_sums(r, &hi, &lo)?;
            Ok(result(op, x.len(), int_or_mean(op, s, x.len()), None))
        }
        ReduceOp::SumSq => {
            let narrow: Vec<i32> = narrow(x, "int64", "int32")?;
            let v = r.reduce_slice(&narrow, ReduceOp::SumSq, SumMode::Fast)?;
            Ok(result(op, x.len(), WideValue::Int(int_of(v.value)?), None))
        }
    }
}

/// Reduces u64 input on the GPU (see the module docs for what is exact).
pub fn reduce_u64(r: &Reducer, x: &[u64], op: ReduceOp) -> Result<WideResult> {
    empty(x.len())?;
    match op {
        ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
            let i = arg_keys(r, x, matches!(op, ReduceOp::Max | ReduceOp::ArgMax))?;
            Ok(result(
                op,
                x.len(),
                WideValue::U64(x[i]),
                op.has_index().then_some(i),
            ))
        }
        ReduceOp::Sum | ReduceOp::Mean => {
            let hi: Vec<u32> = x.iter().map(|&v| (v >> 32) as u32).collect();
            let lo: Vec<u32> = x.iter().map(|&v| v as u32).collect();
            let s = word_sums(r, &hi, &lo)?;
            Ok(result(op, x.len(), int_or_mean(op, s, x.len()), None))
        }
        ReduceOp::SumSq => {
            let narrow: Vec<u32> = narrow(x, "uint64", "uint32")?;
            let v = r.reduce_slice(&narrow, ReduceOp::SumSq, SumMode::Fast)?;
            Ok(result(op, x.len(), WideValue::Int(int_of(v.value)?), None))
        }
    }
}

fn int_or_mean(op: ReduceOp, s: i128, n: usize) -> WideValue {
    if op == ReduceOp::Mean {
        WideValue::F64(s as f64 / n as f64)
    } else {
        WideValue::Int(s)
    }
}

/// `x` in 32 bits, or an error naming the first index that does not fit.
fn narrow<W, N>(x: &[W], wide: &str, name: &str) -> Result<Vec<N>>
where
    W: Copy + std::fmt::Display,
    N: TryFrom<W>,
{
    x.iter()
        .enumerate()
        .map(|(i, &v)| {
            N::try_from(v).map_err(|_| {
                Error::invalid(format!(
                    "index {i} holds {v}, past {name}: a sum of squares of {wide} is exact only \
                     where every value fits {name}"
                ))
            })
        })
        .collect()
}

/// What IEEE 754 makes of a sum holding non-finite values (`None`: all finite).
fn special_sum(x: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut nan, mut pos, mut neg) = (false, false, false);
    for v in x {
        nan |= v.is_nan();
        pos |= v == f64::INFINITY;
        neg |= v == f64::NEG_INFINITY;
    }
    match (nan || (pos && neg), pos, neg) {
        (true, _, _) => Some(f64::NAN),
        (_, true, _) => Some(f64::INFINITY),
        (_, _, true) => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// `v * 2^k`, in two steps so that neither factor overflows or underflows.
fn scale(v: f64, k: i32) -> f64 {
    let a = k / 2;
    v * 2f64.powi(a) * 2f64.powi(k - a)
}

/// The sum of finite `x` through the split halves and the Accurate kernels.
fn split_sum(r: &Reducer, x: &[f64]) -> Result<f64> {
    let m = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if m == 0.0 {
        return Ok(0.0);
    }
    // 2^e > m: the scaled values are below 1 in magnitude, their f32 halves finite.
    let e = m.log2().floor() as i32 + 1;
    let (hi, lo): (Vec<f32>, Vec<f32>) = x
        .iter()
        .map(|&v| {
            let s = scale(v, -e);
            let h = s as f32;
            (h, (s - h as f64) as f32)
        })
        .unzip();
    let sh = r.reduce_slice(&hi, ReduceOp::Sum, SumMode::Accurate)?;
    let sl = r.reduce_slice(&lo, ReduceOp::Sum, SumMode::Accurate)?;
    Ok(scale(sh.value.as_f64() + sl.value.as_f64(), e))
}

/// Reduces f64 input on the GPU: extremes exact, sums within [`f64_sum_bound`] of the sum
/// of magnitudes (see the module docs).
pub fn reduce_f64(r: &Reducer, x: &[f64], op: ReduceOp) -> Result<WideResult> {
    empty(x.len())?;
    let n = x.len();
    let sum = |v: &[f64]| -> Result<f64> {
        match special_sum(v.iter().copied()) {
            Some(s) => Ok(s),
            None => split_sum(r, v),
        }
    };
    let value = match op {
        ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
            let keys: Vec<u64> = x.iter().map(|&v| f64_key(v)).collect();
            let i = arg_keys(r, &keys, matches!(op, ReduceOp::Max | ReduceOp::ArgMax))?;
            return Ok(result(
                op,
                n,
                WideValue::F64(x[i]),
                op.has_index().then_some(i),
            ));
        }
        ReduceOp::Sum => sum(x)?,
        ReduceOp::Mean => sum(x)? / n as f64,
        ReduceOp::SumSq => {
            let sq: Vec<f64> = x.iter().map(|v| v * v).collect();
            sum(&sq)?
        }
    };
    Ok(WideResult {
        bound: Some(f64_sum_bound(n as u64)),
        ..result(op, n, WideValue::F64(value), None)
    })
}

/// The index of the first extreme of `x` under `cmp` (`max`: the largest).
fn first_extreme<T>(x: &[T], max: bool, cmp: impl Fn(&T, &T) -> std::cmp::Ordering) -> usize {
    let mut best = 0;
    for i in 1..x.len() {
        let o = cmp(&x[i], &x[best]);
        if (max && o.is_gt()) || (!max && o.is_lt()) {
            best = i;
        }
    }
    best
}

/// The CPU twin of [`reduce_f64`]: extremes by [`f64::total_cmp`], sums compensated in f64
/// (Neumaier), far inside the GPU path's bound.
pub fn cpu_f64(x: &[f64], op: ReduceOp) -> Result<WideResult> {
    empty(x.len())?;
    let n = x.len();
    let sum = |v: &mut dyn Iterator<Item = f64>| -> f64 {
        let v: Vec<f64> = v.collect();
        if let Some(s) = special_sum(v.iter().copied()) {
            return s;
        }
        let (mut s, mut c) = (0.0f64, 0.0f64);
        for x in v {
            let t = s + x;
            c += if s.abs() >= x.abs() {
                (s - t) + x
            } else {
                (x - t) + s
            };
            s = t;
        }
        s + c
    };
    let value = match op {
        ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
            let max = matches!(op, ReduceOp::Max | ReduceOp::ArgMax);
            let i = first_extreme(x, max, |a, b| a.total_cmp(b));
            return Ok(result(
                op,
                n,
                WideValue::F64(x[i]),
                op.has_index().then_some(i),
            ));
        }
        ReduceOp::Sum => sum(&mut x.iter().copied()),
        ReduceOp::Mean => sum(&mut x.iter().copied()) / n as f64,
        ReduceOp::SumSq => sum(&mut x.iter().map(|v| v * v)),
    };
    Ok(WideResult {
        bound: Some(f64_sum_bound(n as u64)),
        ..result(op, n, WideValue::F64(value), None)
    })
}

/// The CPU twin of the 64-bit integer reductions, exact in i128.
fn cpu_int<T: Copy + Ord + Into<i128>>(
    x: &[T],
    op: ReduceOp,
    value: fn(T) -> WideValue,
    check: impl Fn(&[T]) -> Result<()>,
) -> Result<WideResult> {
    empty(x.len())?;
    let n = x.len();
    Ok(match op {
        ReduceOp::Min | ReduceOp::Max | ReduceOp::ArgMin | ReduceOp::ArgMax => {
            let max = matches!(op, ReduceOp::Max | ReduceOp::ArgMax);
            let i = first_extreme(x, max, |a, b| a.cmp(b));
            result(op, n, value(x[i]), op.has_index().then_some(i))
        }
        ReduceOp::Sum | ReduceOp::Mean => {
            let s: i128 = x.iter().map(|&v| v.into()).sum();
            result(op, n, int_or_mean(op, s, n), None)
        }
        ReduceOp::SumSq => {
            check(x)?;
            let s: i128 = x
                .iter()
                .map(|&v| {
                    let w: i128 = v.into();
                    w * w
                })
                .sum();
            result(op, n, WideValue::Int(s), None)
        }
    })
}

/// The CPU twin of [`reduce_i64`].
pub fn cpu_i64(x: &[i64], op: ReduceOp) -> Result<WideResult> {
    cpu_int(x, op, WideValue::I64, |x| {
        narrow::<i64, i32>(x, "int64", "int32").map(drop)
    })
}

/// The CPU twin of [`reduce_u64`].
pub fn cpu_u64(x: &[u64], op: ReduceOp) -> Result<WideResult> {
    cpu_int(x, op, WideValue::U64, |x| {
        narrow::<u64, u32>(x, "uint64", "uint32").map(drop)
    })
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::testutil::{gpu, rng};

    const SIZES: &[usize] = &[1, 2, 3, 5, 255, 257, 1025, 4097, 65_537];

    /// Random values with many ties in the high word (so the low-word pass decides) and
    /// signs, magnitudes and special values across the range.
    fn f64s(r: &mut impl Rng, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| match r.random_range(0..6) {
                0 => 1.0 + r.random_range(0..8) as f64 * 2f64.powi(-45),
                1 => -1.0 - r.random_range(0..8) as f64 * 2f64.powi(-40),
                2 => r.random_range(-1e12..1e12),
                3 => r.random_range(-1.0..1.0) * 1e-20,
                4 => [0.0, -0.0, 1e300, -1e-300][r.random_range(0..4)],
                _ => r.random_range(-3.0..3.0),
            })
            .collect()
    }

    #[test]
    fn f64_reductions_match_the_twin() {
        let reducer = Reducer::new(gpu()).unwrap();
        let mut r = rng(64);
        for &n in SIZES {
            let x = f64s(&mut r, n);
            let mags: f64 = x.iter().map(|v| v.abs()).sum();
            for op in ReduceOp::ALL {
                let got = reduce_f64(&reducer, &x, op).unwrap();
                let want = cpu_f64(&x, op).unwrap();
                match op {
                    ReduceOp::Sum | ReduceOp::Mean => {
                        let scale = if op == ReduceOp::Mean { n as f64 } else { 1.0 };
                        let err = (got.value.as_f64() - want.value.as_f64()).abs();
                        let bound = got.bound.unwrap() * mags / scale;
                        assert!(err <= bound, "{op} of {n}: off by {err:e} > {bound:e}");
                    }
                    ReduceOp::SumSq => {
                        let w = want.value.as_f64();
                        if !w.is_finite() {
                            assert_eq!(got.value.as_f64(), w, "{op} of {n}");
                            continue;
                        }
                        let err = (got.value.as_f64() - w).abs();
                        assert!(err <= got.bound.unwrap() * w, "{op} of {n}: {err:e}");
                    }
                    _ => assert_eq!(got, want, "{op} of {n}"),
                }
            }
        }
    }

    #[test]
    fn f64_sums_keep_what_f32_loses_and_follow_ieee_specials() {
        let reducer = Reducer::new(gpu()).unwrap();
        // 1 + 2^-30 is no f32: a sum in f32 halves' first word alone would lose it.
        let x = vec![1.0 + 2f64.powi(-30); 3000];
        let got = reduce_f64(&reducer, &x, ReduceOp::Sum)
            .unwrap()
            .value
            .as_f64();
        assert!((got - 3000.0 * (1.0 + 2f64.powi(-30))).abs() <= 1e-12 * 3000.0);
        for (x, want) in [
            (vec![1.0, f64::NAN], f64::NAN),
            (vec![f64::INFINITY, 1.0], f64::INFINITY),
            (vec![f64::INFINITY, f64::NEG_INFINITY], f64::NAN),
            (vec![-0.0, -0.0], 0.0),
        ] {
            let got = reduce_f64(&reducer, &x, ReduceOp::Sum)
                .unwrap()
                .value
                .as_f64();
            assert_eq!(got.to_bits(), want.to_bits(), "{x:?}");
        }
    }

    #[test]
    fn integer_reductions_are_exact() {
        let reducer = Reducer::new(gpu()).unwrap();
        let mut r = rng(65);
        for &n in SIZES {
            // Few distinct high words, so ties there are common.
            let x: Vec<i64> = (0..n)
                .map(|_| match r.random_range(0..3) {
                    0 => r.random(),
                    1 => (r.random_range(-2i64..2) << 32) | r.random_range(0..8),
                    _ => r.random_range(-5..5),
                })
                .collect();
            let u: Vec<u64> = x.iter().map(|&v| v as u64).collect();
            for op in ReduceOp::ALL {
                let (got, want) = (reduce_i64(&reducer, &x, op), cpu_i64(&x, op));
                match (got, want) {
                    (Ok(g), Ok(w)) => assert_eq!(g, w, "i64 {op} of {n}"),
                    (Err(g), Err(w)) => assert_eq!(g.to_string(), w.to_string()),
                    (g, w) => panic!("i64 {op} of {n}: {g:?} against {w:?}"),
                }
                let (got, want) = (reduce_u64(&reducer, &u, op), cpu_u64(&u, op));
                match (got, want) {
                    (Ok(g), Ok(w)) => assert_eq!(g, w, "u64 {op} of {n}"),
                    (Err(g), Err(w)) => assert_eq!(g.to_string(), w.to_string()),
                    (g, w) => panic!("u64 {op} of {n}: {g:?} against {w:?}"),
                }
            }
            // Values that fit 32 bits: sums of squares are exact.
            let small: Vec<i64> = x.iter().map(|&v| v % (1 << 31)).collect();
            assert_eq!(
                reduce_i64(&reducer, &small, ReduceOp::SumSq).unwrap(),
                cpu_i64(&small, ReduceOp::SumSq).unwrap()
            );
        }
        let e = reduce_i64(&reducer, &[1, 2, 1 << 40], ReduceOp::SumSq).unwrap_err();
        assert!(e.to_string().contains("index 2"), "{e}");
    }
}
