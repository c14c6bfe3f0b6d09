//! The raster crate's WGSL, registered once as the `raster` shader library.

use gpgpu_core::ShaderLib;

/// The shadow-map pass.
pub(crate) const DEPTH: &str = include_str!("wgsl/depth.wgsl");
/// The camera passes: G-buffer and shaded image.
pub(crate) const SCENE: &str = include_str!("wgsl/scene.wgsl");
/// The visibility kernel (techniques and reference maps, from the G-buffer).
pub(crate) const VISIBILITY: &str = include_str!("wgsl/visibility.wgsl");

/// Every WGSL file of the renderer, included as `raster/<file>`: the passes (`depth.wgsl`,
/// `scene.wgsl`, `visibility.wgsl`) and what they include (`types.wgsl` the frame's uniform,
/// `shadow.wgsl` the shadow lookups every technique is made of).
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "raster",
    files: &[
        ("types.wgsl", include_str!("wgsl/types.wgsl")),
        ("shadow.wgsl", include_str!("wgsl/shadow.wgsl")),
        ("depth.wgsl", DEPTH),
        ("scene.wgsl", SCENE),
        ("visibility.wgsl", VISIBILITY),
    ],
    deps: &[],
};
