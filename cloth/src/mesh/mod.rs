//! Any triangle mesh as cloth, in physical units: a welded mesh's vertices are the particles,
//! every edge a stretch constraint and every interior edge a bending hinge (dihedral angle,
//! rest angle from the input), all XPBD with compliances made from a material in SI units
//! ([`scene::Material`]). Solved by graph-coloured Gauss-Seidel or Jacobi, on the GPU
//! ([`gpu::MeshGpuSolver`]) or its CPU twin ([`cpu::MeshCpuSolver`]), with the grid cloth's
//! colliders, gravity, damping and pin paths; written back in the file's own topology
//! ([`export::frame_mesh`]).
//!
//! ```no_run
//! use cloth::mesh::{MeshScene, MeshSolver, MeshCpuSolver, frame_mesh};
//! let scene = MeshScene::builtin("tablecloth").unwrap()?;
//! let mut solver = MeshCpuSolver::new(&scene)?;
//! for _ in 0..60 {
//!     solver.step_frame()?;
//! }
//! frame_mesh(solver.sync()?).write_obj("last.obj", cloth::Overwrite::Replace)?;
//! # Ok::<(), cloth::Error>(())
//! ```
//!
//! Pass order per substep (h = dt / substeps): `integrate` (Verlet, pins), lambdas zeroed (on
//! the GPU: read as 0 in the first iteration),
//! `iterations` times the constraints (Gauss-Seidel: each stretch colour, then each bending
//! colour, a pass each; Jacobi: one gathering pass `pos -> pos_out`, copied back), then
//! `collide` where there are colliders. The CPU twin runs the same passes ([`passes`]).

pub mod bending;
pub mod cpu;
pub mod export;
pub mod gpu;
pub mod metrics;
pub mod model;
pub mod passes;
pub mod scene;

pub use cpu::{MeshCpuSolver, MeshSolver};
pub use export::frame_mesh;
pub use gpu::MeshGpuSolver;
pub use metrics::MeshFrameMetrics;
pub use model::MeshCloth;
pub use scene::MeshScene;
