//! The mesh cloth's GPU solver against its CPU twin, on whatever adapter is present (lavapipe
//! in CI, llvmpipe with WGPU_BACKEND=gl): both solvers, pins, colliders, an irregular mesh.

use cloth::mesh::{MeshCpuSolver, MeshGpuSolver, MeshScene, MeshSolver};
use gpgpu_core::testing::gpu;

/// The largest distance between the two solvers' particles after `frames` frames, and the
/// largest displacement from rest (so a comparison of two resting cloths cannot pass).
fn compare(s: &MeshScene, frames: u32) -> (f32, f32) {
    let mut c = MeshCpuSolver::new(s).unwrap();
    let mut g = MeshGpuSolver::new(gpu(), s).unwrap();
    let rest = c.cloth().pos.clone();
    for _ in 0..frames {
        let a = c.step_frame().unwrap();
        let b = g.step_frame().unwrap();
        assert_eq!(a.frame, b.frame);
    }
    let a = c.sync().unwrap().pos.clone();
    let b = g.sync().unwrap().pos.clone();
    let d = |p: &[f32; 4], q: &[f32; 4]| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f32::max);
    let diff = a.iter().zip(&b).map(|(p, q)| d(p, q)).fold(0.0, f32::max);
    let moved = a
        .iter()
        .zip(&rest)
        .map(|(p, q)| d(p, q))
        .fold(0.0, f32::max);
    // The inverse masses (w) agree exactly: the same particles are held.
    assert!(a.iter().zip(&b).all(|(p, q)| p[3] == q[3]));
    (diff, moved)
}

fn scene(method: &str, extra: &str) -> MeshScene {
    MeshScene::from_toml_named(
        &format!(
            r#"
            [cloth]
            builtin = {{ shape = "square", size = 0.5, resolution = 11, grading = 4.0, seed = 2 }}
            rotate = [-90, 0, 0]
            translate = [-0.25, 0.5, 0.25]
            [material]
            stretch_stiffness = 800.0
            bending_stiffness = 1e-5
            [solver]
            method = "{method}"
            substeps = 6
            iterations = 2
            {extra}
            "#
        ),
        "<test>",
        None,
    )
    .unwrap()
}

/// Tolerance: 1e-4 m after 20 frames (0.02% of the 0.5 m sheet). Both solvers run the same
/// f32 operations in the same order per constraint; what differs is the GPU's fused
/// multiply-adds, square roots and atan2, rounding-level per step (about 1e-7 m after one
/// frame), which the cloth's motion amplifies.
const TOL: f32 = 1e-4;
/// With contact and friction, 5e-4 m: a particle one rounding either side of the collision
/// thickness is pushed out, or not, and friction grips it, or not.
const TOL_CONTACT: f32 = 5e-4;

#[test]
fn gpu_matches_cpu_on_a_pinned_irregular_sheet() {
    for method in ["colored", "jacobi"] {
        let s = scene(
            method,
            r#"
            [[pins]]
            box = { min = [-1, -1, 0.249], max = [1, 1, 0.251] }
            path = [{ t = 0.0, offset = [0, 0, 0] }, { t = 0.3, offset = [0, 0.05, 0] }]
            "#,
        );
        let (diff, moved) = compare(&s, 20);
        assert!(moved > 0.05, "{method}: moved {moved}");
        assert!(diff < TOL, "{method}: GPU and CPU differ by {diff} m");
    }
}

#[test]
fn gpu_matches_cpu_with_colliders() {
    for method in ["colored", "jacobi"] {
        let s = scene(
            method,
            r#"
            [[colliders]]
            shape = "sphere"
            center = [0, 0.3, 0]
            radius = 0.15
            friction = 0.4
            [[colliders]]
            shape = "box"
            center = [0, 0.05, 0]
            half_extents = [1, 0.05, 1]
            "#,
        );
        let (diff, moved) = compare(&s, 20);
        assert!(moved > 0.1, "{method}: moved {moved}");
        assert!(
            diff < TOL_CONTACT,
            "{method}: GPU and CPU differ by {diff} m"
        );
    }
}
