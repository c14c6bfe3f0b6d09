//! The CPU twin of the segmented operations: the specification and the tests' oracle.

use std::cmp::Ordering;

use super::SegmentOp;
use crate::element::{ElemKind, Element};

/// The first index of every run of keys with the same bits.
pub fn segment_starts<K: Element>(keys: &[K]) -> Vec<u32> {
    (0..keys.len())
        .filter(|&i| i == 0 || keys[i].to_bits() != keys[i - 1].to_bits())
        .map(|i| i as u32)
        .collect()
}

/// Each run's key, in order (over sorted keys: the distinct keys).
pub fn unique<K: Element>(keys: &[K]) -> Vec<K> {
    segment_starts(keys)
        .iter()
        .map(|&s| keys[s as usize])
        .collect()
}

/// Each run's key and length.
pub fn run_length_encode<K: Element>(keys: &[K]) -> (Vec<K>, Vec<u32>) {
    let starts = segment_starts(keys);
    let lengths = starts
        .iter()
        .enumerate()
        .map(|(r, &s)| starts.get(r + 1).map_or(keys.len() as u32, |&e| e) - s)
        .collect();
    (unique(keys), lengths)
}

/// The order min and max use: integers as integers, f32 by total order.
fn order<V: Element>(a: V, b: V) -> Ordering {
    match V::KIND {
        ElemKind::F32 => f32::from_bits(a.to_bits()).total_cmp(&f32::from_bits(b.to_bits())),
        ElemKind::I32 => (a.to_bits() as i32).cmp(&(b.to_bits() as i32)),
        ElemKind::U32 => a.to_bits().cmp(&b.to_bits()),
    }
}

/// Each run's key and its values combined by `op`, left to right (min and max keep the first
/// of equal values).
pub fn reduce_by_key<K: Element, V: Element>(
    keys: &[K],
    values: &[V],
    op: SegmentOp,
) -> (Vec<K>, Vec<V>) {
    assert_eq!(keys.len(), values.len(), "one value per key");
    let (u, lengths) = run_length_encode(keys);
    let mut out = Vec::with_capacity(u.len());
    let mut at = 0;
    for len in lengths {
        let run = &values[at..at + len as usize];
        at += len as usize;
        out.push(run[1..].iter().fold(run[0], |a, &b| match op {
            SegmentOp::Sum => a.gpu_add(b),
            SegmentOp::Min if order(b, a) == Ordering::Less => b,
            SegmentOp::Max if order(b, a) == Ordering::Greater => b,
            _ => a,
        }));
    }
    (u, out)
}
