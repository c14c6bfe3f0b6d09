//! A whole run as one USD file: the cloth's mesh with time-sampled points and normals, the
//! colliders as prims, the frame rate, the time range, the units and the up axis, so that
//! usdview, Blender and Houdini play the animation from one file.
//!
//! [`UsdAnimation`] collects frames as [`Mesh`]es (positions, faces, UVs, normals), not as the
//! grid, so any cloth that makes a `Mesh` per frame can write it. Nothing is written until
//! [`UsdAnimation::write`], which writes the whole file through [`gpgpu_core::fsutil`] (a
//! temporary name, then a rename): a run cut off before it leaves no file, never a partial one.
//!
//! Layout of the file (`defaultPrim = "World"`):
//! - `/World/Cloth`: a `Mesh` whose `xformOp:translate` (double precision) is the run's origin
//!   and whose `points` (float, relative to it) and `normals` are sampled at every written frame;
//!   `faceVertexCounts`, `faceVertexIndices` and the face-varying `primvars:st` are written once,
//!   or as time samples at the frames where they change (a torn cloth splits particles, so its
//!   points grow in number and its faces point at the new copies: each sample is a complete
//!   mesh of that frame);
//! - `/World/Colliders/<Shape>_<k>`: `Sphere`, `Capsule`, `Plane`, `Cube` (a box, and an oriented
//!   box with `xformOp:orient`), placed by `xformOp:translate`, time-sampled where the collider
//!   moves on a path.
//!
//! Time codes are frame numbers; `timeCodesPerSecond` and `framesPerSecond` are both frames per
//! simulated second.

mod read;

use std::path::Path;
use std::sync::Arc;

use glam::{DQuat, DVec3};
use openusd::gf;
use openusd::sdf::{self, ChildrenKey, FieldKey, SpecType, Specifier, Value, Variability};

pub use read::UsdCloth;

use crate::error::{Error, Result};
use crate::export::{Mesh, Overwrite};
use crate::scene::{ColliderSpec, Keyframe, Scene, path_angle, path_offset};
use crate::volume::Volume;

/// The cloth's prim.
pub const CLOTH_PRIM: &str = "/World/Cloth";
/// The prim under which the colliders are.
pub const COLLIDERS_PRIM: &str = "/World/Colliders";

/// The file a run writes into its output folder.
pub const FILE_NAME: &str = "cloth.usda";

/// A collider's shape, in world coordinates at offset zero of its path.
#[derive(Clone, Debug, PartialEq)]
pub enum UsdShape {
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// The segment `a`-`b` swept by a sphere of `radius`.
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
    /// The plane through `point` with unit `normal`, drawn as a square of side `size`.
    Plane {
        point: [f64; 3],
        normal: [f64; 3],
        size: f64,
    },
    /// A box of half extents `half`, turned by `rotation` (box to world; identity for an
    /// axis-aligned box).
    Box {
        center: [f64; 3],
        half: [f64; 3],
        rotation: DQuat,
    },
    /// A mesh collider's mesh (body frame, metres), its origin at `center`, turned by
    /// `rotation` (body to world).
    Mesh {
        center: [f64; 3],
        rotation: DQuat,
        mesh: mesh::Mesh,
    },
}

/// A collider: its shape and the offsets it moves by over time.
#[derive(Clone, Debug, PartialEq)]
pub struct UsdCollider {
    pub shape: UsdShape,
    /// The scene's path (offset against time, s); empty for a collider that stays put.
    pub path: Vec<Keyframe>,
    /// The axis (unit) a turning collider's keyframe angles turn it about; `None` for one
    /// that does not turn.
    pub turn_axis: Option<[f64; 3]>,
}

impl UsdCollider {
    /// The collider of a scene's `[[colliders]]` entry, with the defaults the solver uses; a
    /// plane is drawn as a square of side `plane_size`, a mesh collider by the mesh its field
    /// was baked from (`None` for a field read from a file, which has no mesh).
    pub fn from_spec(
        c: &ColliderSpec,
        volume: Option<&Volume>,
        plane_size: f64,
    ) -> Option<UsdCollider> {
        let h = crate::model::host_collider(c);
        let turns = c.path.iter().any(|k| k.angle.is_some_and(|a| a != 0.0));
        let turn_axis = turns.then_some(h.turn_axis);
        let f = |v: [f32; 3]| v.map(f64::from);
        let shape = match h.kind {
            crate::model::collider_kind::SPHERE => UsdShape::Sphere {
                center: h.center,
                radius: h.radius as f64,
            },
            crate::model::collider_kind::CAPSULE => UsdShape::Capsule {
                a: h.center,
                b: h.b,
                radius: h.radius as f64,
            },
            crate::model::collider_kind::PLANE => UsdShape::Plane {
                point: h.center,
                normal: f(h.axis),
                size: plane_size,
            },
            crate::model::collider_kind::MESH => {
                let m = volume?.mesh.as_ref()?;
                UsdShape::Mesh {
                    center: h.center,
                    rotation: turned(h.turn_axis, h.angle),
                    mesh: m.clone(),
                }
            }
            kind => {
                // `rot` holds the rows of world-to-box, so its rows are box-to-world's columns.
                let rotation = if kind == crate::model::collider_kind::ORIENTED_BOX {
                    let col = |r: usize| {
                        DVec3::new(h.rot[r][0] as f64, h.rot[r][1] as f64, h.rot[r][2] as f64)
                    };
                    DQuat::from_mat3(&glam::DMat3::from_cols(col(0), col(1), col(2))).normalize()
                } else {
                    DQuat::IDENTITY
                };
                UsdShape::Box {
                    center: h.center,
                    half: f(h.axis),
                    rotation,
                }
            }
        };
        Some(UsdCollider {
            shape,
            path: c.path.clone(),
            turn_axis,
        })
    }

    /// Every collider of `scene` (the mesh colliders' fields in `volumes`, as
    /// [`crate::Cloth::collider_volumes`] gives them), planes drawn `plane_size` across; a
    /// field read from a file has no mesh and is left out.
    pub fn from_scene(
        scene: &Scene,
        volumes: &[Option<Arc<Volume>>],
        plane_size: f64,
    ) -> Vec<UsdCollider> {
        (scene.colliders.iter().enumerate())
            .filter_map(|(k, c)| {
                let v = volumes.get(k).and_then(|v| v.as_deref());
                UsdCollider::from_spec(c, v, plane_size)
            })
            .collect()
    }

    /// The prim's type and the base of its name.
    fn type_name(&self) -> &'static str {
        match self.shape {
            UsdShape::Sphere { .. } => "Sphere",
            UsdShape::Capsule { .. } => "Capsule",
            UsdShape::Plane { .. } => "Plane",
            UsdShape::Box { .. } => "Cube",
            UsdShape::Mesh { .. } => "Mesh",
        }
    }

    /// The point `xformOp:translate` places at offset zero.
    fn anchor(&self) -> DVec3 {
        DVec3::from(match &self.shape {
            UsdShape::Sphere { center, .. }
            | UsdShape::Box { center, .. }
            | UsdShape::Mesh { center, .. } => *center,
            UsdShape::Capsule { a, b, .. } => [0, 1, 2].map(|i| (a[i] + b[i]) * 0.5),
            UsdShape::Plane { point, .. } => *point,
        })
    }
}

/// The body-to-world turn of `degrees` about `axis` (unit).
fn turned(axis: [f64; 3], degrees: f64) -> DQuat {
    DQuat::from_axis_angle(DVec3::from(axis), degrees.to_radians())
}

/// One written frame, as the file stores it.
struct Frame {
    time: f64,
    points: Vec<gf::Vec3f>,
    normals: Vec<gf::Vec3f>,
    extent: [gf::Vec3f; 2],
}

/// A value written once, or sampled at the frames where it changes.
struct Changing<T> {
    samples: Vec<(f64, T)>,
}

impl<T: PartialEq> Changing<T> {
    fn push(&mut self, time: f64, v: T) {
        if self.samples.last().is_none_or(|(_, last)| *last != v) {
            self.samples.push((time, v));
        }
    }
}

/// The frames of a run, collected for one USD file.
pub struct UsdAnimation {
    time_codes_per_second: f64,
    origin: DVec3,
    up_axis: &'static str,
    frames: Vec<Frame>,
    counts: Changing<Vec<i32>>,
    indices: Changing<Vec<i32>>,
    uvs: Changing<Vec<gf::Vec2f>>,
    colliders: Vec<UsdCollider>,
}

impl UsdAnimation {
    /// An empty animation at `frames_per_second` (time codes are frame numbers), with points
    /// stored relative to `origin` (world coordinates, metres; the mesh prim's translation), so
    /// that the file's single-precision points keep their precision far from zero. The up axis
    /// is Y and one unit is a metre.
    pub fn new(frames_per_second: f64, origin: [f64; 3]) -> Result<UsdAnimation> {
        if !(frames_per_second.is_finite() && frames_per_second > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "USD frames per second {frames_per_second}: expected a positive number"
            )));
        }
        Ok(UsdAnimation {
            time_codes_per_second: frames_per_second,
            origin: DVec3::from(origin),
            up_axis: "Y",
            frames: Vec::new(),
            counts: Changing { samples: vec![] },
            indices: Changing { samples: vec![] },
            uvs: Changing { samples: vec![] },
            colliders: Vec::new(),
        })
    }

    /// The animation of a cloth scene: frames per second `1 / dt`, the colliders of the scene
    /// (planes drawn `plane_size` across), points relative to `origin`.
    pub fn for_scene(
        scene: &Scene,
        volumes: &[Option<Arc<Volume>>],
        origin: [f64; 3],
        plane_size: f64,
    ) -> Result<UsdAnimation> {
        // 1 / dt of a dt given to 17 digits (1/60 as 0.016666666666666666) is an integer but
        // for its last bit: keep the integer.
        let fps = 1.0 / scene.solver.dt;
        let fps = if (fps - fps.round()).abs() < 1e-9 * fps {
            fps.round()
        } else {
            fps
        };
        let mut a = UsdAnimation::new(fps, origin)?;
        a.colliders = UsdCollider::from_scene(scene, volumes, plane_size);
        Ok(a)
    }

    /// Adds a collider.
    pub fn add_collider(&mut self, c: UsdCollider) {
        self.colliders.push(c);
    }

    /// Frames collected so far.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame was collected.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The time code of the last frame collected.
    pub fn last_time(&self) -> Option<f64> {
        self.frames.last().map(|f| f.time)
    }

    /// Adds the mesh of frame `time` (a time code: the frame number). Times must increase; the
    /// mesh must have triangles, no index past its positions, and a normal and a UV per
    /// position.
    pub fn push(&mut self, time: f64, mesh: &Mesh) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidArgument(format!("USD frame {time}: {m}")));
        if !time.is_finite() || self.last_time().is_some_and(|t| time <= t) {
            return bad(format!(
                "time codes must increase (the last one is {:?})",
                self.last_time()
            ));
        }
        let n = mesh.positions.len();
        if mesh.triangles.is_empty() {
            return bad(
                "the mesh has no triangles (a rope is written as lines, which USD output does \
                 not take: use OBJ or PLY)"
                    .into(),
            );
        }
        if mesh.normals.len() != n || mesh.uvs.len() != n {
            return bad(format!(
                "{n} positions but {} normals and {} UVs",
                mesh.normals.len(),
                mesh.uvs.len()
            ));
        }
        if let Some(t) = mesh
            .triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= n))
        {
            return bad(format!(
                "triangle {t:?} names a vertex past the {n} positions"
            ));
        }
        let points: Vec<gf::Vec3f> = (mesh.positions.iter())
            .map(|p| {
                let l = DVec3::from(*p) - self.origin;
                gf::Vec3f::from([l.x as f32, l.y as f32, l.z as f32])
            })
            .collect();
        if let Some(i) = points
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        {
            return bad(format!("vertex {i} is not finite: {:?}", mesh.positions[i]));
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &points {
            for (k, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
        self.counts.push(time, vec![3; mesh.triangles.len()]);
        self.indices.push(
            time,
            mesh.triangles.iter().flatten().map(|&i| i as i32).collect(),
        );
        self.uvs.push(
            time,
            (mesh.triangles.iter().flatten())
                .map(|&i| gf::Vec2f::from(mesh.uvs[i as usize]))
                .collect(),
        );
        self.frames.push(Frame {
            time,
            points,
            normals: mesh.normals.iter().map(|&v| gf::Vec3f::from(v)).collect(),
            extent: [lo.into(), hi.into()],
        });
        Ok(())
    }

    /// The whole file as USD scene description.
    pub fn to_data(&self) -> Result<sdf::Data> {
        let (Some(first), Some(last)) = (self.frames.first(), self.frames.last()) else {
            return Err(Error::InvalidArgument(
                "a USD animation needs at least one frame".into(),
            ));
        };
        let mut d = Doc {
            data: sdf::Data::new(),
        };
        let root = d
            .data
            .create_spec(sdf::Path::abs_root(), SpecType::PseudoRoot);
        root.add(
            ChildrenKey::PrimChildren,
            Value::TokenVec(vec!["World".into()]),
        );
        root.add(FieldKey::DefaultPrim, Value::Token("World".into()));
        root.add(
            FieldKey::Documentation,
            Value::String("gpgpu cloth: a cloth run, one time sample per written frame".into()),
        );
        root.add(FieldKey::StartTimeCode, Value::Double(first.time));
        root.add(FieldKey::EndTimeCode, Value::Double(last.time));
        root.add(
            FieldKey::TimeCodesPerSecond,
            Value::Double(self.time_codes_per_second),
        );
        root.add(
            FieldKey::FramesPerSecond,
            Value::Double(self.time_codes_per_second),
        );
        root.add("upAxis", Value::Token(self.up_axis.into()));
        root.add("metersPerUnit", Value::Double(1.0));

        let mut world_children = vec!["Cloth"];
        if !self.colliders.is_empty() {
            world_children.push("Colliders");
        }
        d.prim("/World", "Xform", &world_children, vec![])?;
        self.cloth_prim(&mut d)?;
        if !self.colliders.is_empty() {
            self.collider_prims(&mut d, first.time, last.time)?;
        }
        Ok(d.data)
    }

    fn cloth_prim(&self, d: &mut Doc) -> Result<()> {
        let sampled = |f: &dyn Fn(&Frame) -> Value| -> Attr {
            Attr::Samples(self.frames.iter().map(|fr| (fr.time, f(fr))).collect())
        };
        let changing = |c: &Changing<Vec<i32>>| -> Attr {
            match c.samples.as_slice() {
                [(_, v)] => Attr::Default(Value::IntVec(v.clone())),
                s => Attr::Samples(
                    s.iter()
                        .map(|(t, v)| (*t, Value::IntVec(v.clone())))
                        .collect(),
                ),
            }
        };
        let st = match self.uvs.samples.as_slice() {
            [(_, v)] => Attr::Default(Value::Vec2fVec(v.clone())),
            s => Attr::Samples(
                s.iter()
                    .map(|(t, v)| (*t, Value::Vec2fVec(v.clone())))
                    .collect(),
            ),
        };
        let o = self.origin;
        let props = vec![
            Prop::uniform("doubleSided", "bool", Attr::Default(Value::Bool(true))),
            Prop::uniform(
                "subdivisionScheme",
                "token",
                Attr::Default(Value::Token("none".into())),
            ),
            Prop::varying("faceVertexCounts", "int[]", changing(&self.counts)),
            Prop::varying("faceVertexIndices", "int[]", changing(&self.indices)),
            Prop::varying(
                "points",
                "point3f[]",
                sampled(&|f| Value::Vec3fVec(f.points.clone())),
            ),
            Prop::varying(
                "normals",
                "normal3f[]",
                sampled(&|f| Value::Vec3fVec(f.normals.clone())),
            )
            .interpolation("vertex"),
            Prop::varying(
                "extent",
                "float3[]",
                sampled(&|f| Value::Vec3fVec(f.extent.to_vec())),
            ),
            Prop::varying("primvars:st", "texCoord2f[]", st).interpolation("faceVarying"),
            Prop::varying(
                "xformOp:translate",
                "double3",
                Attr::Default(Value::Vec3d([o.x, o.y, o.z].into())),
            ),
            xform_order(&["xformOp:translate"]),
        ];
        d.prim(CLOTH_PRIM, "Mesh", &[], props)
    }

    fn collider_prims(&self, d: &mut Doc, start: f64, end: f64) -> Result<()> {
        let names: Vec<String> = (self.colliders.iter().enumerate())
            .map(|(k, c)| format!("{}_{k}", c.type_name()))
            .collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        d.prim(COLLIDERS_PRIM, "Scope", &refs, vec![])?;
        let fps = self.time_codes_per_second;
        for (c, name) in self.colliders.iter().zip(&names) {
            let anchor = c.anchor();
            let at = |t: f64| {
                let p = anchor + DVec3::from(path_offset(&c.path, t));
                Value::Vec3d([p.x, p.y, p.z].into())
            };
            // The path is linear between its keyframes, as USD interpolates time samples: a
            // sample at each keyframe inside the run and at both ends is exact.
            let moves = c.path.windows(2).any(|w| w[0].offset != w[1].offset);
            let translate = if moves {
                let mut times = vec![start];
                times.extend(
                    (c.path.iter())
                        .map(|k| k.t * fps)
                        .filter(|&t| t > start && t < end),
                );
                times.push(end);
                times.dedup();
                Attr::Samples(times.into_iter().map(|t| (t, at(t / fps))).collect())
            } else {
                Attr::Default(at(0.0))
            };
            let mut props = vec![Prop::varying("xformOp:translate", "double3", translate)];
            let f = |v: f64| Attr::Default(Value::Double(v));
            let extent = |h: [f64; 3]| {
                let h = h.map(|v| v as f32);
                Attr::Default(Value::Vec3fVec(vec![
                    [-h[0], -h[1], -h[2]].into(),
                    h.into(),
                ]))
            };
            let mut order = vec!["xformOp:translate"];
            let orient = |q: DQuat| {
                Prop::varying(
                    "xformOp:orient",
                    "quatf",
                    Attr::Default(Value::Quatf(gf::Quatf {
                        w: q.w as f32,
                        x: q.x as f32,
                        y: q.y as f32,
                        z: q.z as f32,
                    })),
                )
            };
            match &c.shape {
                UsdShape::Sphere { radius, .. } => {
                    props.push(Prop::varying("radius", "double", f(*radius)));
                    props.push(Prop::varying("extent", "float3[]", extent([*radius; 3])));
                }
                UsdShape::Capsule { a, b, radius } => {
                    let ab = DVec3::from(*b) - DVec3::from(*a);
                    let len = ab.length();
                    let q = if len > 0.0 {
                        DQuat::from_rotation_arc(DVec3::Z, ab / len)
                    } else {
                        DQuat::IDENTITY
                    };
                    props.push(orient(q));
                    order.push("xformOp:orient");
                    props.push(Prop::uniform(
                        "axis",
                        "token",
                        Attr::Default(Value::Token("Z".into())),
                    ));
                    props.push(Prop::varying("height", "double", f(len)));
                    props.push(Prop::varying("radius", "double", f(*radius)));
                    props.push(Prop::varying(
                        "extent",
                        "float3[]",
                        extent([*radius, *radius, len * 0.5 + radius]),
                    ));
                }
                UsdShape::Plane { normal, size, .. } => {
                    let n = DVec3::from(*normal).normalize_or(DVec3::Y);
                    props.push(orient(DQuat::from_rotation_arc(DVec3::Y, n)));
                    order.push("xformOp:orient");
                    props.push(Prop::uniform(
                        "axis",
                        "token",
                        Attr::Default(Value::Token("Y".into())),
                    ));
                    props.push(Prop::varying("width", "double", f(*size)));
                    props.push(Prop::varying("length", "double", f(*size)));
                    props.push(Prop::uniform(
                        "doubleSided",
                        "bool",
                        Attr::Default(Value::Bool(true)),
                    ));
                    props.push(Prop::varying(
                        "extent",
                        "float3[]",
                        extent([size * 0.5, 0.0, size * 0.5]),
                    ));
                }
                UsdShape::Box { half, rotation, .. } => {
                    if *rotation != DQuat::IDENTITY || c.turn_axis.is_some() {
                        props.push(orient(*rotation));
                        order.push("xformOp:orient");
                    }
                    props.push(Prop::varying(
                        "xformOp:scale",
                        "double3",
                        Attr::Default(Value::Vec3d((*half).into())),
                    ));
                    order.push("xformOp:scale");
                    props.push(Prop::varying("size", "double", f(2.0)));
                    props.push(Prop::varying("extent", "float3[]", extent([1.0; 3])));
                }
                UsdShape::Mesh { rotation, mesh, .. } => {
                    props.push(orient(*rotation));
                    order.push("xformOp:orient");
                    let triangles = &mesh.triangles;
                    let (lo, hi) = mesh.bounds().unwrap_or_default();
                    let vec3f = |v: &[[f32; 3]]| v.iter().map(|&p| p.into()).collect();
                    props.push(Prop::varying(
                        "points",
                        "point3f[]",
                        Attr::Default(Value::Vec3fVec(vec3f(&mesh.positions))),
                    ));
                    props.push(Prop::varying(
                        "faceVertexCounts",
                        "int[]",
                        Attr::Default(Value::IntVec(vec![3; triangles.len()])),
                    ));
                    props.push(Prop::varying(
                        "faceVertexIndices",
                        "int[]",
                        Attr::Default(Value::IntVec(
                            triangles.iter().flatten().map(|&i| i as i32).collect(),
                        )),
                    ));
                    props.push(Prop::varying(
                        "extent",
                        "float3[]",
                        Attr::Default(Value::Vec3fVec(vec3f(&[lo, hi]))),
                    ));
                }
            }
            // A turning collider's orientation at every frame: USD interpolates quaternions
            // the short way, which a turn of more than half a revolution between keyframes is
            // not.
            if let Some(axis) = c.turn_axis
                && let Some(o) = props.iter_mut().find(|p| p.name == "xformOp:orient")
            {
                let base = match &c.shape {
                    UsdShape::Box { rotation, .. } | UsdShape::Mesh { rotation, .. } => *rotation,
                    _ => DQuat::IDENTITY,
                };
                let n = (end - start).max(0.0).round() as usize;
                let samples = (0..=n)
                    .map(|k| {
                        let t = start + k as f64;
                        let turn = DQuat::from_axis_angle(
                            DVec3::from(axis),
                            path_angle(&c.path, t / fps).to_radians(),
                        );
                        let q = (turn * base).normalize();
                        let v = Value::Quatf(gf::Quatf {
                            w: q.w as f32,
                            x: q.x as f32,
                            y: q.y as f32,
                            z: q.z as f32,
                        });
                        (t, v)
                    })
                    .collect();
                *o = Prop::varying("xformOp:orient", "quatf", Attr::Samples(samples));
            }
            props.push(xform_order(&order));
            d.prim(
                &format!("{COLLIDERS_PRIM}/{name}"),
                c.type_name(),
                &[],
                props,
            )?;
        }
        Ok(())
    }

    /// Writes the file at `path` as USDA text (replacing one there only with
    /// [`Overwrite::Replace`]), atomically: the whole file appears at once or not at all.
    ///
    /// Not the binary `.usdc`: the crate writer of openusd 0.6 (the last release that builds
    /// with this toolchain) makes files that USD's own library refuses to open.
    pub fn write(&self, path: impl AsRef<Path>, overwrite: Overwrite) -> Result<()> {
        let path = path.as_ref();
        let data = self.to_data()?;
        gpgpu_core::fsutil::write_atomic_with(path, overwrite, |f| {
            openusd::usda::TextWriter::write(&data, f)
                .map_err(|e| std::io::Error::other(format!("{e:#}")))
        })
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// An attribute's value: one for all time, or samples.
enum Attr {
    Default(Value),
    Samples(Vec<(f64, Value)>),
}

/// An attribute of a prim.
struct Prop {
    name: &'static str,
    type_name: &'static str,
    uniform: bool,
    value: Attr,
    interpolation: Option<&'static str>,
}

impl Prop {
    fn varying(name: &'static str, type_name: &'static str, value: Attr) -> Prop {
        Prop {
            name,
            type_name,
            uniform: false,
            value,
            interpolation: None,
        }
    }

    fn uniform(name: &'static str, type_name: &'static str, value: Attr) -> Prop {
        Prop {
            uniform: true,
            ..Prop::varying(name, type_name, value)
        }
    }

    fn interpolation(self, how: &'static str) -> Prop {
        Prop {
            interpolation: Some(how),
            ..self
        }
    }
}

fn xform_order(ops: &[&str]) -> Prop {
    Prop::uniform(
        "xformOpOrder",
        "token[]",
        Attr::Default(Value::TokenVec(ops.iter().map(|&s| s.into()).collect())),
    )
}

/// Scene description under construction.
struct Doc {
    data: sdf::Data,
}

impl Doc {
    /// Defines the prim at `path` of `type_name` with child prims `children` and `props`.
    fn prim(
        &mut self,
        path: &str,
        type_name: &str,
        children: &[&str],
        props: Vec<Prop>,
    ) -> Result<()> {
        let p = usd_path(path)?;
        let spec = self.data.create_spec(p.clone(), SpecType::Prim);
        spec.add(FieldKey::Specifier, Value::Specifier(Specifier::Def));
        spec.add(FieldKey::TypeName, Value::Token(type_name.into()));
        if !children.is_empty() {
            spec.add(
                ChildrenKey::PrimChildren,
                Value::TokenVec(children.iter().map(|&c| c.into()).collect()),
            );
        }
        if !props.is_empty() {
            spec.add(
                ChildrenKey::PropertyChildren,
                Value::TokenVec(props.iter().map(|a| a.name.into()).collect()),
            );
        }
        for a in props {
            let ap = p
                .append_property(a.name)
                .map_err(|e| Error::InvalidArgument(format!("USD property {}: {e}", a.name)))?;
            let s = self.data.create_spec(ap, SpecType::Attribute);
            s.add(FieldKey::TypeName, Value::Token(a.type_name.into()));
            if a.uniform {
                s.add(
                    FieldKey::Variability,
                    Value::Variability(Variability::Uniform),
                );
            }
            if let Some(i) = a.interpolation {
                s.add("interpolation", Value::Token(i.into()));
            }
            match a.value {
                Attr::Default(v) => s.add(FieldKey::Default, v),
                Attr::Samples(v) => s.add(FieldKey::TimeSamples, Value::TimeSamples(v)),
            }
        }
        Ok(())
    }
}

fn usd_path(path: &str) -> Result<sdf::Path> {
    sdf::path(path).map_err(|e| Error::InvalidArgument(format!("USD path {path}: {e}")))
}
