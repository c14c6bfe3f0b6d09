//! Segmented and by-key operations over runs of equal keys: segment starts (the first index of
//! every run), unique keys, run-length encoding and reduce-by-key (sum, min or max per run).
//!
//! A run is a maximal stretch of consecutive keys with the same bits (so `-0.0` and `0.0` are
//! different keys, and a NaN equals a NaN of the same bits). Over sorted keys, runs are the
//! distinct keys and segment starts the first index of each; over unsorted keys, as CUB's
//! run-length encode, each stretch is its own run.
//!
//! - Runs: a kernel flags each run's first element, the scan primitive numbers the runs from 1
//!   ([`crate::scan`], so their count stays on the GPU, in [`RunsPlan::totals`] as
//!   `kernels/scan/result.wgsl` reads it), and two kernels write each run's start, key and length
//!   at its number.
//! - Reduce by key: tiles of 2048 elements reduce every run inside them with a segmented scan in
//!   workgroup memory and leave the parts of the runs that cross their edges; one invocation per
//!   crossing run combines those parts in order. Integer sums wrap; f32 sums add in a fixed order
//!   (repeatable, within the usual bound of the sequential sum); min and max order as
//!   [`crate::reduce`] does (f32 by total order) and keep the first of equal values, so they
//!   are exact.
//!
//! ```no_run
//! use gpgpu_core::Gpu;
//! use kernels::segmented::{SegmentOp, Segmenter};
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let s = Segmenter::new(&gpu)?;
//! let keys = [1u32, 1, 4, 4, 4, 9];
//! assert_eq!(s.segment_starts(&keys)?, [0, 2, 5]);
//! assert_eq!(s.run_length_encode(&keys)?, (vec![1, 4, 9], vec![2, 3, 1]));
//! let (k, sums) = s.reduce_by_key(&keys, &[1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0], SegmentOp::Sum)?;
//! assert_eq!((k, sums), (vec![1, 4, 9], vec![3.0, 12.0, 6.0]));
//! # Ok(()) }
//! ```

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub use gpu::{ReduceByKeyPlan, RunsPlan, Segmenter, for_each_spec};

/// Invocations per workgroup.
pub(crate) const WG: u32 = 256;
/// Consecutive elements per invocation of reduce-by-key's tiles.
pub(crate) const ITEMS: u32 = 8;

/// How reduce-by-key combines a run's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum SegmentOp {
    /// The sum (integers wrap).
    Sum,
    /// The smallest (f32: by total order).
    Min,
    /// The largest (f32: by total order).
    Max,
}

impl SegmentOp {
    /// Every op.
    pub const ALL: [SegmentOp; 3] = [SegmentOp::Sum, SegmentOp::Min, SegmentOp::Max];

    pub(crate) fn code(self) -> u32 {
        match self {
            SegmentOp::Sum => 0,
            SegmentOp::Min => 1,
            SegmentOp::Max => 2,
        }
    }
}
