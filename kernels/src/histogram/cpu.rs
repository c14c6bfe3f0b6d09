//! The CPU twin of the histograms: the specification and the tests' oracle.

use rayon::prelude::*;

use super::{Bins, Histogram};

/// The bin of `bits` (a u32 value, or an f32's bits), or `bins + 0, 1, 2` for below, above,
/// NaN: the same f32 operations as the GPU's.
pub fn bin_of(bits: u32, b: &Bins) -> u32 {
    match *b {
        Bins::U32 { bins } => {
            if bits < bins {
                bits
            } else {
                bins + 1
            }
        }
        Bins::F32 { bins, lo, hi } => {
            let x = f32::from_bits(bits);
            if x.is_nan() {
                bins + 2
            } else if x < lo {
                bins
            } else if x >= hi {
                bins + 1
            } else {
                (((x - lo) * b.scale()) as u32).min(bins - 1)
            }
        }
    }
}

/// The histogram of values given by their bits.
pub fn histogram(bits: &[u32], b: &Bins) -> Histogram {
    let n = b.len() as usize;
    let words = bits
        .par_chunks(1 << 16)
        .map(|c| {
            let mut w = vec![0u32; n + 3];
            for &v in c {
                w[bin_of(v, b) as usize] += 1;
            }
            w
        })
        .reduce(
            || vec![0u32; n + 3],
            |mut a, c| {
                a.iter_mut().zip(c).for_each(|(x, y)| *x += y);
                a
            },
        );
    Histogram::from_words(words)
}

/// The histogram of u32 values into `bins` bins.
pub fn histogram_u32(values: &[u32], bins: u32) -> Histogram {
    histogram(values, &Bins::U32 { bins })
}

/// The histogram of f32 values over `[lo, hi)` in `bins` bins.
pub fn histogram_f32(values: &[f32], bins: u32, lo: f32, hi: f32) -> Histogram {
    histogram(bytemuck::cast_slice(values), &Bins::F32 { bins, lo, hi })
}
