//! Checks of a scene's values against their allowed ranges, each failure named by its key path.

use super::schema::{ColliderSpec, Keyframe, MAX_SIDE, PinSelect, Scene, ShapeKind};
use crate::error::{Error, Result};

/// One step of a key path: a table key or an array index.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Seg {
    Key(&'static str),
    Index(usize),
}

/// A validation failure: where (as a key path) and what.
#[derive(Debug)]
pub(super) struct Invalid {
    pub path: Vec<Seg>,
    pub message: String,
}

pub(super) type VResult = std::result::Result<(), Invalid>;

pub(super) fn key_string(path: &[Seg]) -> String {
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

    pub(super) fn check(&self) -> VResult {
        use Seg::{Index as I, Key as K};
        let c = &self.cloth;
        for (name, v) in [("width", c.width), ("height", c.height)] {
            if !(1..=MAX_SIDE).contains(&v) {
                return Err(Invalid {
                    path: vec![K("cloth"), K(name)],
                    message: format!(
                        "{v} is out of range: allowed from 1 to {MAX_SIDE} (1 only for a rope)"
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
        if let Some(v) = c.spacing_y {
            range_f32(&[K("cloth"), K("spacing_y")], v, 0.0, 1e3)?;
        }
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
                message: format!("{} is out of range: allowed from 0.0001 to 0.1 s", s.dt),
            });
        }
        range_u32(&[K("solver"), K("substeps")], s.substeps, 1, 1000)?;
        range_u32(&[K("solver"), K("iterations")], s.iterations, 1, 1000)?;
        if !(s.omega.is_finite() && s.omega > 0.0 && s.omega < 2.0) {
            return Err(Invalid {
                path: vec![K("solver"), K("omega")],
                message: format!("{} is out of range: allowed above 0 and below 2", s.omega),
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
            refuse_turns(&[&p[..], &[K("path")]].concat(), &pin.path, "a pin")?;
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
        self.check_sheets()?;
        self.check_self_collision()
    }

    fn check_sheets(&self) -> VResult {
        use Seg::Key as K;
        let c = &self.cloth;
        let max_sheets = (MAX_SIDE / c.height).max(1);
        range_u32(&[K("cloth"), K("sheets")], c.sheets, 1, max_sheets)?;
        vec_f64(&[K("cloth"), K("sheet_offset")], &c.sheet_offset, 1e6)?;
        range_f32(&[K("cloth"), K("sheet_turn")], c.sheet_turn, -360.0, 360.0)?;
        if c.sheets > 1 {
            let refuse = |key: &'static str, what: &str| {
                Err(Invalid {
                    path: vec![K(key)],
                    message: format!(
                        "{what} does not work with several sheets yet (cloth.sheets = {})",
                        c.sheets
                    ),
                })
            };
            if !self.pins.is_empty() {
                return refuse("pins", "pinning");
            }
            if self.wind.is_some() {
                return refuse("wind", "wind");
            }
            if self.tearing.is_some() {
                return refuse("tearing", "tearing");
            }
            if !c.particle_mass.is_empty() {
                return refuse("cloth", "cloth.particle_mass");
            }
        }
        Ok(())
    }

    fn check_self_collision(&self) -> VResult {
        use Seg::Key as K;
        let Some(sc) = &self.self_collision else {
            return Ok(());
        };
        let at = |k: &'static str| vec![K("self_collision"), K(k)];
        let bad = |path: Vec<Seg>, message: String| Err(Invalid { path, message });
        let c = &self.cloth;
        if c.width < 2 || c.height < 2 {
            return bad(
                vec![K("self_collision")],
                format!("needs a sheet, not a rope ({} x {})", c.width, c.height),
            );
        }
        if self.tearing.is_some() {
            return bad(
                vec![K("self_collision")],
                "does not work with tearing yet".into(),
            );
        }
        let Some(limit) = self.constraints.stretch_limit else {
            return bad(
                vec![K("self_collision")],
                "needs constraints.stretch_limit: its bound on how close the particles of two \
                 intersecting triangles are is made from it"
                    .into(),
            );
        };
        let reach = c.contact_reach(limit);
        if let Some(t) = sc.thickness {
            if !(t.is_finite() && t > reach) {
                return bad(
                    at("thickness"),
                    format!(
                        "{t} m must exceed {reach:.6} m, the distance within which two particles \
                         of intersecting triangles lie at this spacing and stretch limit"
                    ),
                );
            }
            if t > 1e3 {
                return bad(
                    at("thickness"),
                    format!("{t} m is out of range (at most 1000)"),
                );
            }
        }
        range_f32(&at("filter"), sc.filter, 1.0, 100.0)?;
        range_u32(&at("iterations"), sc.iterations, 1, 100)?;
        range_u32(&at("rebuild"), sc.rebuild, 1, 100)?;
        range_f32(&at("static_friction"), sc.static_friction, 0.0, 10.0)?;
        range_f32(&at("kinetic_friction"), sc.kinetic_friction, 0.0, 10.0)?;
        if sc.kinetic_friction > sc.static_friction {
            return bad(
                at("kinetic_friction"),
                format!(
                    "{} is above static_friction {}: kinetic friction is at most static",
                    sc.kinetic_friction, sc.static_friction
                ),
            );
        }
        Ok(())
    }
}

/// The collider checks alone, for scenes that share the grid cloth's `[[colliders]]` (the mesh
/// cloth's): the failing key and what is wrong.
pub(crate) fn check_colliders(
    colliders: &[ColliderSpec],
) -> std::result::Result<(), (String, String)> {
    for (i, col) in colliders.iter().enumerate() {
        check_collider(i, col).map_err(|inv| (key_string(&inv.path), inv.message))?;
    }
    Ok(())
}

/// The path check of pin entry `i` (`pins[i].path`), for the mesh cloth's pins.
pub(crate) fn check_pin_path(
    i: usize,
    path: &[Keyframe],
) -> std::result::Result<(), (String, String)> {
    let at = [Seg::Key("pins"), Seg::Index(i), Seg::Key("path")];
    check_path(&at, path)
        .and_then(|()| refuse_turns(&at, path, "a pin"))
        .map_err(|inv| (key_string(&inv.path), inv.message))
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
        ShapeKind::Mesh => "mesh",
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
        ShapeKind::Mesh => (
            &[],
            &[
                "center",
                "axis",
                "angle",
                "mesh",
                "sdf",
                "bounds",
                "scale",
                "margin",
                "resolution",
                "sign",
            ],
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
        ("mesh", col.mesh.is_some()),
        ("sdf", col.sdf.is_some()),
        ("bounds", col.bounds.is_some()),
        ("scale", col.scale.is_some()),
        ("margin", col.margin.is_some()),
        ("resolution", col.resolution.is_some()),
        ("sign", col.sign.is_some()),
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
                    message: format!("{v} is out of range: allowed above 0, up to 1e6"),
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
    if col.shape == ShapeKind::Mesh {
        check_mesh_collider(col, &at)?;
    }
    check_path(&at("path"), &col.path)?;
    if !matches!(col.shape, ShapeKind::Mesh | ShapeKind::OrientedBox) {
        refuse_turns(&at("path"), &col.path, &format!("a {shape_name} collider"))?;
    }
    Ok(())
}

/// A mesh collider names one source; a `.npy` field needs its box.
fn check_mesh_collider(col: &ColliderSpec, at: &dyn Fn(&'static str) -> Vec<Seg>) -> VResult {
    let source = match (&col.mesh, &col.sdf) {
        (Some(m), None) => m,
        (None, Some(f)) => f,
        (m, _) => {
            return Err(Invalid {
                path: at(if m.is_some() { "sdf" } else { "shape" }),
                message: "shape = \"mesh\" takes one of `mesh` (a mesh file or builtin:NAME) \
                          and `sdf` (a baked field)"
                    .into(),
            });
        }
    };
    if source.trim().is_empty() {
        return Err(Invalid {
            path: at(if col.mesh.is_some() { "mesh" } else { "sdf" }),
            message: "names no file".into(),
        });
    }
    let npy = col
        .sdf
        .as_deref()
        .is_some_and(|f| f.to_ascii_lowercase().ends_with(".npy"));
    match (npy, &col.bounds) {
        (true, None) => {
            return Err(Invalid {
                path: at("sdf"),
                message: "a .npy field has no box in it: give `bounds = [x0, y0, z0, x1, y1, z1]` \
                          (the --bounds it was baked with)"
                    .into(),
            });
        }
        (false, Some(_)) => {
            return Err(Invalid {
                path: at("bounds"),
                message: "`bounds` is for a .npy field only (a mesh's box is fitted, a .ktx2 \
                          field holds its own)"
                    .into(),
            });
        }
        (true, Some(b)) => {
            for k in 0..3 {
                if !(b[k].is_finite() && b[k + 3].is_finite() && b[k] < b[k + 3]) {
                    return Err(Invalid {
                        path: at("bounds"),
                        message: format!(
                            "the {} range {}..{} is empty or not finite",
                            ["x", "y", "z"][k],
                            b[k],
                            b[k + 3]
                        ),
                    });
                }
            }
        }
        (false, None) => {}
    }
    if col.sdf.is_some() && (col.resolution.is_some() || col.sign.is_some()) {
        return Err(Invalid {
            path: at(if col.resolution.is_some() {
                "resolution"
            } else {
                "sign"
            }),
            message: "a baked field (`sdf`) is used as it is: `resolution` and `sign` are for a \
                      `mesh`"
                .into(),
        });
    }
    if let Some(s) = col.scale {
        pos_f32(&at("scale"), s, 1e6)?;
    }
    if let Some(m) = col.margin {
        range_f32(&at("margin"), m, 0.0, 1.0)?;
    }
    if let Some(r) = col.resolution
        && !(8..=512).contains(&r)
    {
        return Err(Invalid {
            path: at("resolution"),
            message: format!("{r} is out of range: allowed 8 to 512 voxels"),
        });
    }
    Ok(())
}

/// Keyframe `angle`s are refused where nothing can turn.
fn refuse_turns(p: &[Seg], path: &[Keyframe], what: &str) -> VResult {
    match path.iter().position(|k| k.angle.is_some()) {
        Some(j) => Err(Invalid {
            path: [p, &[Seg::Index(j), Seg::Key("angle")]].concat(),
            message: format!(
                "{what} does not turn: keyframe angles are for mesh and oriented_box colliders"
            ),
        }),
        None => Ok(()),
    }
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
        if let Some(a) = k.angle
            && !(a.is_finite() && a.abs() <= 1e6)
        {
            return Err(Invalid {
                path: [&kp[..], &[Seg::Key("angle")]].concat(),
                message: format!("{a} is out of range: allowed -1e6 to 1e6 degrees"),
            });
        }
    }
    Ok(())
}

fn range_f32(p: &[Seg], v: f32, lo: f32, hi: f32) -> VResult {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed from {lo} to {hi}"),
        })
    }
}

fn pos_f32(p: &[Seg], v: f32, hi: f32) -> VResult {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed above 0, up to {hi}"),
        })
    }
}

fn range_u32(p: &[Seg], v: u32, lo: u32, hi: u32) -> VResult {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Invalid {
            path: p.to_vec(),
            message: format!("{v} is out of range: allowed from {lo} to {hi}"),
        })
    }
}

fn vec_f32(p: &[Seg], v: &[f32; 3], max_abs: f32) -> VResult {
    for (j, x) in v.iter().enumerate() {
        if !(x.is_finite() && x.abs() <= max_abs) {
            return Err(Invalid {
                path: [p, &[Seg::Index(j)]].concat(),
                message: format!(
                    "{x} is out of range: allowed a finite value from -{max_abs} to {max_abs}"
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
                    "{x} is out of range: allowed a finite value from -{max_abs} to {max_abs}"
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
