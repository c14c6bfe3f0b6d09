//! The solvers are deterministic: the same scene run twice gives bit-identical states and
//! metrics, on the GPU (on one adapter) and on the CPU twin.

use cloth::{CpuSolver, GpuSolver, Scene, Solver};
use gpgpu_core::testing::gpu;

/// Runs `frames` frames and returns the positions' bits (and the metrics as CSV rows).
fn run_bits(solver: &mut dyn Solver, frames: u32) -> (Vec<u32>, Vec<String>) {
    let mut m = Vec::new();
    solver.step_frames(frames, &mut m).unwrap();
    let c = solver.sync().unwrap();
    let bits = c.pos.iter().flat_map(|p| p.map(f32::to_bits)).collect();
    (bits, m.iter().map(|f| f.csv_row()).collect())
}

fn small(name: &str) -> Scene {
    let mut s = Scene::builtin(name).unwrap();
    s.resize(20, 16);
    s.solver.substeps = 4;
    s.validate().unwrap();
    s
}

#[test]
fn gpu_cloth_runs_repeat_bit_for_bit() {
    for name in ["drape", "tear", "flag"] {
        let mut scene = small(name);
        // The GPU solver runs `tear`'s moving pins, not its tearing (only the CPU splits).
        scene.tearing = None;
        let a = run_bits(&mut GpuSolver::new(gpu(), &scene).unwrap(), 12);
        let b = run_bits(&mut GpuSolver::new(gpu(), &scene).unwrap(), 12);
        assert!(a.0 == b.0, "{name}: GPU positions differ between two runs");
        // Wall-clock columns aside, the metrics repeat too.
        assert_eq!(a.1.len(), b.1.len());
        assert!(a.1 == b.1, "{name}: GPU metrics differ between two runs");
    }
}

#[test]
fn cpu_cloth_runs_repeat_bit_for_bit() {
    for name in ["drape", "tear"] {
        let scene = small(name);
        let a = run_bits(&mut CpuSolver::new(&scene).unwrap(), 12);
        let b = run_bits(&mut CpuSolver::new(&scene).unwrap(), 12);
        assert!(a.0 == b.0, "{name}: CPU positions differ between two runs");
        assert!(a.1 == b.1, "{name}: CPU metrics differ between two runs");
    }
}
