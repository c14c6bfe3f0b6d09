//! The crate's WGSL files, registered in one place: every kernel of the crate names this
//! library, and a user's kernel names it to include from it (`kernels/reduce/result.wgsl`, say).

use gpgpu_core::ShaderLib;

/// The `kernels/…` namespace.
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "kernels",
    files: &[
        (
            "reduce/reduce.wgsl",
            include_str!("reduce/wgsl/reduce.wgsl"),
        ),
        (
            "reduce/acc_fsum.wgsl",
            include_str!("reduce/wgsl/acc_fsum.wgsl"),
        ),
        (
            "reduce/acc_dfsum.wgsl",
            include_str!("reduce/wgsl/acc_dfsum.wgsl"),
        ),
        (
            "reduce/acc_key.wgsl",
            include_str!("reduce/wgsl/acc_key.wgsl"),
        ),
        (
            "reduce/acc_argkey.wgsl",
            include_str!("reduce/wgsl/acc_argkey.wgsl"),
        ),
        (
            "reduce/acc_isum.wgsl",
            include_str!("reduce/wgsl/acc_isum.wgsl"),
        ),
        ("reduce/keys.wgsl", include_str!("reduce/wgsl/keys.wgsl")),
        (
            "reduce/wg_tree.wgsl",
            include_str!("reduce/wgsl/wg_tree.wgsl"),
        ),
        (
            "reduce/wg_subgroup.wgsl",
            include_str!("reduce/wgsl/wg_subgroup.wgsl"),
        ),
        (
            "reduce/result.wgsl",
            include_str!("reduce/wgsl/result.wgsl"),
        ),
        ("scan/scan.wgsl", include_str!("scan/wgsl/scan.wgsl")),
        ("scan/wg_tree.wgsl", include_str!("scan/wgsl/wg_tree.wgsl")),
        (
            "scan/wg_subgroup.wgsl",
            include_str!("scan/wgsl/wg_subgroup.wgsl"),
        ),
        (
            "scan/elem_f32.wgsl",
            include_str!("scan/wgsl/elem_f32.wgsl"),
        ),
        (
            "scan/elem_i32.wgsl",
            include_str!("scan/wgsl/elem_i32.wgsl"),
        ),
        (
            "scan/elem_u32.wgsl",
            include_str!("scan/wgsl/elem_u32.wgsl"),
        ),
        ("scan/result.wgsl", include_str!("scan/wgsl/result.wgsl")),
        (
            "stencil/common.wgsl",
            include_str!("stencil/wgsl/common.wgsl"),
        ),
        (
            "stencil/stencil.wgsl",
            include_str!("stencil/wgsl/stencil.wgsl"),
        ),
        (
            "stencil/stencil4.wgsl",
            include_str!("stencil/wgsl/stencil4.wgsl"),
        ),
        (
            "histogram/histogram.wgsl",
            include_str!("histogram/wgsl/histogram.wgsl"),
        ),
        (
            "segmented/runs.wgsl",
            include_str!("segmented/wgsl/runs.wgsl"),
        ),
        (
            "segmented/reduce_by_key.wgsl",
            include_str!("segmented/wgsl/reduce_by_key.wgsl"),
        ),
        ("hash/grid.wgsl", include_str!("hash/wgsl/grid.wgsl")),
        (
            "hash/neighbors.wgsl",
            include_str!("hash/wgsl/neighbors.wgsl"),
        ),
        ("sort/keys.wgsl", include_str!("sort/wgsl/keys.wgsl")),
        ("sort/sort.wgsl", include_str!("sort/wgsl/sort.wgsl")),
        (
            "sort/rank_subgroup.wgsl",
            include_str!("sort/wgsl/rank_subgroup.wgsl"),
        ),
        (
            "sort/rank_tree.wgsl",
            include_str!("sort/wgsl/rank_tree.wgsl"),
        ),
        ("edt/common.wgsl", include_str!("edt/wgsl/common.wgsl")),
        (
            "edt/nearest1d.wgsl",
            include_str!("edt/wgsl/nearest1d.wgsl"),
        ),
        ("edt/envelope.wgsl", include_str!("edt/wgsl/envelope.wgsl")),
        (
            "edt/env_shared.wgsl",
            include_str!("edt/wgsl/env_shared.wgsl"),
        ),
        (
            "edt/env_global.wgsl",
            include_str!("edt/wgsl/env_global.wgsl"),
        ),
        ("edt/jfa.wgsl", include_str!("edt/wgsl/jfa.wgsl")),
        ("edt/jfa4.wgsl", include_str!("edt/wgsl/jfa4.wgsl")),
    ],
    deps: &[&gpgpu_core::SHADERS],
};
