//! The mesh cloth's CPU twin: [`super::passes`] in the GPU solver's order, plus what a frame
//! ends with (metrics, the non-finite check).

use super::metrics::{MeshFrameMetrics, measure};
use super::model::MeshCloth;
use super::passes;
use super::scene::MeshScene;
use crate::error::{Error, Result};
use crate::scene::SolverMethod;

/// What a runner needs from a mesh cloth solver, CPU or GPU.
pub trait MeshSolver {
    /// Where it runs.
    fn device(&self) -> String;
    /// Advances one frame. On a non-finite state the error names the frame and the solver
    /// keeps the state at its start.
    fn step_frame(&mut self) -> Result<MeshFrameMetrics>;
    /// The current state on the host.
    fn sync(&mut self) -> Result<&MeshCloth>;
    /// Frames completed.
    fn frame(&self) -> u64;
    /// Simulation time, s.
    fn time(&self) -> f64 {
        self.frame() as f64 * self.scene().solver.dt
    }
    /// The scene it runs.
    fn scene(&self) -> &MeshScene;
    /// The GPU time of the last frame, where it ran on a GPU with timestamps.
    fn gpu_time(&self) -> Option<std::time::Duration> {
        None
    }
}

/// The CPU twin.
pub struct MeshCpuSolver {
    cloth: MeshCloth,
    frame: u64,
    lambda_e: Vec<f32>,
    lambda_b: Vec<f32>,
    scratch: Vec<[f32; 4]>,
}

impl MeshCpuSolver {
    /// Builds the scene's cloth and a solver for it.
    pub fn new(scene: &MeshScene) -> Result<MeshCpuSolver> {
        Ok(MeshCpuSolver::from_cloth(MeshCloth::build(scene)?))
    }

    /// A solver for a built cloth.
    pub fn from_cloth(cloth: MeshCloth) -> MeshCpuSolver {
        let c = &cloth.constraints;
        MeshCpuSolver {
            lambda_e: vec![0.0; c.edge_adj.len().max(c.edges.len())],
            lambda_b: vec![0.0; c.bend_adj.len().max(c.bends.len())],
            scratch: cloth.pos.clone(),
            cloth,
            frame: 0,
        }
    }

    /// The state.
    pub fn cloth(&self) -> &MeshCloth {
        &self.cloth
    }

    /// One substep, `s` of the frame starting at `t_frame`.
    fn substep(&mut self, t_frame: f64, s: u32) {
        let inp = self.cloth.substep_inputs(t_frame, s);
        let p = &inp.params;
        let cl = &mut self.cloth;
        passes::integrate(
            p,
            &inp.pin_offsets,
            &cl.rest,
            &cl.pin_group,
            &mut cl.pos,
            &mut cl.prev,
        );
        // The GPU passes treat the first iteration's lambdas as 0 instead.
        self.lambda_e.fill(0.0);
        self.lambda_b.fill(0.0);
        let c = &cl.constraints;
        for _ in 0..cl.scene.solver.iterations {
            match cl.scene.solver.method {
                SolverMethod::Colored => {
                    for &r in &c.edge_colours {
                        passes::stretch_colour(p, &c.edges, r, &mut cl.pos, &mut self.lambda_e);
                    }
                    for &r in &c.bend_colours {
                        passes::bend_colour(p, &c.bends, r, &mut cl.pos, &mut self.lambda_b);
                    }
                }
                SolverMethod::Jacobi => {
                    passes::jacobi(
                        p,
                        c,
                        &cl.pos,
                        &mut self.scratch,
                        &mut self.lambda_e,
                        &mut self.lambda_b,
                    );
                    std::mem::swap(&mut cl.pos, &mut self.scratch);
                }
            }
        }
        if !inp.colliders.is_empty() {
            passes::collide(p, &inp.colliders, &cl.prev, &mut cl.pos);
        }
    }
}

/// Fails with the non-finite count where a state holds NaN or infinity.
pub(crate) fn check_finite(cloth: &MeshCloth, frame: u64, time: f64) -> Result<()> {
    let count = cloth
        .pos
        .iter()
        .chain(&cloth.prev)
        .flat_map(|p| p.iter())
        .filter(|v| !v.is_finite())
        .count() as u64;
    if count == 0 {
        return Ok(());
    }
    Err(Error::NonFinite {
        frame,
        time,
        count,
        cause: "a material too stiff for the substep (raise solver.substeps, or lower \
                material.stretch_stiffness or bending_stiffness), or a collider placed inside \
                the cloth"
            .into(),
    })
}

impl MeshSolver for MeshCpuSolver {
    fn device(&self) -> String {
        "CPU (one thread)".into()
    }

    fn step_frame(&mut self) -> Result<MeshFrameMetrics> {
        let (pos, prev) = (self.cloth.pos.clone(), self.cloth.prev.clone());
        let t = self.time();
        for s in 0..self.cloth.scene.solver.substeps {
            self.substep(t, s);
        }
        let time = t + self.cloth.scene.solver.dt;
        if let Err(e) = check_finite(&self.cloth, self.frame + 1, time) {
            self.cloth.pos = pos;
            self.cloth.prev = prev;
            return Err(e);
        }
        self.frame += 1;
        Ok(measure(&self.cloth, self.frame, time))
    }

    fn sync(&mut self) -> Result<&MeshCloth> {
        Ok(&self.cloth)
    }

    fn frame(&self) -> u64 {
        self.frame
    }

    fn scene(&self) -> &MeshScene {
        &self.cloth.scene
    }
}
