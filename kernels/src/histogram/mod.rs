//! Histograms: u32 values into N bins, and f32 values over a range in N equal bins, with the
//! values outside counted apart.
//!
//! - **u32** ([`Bins::U32`]): value `v` counts in bin `v` when `v < bins`, else as `above`.
//! - **f32** ([`Bins::F32`]): `x` counts in bin `min(floor((x - lo) * scale), bins - 1)` for
//!   `lo <= x < hi`, where `scale = bins / (hi - lo)` rounded to f32 and the subtraction and
//!   product are f32 operations (correctly rounded on the GPU as on the CPU, so the twin agrees
//!   bin for bin); `x < lo` (and `-inf`) counts as `below`, `x >= hi` (and `+inf`) as `above`,
//!   NaNs as `nan`. Bins are half-open, `[lo + k w, lo + (k + 1) w)`, unlike NumPy's last one.
//!   The adapter may flush denormals to zero first (WGSL allows it), which moves a denormal just
//!   below `lo = 0` into bin 0.
//! - Counts are u32 and exact (at most one binding of values, fewer than 2^32).
//!
//! A fixed number of workgroups (about what an H100 keeps resident) loop over the values with
//! vec4 loads; each counts into up to 8 copies of the bins in workgroup memory (workgroup
//! atomics are cheap, and copies spread the contention of skewed data over words), then adds
//! its counts to the global bins once: 256 bins cost a few hundred thousand global atomics
//! whatever the length. Bins that do not fit workgroup memory are counted with global atomics
//! directly (correct, slower). The sort's digit histograms are its own kernel: they count four
//! digit positions of mapped keys in one read, which this general one need not.
//!
//! ```no_run
//! use gpgpu_core::Gpu;
//! use kernels::histogram::Histogrammer;
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let h = Histogrammer::new(&gpu)?;
//! let counts = h.histogram_f32(&[0.1, 0.6, 0.7, 2.0, f32::NAN], 2, 0.0, 1.0)?;
//! assert_eq!((counts.bins, counts.above, counts.nan), (vec![1, 2], 1, 1));
//! # Ok(()) }
//! ```

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub use gpu::{HistogramPlan, Histogrammer, for_each_spec};

/// Invocations per workgroup.
pub(crate) const WG: u32 = 256;
/// Most workgroups of the grid-stride loop.
pub(crate) const GROUPS: u64 = 1024;
/// Most copies of the bins per workgroup.
pub(crate) const MAX_REPS: u32 = 8;

/// What to count into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bins {
    /// u32 values `0..bins`, one bin each.
    U32 {
        /// Bins.
        bins: u32,
    },
    /// f32 values in `[lo, hi)`, in `bins` equal bins.
    F32 {
        /// Bins.
        bins: u32,
        /// The first bin's lower edge.
        lo: f32,
        /// The last bin's upper edge (excluded).
        hi: f32,
    },
}

impl Bins {
    /// The number of bins.
    pub fn len(&self) -> u32 {
        match *self {
            Bins::U32 { bins } | Bins::F32 { bins, .. } => bins,
        }
    }

    /// Whether there are no bins (never valid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `bins / (hi - lo)` in f32, the factor both the GPU and the twin bin by.
    pub fn scale(&self) -> f32 {
        match *self {
            Bins::U32 { .. } => 1.0,
            Bins::F32 { bins, lo, hi } => bins as f32 / (hi - lo),
        }
    }

    pub(crate) fn check(&self) -> gpgpu_core::Result<()> {
        if self.is_empty() {
            return Err(gpgpu_core::Error::invalid("histogram: at least one bin"));
        }
        if let Bins::F32 { lo, hi, .. } = *self {
            let scale = self.scale();
            if !(lo.is_finite() && hi.is_finite() && lo < hi && scale.is_finite()) {
                return Err(gpgpu_core::Error::invalid(format!(
                    "histogram: the range {lo}..{hi} must be finite and not empty, and its bins' scale finite"
                )));
            }
        }
        Ok(())
    }
}

/// Counts per bin and of the values outside the bins.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Histogram {
    /// One count per bin.
    pub bins: Vec<u32>,
    /// f32 values below the range.
    pub below: u32,
    /// Values at or above the range's end (u32: `>= bins`).
    pub above: u32,
    /// NaNs.
    pub nan: u32,
}

impl Histogram {
    /// From the GPU's words: the bins, then below, above and NaN.
    pub(crate) fn from_words(mut w: Vec<u32>) -> Self {
        let nan = w.pop().unwrap_or(0);
        let above = w.pop().unwrap_or(0);
        let below = w.pop().unwrap_or(0);
        Self {
            bins: w,
            below,
            above,
            nan,
        }
    }

    /// All values counted, outside ones included.
    pub fn total(&self) -> u64 {
        self.bins.iter().map(|&c| c as u64).sum::<u64>()
            + self.below as u64
            + self.above as u64
            + self.nan as u64
    }
}
