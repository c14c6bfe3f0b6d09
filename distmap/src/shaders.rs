//! The crate's WGSL files, registered in one place.

use gpgpu_core::ShaderLib;

/// The `distmap/…` namespace.
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "distmap",
    files: &[
        ("voxelize.wgsl", include_str!("wgsl/voxelize.wgsl")),
        ("finish.wgsl", include_str!("wgsl/finish.wgsl")),
        ("render.wgsl", include_str!("render/wgsl/render.wgsl")),
    ],
    deps: &[&gpgpu_core::SHADERS],
};
