//! Scenes: everything a run needs, read from TOML.
//!
//! A scene is data only; [`crate::Cloth::build`] turns it into buffers. Every table but `[cloth]`
//! is optional and every key has a default, so a minimal scene is
//!
//! ```toml
//! [cloth]
//! width = 32
//! height = 32
//! ```
//!
//! Mistakes are reported with the line: unknown keys and wrong types come from the TOML
//! deserializer (whose spans we map back to the key path), out-of-range values from
//! [`Scene::validate`], which names the key and the allowed range.
//!
//! Conventions (shared with the GPU solver):
//! - grid coordinates `(x, y)`, `x` in `0..width`, `y` in `0..height`; row `y = 0` is the *top*
//!   row (for `plane = "vertical"` it is highest; for `"horizontal"` it is the `-z` edge);
//! - `cloth.origin` is the world position (f64) of the cloth's centre at rest. The solver keeps
//!   positions in f32 *relative to it*, so a cloth at 1e4 m has the same precision as at 0;
//! - every time is in seconds from the start of the run; paths are keyframes of an `offset` from
//!   the object's rest placement, linearly interpolated and held constant outside their range.

use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};

use crate::error::{Error, Result};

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
    /// Rest distance between neighbouring particles, metres. 0 is allowed (all constraints have
    /// zero rest length) and must not produce NaN.
    #[serde(default = "default_spacing")]
    pub spacing: f32,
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

const BUILTINS: &[(&str, &str)] = &[
    ("drape", include_str!("../scenes/drape.toml")),
    ("hang", include_str!("../scenes/hang.toml")),
    ("curtain", include_str!("../scenes/curtain.toml")),
    ("flag", include_str!("../scenes/flag.toml")),
    ("tear", include_str!("../scenes/tear.toml")),
];

/// One step of a key path: a table key or an array index.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(&'static str),
    Index(usize),
}

/// A validation failure: where (as a key path) and what.
#[derive(Debug)]
struct Invalid {
    path: Vec<Seg>,
    message: String,
}

type VResult = std::result::Result<(), Invalid>;

fn key_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

impl Scene {
    /// Names of the built-in scenes; the first is the default.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTINS.iter().map(|(n, _)| *n).collect()
    }

    /// The TOML text of a built-in scene, as shipped in `cloth/scenes/`.
    pub fn builtin_source(name: &str) -> Result<&'static str> {
        BUILTINS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, src)| *src)
            .ok_or_else(|| Error::UnknownScene {
                name: name.to_string(),
                known: Self::builtin_names().join(", "),
            })
    }

    /// A built-in scene by name (`drape`, `hang`, `curtain`, `flag`, `tear`).
    pub fn builtin(name: &str) -> Result<Scene> {
        let src = Self::builtin_source(name)?;
        Self::from_toml_named(src, &format!("builtin:{name}"))
    }

    /// The default scene, `drape`.
    pub fn default_scene() -> Scene {
        // The built-ins are tested to parse and validate; fall back to a minimal scene rather
        // than panic should that ever break.
        Self::builtin("drape").unwrap_or_else(|_| Scene::minimal(32, 32))
    }

    /// A scene with only a grid, everything else at its default.
    pub fn minimal(width: u32, height: u32) -> Scene {
        Scene {
            name: String::new(),
            description: String::new(),
            cloth: ClothSpec {
                width,
                height,
                spacing: default_spacing(),
                mass: default_mass(),
                plane: Plane::default(),
                origin: [0.0; 3],
                particle_mass: Vec::new(),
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
        }
    }

    /// Parse and validate a scene from TOML text.
    pub fn from_toml_str(src: &str) -> Result<Scene> {
        Self::from_toml_named(src, "<string>")
    }

    /// Read, parse and validate a scene file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let src = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_named(&src, &path.display().to_string())
    }

    /// Parse and validate; `source_name` only labels errors.
    pub fn from_toml_named(src: &str, source_name: &str) -> Result<Scene> {
        let scene: Scene = match toml::from_str(src) {
            Ok(s) => s,
            Err(e) => return Err(toml_error(src, source_name, &e)),
        };
        if let Err(inv) = scene.check() {
            // Locate the key in the text; a key left at its default has no line.
            let (line, column) = match DeTable::parse(src) {
                Ok(doc) => match span_of(doc.get_ref(), &inv.path) {
                    Some(span) => {
                        let (l, c) = line_col(src, span.start);
                        (Some(l), Some(c))
                    }
                    None => (None, None),
                },
                Err(_) => (None, None),
            };
            return Err(Error::Scene {
                source_name: source_name.to_string(),
                line,
                column,
                key: key_string(&inv.path),
                message: inv.message,
            });
        }
        Ok(scene)
    }

    /// Serialize back to TOML (for `--dump-scene` style tooling and round-trip tests).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| Error::Scene {
            source_name: self.name.clone(),
            line: None,
            column: None,
            key: String::new(),
            message: e.to_string(),
        })
    }

    /// Check every value against its allowed range. Call after changing fields by hand (the
    /// solver calls it too). The error names the key; it has no line, as there is no text.
    pub fn validate(&self) -> Result<()> {
        self.check().map_err(|inv| Error::Scene {
            source_name: if self.name.is_empty() {
                "<scene>".into()
            } else {
                self.name.clone()
            },
            line: None,
            column: None,
            key: key_string(&inv.path),
            message: inv.message,
        })
    }

    /// Change the grid size, keeping the cloth's physical width (its height when `width` is 1)
    /// and total mass, so a scene can be run at several resolutions.
    pub fn resize(&mut self, width: u32, height: u32) {
        let (old, new) = if self.cloth.width > 1 && width > 1 {
            (self.cloth.width, width)
        } else {
            (self.cloth.height, height)
        };
        if old > 1 && new > 1 {
            self.cloth.spacing *= (old - 1) as f32 / (new - 1) as f32;
        }
        self.cloth.width = width;
        self.cloth.height = height;
    }

    fn check(&self) -> VResult {
        use Seg::{Index as I, Key as K};
        let c = &self.cloth;
        for (name, v) in [("width", c.width), ("height", c.height)] {
            if !(1..=MAX_SIDE).contains(&v) {
                return Err(Invalid {
                    path: vec![K("cloth"), K(name)],
                    message: format!(
                        "{v} is out of range: allowed 1..={MAX_SIDE} (1 only for a rope)"
                    ),
                });
            }
        }
        if c.width * c.height < 2 {
            return Err(Invalid {
                path: vec![K("cloth"), K("width")],
                message: "a 1 x 1 grid has no constraints: one side must be at least 2".into(),
            });
        }
        range_f32(&[K("cloth"), K("spacing")], c.spacing, 0.0, 1e3)?;
        pos_f32(&[K("cloth"), K("mass")], c.mass, 1e9)?;
        vec_f64(&[K("cloth"), K("origin")], &c.origin, 1e9)?;
        for (i, m) in c.particle_mass.iter().enumerate() {
            let p = [K("cloth"), K("particle_mass"), I(i)];
            pos_f32(&[&p[..], &[K("scale")]].concat(), m.scale, 1e6)?;
            for (j, at) in m.at.iter().enumerate() {
                in_grid(&[&p[..], &[K("at"), I(j)]].concat(), *at, c.width, c.height)?;
            }
        }

        let s = &self.solver;
        if !(s.dt.is_finite() && (1e-4..=0.1).contains(&s.dt)) {
            return Err(Invalid {
                path: vec![K("solver"), K("dt")],
                message: format!("{} is out of range: allowed 0.0001..=0.1 s", s.dt),
            });
        }
        range_u32(&[K("solver"), K("substeps")], s.substeps, 1, 1000)?;
        range_u32(&[K("solver"), K("iterations")], s.iterations, 1, 1000)?;
        if !(s.omega.is_finite() && s.omega > 0.0 && s.omega < 2.0) {
            return Err(Invalid {
                path: vec![K("solver"), K("omega")],
                message: format!("{} is out of range: allowed (0, 2) exclusive", s.omega),
            });
        }

        vec_f32(&[K("physics"), K("gravity")], &self.physics.gravity, 1e6)?;
        range_f32(
            &[K("physics"), K("damping")],
            self.physics.damping,
            0.0,
            1000.0,
        )?;

        let cs = &self.constraints;
        for (name, t) in [
            ("structural", &cs.structural),
            ("shear", &cs.shear),
            ("bending", &cs.bending),
        ] {
            let p = [K("constraints"), K(name)];
            range_f32(&[&p[..], &[K("stiffness")]].concat(), t.stiffness, 0.0, 1.0)?;
            if let Some(a) = t.compliance {
                range_f32(&[&p[..], &[K("compliance")]].concat(), a, 0.0, 1e3)?;
            }
        }
        if let Some(l) = cs.stretch_limit {
            pos_f32(&[K("constraints"), K("stretch_limit")], l, 10.0)?;
        }
        range_f32(
            &[K("constraints"), K("tether_slack")],
            cs.tether_slack,
            0.0,
            10.0,
        )?;

        for (i, pin) in self.pins.iter().enumerate() {
            let p = [K("pins"), I(i)];
            if pin.select == PinSelect::List {
                if pin.particles.is_empty() {
                    return Err(Invalid {
                        path: vec![K("pins"), I(i), K("particles")],
                        message: "select = \"list\" needs a non-empty `particles` list".into(),
                    });
                }
            } else if !pin.particles.is_empty() {
                return Err(Invalid {
                    path: vec![K("pins"), I(i), K("particles")],
                    message: "`particles` is only used with select = \"list\"".into(),
                });
            }
            if let Some(sp) = pin.span {
                let row_or_col = matches!(
                    pin.select,
                    PinSelect::TopRow
                        | PinSelect::BottomRow
                        | PinSelect::LeftColumn
                        | PinSelect::RightColumn
                );
                if !row_or_col {
                    return Err(Invalid {
                        path: vec![K("pins"), I(i), K("span")],
                        message: "`span` is only used with a row or column select".into(),
                    });
                }
                if !(sp[0].is_finite()
                    && sp[1].is_finite()
                    && 0.0 <= sp[0]
                    && sp[0] <= sp[1]
                    && sp[1] <= 1.0)
                {
                    return Err(Invalid {
                        path: vec![K("pins"), I(i), K("span")],
                        message: format!(
                            "[{}, {}] is out of range: allowed [from, to] with 0 <= from <= to <= 1",
                            sp[0], sp[1]
                        ),
                    });
                }
            }
            for (j, at) in pin.particles.iter().enumerate() {
                in_grid(
                    &[&p[..], &[K("particles"), I(j)]].concat(),
                    *at,
                    c.width,
                    c.height,
                )?;
            }
            if let Some(t) = pin.release_time
                && !(t.is_finite() && t >= 0.0)
            {
                return Err(Invalid {
                    path: vec![K("pins"), I(i), K("release_time")],
                    message: format!("{t} is out of range: allowed a finite time >= 0 s"),
                });
            }
            check_path(&[&p[..], &[K("path")]].concat(), &pin.path)?;
        }

        if let Some(w) = &self.wind {
            vec_f32(&[K("wind"), K("velocity")], &w.velocity, 1e3)?;
            range_f32(&[K("wind"), K("drag")], w.drag, 0.0, 100.0)?;
            range_f32(&[K("wind"), K("lift")], w.lift, 0.0, 100.0)?;
            if let Some(t) = &w.turbulence {
                let p = [K("wind"), K("turbulence")];
                range_f32(
                    &[&p[..], &[K("amplitude")]].concat(),
                    t.amplitude,
                    0.0,
                    100.0,
                )?;
                pos_f32(&[&p[..], &[K("frequency")]].concat(), t.frequency, 100.0)?;
                pos_f32(&[&p[..], &[K("wavelength")]].concat(), t.wavelength, 1e4)?;
            }
        }

        for (i, col) in self.colliders.iter().enumerate() {
            check_collider(i, col)?;
        }
        range_f32(
            &[K("collision"), K("thickness")],
            self.collision.thickness,
            0.0,
            1.0,
        )?;
        if let Some(t) = &self.tearing {
            pos_f32(&[K("tearing"), K("threshold")], t.threshold, 100.0)?;
        }
        if let Some(sl) = &self.sleep {
            pos_f32(&[K("sleep"), K("speed")], sl.speed, 1e3)?;
            range_u32(&[K("sleep"), K("frames")], sl.frames, 1, 1_000_000)?;
        }
        Ok(())
    }
}

fn check_collider(i: usize, col: &ColliderSpec) -> VResult {
    use Seg::{Index as I, Key as K};
    let base = [K("colliders"), I(i)];
    let at = |k: &'static str| [&base[..], &[K(k)]].concat();
    let shape_name = match col.shape {
        ShapeKind::Sphere => "sphere",
        ShapeKind::Capsule => "capsule",
        ShapeKind::Plane => "plane",
        ShapeKind::Box => "box",
        ShapeKind::OrientedBox => "oriented_box",
    };
    let (needed, used): (&[&'static str], &[&'static str]) = match col.shape {
        ShapeKind::Sphere => (&["center", "radius"], &["center", "radius"]),
        ShapeKind::Capsule => (&["a", "b", "radius"], &["a", "b", "radius"]),
        ShapeKind::Plane => (&["point", "normal"], &["point", "normal"]),
        ShapeKind::Box => (&["center", "half_extents"], &["center", "half_extents"]),
        ShapeKind::OrientedBox => (
            &["center", "half_extents", "axis", "angle"],
            &["center", "half_extents", "axis", "angle"],
        ),
    };
    let present = [
        ("center", col.center.is_some()),
        ("radius", col.radius.is_some()),
        ("a", col.a.is_some()),
        ("b", col.b.is_some()),
        ("point", col.point.is_some()),
        ("normal", col.normal.is_some()),
        ("half_extents", col.half_extents.is_some()),
        ("axis", col.axis.is_some()),
        ("angle", col.angle.is_some()),
    ];
    for (k, is) in present {
        if is && !used.contains(&k) {
            return Err(Invalid {
                path: at(k),
                message: format!(
                    "`{k}` is not used by shape = \"{shape_name}\" (it uses {used:?})"
                ),
            });
        }
        if !is && needed.contains(&k) {
            return Err(Invalid {
                path: vec![K("colliders"), I(i), K("shape")],
                message: format!("shape = \"{shape_name}\" needs `{k}` (it uses {used:?})"),
            });
        }
    }
    if let Some(v) = &col.center {
        vec_f64(&at("center"), v, 1e9)?;
    }
    if let Some(v) = &col.a {
        vec_f64(&at("a"), v, 1e9)?;
    }
    if let Some(v) = &col.b {
        vec_f64(&at("b"), v, 1e9)?;
    }
    if let Some(v) = &col.point {
        vec_f64(&at("point"), v, 1e9)?;
    }
    if let Some(r) = col.radius {
        pos_f32(&at("radius"), r, 1e6)?;
    }
    if let Some(e) = &col.half_extents {
        for (j, v) in e.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0 && *v <= 1e6) {
                return Err(Invalid {
                    path: [&at("half_extents")[..], &[I(j)]].concat(),
                    message: format!("{v} is out of range: allowed (0, 1e6]"),
                });
            }
        }
    }
    for (k, v) in [("normal", &col.normal), ("axis", &col.axis)] {
        if let Some(v) = v {
            vec_f32(&at(k), v, 1e6)?;
            let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if len2 < 1e-12 {
                return Err(Invalid {
                    path: at(k),
                    message: "must be a non-zero vector (it gives a direction)".into(),
                });
            }
        }
    }
    if let Some(a) = col.angle {
        range_f32(&at("angle"), a, -3600.0, 3600.0)?;
    }
    range_f32(&at("friction"), col.friction, 0.0, 10.0)?;
    check_path(&at("path"), &col.path)
}

fn check_path(p: &[Seg], path: &[Keyframe]) -> VResult {
    let mut last = f64::NEG_INFINITY;
    for (j, k) in path.iter().enumerate() {
        let kp = [p, &[Seg::Index(j)]].concat();
        if !(k.t.is_finite() && k.t >= 0.0) {
            return Err(Invalid {
                path: [&kp[..], &[Seg::Key("t")]].concat(),
                message: format!("{} is out of range: allowed a finite time >= 0 s", k.t),
            });
        }
        if k.t < last {
            return Err(Invalid {
                path: [&kp[..], &[Seg::Key("t")]].concat(),
                message: format!("keyframe times must not decrease ({} after {last})", k.t),
            });
        }
        last = k.t;
        vec_f64(&[&kp[..], &[Seg::Key("offset")]].concat(), &k.offset, 1e9)?;
    }
    Ok(())
}

fn range_f32(p: &[Seg], v: f32, lo: f32, hi: f32) -> VResult {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed {lo}..={hi}"),
        })
    }
}

fn pos_f32(p: &[Seg], v: f32, hi: f32) -> VResult {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed (0, {hi}]"),
        })
    }
}

fn range_u32(p: &[Seg], v: u32, lo: u32, hi: u32) -> VResult {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed {lo}..={hi}"),
        })
    }
}

fn vec_f32(p: &[Seg], v: &[f32; 3], max_abs: f32) -> VResult {
    for (j, x) in v.iter().enumerate() {
        if !(x.is_finite() && x.abs() <= max_abs) {
            return Err(Invalid {
                path: [p, &[Seg::Index(j)]].concat(),
                message: format!(
                    "{x} is out of range: allowed a finite value in -{max_abs}..={max_abs}"
                ),
            });
        }
    }
    Ok(())
}

fn vec_f64(p: &[Seg], v: &[f64; 3], max_abs: f64) -> VResult {
    for (j, x) in v.iter().enumerate() {
        if !(x.is_finite() && x.abs() <= max_abs) {
            return Err(Invalid {
                path: [p, &[Seg::Index(j)]].concat(),
                message: format!(
                    "{x} is out of range: allowed a finite value in -{max_abs}..={max_abs}"
                ),
            });
        }
    }
    Ok(())
}

fn in_grid(p: &[Seg], at: [u32; 2], w: u32, h: u32) -> VResult {
    if at[0] < w && at[1] < h {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!(
                "[{}, {}] is outside the {w} x {h} grid: allowed x in 0..{w}, y in 0..{h}",
                at[0], at[1]
            ),
        })
    }
}

/// Turn a toml error into ours: 1-based line and column from the span, and the key path found
/// by walking the spanned document to the innermost key whose key or value covers the span.
fn toml_error(src: &str, source_name: &str, e: &toml::de::Error) -> Error {
    let span = e.span();
    let (line, column) = match &span {
        Some(s) => {
            let (l, c) = line_col(src, s.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    let key = match (&span, DeTable::parse(src)) {
        (Some(s), Ok(doc)) => {
            let mut path = String::new();
            key_at(doc.get_ref(), s, &mut path);
            path
        }
        _ => String::new(),
    };
    Error::Scene {
        source_name: source_name.to_string(),
        line,
        column,
        key,
        message: e.message().trim().to_string(),
    }
}

fn covers(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.start < outer.end.max(outer.start + 1)
}

fn key_at(table: &DeTable<'_>, span: &Range<usize>, path: &mut String) {
    for (k, v) in table.iter() {
        let in_key = covers(&k.span(), span);
        let in_val = covers(&v.span(), span);
        if in_key || in_val {
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(k.get_ref());
            if in_val {
                value_key_at(v.get_ref(), span, path);
            }
            return;
        }
    }
    // Header tables (`[cloth]`) may span only their header; fall back to the nearest table whose
    // contents come before the span, so an unknown key inside `[cloth]` still names `cloth`.
    let mut best: Option<(usize, &toml::Spanned<toml::de::DeString<'_>>, &DeValue<'_>)> = None;
    for (k, v) in table.iter() {
        let start = k.span().start;
        if start <= span.start
            && matches!(v.get_ref(), DeValue::Table(_) | DeValue::Array(_))
            && best.is_none_or(|(b, _, _)| start > b)
        {
            best = Some((start, k, v.get_ref()));
        }
    }
    if let Some((_, k, v)) = best {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k.get_ref());
        value_key_at(v, span, path);
    }
}

fn value_key_at(v: &DeValue<'_>, span: &Range<usize>, path: &mut String) {
    match v {
        DeValue::Table(t) => key_at(t, span, path),
        DeValue::Array(a) => {
            // Array of tables: the element whose start is the last one before the span.
            let mut pick = None;
            for (i, e) in a.iter().enumerate() {
                if covers(&e.span(), span) {
                    pick = Some(i);
                    break;
                }
                if e.span().start <= span.start {
                    pick = Some(i);
                }
            }
            if let Some(i) = pick {
                path.push_str(&format!("[{i}]"));
                if let Some(e) = a.get(i) {
                    value_key_at(e.get_ref(), span, path);
                }
            }
        }
        _ => {}
    }
}

/// The span of the value at `path`, or of the deepest table on the way when the key is absent.
fn span_of(table: &DeTable<'_>, path: &[Seg]) -> Option<Range<usize>> {
    let mut cur_table = table;
    let mut cur_array: Option<&toml::de::DeArray<'_>> = None;
    let mut last: Option<Range<usize>> = None;
    for seg in path {
        let next = match (seg, cur_array) {
            (Seg::Key(k), None) => cur_table
                .iter()
                .find(|(key, _)| key.get_ref() == k)
                .map(|(key, v)| (key.span(), v)),
            (Seg::Index(i), Some(a)) => a.get(*i).map(|v| (v.span(), v)),
            _ => None,
        };
        let (key_span, v) = next?;
        // Point at the key for scalars (its line is where the value is), at the value for items.
        last = Some(if matches!(seg, Seg::Key(_)) {
            key_span
        } else {
            v.span()
        });
        match v.get_ref() {
            DeValue::Table(t) => {
                cur_table = t;
                cur_array = None;
            }
            DeValue::Array(a) => cur_array = Some(a),
            _ => cur_array = None,
        }
    }
    last
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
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
    path.windows(2)
        .any(|w| w[0].offset != w[1].offset && w[1].t > t0 && w[0].t < t1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_err(src: &str) -> (Option<usize>, String, String) {
        match Scene::from_toml_str(src) {
            Ok(_) => panic!("expected an error for:\n{src}"),
            Err(Error::Scene {
                line, key, message, ..
            }) => (line, key, message),
            Err(e) => panic!("wrong error kind: {e}"),
        }
    }

    const GRID: &str = "[cloth]\nwidth = 8\nheight = 6\n";

    #[test]
    fn every_builtin_parses_validates_and_round_trips() {
        let names = Scene::builtin_names();
        assert_eq!(names, ["drape", "hang", "curtain", "flag", "tear"]);
        for name in names {
            let s = Scene::builtin(name).unwrap();
            assert_eq!(s.name, name);
            s.validate().unwrap();
            let again = Scene::from_toml_str(&s.to_toml().unwrap()).unwrap();
            assert_eq!(again, s, "{name} does not round-trip through TOML");
        }
        assert_eq!(Scene::default_scene().name, "drape");
    }

    #[test]
    fn builtins_use_the_features_they_advertise() {
        let drape = Scene::builtin("drape").unwrap();
        assert!(drape.pins.is_empty() && drape.colliders.len() == 2);
        let hang = Scene::builtin("hang").unwrap();
        assert_eq!(hang.pins[0].select, PinSelect::TopCorners);
        let curtain = Scene::builtin("curtain").unwrap();
        assert!(curtain.wind.is_some() && curtain.pins[0].select == PinSelect::TopRow);
        let flag = Scene::builtin("flag").unwrap();
        assert!(flag.wind.as_ref().unwrap().turbulence.is_some());
        let tear = Scene::builtin("tear").unwrap();
        assert!(tear.tearing.is_some() && tear.pins.iter().any(|p| p.path.len() >= 2));
    }

    #[test]
    fn unknown_builtin_lists_the_known_names() {
        let e = Scene::builtin("drap").unwrap_err().to_string();
        assert!(e.contains("`drap`"), "{e}");
        for n in Scene::builtin_names() {
            assert!(e.contains(n), "{e}");
        }
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let (line, key, msg) = scene_err(&format!("{GRID}colour = 3\n"));
        assert_eq!(line, Some(4));
        assert_eq!(key, "cloth.colour");
        assert!(msg.contains("unknown field `colour`"), "{msg}");
        // Inside an array of tables, the element is named too.
        let src = format!(
            "{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
             [[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nfrobnicate = 2\n"
        );
        let (line, key, _) = scene_err(&src);
        assert_eq!((line, key.as_str()), (Some(12), "colliders[1].frobnicate"));
        let (line, key, _) = scene_err("[clothes]\nwidth = 8\n");
        assert_eq!((line, key.as_str()), (Some(1), "clothes"));
    }

    #[test]
    fn wrong_type_names_key_and_line() {
        let (line, key, msg) = scene_err("[cloth]\nwidth = 8\nheight = \"tall\"\n");
        assert_eq!(line, Some(3));
        assert_eq!(key, "cloth.height");
        assert!(msg.contains("invalid type"), "{msg}");
        let (line, key, msg) = scene_err(&format!("{GRID}[wind]\nvelocity = [1, 2]\n"));
        assert_eq!((line, key.as_str()), (Some(5), "wind.velocity"));
        assert!(msg.contains("length 3"), "{msg}");
        let (line, key, msg) = scene_err(&format!("{GRID}[solver]\nmethod = \"multigrid\"\n"));
        assert_eq!((line, key.as_str()), (Some(5), "solver.method"));
        assert!(msg.contains("jacobi") && msg.contains("colored"), "{msg}");
    }

    #[test]
    fn out_of_range_names_key_line_and_range() {
        let (line, key, msg) = scene_err(&format!("{GRID}\n[solver]\ndt = 0.5\n"));
        assert_eq!((line, key.as_str()), (Some(6), "solver.dt"));
        assert!(msg.contains("0.5") && msg.contains("0.0001..=0.1"), "{msg}");

        let (line, key, msg) = scene_err("[cloth]\nwidth = 8\nheight = 4096\n");
        assert_eq!((line, key.as_str()), (Some(3), "cloth.height"));
        assert!(msg.contains("1..=2048"), "{msg}");

        let (line, key, msg) = scene_err(&format!(
            "{GRID}[constraints]\nstructural = {{ stiffness = 1.5 }}\n"
        ));
        assert_eq!(
            (line, key.as_str()),
            (Some(5), "constraints.structural.stiffness")
        );
        assert!(msg.contains("0..=1"), "{msg}");

        let src =
            format!("{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n");
        let (line, key, msg) = scene_err(&src);
        assert_eq!((line, key.as_str()), (Some(7), "colliders[0].radius"));
        assert!(msg.contains("(0, 1000000]"), "{msg}");

        let src = format!("{GRID}[[pins]]\nselect = \"list\"\nparticles = [[0, 0], [9, 1]]\n");
        let (line, key, msg) = scene_err(&src);
        assert_eq!((line, key.as_str()), (Some(6), "pins[0].particles[1]"));
        assert!(msg.contains("8 x 6"), "{msg}");

        let (line, key, _) = scene_err("[cloth]\nwidth = 1\nheight = 1\n");
        assert_eq!((line, key.as_str()), (Some(2), "cloth.width"));
    }

    #[test]
    fn collider_keys_must_fit_the_shape() {
        let src = format!("{GRID}[[colliders]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\n");
        let (line, key, msg) = scene_err(&src);
        assert_eq!((line, key.as_str()), (Some(5), "colliders[0].shape"));
        assert!(msg.contains("needs `radius`"), "{msg}");
        let src = format!(
            "{GRID}[[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 2\n"
        );
        let (line, key, msg) = scene_err(&src);
        assert_eq!((line, key.as_str()), (Some(8), "colliders[0].radius"));
        assert!(msg.contains("not used"), "{msg}");
        let src = format!(
            "{GRID}[[colliders]]\nshape = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n"
        );
        let (_, key, _) = scene_err(&src);
        assert_eq!(key, "colliders[0].normal");
    }

    #[test]
    fn validate_names_keys_of_edited_scenes() {
        let mut s = Scene::minimal(8, 8);
        s.validate().unwrap();
        s.solver.substeps = 0;
        let e = s.validate().unwrap_err().to_string();
        assert!(
            e.contains("solver.substeps") && e.contains("1..=1000"),
            "{e}"
        );
    }

    #[test]
    fn syntax_errors_have_a_line() {
        match Scene::from_toml_str("[cloth]\nwidth = 8\nheight = 8\n[solver\n") {
            Err(Error::Scene { line, .. }) => assert_eq!(line, Some(4)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn paths_interpolate_and_hold() {
        let k = |t: f64, y: f64| Keyframe {
            t,
            offset: [0.0, y, 0.0],
        };
        let path = [k(1.0, 0.0), k(3.0, -2.0), k(3.0, 5.0)];
        assert_eq!(path_offset(&path, 0.0)[1], 0.0);
        assert_eq!(path_offset(&path, 2.0)[1], -1.0);
        assert_eq!(path_offset(&path, 2.5)[1], -1.5);
        assert_eq!(path_offset(&path, 10.0)[1], 5.0);
        assert_eq!(path_offset(&[], 1.0), [0.0; 3]);
        assert!(path_moves(&path, 1.5, 1.6));
        assert!(!path_moves(&path, 3.5, 4.0));
        assert!(!path_moves(&path, 0.0, 0.9));
    }

    #[test]
    fn resize_keeps_the_width_in_metres() {
        let mut s = Scene::builtin("drape").unwrap();
        let before = s.cloth.spacing * (s.cloth.width - 1) as f32;
        s.resize(16, 16);
        s.validate().unwrap();
        let after = s.cloth.spacing * 15.0;
        assert!((before - after).abs() < 1e-5);
    }
}
