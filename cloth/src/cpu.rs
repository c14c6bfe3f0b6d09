//! The CPU twin: the solver the GPU one mirrors, pass for pass (see the crate docs for the
//! order). It is the specification and the oracle of the GPU solver's tests, so it stays plain.

pub mod kernels;

use crate::error::{Error, Result};
use crate::metrics::{FrameMetrics, measure};
use crate::model::{Cloth, SubstepInputs, Wind, flags};
use crate::scene::{Scene, SolverMethod};
use crate::selfcol::{self, Broadphase, SelfParams};
use crate::topology::Links;

/// Steps a [`Cloth`] on the CPU.
#[derive(Clone, Debug)]
pub struct CpuSolver {
    cloth: Cloth,
    frame: u64,
    /// Second ping-pong position buffer.
    pos_b: Vec<[f32; 4]>,
    alive_b: Vec<u32>,
    /// The particles and their constraints, remade whenever `alive` changes.
    links: Links,
    /// Jacobi mass-splitting counts, remade each substep.
    split: Vec<f32>,
    cell_force: Vec<[f32; 4]>,
    initial_constraints: u64,
    calm_frames: u32,
    sleeping: bool,
    skipped: u64,
    wake_requested: bool,
    last: FrameMetrics,
    /// Self-collision: its settings and the grid.
    selfcol: Option<(SelfParams, Option<Broadphase>)>,
}

/// State saved at the start of a frame, restored if the frame goes non-finite.
struct Backup {
    pos: Vec<[f32; 4]>,
    prev: Vec<[f32; 4]>,
    rest: Vec<[f32; 4]>,
    alive: Vec<u32>,
}

impl CpuSolver {
    /// Validate the scene and build the cloth.
    pub fn new(scene: &Scene) -> Result<CpuSolver> {
        Self::from_cloth(Cloth::build(scene)?)
    }

    /// Step an already built (possibly edited) cloth, e.g. one also uploaded to the GPU. Fails
    /// when its buffers do not have the lengths the grid needs.
    pub fn from_cloth(mut cloth: Cloth) -> Result<CpuSolver> {
        cloth.check_buffers()?;
        let links = cloth.links();
        if cloth.splits() && (0..cloth.len()).any(|i| links.used(i) && cloth.rest[i][3] <= 0.0) {
            // An edited mask splits nodes the buffers hold as one particle: its new particles
            // start as copies of their node, as after a tear.
            let whole = Links::whole(cloth.width as usize, cloth.height as usize);
            let c = &mut cloth;
            kernels::split(&whole, &mut c.alive, &mut c.pos, &mut c.prev, &mut c.rest);
        }
        let n = cloth.len();
        let (w, h) = (cloth.width as usize, cloth.height as usize);
        let cells = if cloth.flags() & flags::WIND != 0 && w >= 2 && h >= 2 {
            (w - 1) * (h - 1) * 4
        } else {
            0
        };
        let initial_constraints = cloth.alive_count().iter().sum();
        let h_sub = cloth.substep_len();
        let colliders = cloth.colliders_at(0.0, h_sub);
        let mut last = measure(&cloth, &cloth.links(), &colliders, h_sub);
        last.set_check(selfcol::check_cloth(&cloth));
        Ok(CpuSolver {
            selfcol: SelfParams::of(&cloth).map(|sp| (sp, None)),
            pos_b: cloth.pos.clone(),
            alive_b: vec![0; cloth.alive.len()],
            links: cloth.links(),
            split: vec![1.0; n],
            cell_force: vec![[0.0; 4]; cells],
            cloth,
            frame: 0,
            initial_constraints,
            calm_frames: 0,
            sleeping: false,
            skipped: 0,
            wake_requested: false,
            last,
        })
    }

    /// Continue a run from `cloth`'s state at the end of frame `frame` (awake), e.g. a GPU
    /// solver's state read back, to step one frame of it on the CPU.
    pub fn resume(cloth: Cloth, frame: u64) -> Result<CpuSolver> {
        let mut s = Self::from_cloth(cloth)?;
        s.frame = frame;
        Ok(s)
    }

    pub fn cloth(&self) -> &Cloth {
        &self.cloth
    }

    /// Frames completed (stepped or slept through).
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Simulation time, s (`frame * dt`, so it does not drift).
    pub fn time(&self) -> f64 {
        self.frame as f64 * self.cloth.scene().solver.dt
    }

    pub fn is_sleeping(&self) -> bool {
        self.sleeping
    }

    /// Frames skipped while sleeping, in total.
    pub fn skipped_frames(&self) -> u64 {
        self.skipped
    }

    /// Metrics of the last frame (of the initial state before the first).
    pub fn last_metrics(&self) -> &FrameMetrics {
        &self.last
    }

    /// Positions of the particles in use in world space (local + origin, in f64).
    pub fn positions_world(&self) -> Vec<[f64; 3]> {
        self.cloth.positions_world()
    }

    /// Wake the solver if it sleeps (something outside the scene changed).
    pub fn wake(&mut self) {
        self.wake_requested = true;
    }

    /// Change the mean wind (m/s) from now on; adds wind with default coefficients when the scene
    /// had none. Wakes the solver.
    pub fn set_wind(&mut self, velocity: [f32; 3]) -> Result<()> {
        if velocity.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "wind velocity {velocity:?} is not finite"
            )));
        }
        if self.cloth.sheet_rows != self.cloth.height {
            return Err(Error::InvalidArgument(
                "wind does not work with several sheets yet (the wind pass would blow on the \
                 cells between them)"
                    .into(),
            ));
        }
        match &mut self.cloth.wind {
            Some(w) => w.velocity = velocity,
            None => {
                self.cloth.wind = Some(Wind {
                    velocity,
                    drag: 0.6,
                    lift: 0.3,
                    turbulence: None,
                });
                self.cloth.flags |= flags::WIND;
                let (w, h) = (self.cloth.width as usize, self.cloth.height as usize);
                if w >= 2 && h >= 2 {
                    self.cell_force = vec![[0.0; 4]; (w - 1) * (h - 1) * 4];
                }
            }
        }
        self.wake();
        Ok(())
    }

    /// Advance one frame (`substeps` substeps), or skip it while sleeping. On a non-finite state
    /// the frame is undone and an error names it; the solver keeps the last good state.
    pub fn step_frame(&mut self) -> Result<FrameMetrics> {
        let dt = self.cloth.scene().solver.dt;
        let t0 = self.time();
        let t1 = t0 + dt;
        let sleep = self.cloth.scene().sleep.clone();
        let scripted = self.cloth.scripted_activity(t0, t1);

        if self.sleeping {
            if self.wake_requested || scripted {
                self.sleeping = false;
                self.calm_frames = 0;
            } else {
                self.frame += 1;
                self.skipped += 1;
                self.last.frame = self.frame;
                self.last.time = self.time();
                self.last.sleeping = true;
                return Ok(self.last.clone());
            }
        }
        self.wake_requested = false;

        let backup = Backup {
            pos: self.cloth.pos.clone(),
            prev: self.cloth.prev.clone(),
            rest: self.cloth.rest.clone(),
            alive: self.cloth.alive.clone(),
        };
        for s in 0..self.cloth.scene().solver.substeps {
            let inputs = self.cloth.substep_inputs(t0, s);
            self.substep(&inputs, s);
        }

        let h = self.cloth.substep_len();
        let colliders = self.cloth.colliders_at(t1, h);
        let mut m = measure(&self.cloth, &self.links, &colliders, h);
        m.set_check(selfcol::check_cloth(&self.cloth));
        let frame = self.frame + 1;
        m.frame = frame;
        m.time = t1;
        m.broken = self
            .initial_constraints
            .saturating_sub(self.cloth.alive_count().iter().sum());
        if m.nan_count > 0 {
            self.cloth.pos = backup.pos;
            self.cloth.prev = backup.prev;
            self.cloth.rest = backup.rest;
            self.cloth.alive = backup.alive;
            self.links = self.cloth.links();
            return Err(Error::NonFinite {
                frame,
                time: t1,
                count: m.nan_count,
                cause: likely_cause(self.cloth.scene()),
            });
        }
        self.frame = frame;

        if let Some(sl) = sleep {
            if m.max_speed < sl.speed && !scripted {
                self.calm_frames = self.calm_frames.saturating_add(1);
            } else {
                self.calm_frames = 0;
            }
            if self.calm_frames >= sl.frames {
                self.sleeping = true;
            }
        }
        self.last = m.clone();
        Ok(m)
    }

    /// One substep, in the documented pass order. (Not public: the frame loop owns the time;
    /// compare single substeps with the GPU by running a scene with `substeps = 1`.)
    fn substep(&mut self, inp: &SubstepInputs, sub: u32) {
        let p = &inp.params;
        let c = &mut self.cloth;
        let links = &self.links;
        if p.flags & flags::WIND != 0 && !self.cell_force.is_empty() {
            kernels::wind_cells(p, &c.pos, &c.prev, links, &mut self.cell_force);
        }
        let cell_force: &[[f32; 4]] = if p.flags & flags::WIND != 0 {
            &self.cell_force
        } else {
            &[]
        };
        kernels::integrate(
            p,
            links,
            &inp.pin_offsets,
            &c.rest,
            &c.pin_group,
            cell_force,
            &mut c.pos,
            &mut c.prev,
        );
        c.lambda.fill(0.0);
        let iterations = c.scene.solver.iterations;
        match c.scene.solver.method {
            SolverMethod::Jacobi => {
                kernels::split_counts(p, links, &mut self.split);
                for _ in 0..iterations {
                    kernels::jacobi(
                        p,
                        links,
                        &self.split,
                        &c.pos,
                        &mut self.pos_b,
                        &mut c.lambda,
                    );
                    std::mem::swap(&mut c.pos, &mut self.pos_b);
                }
            }
            SolverMethod::Colored => {
                for _ in 0..iterations {
                    for b in 0..kernels::BATCHES.len() {
                        kernels::colored_batch(p, b, links, &c.pos, &mut self.pos_b, &mut c.lambda);
                        std::mem::swap(&mut c.pos, &mut self.pos_b);
                    }
                }
            }
        }
        if p.flags & flags::STRETCH_LIMIT != 0 {
            kernels::stretch_clamp(p, links, &c.pos, &mut self.pos_b);
            std::mem::swap(&mut c.pos, &mut self.pos_b);
        }
        if p.flags & (flags::TETHERS | flags::COLLIDERS) != 0 {
            kernels::tethers_and_collisions(
                p,
                &inp.colliders,
                &c.volume_data,
                &c.tether_anchor,
                &c.tether_length,
                &c.prev,
                &c.pos,
                &mut self.pos_b,
            );
            std::mem::swap(&mut c.pos, &mut self.pos_b);
        }
        if let Some((sp, bp)) = &mut self.selfcol {
            selfcol::clamp_steps(sp, &c.prev, &mut c.pos);
            // Rebuilt at the substeps of a frame that are multiples of `rebuild`, as the GPU
            // solver's frame plan does.
            if bp.is_none() || sub % sp.rebuild == 0 {
                *bp = Some(Broadphase::build(sp, &c.prev));
            }
            let grid = bp.as_ref().expect("built above");
            for it in 0..sp.iterations {
                let last = it + 1 == sp.iterations;
                selfcol::collide(sp, grid, &c.rest, &c.prev, &c.pos, &mut self.pos_b, last);
                std::mem::swap(&mut c.pos, &mut self.pos_b);
            }
        }
        if p.flags & flags::TEARING != 0 {
            kernels::tear_mark(p, links, &c.pos, &c.alive, &mut self.alive_b);
            kernels::tear_apply(p, &self.alive_b, &mut c.alive);
            if self
                .alive_b
                .iter()
                .zip(&c.alive)
                .any(|(m, a)| m & 0xFFF != *a)
            {
                self.links = if c.splits() {
                    kernels::split(links, &mut c.alive, &mut c.pos, &mut c.prev, &mut c.rest)
                } else {
                    c.links()
                };
            }
        }
    }
}

/// A best guess at why a run blew up, from the scene's numbers.
pub(crate) fn likely_cause(scene: &Scene) -> String {
    let s = &scene.solver;
    let h = s.dt / s.substeps as f64;
    let mut causes = Vec::new();
    if h > 1.0 / 120.0 {
        causes.push(format!(
            "substep dt = dt / substeps = {h:.5} s is large: raise solver.substeps or lower solver.dt"
        ));
    }
    let g = scene.physics.gravity;
    let gmag = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    if gmag > 1e3 {
        causes.push(format!(
            "gravity {gmag:.3e} m/s^2 is extreme for dt = {:.5} s",
            s.dt
        ));
    }
    if let Some(w) = &scene.wind {
        let n = (scene.cloth.width * scene.cloth.height) as f64;
        let [sx, sy] = scene.cloth.spacing_xy();
        let area = sx as f64 * sy as f64;
        let m = scene.cloth.mass as f64 / n;
        let v = w
            .velocity
            .iter()
            .map(|x| (*x as f64).powi(2))
            .sum::<f64>()
            .sqrt()
            + w.turbulence.as_ref().map_or(0.0, |t| t.amplitude as f64);
        // Explicit drag is unstable once the drag impulse per substep exceeds the momentum.
        if (w.drag.max(w.lift) as f64) * area * v * h / m > 1.0 {
            causes.push(
                "wind drag/lift too strong for the particle mass at this substep: lower \
                 wind.drag / wind.lift, raise cloth.mass or solver.substeps"
                    .into(),
            );
        }
    }
    if s.method == SolverMethod::Jacobi && s.omega > 1.8 {
        causes.push(format!(
            "solver.omega = {} is close to 2: over-relaxation may diverge",
            s.omega
        ));
    }
    let cs = &scene.constraints;
    if [&cs.structural, &cs.shear, &cs.bending]
        .iter()
        .any(|t| t.compliance.is_none() && t.stiffness >= 0.99)
        && causes.is_empty()
    {
        causes.push(
            "stiffness near 1 with this dt: lower the stiffness, set an XPBD compliance, or raise \
             solver.substeps"
                .into(),
        );
    }
    if causes.is_empty() {
        causes
            .push("time step too large for the stiffness/compliance: raise solver.substeps".into());
    }
    causes.join("; ")
}
