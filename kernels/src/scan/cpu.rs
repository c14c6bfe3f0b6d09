//! The CPU twin of the scans and compaction: the specification and the tests' oracle.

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

/// The prefix sum along axis `axis` of the C-order array of `shape` in `data`, each lane along
/// that axis on its own (inclusive: NumPy's `cumsum(x, axis)`), summed in order lane by lane.
/// Integer sums wrap.
pub fn scan_axis<T: Element>(data: &[T], shape: &[usize], axis: usize, kind: ScanKind) -> Vec<T> {
    assert_eq!(
        shape.iter().product::<usize>(),
        data.len(),
        "shape {shape:?}"
    );
    let len = shape[axis];
    let inner: usize = shape[axis + 1..].iter().product();
    let mut out = vec![T::ZERO; data.len()];
    let block = len * inner;
    if block == 0 {
        return out;
    }
    for (o, d) in out.chunks_mut(block).zip(data.chunks(block)) {
        for i in 0..inner {
            let mut acc = T::ZERO;
            for k in 0..len {
                let j = k * inner + i;
                match kind {
                    ScanKind::Exclusive => {
                        o[j] = acc;
                        acc = acc.gpu_add(d[j]);
                    }
                    ScanKind::Inclusive => {
                        acc = acc.gpu_add(d[j]);
                        o[j] = acc;
                    }
                }
            }
        }
    }
    out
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
