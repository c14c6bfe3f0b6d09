//! What the command line's fuzz tests share.

/// Rounds of a fuzz test, scaled by `HARDENING_SCALE` (default 1) for long runs by hand.
pub fn scale(n: usize) -> usize {
    std::env::var("HARDENING_SCALE")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .map_or(n, |k| n.saturating_mul(k.max(1)))
}
