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
pub mod reduce;
pub mod scan;
pub mod stencil;
mod tuning;

#[cfg(test)]
mod testutil;

pub use element::{ElemKind, Element};

use gpgpu_core::Gpu;

/// The WGSL files kernels pull in with `#include`, by name.
const INCLUDES: &[(&str, &str)] = &[
    (
        "kernels/stencil/common.wgsl",
        include_str!("wgsl/stencil/common.wgsl"),
    ),
    ("kernels/reduce.wgsl", include_str!("wgsl/reduce.wgsl")),
    (
        "kernels/reduce/acc_fsum.wgsl",
        include_str!("wgsl/reduce/acc_fsum.wgsl"),
    ),
    (
        "kernels/reduce/acc_dfsum.wgsl",
        include_str!("wgsl/reduce/acc_dfsum.wgsl"),
    ),
    (
        "kernels/reduce/acc_key.wgsl",
        include_str!("wgsl/reduce/acc_key.wgsl"),
    ),
    (
        "kernels/reduce/acc_argkey.wgsl",
        include_str!("wgsl/reduce/acc_argkey.wgsl"),
    ),
    (
        "kernels/reduce/acc_isum.wgsl",
        include_str!("wgsl/reduce/acc_isum.wgsl"),
    ),
    (
        "kernels/reduce/keys.wgsl",
        include_str!("wgsl/reduce/keys.wgsl"),
    ),
    (
        "kernels/reduce/wg_tree.wgsl",
        include_str!("wgsl/reduce/wg_tree.wgsl"),
    ),
    (
        "kernels/reduce/wg_subgroup.wgsl",
        include_str!("wgsl/reduce/wg_subgroup.wgsl"),
    ),
    ("kernels/scan.wgsl", include_str!("wgsl/scan.wgsl")),
    (
        "kernels/scan/wg_tree.wgsl",
        include_str!("wgsl/scan/wg_tree.wgsl"),
    ),
    (
        "kernels/scan/wg_subgroup.wgsl",
        include_str!("wgsl/scan/wg_subgroup.wgsl"),
    ),
];

/// Makes the kernels' WGSL files known to `gpu` (idempotent).
pub(crate) fn register_includes(gpu: &Gpu) {
    for (name, src) in INCLUDES {
        gpu.register_include(name, src);
    }
}
