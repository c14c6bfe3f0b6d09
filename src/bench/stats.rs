//! Median and spread of repeated timings.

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
    /// Statistics of `samples` (all zero when empty).
    pub fn of(samples: &[Duration]) -> Self {
        let mut s: Vec<f64> = samples.iter().map(|d| d.as_secs_f64()).collect();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        if n == 0 {
            return Self {
                median: 0.0,
                min: 0.0,
                max: 0.0,
                n,
            };
        }
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        Self {
            median,
            min: s[0],
            max: s[n - 1],
            n,
        }
    }
    /// Median in microseconds.
    pub fn median_us(&self) -> f64 {
        self.median * 1e6
    }
    /// Median in milliseconds.
    pub fn median_ms(&self) -> f64 {
        self.median * 1e3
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
