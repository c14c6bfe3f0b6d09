//! Shared test helpers: one Gpu per test binary (opening a device is the slow part).

// Every test binary that declares `mod common` compiles all of it and uses only some helpers.
#![allow(dead_code)]

pub mod cli;

use std::io::Write;

pub use gpgpu_core::testing::gpu;

/// Prints why a test skips part of itself (the GL backend lacks some features), to stderr
/// itself: the harness captures eprintln! and shows it only for failures, and a skip must be
/// seen.
pub fn skip(what: &str) {
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED on {}: {what}",
        gpu().info().backend
    );
}
