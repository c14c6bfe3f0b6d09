//! Shared test helpers: one Gpu per test binary (opening a device is the slow part).

#![allow(dead_code)]

pub mod cli;

pub use gpgpu_core::testing::gpu;

/// Prints why a test skips part of itself (the GL backend lacks some features).
pub fn skip(what: &str) {
    eprintln!("SKIPPED on {}: {what}", gpu().info().backend);
}
