//! Radix sort of u32, i32 and f32 keys, alone or with u32 values (an argsort is a sort of
//! (key, index) pairs), ascending or descending, over any bit range of the keys.
//!
//! Guarantees, for every length from 0 to the largest buffer of the adapter:
//!
//! - **Order**: u32 and i32 as integers; f32 as [`f32::total_cmp`] orders them (`-0.0` before
//!   `+0.0`) but with every NaN last, as NumPy sorts: `-inf < ... < -0.0 < +0.0 < ... < +inf <
//!   +NaN < -NaN` (NaNs with the sign bit set after the others). Keys come back bit for bit, NaN
//!   payloads included.
//! - **Stable**, both ways: equal keys keep their input order, in a descending sort too (a
//!   descending sort is an ascending sort of the inverted radix keys, not a reversal).
//! - **Bit range** ([`SortOptions::bits`]): only bits `begin..end` of the radix key are compared
//!   (for u32 keys, of the key itself), so cell ids below `2^k` sort in `ceil(k / 8)` passes instead
//!   of 4. Keys whose compared bits are equal are equal: they keep their input order.
//! - The CPU twin ([`cpu`]) is a stable `sort_by_key` on the same radix key; the GPU gives exactly
//!   its output.
//!
//! Keys are mapped to u32 radix keys whose unsigned order is the keys' order (`wgsl/keys.wgsl`:
//! i32 flips the sign bit; f32 flips the sign bit of positives and every bit of negatives;
//! descending inverts), sorted by 8-bit digits least significant first, and mapped back as the
//! last pass writes them. Each pass ranks tiles of 256 x [`Tuning::items`] elements stably in
//! workgroup memory and scatters them. Two ways find where a tile's digits go ([`Algorithm`]):
//!
//! - **One sweep** (Adinets and Merrill's Onesweep): one read of the keys counts every pass's
//!   digits at once; then each pass is a single dispatch in which every tile publishes its 256
//!   digit counts and looks back over its predecessors' (decoupled look-back), so a pass reads
//!   and writes the data once. Tiles are numbered in the order their workgroups start, and a
//!   tile whose predecessor stays unpublished for [`Tuning::spins`] polls counts that tile's keys
//!   itself, so a pass cannot hang where workgroups are not guaranteed to make progress side by
//!   side (lavapipe, llvmpipe, some mobile GPUs); there it is correct, only slower.
//! - **Reduce-then-scan**: per pass an upsweep writes every tile's digit counts, the scan
//!   primitive ([`crate::scan`]) scans them, and a downsweep ranks and scatters. No workgroup ever
//!   waits on another; the keys are read twice a pass instead of once.
//!
//! [`Algorithm::Auto`] takes reduce-then-scan on every adapter: it needs no forward progress,
//! and it is also the faster of the two on the discrete GPU timed (BENCHMARKS.md), where the
//! one sweep's look-back costs more than the second read of the keys saves.
//! `GPGPU_SORT_TUNING=lookback=0|1` or [`Tuning::algorithm`] override it, and lengths of 2^30
//! or more (the look-back holds counts in 30 bits) always take reduce-then-scan.
//!
//! Ranking within a tile never assumes a subgroup size. With subgroups (where
//! [`crate::reduce`]'s rule finds them usable, and at most 128 lanes) lanes with the same digit
//! find each other by 8 ballots, as Onesweep's warp-level multi-split; without, each 8-bit digit
//! is ranked as two 4-bit digits by per-invocation counters and a workgroup scan.
//!
//! ```no_run
//! use gpgpu_core::Gpu;
//! use kernels::sort::{Order, SortOptions, Sorter};
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let sorter = Sorter::new(&gpu)?;
//! let keys = [3.0f32, -1.0, f32::NAN, -0.0, 0.0];
//! let sorted = sorter.sort_slice(&keys, &SortOptions::default())?;
//! assert_eq!(sorted[0], -1.0);
//! assert_eq!(sorter.argsort(&keys, &SortOptions::default().order(Order::Descending))?, [2, 0, 4, 3, 1]);
//! # Ok(()) }
//! ```

use std::ops::Range;

use gpgpu_core::{Error, Result};

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub use gpu::{SortPlan, Sorter, for_each_spec};

/// Invocations per workgroup: one per digit.
pub(crate) const WG: u32 = 256;
/// Elements per invocation of the global histogram's chunks.
pub(crate) const GH_ITEMS: u32 = 16;
/// Most workgroups of the global histogram's grid-stride loop.
pub(crate) const GH_GROUPS: u64 = 1024;
/// Elements per invocation [`Tuning::items`] = 0 picks (fewer where the tile does not fit the
/// workgroup memory): more keeps more of a pass's private arrays than registers hold.
pub(crate) const AUTO_ITEMS: u32 = 6;

/// Which way a sort runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub enum Algorithm {
    /// Reduce-then-scan, the faster and the portable one (module docs).
    #[default]
    Auto,
    /// A global histogram, then one dispatch a pass with decoupled look-back.
    OneSweep,
    /// Upsweep, scan and downsweep every pass.
    ReduceThenScan,
}

/// Ascending or descending.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub enum Order {
    /// Smallest first.
    #[default]
    Ascending,
    /// Largest first; equal keys still in input order.
    Descending,
}

/// What to sort by.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct SortOptions {
    /// Ascending or descending.
    pub order: Order,
    /// The bits of the radix key compared (for u32 keys, the key's own bits); `0..32` for all.
    pub bits: Range<u32>,
}

impl Default for SortOptions {
    fn default() -> Self {
        Self {
            order: Order::Ascending,
            bits: 0..32,
        }
    }
}

impl SortOptions {
    /// These options in `order`.
    pub fn order(self, order: Order) -> Self {
        Self { order, ..self }
    }

    /// These options comparing only bits `bits` (`0..k`: the low `k` bits).
    pub fn bits(self, bits: Range<u32>) -> Self {
        Self { bits, ..self }
    }

    /// The options comparing the bits a value below `max_key + 1` can have (cell ids up to
    /// `max_key`): `0..bit_length(max_key)`, at least one bit.
    pub fn for_max_key(max_key: u32) -> Self {
        Self::default().bits(0..(32 - max_key.leading_zeros()).max(1))
    }

    /// Passes of 8-bit digits over [`SortOptions::bits`].
    pub fn passes(&self) -> u32 {
        self.bits.len().div_ceil(8) as u32
    }

    pub(crate) fn check(&self) -> Result<()> {
        if self.bits.start >= self.bits.end || self.bits.end > 32 {
            return Err(Error::invalid(format!(
                "sort: key bits {:?} must be a non-empty range within 0..32",
                self.bits
            )));
        }
        Ok(())
    }
}

/// Knobs of the sort. `GPGPU_SORT_TUNING=items=N,lookback=0|1,spins=N,wide=0|1` sets them
/// without a rebuild.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Elements per invocation: a tile is 256 times this (1 to 32; 0: 6, or the most below
    /// that whose tile fits the adapter's workgroup memory).
    pub items: u32,
    /// Which way to sort.
    pub algorithm: Algorithm,
    /// The look-back's patience (0 to 65536): polls of unpublished states a tile's digits make
    /// on their own before the workgroup steps back together, and then polls of a predecessor
    /// before it counts that tile's keys itself (0: at the first unpublished poll).
    pub spins: u32,
    /// Ballots of 4 words (128 lanes) even where no subgroup has more than 32 lanes, whose
    /// ballots the ranking otherwise reads from their first word alone.
    pub wide_ballots: bool,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            items: 0,
            algorithm: Algorithm::Auto,
            spins: 256,
            wide_ballots: false,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_SORT_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        crate::tuning::from_env()
    }

    /// The defaults, overridden by a comma list of `key=N`.
    pub fn parse(spec: &str) -> Result<Self> {
        crate::tuning::parse(spec)
    }
}

impl crate::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_SORT_TUNING";
    const WHAT: &'static str = "sort tuning";
    const EXPECTED: &'static str = "items=N (0 to 32), lookback=0|1 (reduce-then-scan or one sweep), spins=N (0 to 65536) or wide=0|1 (4-word ballots)";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "items" if v <= 32 => self.items = v,
            "lookback" if v <= 1 => {
                self.algorithm = if v == 1 {
                    Algorithm::OneSweep
                } else {
                    Algorithm::ReduceThenScan
                }
            }
            "spins" if v <= 65536 => self.spins = v,
            "wide" if v <= 1 => self.wide_ballots = v == 1,
            _ => return false,
        }
        true
    }
}

/// Words of workgroup memory a ranking kernel declares for tiles of `items` per invocation:
/// the tile, the ranking's counters (16-bit, two a word: per subgroup of the smallest size, or 8
/// per invocation without subgroups), and the digit tables.
pub(crate) fn workgroup_words(items: u32, subgroup_min: Option<u32>) -> u32 {
    WG * items + counter_words(subgroup_min) + 5 * 256 + 3
}

/// `CNT` of the ranking include.
pub(crate) fn counter_words(subgroup_min: Option<u32>) -> u32 {
    match subgroup_min {
        Some(s) => WG / s * 128,
        None => 8 * WG,
    }
}
