//! Test fixtures for every crate of the workspace (the `testing` feature): one [`Gpu`] shared by
//! all tests of a test binary, since opening a device is the slow part of a GPU test.
//!
//! A machine with no adapter fails the tests that ask for one, with a message that names the
//! software GPU to install: a test that cannot run its GPU half must not pass.

use std::sync::OnceLock;

use crate::Gpu;

/// The Gpu all tests of this binary share: the adapter the layer picks (lavapipe in CI, llvmpipe
/// under `WGPU_BACKEND=gl`), honouring `GPGPU_ADAPTER` and `WGPU_BACKEND`.
///
/// # Panics
///
/// When no adapter opens, with the layer's error and the command that installs a software GPU.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(new_gpu)
}

/// A Gpu of its own, for a test that must not share one: it destroys its device, or counts
/// what its kernel cache holds while other tests fill the shared one.
///
/// # Panics
///
/// As [`gpu`].
pub fn new_gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| {
        panic!(
            "this test needs a GPU adapter and none opened: {e}\n\
             On a machine without a GPU, install the lavapipe software GPU \
             (Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers libvulkan1`)"
        )
    })
}
