//! Prefix sums (exclusive and inclusive) over f32, i32 and u32, and stream compaction.
//!
//! Tiles of 256 x [`Tuning::items`] elements (2048 by default), scanned two ways:
//!
//! - **Reduce-then-scan** (the default). Per-tile sums, a recursive scan of those sums into
//!   per-tile carries, then a pass that scans every tile and adds its carry: the input is read
//!   twice and written once, and the additions come in a fixed tree order, so f32 results repeat
//!   bit for bit on one adapter (they differ in the last bits from a sequential CPU sum).
//! - **One chained pass with decoupled look-back** (Merrill and Garland, 2016), for i32, u32 and
//!   compaction with `lookback=1` in [`Tuning`]: each tile publishes its sum, then adds up its
//!   predecessors' published sums, [`Tuning::window`] x 256 at a time, back to the first
//!   published prefix. The input is read once and written once. Which sums a tile finds
//!   published depends on timing, harmless for integer sums (they associate) but not for f32's,
//!   which never take this path. Tiles are numbered in the order their workgroups start, so a
//!   tile waits only on tiles that are running, and a tile that waits past [`Tuning::spins`]
//!   polls sums its predecessor's elements itself: no hang on adapters without forward-progress
//!   guarantees either. It is not the default because on an H100 it measured slower than
//!   reduce-then-scan (`BENCHMARKS.md`): the look-back, not the memory traffic, bounds it there.
//!
//! Integer sums wrap (as `wrapping_add`).
//!
//! Special values (f32): each output is the sum of its prefix, so it is NaN from the first NaN
//! on, and from the first point where the prefix holds infinities of both signs; an infinity
//! stays from where it enters (exclusive scans: from the element after it). A finite prefix
//! whose magnitudes cannot overflow is finite and within the tree's rounding of the exact sum.
//! Denormals may be flushed to zero by the adapter; zero prefixes may come out as either `+0.0`
//! or `-0.0`. `tests/special_values.rs` checks this against the twin on random inputs.
//!
//! Compaction turns u32 flags (non-zero = set) into the indices of the set elements, in order,
//! their count, and indirect-dispatch arguments `[ceil(count / group_size), 1, 1]` (folded into
//! 2D past the per-dimension limit) written on the GPU, so that later work runs only over the set
//! elements without a readback:
//!
//! ```no_run
//! use gpgpu_core::{Buffer, Gpu};
//! use kernels::scan::Scanner;
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let scanner = Scanner::new(&gpu)?;
//! let flags = Buffer::from_slice(&gpu, &[0u32, 1, 1, 0, 1])?;
//! let c = scanner.compact(&flags, 64)?;
//! assert_eq!(c.read_indices()?, vec![1, 2, 4]);
//! assert_eq!(c.read_args()?, [1, 1, 1]);
//! # Ok(()) }
//! ```

use gpgpu_core::Result;

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub use gpu::{Compaction, ScanPlan, Scanner, for_each_spec};

pub(crate) const WG: u32 = 256;

pub(crate) const INCLUSIVE: u32 = 1;
pub(crate) const CARRY: u32 = 2;
pub(crate) const TOTAL: u32 = 4;
pub(crate) const PREDICATE: u32 = 8;
pub(crate) const COMPACT: u32 = 16;

/// Which prefix sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ScanKind {
    /// `out[i] = x[0] + ... + x[i-1]` (`out[0] = 0`).
    Exclusive,
    /// `out[i] = x[0] + ... + x[i]`.
    Inclusive,
}

/// Knobs of the scan. `GPGPU_SCAN_TUNING=items=N,lookback=0|1,spins=N,window=N` sets them
/// without a rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Consecutive elements each invocation scans (1 to 32): a tile is 256 times this, staged in
    /// workgroup memory.
    pub items: u32,
    /// Integer scans and compaction in one chained pass with decoupled look-back (else
    /// reduce-then-scan, as f32 always is).
    pub lookback: bool,
    /// Polls a waiting tile repeats while its nearest predecessor is unpublished, before it sums
    /// that tile's elements itself (0 to 65536; 0: at the first unpublished poll).
    pub spins: u32,
    /// Predecessor tiles each invocation reads per look-back window (1 to 8): a window is 256
    /// times this (1 is fastest on an H100: 4 and 8 cost more per window than they save).
    pub window: u32,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            items: 8,
            lookback: false,
            spins: 256,
            window: 1,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_SCAN_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        crate::tuning::from_env()
    }

    /// The defaults, overridden by a comma list of `items=N` (1 to 32).
    pub fn parse(spec: &str) -> Result<Self> {
        crate::tuning::parse(spec)
    }

    /// Elements one workgroup scans.
    pub fn tile(&self) -> u64 {
        (WG * self.items) as u64
    }
}

/// Workgroup memory of the downsweep: the tile padded one word in 32 (`wgsl/scan.wgsl`), and the
/// workgroup scan's own array (`wg_part` with subgroups, `wg_scan` of twice the size without).
pub(crate) fn workgroup_bytes(tuning: Tuning, subgroups: bool) -> u64 {
    let tile = tuning.tile();
    let scan = if subgroups { WG } else { 2 * WG } as u64;
    4 * (tile + tile / 32 + scan)
}

impl crate::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_SCAN_TUNING";
    const WHAT: &'static str = "scan tuning";
    const EXPECTED: &'static str =
        "items=N (1 to 32), lookback=0|1, spins=N (0 to 65536) or window=N (1 to 8)";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "items" if crate::tuning::ITEMS.contains(&v) => self.items = v,
            "lookback" if v <= 1 => self.lookback = v == 1,
            "spins" if v <= 65536 => self.spins = v,
            "window" if (1..=8).contains(&v) => self.window = v,
            _ => return false,
        }
        true
    }
}
