//! gpgpu: a small stream-computing layer on wgpu compute, GPU primitives with CPU twins, and
//! applications written as kernels on top (cloth). This crate is the command-line tool; the
//! pieces are re-exported here for tests, benches and examples.

pub mod bench;
pub mod cloth_raster;
pub mod plot;
pub mod sizes;

pub use cloth;
pub use distmap;
pub use gpgpu_core as core;
pub use kernels;
