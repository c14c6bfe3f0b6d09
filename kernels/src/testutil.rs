//! Shared test fixtures: one Gpu for every test of the crate, seeded randomness.

use std::sync::OnceLock;

use gpgpu_core::Gpu;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The Gpu all tests share (the adapter the layer picks; lavapipe in CI).
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new() {
        Ok(g) => g,
        Err(e) => panic!("the kernels' tests need a GPU adapter: {e}"),
    })
}

/// A seeded generator, so that failures reproduce.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}
