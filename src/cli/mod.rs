//! One module per subcommand.

pub mod bench;
pub mod cloth;
pub mod cloth_sweep;
pub mod distmap;
pub mod distmap_bake;
pub mod distmap_render;
pub mod edt;
pub mod info;
pub mod npy;
pub mod reduce;
pub mod scan;
pub mod stencil;

/// Rounds of a fuzz test, scaled by `HARDENING_SCALE` (default 1) for long runs by hand.
#[cfg(test)]
pub(crate) fn fuzz_scale(n: usize) -> usize {
    std::env::var("HARDENING_SCALE")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .map_or(n, |k| n.saturating_mul(k.max(1)))
}

/// Errors the CLI reports: the library's, or its own about files and arguments.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error>>;
