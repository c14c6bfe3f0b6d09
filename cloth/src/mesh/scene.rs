//! The mesh cloth's scene format: a mesh (a file or a built-in), its placement, a material in
//! physical units, the solver, pins by vertex or region, and the grid cloth's colliders.
//!
//! ```toml
//! name = "tablecloth"
//! [cloth]
//! builtin = { shape = "disc", size = 0.9, resolution = 24 }   # or: mesh = "tablecloth.obj"
//! rotate = [-90, 0, 0]          # degrees about x, then y, then z
//! translate = [0, 0.85, 0]      # metres
//! [material]
//! density = 0.15                # kg/m^2
//! stretch_stiffness = 2000      # N/m
//! bending_stiffness = 2e-6      # N m
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scene::{ColliderSpec, CollisionSpec, Keyframe, PhysicsSpec, SolverSpec};

/// A mesh cloth scene. `[cloth]` names the mesh; `[solver]`, `[physics]`, `[[colliders]]` and
/// `[collision]` are the grid cloth's tables, with the same keys and ranges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshScene {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub cloth: MeshSource,
    #[serde(default)]
    pub material: Material,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub pins: Vec<MeshPinSpec>,
    #[serde(default)]
    pub colliders: Vec<ColliderSpec>,
    #[serde(default)]
    pub collision: CollisionSpec,
    /// The folder a relative `cloth.mesh` is found in (the scene file's); not a key.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// Which mesh, and where it goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSource {
    /// A mesh file (OBJ, glTF/GLB, PLY or STL), relative to the scene file. Exactly one of
    /// `mesh` and `builtin`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// A mesh made by code.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<BuiltinMesh>,
    /// Which object of the file, by its name or its index; absent: the file must hold one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    /// Uniform scale from the file's units to metres, `(0, 1e6]`.
    #[serde(default = "one")]
    pub scale: f32,
    /// Rotation in degrees about x, then y, then z (after the scale).
    #[serde(default)]
    pub rotate: [f32; 3],
    /// Translation in metres (after the rotation); the cloth's local origin.
    #[serde(default)]
    pub translate: [f64; 3],
    /// Vertices closer than this (in the file's units) are welded into one particle; absent:
    /// a millionth of the bounding box's diagonal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weld: Option<f32>,
}

/// The meshes made by code ([`mesh::shapes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltinShape {
    /// An irregular Delaunay triangulation of a square of side `size`.
    Square,
    /// An irregular Delaunay triangulation of a disc of radius `size`.
    Disc,
    /// An open tube of radius `size` and `height`.
    Cylinder,
    /// The grid cloth's grid: `size` wide, `height` tall, two triangles a cell.
    Grid,
}

/// A built-in mesh, in the xy plane (the cylinder along y), in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuiltinMesh {
    pub shape: BuiltinShape,
    /// Side (square, grid width) or radius (disc, cylinder), metres, `(0, 1e4]`.
    pub size: f32,
    /// Cylinder and grid height, metres; absent: `size`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f32>,
    /// Vertices along a side (square, grid x), rings (disc), vertices around (cylinder),
    /// `2..=4096`.
    pub resolution: u32,
    /// Square only: the spacing grows by this factor across the square, `[1, 100]`.
    #[serde(default = "one")]
    pub grading: f32,
    /// The jitter of the irregular shapes.
    #[serde(default = "one_u64")]
    pub seed: u64,
}

/// How bending is modelled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BendingModel {
    /// A dihedral-angle constraint across every interior edge, its rest angle from the input.
    #[default]
    Dihedral,
    /// No bending constraints.
    None,
}

/// The fabric, in SI units. Compliances follow from it per constraint, so one material
/// behaves alike at any mesh resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Mass per area, kg/m^2, `(0, 100]`; a vertex gets a third of each of its triangles.
    pub density: f32,
    /// Membrane stiffness, N/m, `(0, 1e9]`: an even stretch by strain e stores
    /// `stretch_stiffness * e^2 / 2` joules per square metre. Edge (i, j) of rest length L gets
    /// the XPBD compliance `L^2 / (stretch_stiffness * A)` m/N, A a third of the area of its
    /// triangles.
    pub stretch_stiffness: f32,
    /// Bending stiffness, N m, `[0, 1e3]`: an interior edge e bent by angle t from rest stores
    /// `bending_stiffness * 3 |e|^2 / (A1 + A2) * t^2 / 2` joules (discrete shells), so its
    /// compliance is `(A1 + A2) / (3 bending_stiffness |e|^2)` 1/(N m). 0 turns bending off.
    pub bending_stiffness: f32,
    pub bending: BendingModel,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            density: 0.15,
            stretch_stiffness: 2000.0,
            bending_stiffness: 2e-6,
            bending: BendingModel::Dihedral,
        }
    }
}

/// A region of the rest mesh (world coordinates, after the transform).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxRegion {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// A ball of the rest mesh (world coordinates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereRegion {
    pub center: [f64; 3],
    pub radius: f64,
}

/// Vertices held on a path: the file's vertex indices, every vertex at rest in a box, in a
/// sphere, or all of these together. Later entries win for a vertex named twice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshPinSpec {
    /// Indices into the loaded mesh's vertices, 0-based: a PLY's, STL's or glTF's as the file
    /// lists them, an OBJ's one per position/UV pair in the order the faces first use them
    /// (the order of the written frames).
    #[serde(default)]
    pub vertices: Vec<u32>,
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub in_box: Option<BoxRegion>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<SphereRegion>,
    #[serde(default)]
    pub release_time: Option<f64>,
    #[serde(default)]
    pub path: Vec<Keyframe>,
}

fn one() -> f32 {
    1.0
}
fn one_u64() -> u64 {
    1
}

/// The built-in mesh cloth scenes.
const BUILTINS: &[(&str, &str)] = &[("tablecloth", include_str!("scenes/tablecloth.toml"))];

impl MeshScene {
    /// The built-in scenes' names.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTINS.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in scene by name; `None` where there is none of that name.
    pub fn builtin(name: &str) -> Option<Result<MeshScene>> {
        let (_, src) = BUILTINS.iter().find(|(n, _)| *n == name)?;
        Some(MeshScene::from_toml_named(
            src,
            &format!("builtin:{name}"),
            None,
        ))
    }

    /// Whether a scene text is a mesh cloth's: its `[cloth]` table names a `mesh` or a
    /// `builtin` (the grid cloth's has `width` and `height`).
    pub fn is_mesh_scene(src: &str) -> bool {
        let Ok(v) = src.parse::<toml::Table>() else {
            return false;
        };
        v.get("cloth")
            .and_then(|c| c.as_table())
            .is_some_and(|c| c.contains_key("mesh") || c.contains_key("builtin"))
    }

    /// Reads a scene file; a relative mesh path is taken from the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<MeshScene> {
        let path = path.as_ref();
        let src = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().map(Path::to_path_buf);
        MeshScene::from_toml_named(&src, &path.display().to_string(), dir)
    }

    /// Parses and checks a scene; `source_name` names it in errors.
    pub fn from_toml_named(
        src: &str,
        source_name: &str,
        base_dir: Option<PathBuf>,
    ) -> Result<MeshScene> {
        let mut s: MeshScene = toml::from_str(src).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|sp| {
                    let before = &src[..sp.start.min(src.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                    (Some(line), Some(col))
                })
                .unwrap_or((None, None));
            Error::Scene {
                source_name: source_name.into(),
                line,
                column,
                key: String::new(),
                message: e.message().to_string(),
            }
        })?;
        s.base_dir = base_dir;
        s.validate().map_err(|e| match e {
            Error::Scene {
                key,
                message,
                line,
                column,
                ..
            } => Error::Scene {
                source_name: source_name.into(),
                line,
                column,
                key,
                message,
            },
            e => e,
        })?;
        Ok(s)
    }

    /// The scene as TOML (what a run writes beside its output).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| Error::InvalidArgument(e.to_string()))
    }

    /// Checks every value against its range; the error names the key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: String, message: String| {
            Err(Error::Scene {
                source_name: if self.name.is_empty() {
                    "<scene>".into()
                } else {
                    self.name.clone()
                },
                line: None,
                column: None,
                key,
                message,
            })
        };
        let c = &self.cloth;
        match (&c.mesh, &c.builtin) {
            (Some(_), Some(_)) | (None, None) => {
                return bad(
                    "cloth".into(),
                    "give exactly one of `mesh` (a file) and `builtin` (a mesh made by code)"
                        .into(),
                );
            }
            _ => {}
        }
        let range = |key: &str, v: f64, lo: f64, hi: f64, open_lo: bool| {
            let ok = v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let b = if open_lo { "(" } else { "[" };
                bad(key.into(), format!("{v} is out of range {b}{lo}, {hi}]"))
            }
        };
        range("cloth.scale", c.scale as f64, 0.0, 1e6, true)?;
        for (k, v) in c.rotate.iter().enumerate() {
            range(&format!("cloth.rotate[{k}]"), *v as f64, -1e4, 1e4, false)?;
        }
        for (k, v) in c.translate.iter().enumerate() {
            range(&format!("cloth.translate[{k}]"), *v, -1e7, 1e7, false)?;
        }
        if let Some(w) = c.weld {
            range("cloth.weld", w as f64, 0.0, 1e6, false)?;
        }
        if let Some(b) = &c.builtin {
            range("cloth.builtin.size", b.size as f64, 0.0, 1e4, true)?;
            if let Some(h) = b.height {
                range("cloth.builtin.height", h as f64, 0.0, 1e4, true)?;
            }
            range(
                "cloth.builtin.resolution",
                b.resolution as f64,
                2.0,
                4096.0,
                false,
            )?;
            range("cloth.builtin.grading", b.grading as f64, 1.0, 100.0, false)?;
        }
        let m = &self.material;
        range("material.density", m.density as f64, 0.0, 100.0, true)?;
        range(
            "material.stretch_stiffness",
            m.stretch_stiffness as f64,
            0.0,
            1e9,
            true,
        )?;
        range(
            "material.bending_stiffness",
            m.bending_stiffness as f64,
            0.0,
            1e3,
            false,
        )?;
        let s = &self.solver;
        range("solver.dt", s.dt, 1e-4, 0.1, false)?;
        range("solver.substeps", s.substeps as f64, 1.0, 1000.0, false)?;
        range("solver.iterations", s.iterations as f64, 1.0, 1000.0, false)?;
        range("solver.omega", s.omega as f64, 0.0, 1.999_999, true)?;
        let p = &self.physics;
        for (k, g) in p.gravity.iter().enumerate() {
            range(
                &format!("physics.gravity[{k}]"),
                *g as f64,
                -1e4,
                1e4,
                false,
            )?;
        }
        range("physics.damping", p.damping as f64, 0.0, 1000.0, false)?;
        range(
            "collision.thickness",
            self.collision.thickness as f64,
            0.0,
            1.0,
            false,
        )?;
        for (i, pin) in self.pins.iter().enumerate() {
            if pin.vertices.is_empty() && pin.in_box.is_none() && pin.sphere.is_none() {
                return bad(
                    format!("pins[{i}]"),
                    "selects nothing: give `vertices`, `box` or `sphere`".into(),
                );
            }
            if let Some(s) = &pin.sphere {
                range(
                    &format!("pins[{i}].sphere.radius"),
                    s.radius,
                    0.0,
                    1e7,
                    true,
                )?;
            }
            if let Some(b) = &pin.in_box {
                if (0..3).any(|k| b.min[k].partial_cmp(&b.max[k]).is_none_or(|o| o.is_gt())) {
                    return bad(
                        format!("pins[{i}].box"),
                        "`min` must not exceed `max` on any axis".into(),
                    );
                }
            }
            if let Err((key, message)) = crate::scene::check_pin_path(i, &pin.path) {
                return bad(key, message);
            }
            if let Some(t) = pin.release_time {
                range(&format!("pins[{i}].release_time"), t, 0.0, 1e9, false)?;
            }
        }
        crate::scene::check_colliders(&self.colliders).map_err(|(key, message)| Error::Scene {
            source_name: self.name.clone(),
            line: None,
            column: None,
            key,
            message,
        })?;
        if let Some(i) =
            (self.colliders.iter()).position(|c| c.shape == crate::scene::ShapeKind::Mesh)
        {
            return bad(
                format!("colliders[{i}].shape"),
                "a mesh cloth takes no mesh colliders yet (a grid cloth does): use the \
                 analytic shapes"
                    .into(),
            );
        }
        if let Some(i) =
            (self.colliders.iter()).position(|c| c.path.iter().any(|k| k.angle.is_some()))
        {
            return bad(
                format!("colliders[{i}].path"),
                "a mesh cloth's colliders do not turn yet (a grid cloth's do): give the path \
                 offsets only"
                    .into(),
            );
        }
        Ok(())
    }
}
