//! The cloth crate's WGSL, registered once as the `cloth` shader library.

use gpgpu_core::ShaderLib;

/// The substep passes, one entry point each.
pub(super) const STEP: &str = include_str!("wgsl/step.wgsl");
/// Once per frame: the state saved, the metrics reduced.
pub(super) const FRAME: &str = include_str!("wgsl/frame.wgsl");
/// Self-collision's passes.
pub(super) const SELFCOL: &str = include_str!("wgsl/selfcol.wgsl");
/// The mesh cloth's substep passes ([`crate::mesh`]).
pub(crate) const MESH: &str = include_str!("../mesh/wgsl/mesh.wgsl");
/// Start of a frame: whether it runs, and every pass's indirect arguments.
pub(super) const GATE: &str = include_str!("wgsl/gate.wgsl");

/// Every WGSL file of the cloth solver, included as `cloth/<file>`: the kernels' own modules
/// (`step.wgsl`, `frame.wgsl`, `gate.wgsl`) and what they include (`types.wgsl` the structs and
/// helpers shared with the CPU twin, `inputs.wgsl` the per-substep bindings, `control.wgsl` the
/// frame control the gate and the metrics share), and the mesh cloth's `mesh.wgsl`.
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "cloth",
    files: &[
        ("types.wgsl", include_str!("wgsl/types.wgsl")),
        ("inputs.wgsl", include_str!("wgsl/inputs.wgsl")),
        ("collide.wgsl", include_str!("wgsl/collide.wgsl")),
        ("control.wgsl", include_str!("wgsl/control.wgsl")),
        ("step.wgsl", STEP),
        ("frame.wgsl", FRAME),
        ("gate.wgsl", GATE),
        ("selfcol.wgsl", SELFCOL),
        ("mesh.wgsl", MESH),
    ],
    deps: &[&gpgpu_core::SHADERS, &::kernels::SHADERS],
};
