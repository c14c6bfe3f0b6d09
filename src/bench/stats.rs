//! Median and spread of repeated timings, in seconds for the bench's tables and arithmetic.

use std::time::Duration;

/// Median, minimum and maximum of a set of timings, in seconds.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// Fastest.
    pub min: f64,
    /// Slowest.
    pub max: f64,
    /// Number of samples.
    pub n: usize,
}

impl Stats {
    /// Statistics of `samples` (all zero when empty); the median is
    /// [`gpgpu_core::stats::median`]'s.
    pub fn of(samples: &[Duration]) -> Self {
        let secs = |d: Option<&Duration>| d.map_or(0.0, Duration::as_secs_f64);
        Self {
            median: gpgpu_core::stats::median(samples).as_secs_f64(),
            min: secs(samples.iter().min()),
            max: secs(samples.iter().max()),
            n: samples.len(),
        }
    }

    /// The same timings times `k` (a time measured on a part of the work, scaled to all of it).
    pub fn scaled(self, k: f64) -> Self {
        Self {
            median: self.median * k,
            min: self.min * k,
            max: self.max * k,
            n: self.n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        let d = |ms: u64| Duration::from_millis(ms);
        let s = Stats::of(&[d(5), d(1), d(3)]);
        assert_eq!((s.median, s.min, s.max, s.n), (0.003, 0.001, 0.005, 3));
        assert_eq!(Stats::of(&[d(1), d(2), d(4), d(100)]).median, 0.003);
        assert_eq!(Stats::of(&[]).n, 0);
    }
}
