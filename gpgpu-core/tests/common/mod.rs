//! What the stream layer's integration tests share.

use std::sync::OnceLock;

use gpgpu_core::Gpu;

/// One Gpu for all tests of a test binary.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new() {
        Ok(g) => g,
        Err(e) => panic!("these tests need a GPU adapter: {e}"),
    })
}
