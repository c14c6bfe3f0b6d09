//! Prefix sums of f64 (NumPy's default float) along an axis, through the exact 32-bit integer
//! scans: WGSL has no f64 without `SHADER_F64`, and an f32 scan keeps 24 bits of each prefix.
//!
//! Every finite value is a signed integer multiple of `2^low`, where `low` is the place of the
//! lowest set bit of any element's mantissa. The magnitudes are cut into digits of `b` bits,
//! `b = 31 - ceil(log2(len + 1))` for lanes of `len` elements, and each digit position is scanned
//! on its own as i32 along the axis ([`Scanner::plan_axis`]): the digits carry the value's
//! sign, so a lane's prefix of one position is at most `len * (2^b - 1) < 2^31` in magnitude
//! and the integer scan is exact. Each prefix is then `sum_j P_j * 2^(low + j b)`, every term
//! exact in f64, added in double-double: within half an ulp of the exact prefix plus
//! `2^-100` of its sum of magnitudes ([`Precision`]).
//!
//! The digit positions a range of magnitudes needs are `(top - low) / b`, a few for data of
//! one scale; past [`MAX_DIGITS`] the lowest bits are rounded off (to the nearest multiple of
//! the new `2^low`), and [`Precision::quantum`] says by how much each prefix may then move.
//! NaN and infinities are counted by three more u32 scans (only where there are any): a
//! prefix holding a NaN, or infinities of both signs, is NaN; one holding infinities of one
//! sign is that infinity (as IEEE 754 in any order).
//!
//! The cutting into digits and the final additions are passes over the data on the CPU; the
//! scans, the part that carries from element to element, are the GPU's.

use gpgpu_core::{Error, Result};

use super::{ScanKind, Scanner};

/// The most digit positions scanned; a wider range of magnitudes is rounded at the bottom.
pub const MAX_DIGITS: usize = 24;

/// How close an f64 scan's results are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Precision {
    /// Bits per digit.
    pub digit_bits: u32,
    /// Digit positions scanned.
    pub digits: usize,
    /// Zero where every value was cut into digits exactly; else each value was rounded to a
    /// multiple of this, so a prefix of `k` values may be off by `k * quantum / 2` more.
    pub quantum: f64,
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "float64 from exact integer scans of {} digits of {} bits: each prefix within half \
             an ulp plus 2^-100 of its sum of magnitudes",
            self.digits, self.digit_bits
        )?;
        if self.quantum > 0.0 {
            write!(
                f,
                ", plus k * {:e} for the k-th element of a lane (the range of magnitudes is \
                 wider than {} digits, so values were rounded to multiples of {:e})",
                self.quantum / 2.0,
                self.digits,
                self.quantum
            )?;
        }
        Ok(())
    }
}

/// The mantissa and exponent of finite `v`: `|v| = m * 2^e`, `m < 2^53` (zero for zero).
fn parts(v: f64) -> (u64, i32) {
    let b = v.to_bits();
    let exp = ((b >> 52) & 0x7ff) as i32;
    let frac = b & ((1 << 52) - 1);
    if exp == 0 {
        (frac, -1074)
    } else {
        (frac | 1 << 52, exp - 1075)
    }
}

/// `m * 2^e` exactly (the caller keeps it within f64's range), in two steps so that neither
/// power of two overflows or underflows.
fn times_pow2(m: f64, e: i32) -> f64 {
    let a = e / 2;
    m * 2f64.powi(a) * 2f64.powi(e - a)
}

/// `a + b` as an exact double-double (Knuth's TwoSum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Scans f64 `data` (C order, of `shape`) along `axis` (see the module docs).
pub fn scan_f64_axis(
    scanner: &Scanner,
    data: &[f64],
    shape: &[usize],
    axis: usize,
    kind: ScanKind,
) -> Result<(Vec<f64>, Precision)> {
    let n = data.len();
    if shape.iter().product::<usize>() != n || axis >= shape.len() {
        return Err(Error::invalid(format!(
            "a scan along axis {axis} of shape {shape:?} over {n} elements"
        )));
    }
    let len = shape[axis];
    if len >= 1 << 30 {
        return Err(Error::invalid(format!(
            "a float64 scan of lanes of {len} elements: at most 2^30 - 1"
        )));
    }
    // Bits per digit: a lane's sum of digits stays below 2^31.
    let b = 31 - (usize::BITS - len.leading_zeros());
    let finite = |v: &f64| v.is_finite() && *v != 0.0;
    let (mut low, mut top) = (i32::MAX, i32::MIN);
    for v in data.iter().filter(|v| finite(v)) {
        let (m, e) = parts(*v);
        low = low.min(e + m.trailing_zeros() as i32);
        top = top.max(e + 64 - m.leading_zeros() as i32);
    }
    let mut out = vec![0.0f64; n];
    let mut quantum = 0.0;
    let mut digits = 0;
    if top > low {
        digits = ((top - low) as u32).div_ceil(b) as usize;
        if digits > MAX_DIGITS {
            digits = MAX_DIGITS;
            // One bit short of the digits' span: a value rounded up cannot carry past them.
            low = top - (b * MAX_DIGITS as u32) as i32 + 1;
            quantum = times_pow2(1.0, low);
        }
        // Each value's magnitude as an integer multiple of 2^low (rounded where low was
        // raised): its mantissa and the shift that places it.
        let sign: Vec<i32> = data
            .iter()
            .map(|v| {
                if finite(v) {
                    if *v < 0.0 { -1 } else { 1 }
                } else {
                    0
                }
            })
            .collect();
        let shifted: Vec<(u64, i32)> = data
            .iter()
            .map(|v| {
                if !finite(v) {
                    return (0, 0);
                }
                let (m, e) = parts(*v);
                let s = e - low;
                if s >= 0 {
                    (m, s)
                } else if -s >= 64 {
                    // Less than half the quantum: rounds to zero.
                    (0, 0)
                } else {
                    // Round to nearest, ties away from zero.
                    ((m >> -s) + ((m >> (-s - 1)) & 1), 0)
                }
            })
            .collect();
        let mask = (1u128 << b) - 1;
        let (mut hi, mut lo) = (vec![0.0f64; n], vec![0.0f64; n]);
        // From the most significant position down, so the double-double sums meet their
        // largest terms first.
        for j in (0..digits).rev() {
            let at = j as i32 * b as i32;
            let word: Vec<i32> = shifted
                .iter()
                .zip(&sign)
                .map(|(&(m, s), &sg)| {
                    // Bits [at, at + b) of m * 2^s.
                    let off = at - s;
                    let d = if off >= 0 {
                        if off >= 128 {
                            0
                        } else {
                            (m as u128 >> off) & mask
                        }
                    } else if -off >= 128 - 53 {
                        0
                    } else {
                        ((m as u128) << -off) & mask
                    };
                    sg * d as i32
                })
                .collect();
            let p = scanner.scan_axis_slice(&word, shape, axis, kind)?;
            let place = low + at;
            for ((h, l), &pj) in hi.iter_mut().zip(lo.iter_mut()).zip(&p) {
                let t = times_pow2(pj as f64, place);
                let (s, e) = two_sum(*h, t);
                *h = s;
                *l += e;
            }
        }
        for ((o, h), l) in out.iter_mut().zip(&hi).zip(&lo) {
            *o = h + l;
        }
    }
    if data.iter().any(|v| !v.is_finite()) {
        let count = |f: fn(&f64) -> bool| -> Result<Vec<u32>> {
            let flags: Vec<u32> = data.iter().map(|v| f(v) as u32).collect();
            scanner.scan_axis_slice(&flags, shape, axis, kind)
        };
        let nan = count(|v| v.is_nan())?;
        let pos = count(|v| *v == f64::INFINITY)?;
        let neg = count(|v| *v == f64::NEG_INFINITY)?;
        for i in 0..n {
            if nan[i] > 0 || (pos[i] > 0 && neg[i] > 0) {
                out[i] = f64::NAN;
            } else if pos[i] > 0 {
                out[i] = f64::INFINITY;
            } else if neg[i] > 0 {
                out[i] = f64::NEG_INFINITY;
            }
        }
    }
    Ok((
        out,
        Precision {
            digit_bits: b,
            digits,
            quantum,
        },
    ))
}

/// The CPU twin of [`scan_f64_axis`]: each lane summed in order in double-double (within
/// about 2^-100 of each prefix's sum of magnitudes), specials as IEEE 754 in f64.
pub fn cpu_scan_f64_axis(data: &[f64], shape: &[usize], axis: usize, kind: ScanKind) -> Vec<f64> {
    let len = shape[axis];
    let inner: usize = shape[axis + 1..].iter().product();
    let mut out = vec![0.0f64; data.len()];
    let block = len * inner;
    if block == 0 {
        return out;
    }
    for (o, d) in out.chunks_mut(block).zip(data.chunks(block)) {
        for i in 0..inner {
            let (mut s, mut c, mut special) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..len {
                let j = k * inner + i;
                let value = |s: f64, c: f64, special: f64| {
                    if special != 0.0 { special } else { s + c }
                };
                if kind == ScanKind::Exclusive {
                    o[j] = value(s, c, special);
                }
                if d[j].is_finite() {
                    let (t, e) = two_sum(s, d[j]);
                    s = t;
                    c += e;
                } else {
                    special += d[j];
                }
                if kind == ScanKind::Inclusive {
                    o[j] = value(s, c, special);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::testutil::{gpu, rng};

    /// Lanes not multiples of a workgroup or a tile, along every axis; values of one scale
    /// and of scales far apart (1 + 2^-30 is no f32; 1e10 and 1e-10 cancel and vanish).
    #[test]
    fn f64_scans_along_every_axis_match_the_twin() {
        let s = Scanner::new(gpu()).unwrap();
        let mut r = rng(640);
        let shapes: &[&[usize]] = &[&[1], &[1000], &[3, 700], &[257, 3], &[2, 5, 33], &[2, 0]];
        for &shape in shapes {
            let n: usize = shape.iter().product();
            let sets: [Vec<f64>; 3] = [
                (0..n).map(|_| r.random_range(-1.0..1.0)).collect(),
                (0..n)
                    .map(|_| match r.random_range(0..4) {
                        0 => 1.0 + 2f64.powi(-30),
                        1 => 1e10,
                        2 => -1e10,
                        _ => r.random_range(-1e-10..1e-10),
                    })
                    .collect(),
                (0..n)
                    .map(|_| match r.random_range(0..8) {
                        0 => f64::NAN,
                        1 => f64::INFINITY,
                        2 => f64::NEG_INFINITY,
                        3 => -0.0,
                        _ => r.random_range(-5.0..5.0),
                    })
                    .collect(),
            ];
            for data in &sets {
                for axis in 0..shape.len() {
                    for kind in [ScanKind::Exclusive, ScanKind::Inclusive] {
                        let (got, p) = scan_f64_axis(&s, data, shape, axis, kind).unwrap();
                        assert_eq!(p.quantum, 0.0);
                        let want = cpu_scan_f64_axis(data, shape, axis, kind);
                        let mags = cpu_scan_f64_axis(
                            &data.iter().map(|v| v.abs()).collect::<Vec<_>>(),
                            shape,
                            axis,
                            kind,
                        );
                        for i in 0..n {
                            let (g, w) = (got[i], want[i]);
                            if w.is_nan() {
                                assert!(g.is_nan(), "{shape:?} axis {axis} [{i}]: {g}");
                                continue;
                            }
                            if w.is_infinite() {
                                assert_eq!(g, w, "{shape:?} axis {axis} [{i}]");
                                continue;
                            }
                            let tol = w.abs() * 2f64.powi(-52) + mags[i] * 2f64.powi(-90);
                            assert!(
                                (g - w).abs() <= tol,
                                "{shape:?} axis {axis} {kind:?} [{i}]: {g} against {w}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// A range of magnitudes wider than the digits: the bottom is rounded, and the stated
    /// quantum bounds what moves.
    #[test]
    fn f64_scans_of_extreme_ranges_round_within_the_stated_quantum() {
        let s = Scanner::new(gpu()).unwrap();
        let data = vec![1e300, 1e-300, 3.0, -1e300, 2.5e-7];
        let (got, p) = scan_f64_axis(&s, &data, &[5], 0, ScanKind::Inclusive).unwrap();
        assert!(p.quantum > 0.0 && p.to_string().contains("rounded"), "{p}");
        let want = cpu_scan_f64_axis(&data, &[5], 0, ScanKind::Inclusive);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            let tol =
                w.abs() * 2f64.powi(-52) + 1e300 * 2f64.powi(-90) + (i + 1) as f64 * p.quantum;
            assert!((g - w).abs() <= tol, "[{i}]: {g} against {w}");
        }
    }
}
