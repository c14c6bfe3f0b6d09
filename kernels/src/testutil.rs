//! Shared test fixtures: the workspace's one Gpu per test binary, seeded randomness.

use rand::SeedableRng;
use rand::rngs::StdRng;

pub use gpgpu_core::testing::gpu;

/// A seeded generator, so that failures reproduce.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}
