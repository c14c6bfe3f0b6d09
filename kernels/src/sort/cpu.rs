//! The CPU twin of the sort: the specification and the tests' oracle. A stable sort by the radix
//! key's compared bits, nothing more.

use rayon::prelude::*;

use super::{Order, SortOptions};
use crate::element::{ElemKind, Element};

/// The total-order image of `-inf` (`!0xff80_0000`): the NaNs with the sign bit set lie below
/// it, and rotating every f32 image down by it moves them to the top.
const F32_ROTATE: u32 = 0x007f_ffff;

/// The u32 whose unsigned order is `key`'s order, inverted for a descending sort: what the GPU
/// sorts by (`wgsl/keys.wgsl`). f32 keys order as [`f32::total_cmp`] does but for the NaNs with
/// the sign bit set, which come after the others, so that every NaN sorts last, as in NumPy:
/// `-inf < ... < -0.0 < +0.0 < ... < +inf < +NaN < -NaN`.
pub fn radix_key<K: Element>(key: K, order: Order) -> u32 {
    let k = key.to_bits();
    let r = match K::KIND {
        ElemKind::U32 => k,
        ElemKind::I32 => k ^ 0x8000_0000,
        ElemKind::F32 if k >> 31 == 1 => (!k).wrapping_sub(F32_ROTATE),
        ElemKind::F32 => (k ^ 0x8000_0000).wrapping_sub(F32_ROTATE),
    };
    match order {
        Order::Ascending => r,
        Order::Descending => !r,
    }
}

/// The bits of the radix key that `opts` compares.
pub fn sort_key<K: Element>(key: K, opts: &SortOptions) -> u64 {
    let r = radix_key(key, opts.order) as u64;
    (r >> opts.bits.start) & ((1u64 << opts.bits.len()) - 1)
}

/// The stable permutation that sorts `keys` by `opts`: `keys[perm[0]]` comes first. (Sorting
/// the pairs (compared bits, index) is stable whatever the sort, the indices being distinct; it
/// runs on every core.)
pub fn argsort<K: Element>(keys: &[K], opts: &SortOptions) -> Vec<u32> {
    let mut pairs: Vec<(u64, u32)> = (keys.par_iter().enumerate())
        .map(|(i, &k)| (sort_key(k, opts), i as u32))
        .collect();
    pairs.par_sort_unstable();
    pairs.into_par_iter().map(|(_, i)| i).collect()
}

/// `keys` sorted stably by `opts`, on every core.
pub fn sort<K: Element>(keys: &[K], opts: &SortOptions) -> Vec<K> {
    let mut v = keys.to_vec();
    v.par_sort_by_key(|&k| sort_key(k, opts));
    v
}

/// `keys` and `values` sorted stably by key.
pub fn sort_pairs<K: Element>(
    keys: &[K],
    values: &[u32],
    opts: &SortOptions,
) -> (Vec<K>, Vec<u32>) {
    assert_eq!(keys.len(), values.len(), "one value per key");
    let perm = argsort(keys, opts);
    (
        perm.iter().map(|&i| keys[i as usize]).collect(),
        perm.iter().map(|&i| values[i as usize]).collect(),
    )
}
