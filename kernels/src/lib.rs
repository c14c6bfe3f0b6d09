//! # kernels: GPU primitives with CPU twins
//!
//! Each module is a kernel pair, `name.rs` beside `wgsl/name.wgsl`, with its CPU twin (the
//! kernel's specification and its tests' oracle):
//!
//! - [`reduce`]: sum, min, max, argmin, argmax, mean and sum of squares over f32, i32 and u32, with
//!   Fast and Accurate (compensated) f32 sums, inputs longer than one storage binding, and results
//!   that can stay on the GPU.
//! - [`scan`]: exclusive and inclusive prefix sums, and stream compaction with indirect-dispatch
//!   arguments written on the GPU.
//! - [`hash`]: a spatial hash grid (dense or hashed): points sorted by cell, each cell's range,
//!   and a WGSL include that visits the 27 cells around a point.
//! - [`histogram`]: u32 values into N bins and f32 values over a range in N equal bins, the
//!   values outside counted apart, with workgroup-privatised atomics.
//! - [`segmented`]: runs of equal keys: segment starts, unique, run-length encoding and
//!   reduce-by-key (sum, min, max).
//! - [`sort`]: stable radix sort of u32, i32 and f32 keys (alone, with u32 values, or as an
//!   argsort), ascending or descending, over any bit range; one sweep with decoupled look-back
//!   or reduce-then-scan, chosen by adapter.
//! - [`stencil`]: 2D 5-point stencil steps (heat diffusion, Jacobi) through a ping-pong pair, with
//!   clamp, wrap and fixed boundaries.
//! - [`edt`]: Euclidean distance transforms, 2D and 3D: exact (with the feature transform) and
//!   jump flooding on the GPU, CPU twins, and error reports of the approximate methods.
//! - [`bench`](mod@bench): the ops `gpgpu bench` times and their deterministic synthetic inputs.
//!
//! Every GPU entry point has a recording form (into a caller's [`gpgpu_core::Recorder`], so many
//! ops share one submit) and a blocking convenience form.

pub mod bench;
pub mod edt;
mod element;
pub mod hash;
pub mod histogram;
pub mod reduce;
pub mod scan;
pub mod segmented;
mod shaders;
pub mod sort;
pub mod stencil;
mod tuning;

#[cfg(test)]
mod testutil;

pub use element::{ElemKind, Element};
pub use shaders::SHADERS;
