//! The CPU twin of the reductions: the same ops with the same results, over slices (rayon
//! for long ones); the specification and the oracle of the GPU kernels' tests.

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
fn exact(xs: &[f32], term: impl Fn(f32) -> std::result::Result<(i128, i32), f32> + Sync) -> f64 {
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
