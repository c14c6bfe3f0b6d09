//! What a runner needs from a solver, so the CPU twin and the GPU solver are interchangeable.

use crate::error::Result;
use crate::metrics::FrameMetrics;
use crate::model::Cloth;

/// A cloth solver, CPU or GPU.
pub trait Solver {
    /// Where it runs: "CPU (n threads)" or the GPU adapter's name.
    fn device(&self) -> String;
    /// Advances `n` frames, pushing each finished frame's metrics onto `out`. The GPU solver
    /// records all `n` frames into one submit, so there is no per-frame stall. On a non-finite
    /// state the error names the frame, `out` holds the good frames before it, and the solver
    /// keeps the last good state.
    fn step_frames(&mut self, n: u32, out: &mut Vec<FrameMetrics>) -> Result<()>;
    /// The current state on the host (the GPU solver reads it back first).
    fn sync(&mut self) -> Result<&Cloth>;
    /// Frames completed (stepped or slept through).
    fn frame(&self) -> u64;
    /// Simulation time, s.
    fn time(&self) -> f64;
    /// Whether stepping is paused because the cloth came to rest.
    fn is_sleeping(&self) -> bool;
    /// Frames skipped while sleeping, in total.
    fn skipped_frames(&self) -> u64;
    /// Wakes the solver (something outside the scene changed).
    fn wake(&mut self);
    /// Changes the mean wind from now on (wakes the solver).
    fn set_wind(&mut self, velocity: [f32; 3]) -> Result<()>;
}

impl Solver for crate::CpuSolver {
    fn device(&self) -> String {
        format!("CPU ({} threads)", rayon::current_num_threads())
    }
    fn step_frames(&mut self, n: u32, out: &mut Vec<FrameMetrics>) -> Result<()> {
        for _ in 0..n {
            out.push(self.step_frame()?);
        }
        Ok(())
    }
    fn sync(&mut self) -> Result<&Cloth> {
        Ok(self.cloth())
    }
    fn frame(&self) -> u64 {
        crate::CpuSolver::frame(self)
    }
    fn time(&self) -> f64 {
        crate::CpuSolver::time(self)
    }
    fn is_sleeping(&self) -> bool {
        crate::CpuSolver::is_sleeping(self)
    }
    fn skipped_frames(&self) -> u64 {
        crate::CpuSolver::skipped_frames(self)
    }
    fn wake(&mut self) {
        crate::CpuSolver::wake(self)
    }
    fn set_wind(&mut self, velocity: [f32; 3]) -> Result<()> {
        crate::CpuSolver::set_wind(self, velocity)
    }
}
