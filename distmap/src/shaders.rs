//! The crate's WGSL files, registered in one place.

use gpgpu_core::ShaderLib;

/// The `distmap/…` namespace.
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "distmap",
    files: &[
        ("voxelize.wgsl", include_str!("wgsl/voxelize.wgsl")),
        ("finish.wgsl", include_str!("wgsl/finish.wgsl")),
        ("render.wgsl", include_str!("render/wgsl/render.wgsl")),
        ("sdf/common.wgsl", include_str!("sdf/wgsl/common.wgsl")),
        ("sdf/rows.wgsl", include_str!("sdf/wgsl/rows.wgsl")),
        ("sdf/splat.wgsl", include_str!("sdf/wgsl/splat.wgsl")),
        ("sdf/seeds.wgsl", include_str!("sdf/wgsl/seeds.wgsl")),
        ("sdf/finish.wgsl", include_str!("sdf/wgsl/finish.wgsl")),
        ("sdf/winding.wgsl", include_str!("sdf/wgsl/winding.wgsl")),
    ],
    deps: &[&gpgpu_core::SHADERS],
};
