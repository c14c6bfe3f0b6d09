//! Verlet cloth after Zeller (2005): a particle grid, position Verlet, distance constraints on a
//! fixed 12-neighbour stencil, collisions, pins and tearing. This crate holds the scene format,
//! the built state, the CPU twin solver, metrics and export; the GPU solver mirrors the CPU one
//! pass for pass and uploads [`Cloth`]'s buffers as they are. Any triangle mesh as cloth, in
//! physical units, is [`mesh`]'s (its own scene format, model, GPU solver and CPU
//! twin).
//!
//! ```no_run
//! let scene = cloth::Scene::builtin("drape")?;
//! let mut solver = cloth::CpuSolver::new(&scene)?;
//! for _ in 0..120 {
//!     let m = solver.step_frame()?;
//!     println!("{} {:.3}", m.frame, m.max_strain());
//! }
//! cloth::Mesh::from_cloth(solver.cloth()).write_obj("last.obj", cloth::Overwrite::Replace)?;
//! # Ok::<(), cloth::Error>(())
//! ```
//!
//! # Buffers
//!
//! N = W x H nodes, particle `i = y * W + x`, row `y = 0` on top; several sheets
//! (`cloth.sheets`) are stacked along y, `Cloth::sheet_rows` rows each, with no constraint
//! between them; a tearing sheet has four
//! particle slots per node, the nodes first and three spare ones per node after them, which a
//! crack fills as it splits nodes ([`topology`]). All positions are f32
//! *relative to* `Cloth::origin` (f64, world): f32 has ~1 mm resolution at 1e4 m, less than one
//! substep's fall under gravity, so world-space f32 Verlet would stall or jitter far from the
//! origin; relative coordinates keep the same precision anywhere. Colliders and pin paths are
//! kept in f64 and converted to local f32 on the host each substep.
//!
//! | buffer          | element      | meaning                                                     |
//! |-----------------|--------------|-------------------------------------------------------------|
//! | `pos`           | `vec4<f32>`  | xyz local position; w inverse mass now (0 = pinned)         |
//! | `prev`          | `vec4<f32>`  | xyz position at the start of the substep; w reserved (0)    |
//! | `rest`          | `vec4<f32>`  | xyz local rest position; w inverse mass when free           |
//! | `alive`         | `u32` per node | bit d: constraint to `OFFSETS[d]` alive (12 bits, symmetric) |
//! | `pin_group`     | `u32`        | pin group index or `NONE` (`u32::MAX`)                      |
//! | `tether_anchor` | `u32`        | nearest permanent pin or `NONE`                             |
//! | `tether_length` | `f32`        | rest distance to that pin, m                                |
//! | `lambda`        | `f32` x 12   | XPBD multiplier of (i, d) at `i * 12 + d`, equal at both ends (only with XPBD; a pinned end's slot is not updated) |
//! | cell forces     | `vec4<f32>` x 4 per cell | wind force on the 4 corners of cell (x, y), `(W-1)(H-1)` cells |
//!
//! Directions (bit d, offset): 0 (+1,0) 1 (-1,0) 2 (0,+1) 3 (0,-1) structural; 4 (+1,+1)
//! 5 (-1,-1) 6 (+1,-1) 7 (-1,+1) shear; 8 (+2,0) 9 (-2,0) 10 (0,+2) 11 (0,-2) bending. `d ^ 1`
//! is the opposite direction; even bits are the owner ends. Rest lengths are the offsets' lengths
//! in metres, with a spacing per axis (dx, dy): dx or dy, sqrt(dx^2 + dy^2), 2 dx or 2 dy. Per
//! substep the host makes a [`SimParams`] uniform (208 bytes), the colliders at the substep's end time ([`GpuCollider`], 192 bytes each, with their
//! displacement over the substep) and the pin offsets (`vec4`: offset, w = 1 while held), all via
//! [`Cloth::substep_inputs`]. At build time free particles get `prev = pos + g h^2 / 2` (a
//! second-order start: free fall is then exact, not lagging by `g h t / 2`).
//!
//! Many small cloths run faster as the worlds of one batch ([`GpuWorlds`], [`worlds`]): stacked
//! as row blocks like sheets, each with its own parameters, advanced by the same dispatches.
//!
//! # Pass order per substep (h = dt / substeps)
//!
//! 1. `wind_cells` (only with wind): per cell, drag and lift of its two triangles from the
//!    velocities `(pos - prev) / h`, thirds to the corners.
//! 2. `integrate` (in place): free particles `x' = x + (x - prev)(1 - damping) + (g + w F) h^2`,
//!    `prev = x`; pinned ones go to `rest + offset(t_end)` with w = 0, released ones get
//!    `rest.w` back. `lambda` is zeroed.
//! 3. Relaxation, `iterations` times, with the correction of [`cpu::kernels::correction`]:
//!    - `jacobi`: one pass, `pos -> pos_b`, swap. Each particle gathers all its alive
//!      constraints against the previous iterate, solved with mass splitting (a particle in K
//!      stiffness-weighted constraints counts as K copies of mass m / K, i.e. the corrections
//!      are averaged) and over-relaxed by `omega` (1.5 by default). Preceded once per substep
//!      by `split_counts`, the K of every particle, into a scratch `f32` x N.
//!    - `colored`: 12 batches in [`cpu::kernels::BATCHES`] order, each `pos -> pos_b`, swap;
//!      each constraint of a batch gets its full correction (no averaging, `omega` = 1).
//! 4. `stretch_clamp` (only with a stretch limit, `pos -> pos_b`, swap).
//! 5. `tethers_and_collisions` (only with tethers or colliders, `pos -> pos_b`, swap): tether
//!    clamp, then each collider in order: push out to `thickness`, Coulomb friction.
//! 6. Self-collision (only with `[self_collision]`, [`selfcol`]): the step clamp, the hash
//!    grid every `rebuild` substeps, `iterations` push-out passes (`pos -> pos_b`, swap), the
//!    last with friction.
//! 7. `tear_mark` then `tear_apply` (only with tearing, `alive -> marks -> alive`): a
//!    structural constraint past the threshold breaks when it is the most strained one at both
//!    its ends; bending constraints go with the links they span. Then, on a sheet (CPU twin
//!    only; the GPU solver refuses tearing sheets), `split` ([`cpu::kernels::split`]): the
//!    nodes the crack runs through become several particles, and the written mesh keeps every
//!    triangle, split along the crack.
//!
//! After the last substep of a frame: metrics ([`metrics`]), the non-finite check (roll back and
//! fail), and the sleep counter.
//!
//! The GPU solver computes the same things in fewer passes: with the Jacobi solver, steps 2,
//! the first iteration of 3 and (where no other pass comes between) 5 are one pass, which
//! makes step 2 for a tile of particles and its ring in workgroup memory instead of storing it
//! and reading it back ([`gpu`]).
//!
//! [`SimParams`]: model::SimParams
//! [`GpuCollider`]: model::GpuCollider

pub mod cpu;
pub mod error;
pub mod export;
pub mod geometry;
pub mod gpu;
pub mod mesh;
pub mod metrics;
pub mod model;
pub mod picture;
pub mod scene;
pub mod selfcol;
pub mod solver;
pub mod topology;
pub mod usd;
pub mod volume;
pub mod worlds;

pub use cpu::CpuSolver;
pub use error::{Error, Result};
pub use export::{Mesh, MeshFormat, Overwrite, StatsWriter, write_stats_csv};
pub use gpu::{GpuSolver, GpuWorlds, SHADERS, Tuning, WorldFrames};
pub use metrics::{FrameMetrics, StrainStats};
pub use model::Cloth;
pub use scene::{Scene, SolverMethod};
pub use solver::Solver;
pub use usd::{UsdAnimation, UsdCloth};
