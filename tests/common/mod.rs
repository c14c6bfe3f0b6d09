//! Shared test helpers: one Gpu per test binary (opening a device is the slow part).

#![allow(dead_code)]

pub mod cli;

use std::sync::OnceLock;

use gpgpu::core::Gpu;

/// The Gpu the rules pick (lavapipe in CI; llvmpipe with WGPU_BACKEND=gl).
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new() {
        Ok(g) => g,
        Err(e) => panic!("tests need a GPU adapter: {e}"),
    })
}

/// Prints why a test skips part of itself (the GL backend lacks some features).
pub fn skip(what: &str) {
    eprintln!("SKIPPED on {}: {what}", gpu().info().backend);
}
