//! The scene format: every table and key a scene file may hold, with its default.

use serde::{Deserialize, Serialize};

/// Largest grid side (particles). 2048^2 = 4M particles is the size the GPU solver targets.
pub const MAX_SIDE: u32 = 2048;

/// A full scene description. See the module docs for conventions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub cloth: ClothSpec,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub constraints: ConstraintSpec,
    #[serde(default)]
    pub pins: Vec<PinSpec>,
    #[serde(default)]
    pub wind: Option<WindSpec>,
    #[serde(default)]
    pub colliders: Vec<ColliderSpec>,
    #[serde(default)]
    pub collision: CollisionSpec,
    /// Absent: no tearing (and no break pass at all).
    #[serde(default)]
    pub tearing: Option<TearingSpec>,
    /// Absent: the solver never sleeps.
    #[serde(default)]
    pub sleep: Option<SleepSpec>,
    /// Collision between the cloth's (and the sheets') own non-neighbouring particles; absent:
    /// off, and no pass of it is compiled.
    #[serde(default)]
    pub self_collision: Option<SelfCollisionSpec>,
}

/// Which plane the rest grid lies in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// Grid `x` along world `+x`, grid `y` along world `+z` (a sheet lying flat).
    #[default]
    Horizontal,
    /// Grid `x` along world `+x`, grid `y` along world `-y` (a hanging sheet, row 0 on top).
    Vertical,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClothSpec {
    /// Particles along grid x, `1..=2048`. A side of 1 makes a rope.
    pub width: u32,
    /// Particles along grid y, `1..=2048`.
    pub height: u32,
    /// Rest distance between neighbouring particles along grid x (and along grid y too unless
    /// `spacing_y` is given), metres. 0 is allowed (all constraints have zero rest length) and
    /// must not produce NaN.
    #[serde(default = "default_spacing")]
    pub spacing: f32,
    /// Rest distance between neighbouring rows (along grid y), metres; absent: `spacing`.
    /// [`Scene::resize`] sets it when a new grid has another aspect ratio than the old.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_y: Option<f32>,
    /// Total mass of the cloth in kg, shared equally by the particles (before `particle_mass`).
    #[serde(default = "default_mass")]
    pub mass: f32,
    #[serde(default)]
    pub plane: Plane,
    /// World position of the cloth's centre at rest (f64: see the module docs).
    #[serde(default)]
    pub origin: [f64; 3],
    /// Per-particle mass multipliers, for heavy hems, weights, mass-ratio tests.
    #[serde(default)]
    pub particle_mass: Vec<MassSpec>,
    /// Number of separate `width x height` sheets, `1..`, stacked in one grid of
    /// `width x (height * sheets)` particles with no constraint between sheets. Each sheet has
    /// the cloth's `mass`.
    #[serde(default = "one_u32", skip_serializing_if = "is_one")]
    pub sheets: u32,
    /// World offset from each sheet's centre to the next one's, metres.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub sheet_offset: [f64; 3],
    /// Turn of each sheet against the one before, about the world vertical axis, degrees.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub sheet_turn: f32,
}

/// Self-collision and collision between sheets: a particle model (see the `selfcol` module
/// for why it cannot let a triangle pass through another).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelfCollisionSpec {
    /// Smallest distance kept between two particles that are not rest neighbours, metres;
    /// absent: twice the smallest that the no-pass-through bound allows.
    pub thickness: Option<f32>,
    /// Particles of one sheet closer than `filter * thickness` at rest never collide,
    /// `[1, 100]`.
    pub filter: f32,
    /// Self-collision passes per substep, `1..=100`.
    pub iterations: u32,
    /// Substeps between rebuilds of the broadphase grid, `1..=100`.
    pub rebuild: u32,
    /// Coulomb friction between particles in contact: static and kinetic coefficient,
    /// `[0, 10]`, kinetic at most static.
    pub static_friction: f32,
    pub kinetic_friction: f32,
}

impl Default for SelfCollisionSpec {
    fn default() -> Self {
        SelfCollisionSpec {
            thickness: None,
            filter: 2.0,
            iterations: 2,
            rebuild: 1,
            static_friction: 0.4,
            kinetic_friction: 0.3,
        }
    }
}

/// Multiply the mass of some particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    /// Grid coordinates `[x, y]` of the particles.
    pub at: Vec<[u32; 2]>,
    /// Multiplier on the base particle mass, `(0, 1e6]`.
    pub scale: f32,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverMethod {
    /// Jacobi-gather: one fused pass per iteration, averaged and over-relaxed.
    #[default]
    Jacobi,
    /// Graph-coloured Gauss-Seidel: 12 independent batches per iteration.
    Colored,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// Frame time step in seconds (1/frame rate), `[1e-4, 0.1]`.
    pub dt: f64,
    /// Substeps per frame, `1..=1000`.
    pub substeps: u32,
    /// Constraint iterations per substep, `1..=1000`.
    pub iterations: u32,
    pub method: SolverMethod,
    /// Jacobi over-relaxation factor, `(0, 2)`; ignored by `colored`. See `cpu.rs` for why 1.5.
    pub omega: f32,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            dt: 1.0 / 60.0,
            substeps: 8,
            iterations: 1,
            method: SolverMethod::Jacobi,
            omega: 1.5,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// m/s^2, world frame.
    pub gravity: [f32; 3],
    /// Velocity damping rate in 1/s, `[0, 1000]`. Per substep of length h the Verlet factor is
    /// `1 - exp(-damping * h)`, so the damping does not change with the substep count.
    pub damping: f32,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        PhysicsSpec {
            gravity: [0.0, -9.81, 0.0],
            damping: 0.1,
        }
    }
}

/// Settings of one constraint type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TypeSpec {
    /// PBD stiffness per iteration, `[0, 1]`. Used when `compliance` is absent.
    #[serde(default = "one")]
    pub stiffness: f32,
    /// XPBD compliance (inverse stiffness, m/N), `[0, 1e3]`. When present it replaces
    /// `stiffness`, and the material no longer depends on dt and the iteration count.
    #[serde(default)]
    pub compliance: Option<f32>,
}

impl TypeSpec {
    fn with_stiffness(stiffness: f32) -> Self {
        TypeSpec {
            stiffness,
            compliance: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintSpec {
    /// Offsets (+-1, 0), (0, +-1).
    pub structural: TypeSpec,
    /// Offsets (+-1, +-1).
    pub shear: TypeSpec,
    /// Offsets (+-2, 0), (0, +-2).
    pub bending: TypeSpec,
    /// Largest strain `(|d| - r) / r` a constraint may reach, `(0, 10]`; absent: no limit.
    pub stretch_limit: Option<f32>,
    /// Keep each free particle within its rest distance of its nearest permanently pinned
    /// particle (one-sided).
    pub tethers: bool,
    /// Extra length allowed to tethers, as a fraction of the rest distance, `[0, 10]`.
    pub tether_slack: f32,
}

impl Default for ConstraintSpec {
    fn default() -> Self {
        ConstraintSpec {
            structural: TypeSpec::with_stiffness(1.0),
            shear: TypeSpec::with_stiffness(1.0),
            bending: TypeSpec::with_stiffness(0.5),
            stretch_limit: None,
            tethers: false,
            tether_slack: 0.0,
        }
    }
}

/// Which particles a pin entry holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PinSelect {
    /// (0, 0) and (W-1, 0).
    TopCorners,
    /// All four corners.
    Corners,
    /// Row y = 0.
    TopRow,
    /// Row y = H-1.
    BottomRow,
    /// Column x = 0.
    LeftColumn,
    /// Column x = W-1.
    RightColumn,
    /// The `particles` list.
    List,
}

/// A group of pinned particles sharing one path and release time. Later entries override
/// earlier ones for a particle named twice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinSpec {
    pub select: PinSelect,
    /// `[x, y]` grid coordinates, only with `select = "list"`.
    #[serde(default)]
    pub particles: Vec<[u32; 2]>,
    /// Part of the row or column to hold, as fractions `[from, to]` of its length (inclusive,
    /// `0 <= from <= to <= 1`), so a selection survives a change of grid size. Rows and columns
    /// only; absent: all of it.
    #[serde(default)]
    pub span: Option<[f32; 2]>,
    /// Time at which the pins let go; absent: never.
    #[serde(default)]
    pub release_time: Option<f64>,
    /// Offset from the rest position over time; empty: the pins stay put.
    #[serde(default)]
    pub path: Vec<Keyframe>,
}

/// A point on a path: at time `t` the object is displaced by `offset` from its rest placement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    pub t: f64,
    pub offset: [f64; 3],
    /// Turn about the collider's `axis` at time `t`, degrees, added to its `angle` (mesh and
    /// oriented-box colliders only); absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Mean wind velocity, m/s.
    pub velocity: [f32; 3],
    /// Drag coefficient (with half the air density folded in), kg/m^3, `[0, 100]`.
    #[serde(default = "default_drag")]
    pub drag: f32,
    /// Lift coefficient (same units), `[0, 100]`.
    #[serde(default = "default_lift")]
    pub lift: f32,
    #[serde(default)]
    pub turbulence: Option<TurbulenceSpec>,
}

/// Deterministic gusts: a travelling sine per axis, phases and directions drawn from `seed`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceSpec {
    /// Gust amplitude, m/s, `[0, 100]`.
    pub amplitude: f32,
    /// Gust frequency, Hz, `(0, 100]`.
    pub frequency: f32,
    /// Spatial wavelength of the gusts along the cloth, metres, `(0, 1e4]`.
    #[serde(default = "default_wavelength")]
    pub wavelength: f32,
    #[serde(default)]
    pub seed: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// `center`, `radius`.
    Sphere,
    /// Segment `a`-`b`, `radius`.
    Capsule,
    /// `point` on the plane and `normal` (pointing out of the solid half-space).
    Plane,
    /// Axis-aligned box: `center`, `half_extents`.
    Box,
    /// Oriented box: `center`, `half_extents`, rotation `axis` and `angle` (degrees).
    OrientedBox,
    /// A triangle mesh (`mesh`: a file or `builtin:NAME`) or a baked signed distance field
    /// (`sdf`: a `.ktx2` from `gpgpu sdf`, or a `.npy` with its `bounds`), placed at `center`,
    /// scaled by `scale` and turned by `axis` and `angle`; contact by trilinear sampling of
    /// the field ([`crate::volume`]).
    Mesh,
}

/// How a mesh collider's field gets its sign.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SdfSign {
    /// Generalised winding number: any mesh, open or with holes.
    #[default]
    Winding,
    /// Angle-weighted pseudonormals: closed, consistently wound meshes only.
    Pseudonormal,
}

/// A collider. Which keys are used depends on `shape`; a key the shape does not use is an error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColliderSpec {
    pub shape: ShapeKind,
    #[serde(default)]
    pub center: Option<[f64; 3]>,
    #[serde(default)]
    pub radius: Option<f32>,
    #[serde(default)]
    pub a: Option<[f64; 3]>,
    #[serde(default)]
    pub b: Option<[f64; 3]>,
    #[serde(default)]
    pub point: Option<[f64; 3]>,
    #[serde(default)]
    pub normal: Option<[f32; 3]>,
    #[serde(default)]
    pub half_extents: Option<[f32; 3]>,
    #[serde(default)]
    pub axis: Option<[f32; 3]>,
    #[serde(default)]
    pub angle: Option<f32>,
    /// Mesh collider: the mesh file (OBJ, glTF/GLB, PLY or STL; relative to the scene file),
    /// or `builtin:NAME` ([`crate::volume::BUILTIN_MESHES`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
    /// Mesh collider: a baked field instead of a mesh (`.ktx2` from `gpgpu sdf`, or `.npy`
    /// with `bounds`), in the units the mesh had.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sdf: Option<String>,
    /// The box of a `.npy` field: `x0, y0, z0, x1, y1, z1` in its units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<[f32; 6]>,
    /// Mesh collider: uniform scale from mesh units to metres; absent: 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// Mesh collider: the surface is moved out by this much, metres; absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f32>,
    /// Mesh collider: voxels along the mesh's longest side, `8..=512`; absent: 64.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution: Option<u32>,
    /// Mesh collider: how the baked field gets its sign; absent: winding.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sign: Option<SdfSign>,
    /// Coulomb friction coefficient, `[0, 10]`.
    #[serde(default = "default_friction")]
    pub friction: f32,
    /// Offset over time; empty: static.
    #[serde(default)]
    pub path: Vec<Keyframe>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionSpec {
    /// Particles are pushed out to this distance from collider surfaces, metres, `[0, 1]`.
    pub thickness: f32,
}

impl Default for CollisionSpec {
    fn default() -> Self {
        CollisionSpec { thickness: 0.005 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TearingSpec {
    /// A structural or shear constraint whose strain exceeds this breaks, `(0, 100]`.
    pub threshold: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleepSpec {
    /// Largest particle speed (m/s) that counts as at rest, `(0, 1e3]`.
    pub speed: f32,
    /// Consecutive frames at rest before stepping stops, `1..=1000000`.
    pub frames: u32,
}

fn default_spacing() -> f32 {
    0.05
}
fn default_mass() -> f32 {
    0.5
}
fn one() -> f32 {
    1.0
}
fn one_u32() -> u32 {
    1
}
fn is_one(v: &u32) -> bool {
    *v == 1
}
fn is_zero(v: &f32) -> bool {
    *v == 0.0
}
fn is_zero3(v: &[f64; 3]) -> bool {
    *v == [0.0; 3]
}
fn default_drag() -> f32 {
    0.6
}
fn default_lift() -> f32 {
    0.3
}
fn default_wavelength() -> f32 {
    2.0
}
fn default_friction() -> f32 {
    0.3
}

impl Scene {
    /// A scene with only a grid, everything else at its default.
    pub fn minimal(width: u32, height: u32) -> Scene {
        Scene {
            name: String::new(),
            description: String::new(),
            cloth: ClothSpec {
                width,
                height,
                spacing: default_spacing(),
                spacing_y: None,
                mass: default_mass(),
                plane: Plane::default(),
                origin: [0.0; 3],
                particle_mass: Vec::new(),
                sheets: 1,
                sheet_offset: [0.0; 3],
                sheet_turn: 0.0,
            },
            solver: SolverSpec::default(),
            physics: PhysicsSpec::default(),
            constraints: ConstraintSpec::default(),
            pins: Vec::new(),
            wind: None,
            colliders: Vec::new(),
            collision: CollisionSpec::default(),
            tearing: None,
            sleep: None,
            self_collision: None,
        }
    }

    /// Change the grid size, keeping the cloth's physical extent along each axis and its total
    /// mass (so its mass per area too), so a scene can be run at several resolutions: the
    /// spacing follows per axis. An axis of one particle has no extent; its spacing stays.
    pub fn resize(&mut self, width: u32, height: u32) {
        let [dx, dy] = self.cloth.spacing_xy();
        let keep = |d: f32, old: u32, new: u32| {
            if old > 1 && new > 1 {
                // In f64, so that a round trip to the old size gives back the old spacing.
                (d as f64 * (old - 1) as f64 / (new - 1) as f64) as f32
            } else {
                d
            }
        };
        let (dx, dy) = (
            keep(dx, self.cloth.width, width),
            keep(dy, self.cloth.height, height),
        );
        self.cloth.width = width;
        self.cloth.height = height;
        // A rope has the spacing of its one axis only, which `spacing` then holds.
        if width == 1 || height == 1 {
            self.cloth.spacing = if width == 1 { dy } else { dx };
            self.cloth.spacing_y = None;
        } else {
            self.cloth.spacing = dx;
            self.cloth.spacing_y = (dy != dx).then_some(dy);
        }
    }
}

impl ClothSpec {
    /// Rest spacing along grid x and grid y, metres.
    pub fn spacing_xy(&self) -> [f32; 2] {
        [self.spacing, self.spacing_y.unwrap_or(self.spacing)]
    }

    /// The largest distance between two particles of two intersecting triangles, under the
    /// stretch limit `limit`: see [`crate::selfcol`]. Self-collision's thickness must exceed it.
    pub fn contact_reach(&self, limit: f32) -> f32 {
        let [dx, dy] = self.spacing_xy();
        let diag = (dx as f64).hypot(dy as f64);
        ((1.0 + limit as f64) * diag * (0.5 + 1.0 / 3f64.sqrt())) as f32
    }
}

impl SelfCollisionSpec {
    /// The thickness in use: the given one, or twice `reach` ([`ClothSpec::contact_reach`]).
    pub fn thickness_for(&self, reach: f32) -> f32 {
        self.thickness.unwrap_or(2.0 * reach)
    }
}

/// Piecewise-linear path evaluation: the offset at time `t`, held constant outside the keys.
pub(crate) fn path_offset(path: &[Keyframe], t: f64) -> [f64; 3] {
    let Some(first) = path.first() else {
        return [0.0; 3];
    };
    if t <= first.t {
        return first.offset;
    }
    for w in path.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if t <= b.t {
            let span = b.t - a.t;
            let s = if span > 0.0 { (t - a.t) / span } else { 1.0 };
            return [
                a.offset[0] + (b.offset[0] - a.offset[0]) * s,
                a.offset[1] + (b.offset[1] - a.offset[1]) * s,
                a.offset[2] + (b.offset[2] - a.offset[2]) * s,
            ];
        }
    }
    path.last().map_or([0.0; 3], |k| k.offset)
}

/// Whether the path's offset changes anywhere in `(t0, t1]` (a wake-up reason).
pub(crate) fn path_moves(path: &[Keyframe], t0: f64, t1: f64) -> bool {
    path.windows(2).any(|w| {
        (w[0].offset != w[1].offset || w[0].angle != w[1].angle) && w[1].t > t0 && w[0].t < t1
    })
}

/// The path's turn at time `t`, degrees: its keyframes' `angle`s interpolated linearly as the
/// offsets are.
pub(crate) fn path_angle(path: &[Keyframe], t: f64) -> f64 {
    let a = |k: &Keyframe| k.angle.unwrap_or(0.0);
    let Some(first) = path.first() else {
        return 0.0;
    };
    if t <= first.t {
        return a(first);
    }
    for w in path.windows(2) {
        if t <= w[1].t {
            let span = w[1].t - w[0].t;
            let s = if span > 0.0 { (t - w[0].t) / span } else { 1.0 };
            return a(&w[0]) + (a(&w[1]) - a(&w[0])) * s;
        }
    }
    path.last().map_or(0.0, a)
}
