//! The built state: flat arrays laid out as the GPU storage buffers, plus the host-side data
//! (paths, colliders in f64 world space) from which each substep's small inputs are made.
//!
//! The topology is a fixed 12-neighbour stencil, so there is no constraint list: a constraint is
//! a (particle, direction) pair whose `alive` bit is set, its rest length is the length of the
//! offset scaled by the spacing of each axis ([`rest_length`]), and both ends hold the bit (the
//! mask is kept symmetric).

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::scene::{self, Keyframe, PinSelect, Plane, Scene, ShapeKind, SolverMethod};
use crate::topology::{self, Links};
use crate::volume::Volume;

/// Directions per particle.
pub const DIRS: usize = 12;

/// Grid offsets `(dx, dy)` by direction bit. `d ^ 1` is the opposite direction; even bits are
/// the "owner" ends (the coloured solver and the metrics visit each constraint from there).
pub const OFFSETS: [[i32; 2]; DIRS] = [
    [1, 0],   // 0  structural
    [-1, 0],  // 1
    [0, 1],   // 2
    [0, -1],  // 3
    [1, 1],   // 4  shear, diagonal "\"
    [-1, -1], // 5
    [1, -1],  // 6  shear, diagonal "/"
    [-1, 1],  // 7
    [2, 0],   // 8  bending
    [-2, 0],  // 9
    [0, 2],   // 10
    [0, -2],  // 11
];

/// Type of direction `d`, the index into `SimParams::stiffness` and the other per-type arrays:
/// 0 structural (bits 0-3), 1 shear (4-7), 2 bending (8-11).
#[inline]
pub const fn dir_type(d: usize) -> usize {
    d / 4
}

/// Rest length of the constraint in direction `d` on a grid of spacings
/// `[dx, dy, diagonal, -]` ([`SimParams::spacing`]): the offset's length in metres, so `dx` or
/// `dy` for a structural link, the diagonal for a shear one, twice `dx` or `dy` for bending.
#[inline]
pub fn rest_length(spacing: [f32; 4], d: usize) -> f32 {
    let [dx, dy, diagonal, _] = spacing;
    match d >> 1 {
        0 => dx,
        1 => dy,
        2 | 3 => diagonal,
        4 => 2.0 * dx,
        _ => 2.0 * dy,
    }
}

/// "No index" marker in u32 index buffers (`pin_group`, `tether_anchor`).
pub const NONE: u32 = u32::MAX;

/// Bits of [`SimParams::flags`]. The GPU solver turns them into WGSL `override` constants so a
/// scene compiles only the passes it uses; the CPU twin skips the same passes.
pub mod flags {
    pub const WIND: u32 = 1;
    pub const TURBULENCE: u32 = 2;
    pub const COLLIDERS: u32 = 4;
    pub const TEARING: u32 = 8;
    pub const TETHERS: u32 = 16;
    /// At least one type uses XPBD compliance (the `lambda` buffer is live).
    pub const XPBD: u32 = 32;
    pub const STRETCH_LIMIT: u32 = 64;
    pub const PINS: u32 = 128;
    /// Self-collision and collision between sheets ([`crate::selfcol`]).
    pub const SELF_COLLISION: u32 = 256;
    /// At least one mesh collider ([`crate::volume`]): the field sampling is compiled in.
    pub const MESH_COLLIDERS: u32 = 512;
    /// A collider turns on its path: friction takes each surface point's own motion.
    pub const TURNING: u32 = 1024;
}

/// Collider kinds in [`GpuCollider::kind`].
pub mod collider_kind {
    pub const SPHERE: u32 = 0;
    pub const CAPSULE: u32 = 1;
    pub const PLANE: u32 = 2;
    pub const BOX: u32 = 3;
    pub const ORIENTED_BOX: u32 = 4;
    /// A signed distance field ([`crate::volume`]).
    pub const MESH: u32 = 5;
}

gpgpu_core::host_struct! {
    /// Per-substep uniform, laid out for WGSL (`vec4` groups, 16-byte aligned, 208 bytes): the twin
    /// of types.wgsl's `SimParams`, checked against it field by field when a kernel is created.
    #[derive(Debug, Default, PartialEq)]
    pub struct SimParams {
        pub width: u32,
        pub height: u32,
        /// [`flags`] bits.
        pub flags: u32,
        pub collider_count: u32,
        /// Substep length, s.
        pub h: f32,
        /// Verlet damping factor per substep: `1 - exp(-rate * h)`.
        pub damping: f32,
        /// Jacobi over-relaxation.
        pub omega: f32,
        /// Collision thickness, m.
        pub thickness: f32,
        /// xyz: gravity, m/s^2.
        pub gravity: [f32; 4],
        /// PBD stiffness per type (structural, shear, bending, -).
        pub stiffness: [f32; 4],
        /// XPBD `compliance / h^2` per type; negative: that type uses `stiffness` (PBD).
        pub alpha: [f32; 4],
        /// Rest spacing along grid x and grid y and the cell's diagonal, m; w: 0. Rest lengths
        /// per direction come from it ([`rest_length`]).
        pub spacing: [f32; 4],
        /// xyz: mean wind velocity, m/s.
        pub wind: [f32; 4],
        /// drag, lift, turbulence amplitude, -.
        pub aero: [f32; 4],
        /// Per-axis turbulence phase `(2 pi f t + phi) mod 2 pi`, made in f64 on the host so long
        /// runs keep their precision.
        pub turb_phase: [f32; 4],
        /// Per-axis turbulence wave vector, grid-x and grid-y components, rad/m.
        pub turb_kx: [f32; 4],
        pub turb_ky: [f32; 4],
        /// stretch limit (< 0: off), tear threshold (< 0: off), tether length factor
        /// (1 + slack), -.
        pub limits: [f32; 4],
        /// Worlds in the buffers ([`crate::worlds`]): 1 for a lone cloth, whose parameters are
        /// these; more, and each world's are its entry of the per-world array.
        pub world_count: u32,
        /// Rows per world (`height` for a lone cloth).
        pub world_rows: u32,
        /// The world's first collider in the collider array (0 for a lone cloth).
        pub collider_first: u32,
        pub _pad_world: u32,
    }
}

gpgpu_core::host_struct! {
    /// A collider at one substep, in local coordinates (192 bytes, WGSL-aligned): the twin of
    /// types.wgsl's `Collider`.
    #[derive(Debug, Default, PartialEq)]
    pub struct GpuCollider {
        /// [`collider_kind`].
        pub kind: u32,
        pub friction: f32,
        /// Sphere and capsule radius; a mesh's margin.
        pub radius: f32,
        pub _pad: u32,
        /// Sphere/box centre, capsule end `a`, a point on the plane, a mesh's origin.
        pub center: [f32; 4],
        /// Capsule end `b`, plane normal (unit), box half extents, a mesh field's `lo`.
        pub axis: [f32; 4],
        /// Oriented box and mesh: rows of the world-to-body rotation (identity otherwise).
        pub rot: [[f32; 4]; 3],
        /// Displacement of the collider over this substep (friction acts on the relative motion).
        pub delta: [f32; 4],
        /// Oriented box and mesh: `rot` at the substep's start, with the centre then in the
        /// rows' w: a turning body's surface moves differently at every point.
        pub prev_rot: [[f32; 4]; 3],
        /// Mesh: 1 / voxel size per axis.
        pub grid: [f32; 4],
        /// Mesh: voxels per axis, and in w the index of its first value in the volume data.
        pub dims: [u32; 4],
    }
}

/// Pin group at one substep: xyz offset from the rest position, w = 1 while pinned, 0 once
/// released.
pub type PinOffset = [f32; 4];

/// What a substep needs besides the state buffers; all of it small and made on the host in f64.
#[derive(Clone, Debug)]
pub struct SubstepInputs {
    pub params: SimParams,
    pub colliders: Vec<GpuCollider>,
    pub pin_offsets: Vec<PinOffset>,
}

#[derive(Clone, Debug)]
pub(crate) struct PinGroup {
    pub path: Vec<Keyframe>,
    pub release_time: Option<f64>,
}

#[derive(Clone, Debug)]
pub(crate) struct HostCollider {
    pub kind: u32,
    pub friction: f32,
    pub radius: f32,
    /// World-space anchor (centre, `a` or plane point), f64.
    pub center: [f64; 3],
    /// World-space capsule `b` (f64) or the `axis` vector cast later.
    pub b: [f64; 3],
    pub axis: [f32; 3],
    pub rot: [[f32; 4]; 3],
    pub path: Vec<Keyframe>,
    /// Oriented box and mesh: the turning axis (unit) and the angle at rest, degrees; the
    /// path's keyframe angles add to it.
    pub turn_axis: [f64; 3],
    pub angle: f64,
    /// Mesh: its field and where its values start in [`Cloth::volume_data`].
    pub volume: Option<(Arc<Volume>, u32)>,
}

#[derive(Clone, Debug)]
pub(crate) struct Turbulence {
    pub amplitude: f32,
    pub omega: f64,
    pub phase0: [f64; 3],
    pub kx: [f32; 3],
    pub ky: [f32; 3],
}

#[derive(Clone, Debug)]
pub(crate) struct Wind {
    pub velocity: [f32; 3],
    pub drag: f32,
    pub lift: f32,
    pub turbulence: Option<Turbulence>,
}

/// The built cloth. Buffer layout (N = width * height, particle `i = y * width + x`; a tearing
/// sheet has 4N particle slots, [`topology`], while `alive` stays one mask per node):
///
/// | buffer          | type         | contents                                                |
/// |-----------------|--------------|---------------------------------------------------------|
/// | `pos`           | `vec4<f32>`xN | xyz: position relative to `origin`; w: inverse mass now (0 = pinned) |
/// | `prev`          | `vec4<f32>`xN | xyz: position at the start of the substep; w: 0 (reserved) |
/// | `rest`          | `vec4<f32>`xN | xyz: rest position relative to `origin`; w: inverse mass when free |
/// | `alive`         | `u32`xN      | bit d set: constraint to neighbour `OFFSETS[d]` exists    |
/// | `pin_group`     | `u32`xN      | index into the pin offsets, or `NONE`                     |
/// | `tether_anchor` | `u32`xN      | nearest permanent pin, or `NONE`                          |
/// | `tether_length` | `f32`xN      | rest distance to it                                       |
/// | `lambda`        | `f32`x12N    | XPBD multiplier of (i, d) at `i * 12 + d`; both free ends hold the same value; empty without XPBD |
#[derive(Clone, Debug)]
pub struct Cloth {
    pub width: u32,
    /// Rows of the grid: `sheet_rows` times the number of sheets.
    pub height: u32,
    /// Rows per sheet: sheet `k` is rows `k * sheet_rows..(k + 1) * sheet_rows`, with no
    /// constraint to another sheet. One sheet: `height`.
    pub sheet_rows: u32,
    /// Rest spacing along grid x and grid y, m.
    pub spacing: [f32; 2],
    /// World position of the local origin, f64. World = origin + local.
    pub origin: [f64; 3],
    pub pos: Vec<[f32; 4]>,
    pub prev: Vec<[f32; 4]>,
    pub rest: Vec<[f32; 4]>,
    pub alive: Vec<u32>,
    pub pin_group: Vec<u32>,
    pub tether_anchor: Vec<u32>,
    pub tether_length: Vec<f32>,
    pub lambda: Vec<f32>,
    pub(crate) scene: Scene,
    pub(crate) pins: Vec<PinGroup>,
    pub(crate) colliders: Vec<HostCollider>,
    /// The mesh colliders' fields one after another (one zero where there are none: a binding
    /// is never empty).
    pub(crate) volume_data: Arc<Vec<f32>>,
    pub(crate) wind: Option<Wind>,
    pub(crate) flags: u32,
}

impl Cloth {
    /// Build the buffers from a (validated here) scene.
    pub fn build(scene: &Scene) -> Result<Cloth> {
        scene.validate()?;
        let c = &scene.cloth;
        // Sheets are stacked along grid y: rows `k * rows..(k + 1) * rows` are sheet k.
        let rows = c.height as usize;
        let (w, h) = (c.width as usize, rows * c.sheets as usize);
        let n = w * h;
        let [sx, sy] = c.spacing_xy();
        let hw = (w as f32 - 1.0) * 0.5;
        let hh = (rows as f32 - 1.0) * 0.5;

        let base_inv = (w * rows) as f32 / c.mass;
        let mut inv_mass = vec![base_inv; n];
        for m in &c.particle_mass {
            for at in &m.at {
                let i = at[1] as usize * w + at[0] as usize;
                if let Some(v) = inv_mass.get_mut(i) {
                    *v = base_inv / m.scale;
                }
            }
        }

        let mut rest = Vec::with_capacity(n);
        for y in 0..h {
            let k = (y / rows) as f64;
            let (sin, cos) = (k * c.sheet_turn as f64).to_radians().sin_cos();
            let o = c.sheet_offset.map(|v| (v * k) as f32);
            for x in 0..w {
                let u = (x as f32 - hw) * sx;
                let v = ((y % rows) as f32 - hh) * sy;
                let p = match c.plane {
                    Plane::Horizontal => [u, 0.0, v],
                    Plane::Vertical => [u, -v, 0.0],
                };
                let p = if k > 0.0 {
                    let (px, pz) = (p[0] as f64, p[2] as f64);
                    [
                        (cos * px + sin * pz) as f32 + o[0],
                        p[1] + o[1],
                        (cos * pz - sin * px) as f32 + o[2],
                    ]
                } else {
                    p
                };
                rest.push([p[0], p[1], p[2], inv_mass[(y % rows) * w + x]]);
            }
        }

        let mut alive = vec![0u32; n];
        for y in 0..h {
            let (lo, hi) = ((y / rows * rows) as i64, (y / rows * rows + rows) as i64);
            for x in 0..w {
                let mut m = 0u32;
                for (d, o) in OFFSETS.iter().enumerate() {
                    let (nx, ny) = (x as i64 + o[0] as i64, y as i64 + o[1] as i64);
                    if nx >= 0 && ny >= lo && (nx as usize) < w && ny < hi {
                        m |= 1 << d;
                    }
                }
                alive[y * w + x] = m;
            }
        }

        let mut pin_group = vec![NONE; n];
        let mut pins = Vec::new();
        for (g, p) in scene.pins.iter().enumerate() {
            for (x, y) in pin_particles(p.select, &p.particles, p.span, w, h) {
                pin_group[y * w + x] = g as u32;
            }
            pins.push(PinGroup {
                path: p.path.clone(),
                release_time: p.release_time,
            });
        }

        let mut colliders: Vec<HostCollider> = scene.colliders.iter().map(host_collider).collect();
        let mut volume_data = Vec::new();
        for (i, c) in scene.colliders.iter().enumerate() {
            if c.shape == ShapeKind::Mesh {
                let v = crate::volume::resolve(c, i, crate::volume::source::reach(scene, c), None)?;
                let offset = u32::try_from(volume_data.len())
                    .ok()
                    .filter(|&o| (o as usize) + v.len() <= u32::MAX as usize / 2)
                    .ok_or_else(|| Error::Collider {
                        index: i,
                        file: v.label.clone(),
                        message: "the scene's fields together have too many voxels".into(),
                    })?;
                volume_data.extend_from_slice(&v.values);
                colliders[i].volume = Some((v, offset));
            }
        }
        if volume_data.is_empty() {
            volume_data.push(0.0);
        }

        let wind = scene.wind.as_ref().map(|ws| Wind {
            velocity: ws.velocity,
            drag: ws.drag,
            lift: ws.lift,
            turbulence: ws.turbulence.as_ref().map(|t| {
                let mut rng = SplitMix(t.seed);
                let k = std::f64::consts::TAU / t.wavelength as f64;
                let mut phase0 = [0.0; 3];
                let mut kx = [0.0; 3];
                let mut ky = [0.0; 3];
                for a in 0..3 {
                    phase0[a] = rng.unit() * std::f64::consts::TAU;
                    let ang = rng.unit() * std::f64::consts::TAU;
                    kx[a] = (k * ang.cos()) as f32;
                    ky[a] = (k * ang.sin()) as f32;
                }
                Turbulence {
                    amplitude: t.amplitude,
                    omega: std::f64::consts::TAU * t.frequency as f64,
                    phase0,
                    kx,
                    ky,
                }
            }),
        });

        let cs = &scene.constraints;
        let mut flags = 0;
        if wind.is_some() {
            flags |= flags::WIND;
        }
        if wind.as_ref().is_some_and(|w| w.turbulence.is_some()) {
            flags |= flags::TURBULENCE;
        }
        if !scene.colliders.is_empty() {
            flags |= flags::COLLIDERS;
            if scene.colliders.iter().any(|c| c.shape == ShapeKind::Mesh) {
                flags |= flags::MESH_COLLIDERS;
            }
            if (scene.colliders.iter()).any(|c| c.path.iter().any(|k| k.angle.is_some())) {
                flags |= flags::TURNING;
            }
        }
        if scene.tearing.is_some() {
            flags |= flags::TEARING;
        }
        if [&cs.structural, &cs.shear, &cs.bending]
            .iter()
            .any(|t| t.compliance.is_some())
        {
            flags |= flags::XPBD;
        }
        if cs.stretch_limit.is_some() {
            flags |= flags::STRETCH_LIMIT;
        }
        if !pins.is_empty() {
            flags |= flags::PINS;
        }
        if scene.self_collision.is_some() {
            flags |= flags::SELF_COLLISION;
        }

        let (tether_anchor, tether_length) = if cs.tethers {
            let seeds: Vec<bool> = pin_group
                .iter()
                .map(|&g| {
                    g != NONE
                        && pins
                            .get(g as usize)
                            .is_some_and(|p| p.release_time.is_none())
                })
                .collect();
            nearest_seed(w, h, &seeds, [sx, sy])
        } else {
            (vec![NONE; n], vec![0.0; n])
        };
        if tether_anchor.iter().any(|&a| a != NONE) {
            flags |= flags::TETHERS;
        }

        let mut cloth = Cloth {
            width: c.width,
            height: h as u32,
            sheet_rows: c.height,
            spacing: [sx, sy],
            origin: c.origin,
            pos: rest.clone(),
            prev: vec![[0.0; 4]; n],
            rest,
            alive,
            pin_group,
            tether_anchor,
            tether_length,
            lambda: if flags & flags::XPBD != 0 {
                vec![0.0; n * DIRS]
            } else {
                Vec::new()
            },
            scene: scene.clone(),
            pins,
            colliders,
            volume_data: Arc::new(volume_data),
            wind,
            flags,
        };

        // Place pins at t = 0, then give free particles a second-order start: with
        // x_prev = x0 + g h^2 / 2 and no other forces, position Verlet reproduces
        // x0 + g t^2 / 2 exactly at every substep instead of lagging by g h t / 2.
        let hsub = cloth.substep_len() as f32;
        let offsets = cloth.pin_offsets_at(0.0);
        let g = scene.physics.gravity;
        for i in 0..n {
            let r = cloth.rest[i];
            let grp = cloth.pin_group[i];
            if let Some(o) = (grp != NONE)
                .then(|| offsets.get(grp as usize))
                .flatten()
                .filter(|o| o[3] > 0.0)
            {
                let p = [r[0] + o[0], r[1] + o[1], r[2] + o[2], 0.0];
                cloth.pos[i] = p;
                cloth.prev[i] = [p[0], p[1], p[2], 0.0];
            } else {
                let p = cloth.pos[i];
                let k = 0.5 * hsub * hsub;
                cloth.prev[i] = [p[0] + g[0] * k, p[1] + g[1] * k, p[2] + g[2] * k, 0.0];
            }
        }
        if cloth.splits() {
            // Three spare slots per node, unused (no mass, no pin) until a crack splits the
            // node; they keep the node's tether, which a split-off particle shares.
            let spare = |v: &[[f32; 4]]| -> Vec<[f32; 4]> {
                (0..3 * n)
                    .map(|s| {
                        let r = v[s / 3];
                        [r[0], r[1], r[2], 0.0]
                    })
                    .collect()
            };
            let (rs, ps, qs) = (spare(&cloth.rest), spare(&cloth.pos), spare(&cloth.prev));
            cloth.rest.extend(rs);
            cloth.pos.extend(ps);
            cloth.prev.extend(qs);
            cloth.pin_group.extend(std::iter::repeat_n(NONE, 3 * n));
            let anchors: Vec<u32> = (0..3 * n).map(|s| cloth.tether_anchor[s / 3]).collect();
            let lengths: Vec<f32> = (0..3 * n).map(|s| cloth.tether_length[s / 3]).collect();
            cloth.tether_anchor.extend(anchors);
            cloth.tether_length.extend(lengths);
            if !cloth.lambda.is_empty() {
                cloth.lambda.resize(4 * n * DIRS, 0.0);
            }
        }
        Ok(cloth)
    }

    /// Whether nodes split where the cloth tears: a tearing scene with cells. Its particle
    /// buffers then have four slots per node ([`topology`]).
    pub fn splits(&self) -> bool {
        self.flags & flags::TEARING != 0 && self.width >= 2 && self.height >= 2
    }

    /// The particles and the constraints each holds, from the current `alive` masks.
    pub fn links(&self) -> Links {
        Links::new(
            self.width as usize,
            self.height as usize,
            self.splits(),
            &self.alive,
        )
    }

    /// Check that every buffer has the length the grid needs (they are public, so an edited
    /// cloth may not).
    pub fn check_buffers(&self) -> Result<()> {
        let n = self.width as usize * self.height as usize;
        let slots = topology::slots(self.width as usize, self.height as usize, self.splits());
        let xpbd = self.flags & flags::XPBD != 0;
        let lens = [
            ("pos", self.pos.len(), slots),
            ("prev", self.prev.len(), slots),
            ("rest", self.rest.len(), slots),
            ("alive", self.alive.len(), n),
            ("pin_group", self.pin_group.len(), slots),
            ("tether_anchor", self.tether_anchor.len(), slots),
            ("tether_length", self.tether_length.len(), slots),
            (
                "lambda",
                self.lambda.len(),
                if xpbd { slots * DIRS } else { 0 },
            ),
        ];
        for (name, got, want) in lens {
            if got != want {
                return Err(Error::InvalidArgument(format!(
                    "buffer `{name}` has {got} elements, the {} x {} cloth needs {want}",
                    self.width, self.height
                )));
            }
        }
        if self.sheet_rows == 0 || self.height % self.sheet_rows != 0 {
            return Err(Error::InvalidArgument(format!(
                "sheet_rows {} does not divide the grid's {} rows into sheets",
                self.sheet_rows, self.height
            )));
        }
        if let Some(&a) = self
            .tether_anchor
            .iter()
            .find(|&&a| a != NONE && a as usize >= n)
        {
            return Err(Error::InvalidArgument(format!(
                "tether anchor {a} is outside the {n} particles"
            )));
        }
        // The GPU's constraint pass trusts the mask's bits to stay inside the grid.
        let (w, h) = (self.width as i64, self.height as i64);
        for (i, &m) in self.alive.iter().enumerate() {
            let (x, y) = (i as i64 % w, i as i64 / w);
            for (d, o) in OFFSETS.iter().enumerate() {
                let (nx, ny) = (x + o[0] as i64, y + o[1] as i64);
                if m & (1 << d) != 0 && (nx < 0 || ny < 0 || nx >= w || ny >= h) {
                    return Err(Error::InvalidArgument(format!(
                        "alive bit {d} of particle ({x}, {y}) names a constraint to ({nx}, {ny}), \
                         outside the {w} x {h} grid"
                    )));
                }
            }
        }
        Ok(())
    }

    /// [`SimParams::spacing`]: the spacing along grid x and y and the cell's diagonal.
    pub fn spacing4(&self) -> [f32; 4] {
        let [dx, dy] = self.spacing;
        [dx, dy, (dx as f64).hypot(dy as f64) as f32, 0.0]
    }

    /// Number of particle slots: one per node, four per node where the cloth splits (see
    /// [`Cloth::links`] for the slots in use).
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Always false: a valid grid has at least two particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The scene this cloth was built from.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// [`flags`] bits of this scene (which passes run).
    pub fn flags(&self) -> u32 {
        self.flags
    }

    /// Substep length `dt / substeps`, s.
    pub fn substep_len(&self) -> f64 {
        self.scene.solver.dt / self.scene.solver.substeps as f64
    }

    pub fn method(&self) -> SolverMethod {
        self.scene.solver.method
    }

    /// Particle index of grid `(x, y)`.
    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// Position of particle `i` in world space (f64).
    pub fn world(&self, i: usize) -> [f64; 3] {
        let p = self.pos.get(i).copied().unwrap_or([0.0; 4]);
        [
            self.origin[0] + p[0] as f64,
            self.origin[1] + p[1] as f64,
            self.origin[2] + p[2] as f64,
        ]
    }

    /// The particle slots in use, in order: every node, then the particles a crack split off
    /// (spare slots no crack has used hold no particle).
    pub fn particles(&self) -> Vec<usize> {
        if !self.splits() {
            return (0..self.len()).collect();
        }
        let links = self.links();
        (0..self.len()).filter(|&i| links.used(i)).collect()
    }

    /// The positions of the particles in use ([`Cloth::particles`]) in world space: the mesh's
    /// vertices.
    pub fn positions_world(&self) -> Vec<[f64; 3]> {
        self.particles()
            .into_iter()
            .map(|i| self.world(i))
            .collect()
    }

    /// Number of constraints currently alive per type (each counted once).
    pub fn alive_count(&self) -> [u64; 3] {
        let mut c = [0u64; 3];
        for &m in &self.alive {
            for d in (0..DIRS).step_by(2) {
                if m & (1 << d) != 0 {
                    c[dir_type(d)] += 1;
                }
            }
        }
        c
    }

    /// Whether every alive bit has its twin on the neighbour (the mask's invariant).
    pub fn topology_is_symmetric(&self) -> bool {
        let (w, h) = (self.width as i64, self.height as i64);
        for y in 0..h {
            for x in 0..w {
                let m = self.alive[(y * w + x) as usize];
                for (d, o) in OFFSETS.iter().enumerate() {
                    if m & (1 << d) == 0 {
                        continue;
                    }
                    let (nx, ny) = (x + o[0] as i64, y + o[1] as i64);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        return false;
                    }
                    if self.alive[(ny * w + nx) as usize] & (1 << (d ^ 1)) == 0 {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Pin offsets at time `t` (local, since offsets are translations).
    pub fn pin_offsets_at(&self, t: f64) -> Vec<PinOffset> {
        pin_offsets(&self.pins, t)
    }

    /// Colliders at time `t` in local coordinates, with their displacement since `t - h`.
    pub fn colliders_at(&self, t: f64, h: f64) -> Vec<GpuCollider> {
        colliders_local(&self.colliders, self.origin, t, h)
    }

    /// The mesh colliders' fields, one after another, as [`GpuCollider::dims`] index them.
    pub fn volume_data(&self) -> &[f32] {
        &self.volume_data
    }

    /// Every collider's field (`Some` for the mesh colliders), in the scene's order.
    pub fn collider_volumes(&self) -> Vec<Option<Arc<Volume>>> {
        self.colliders
            .iter()
            .map(|c| c.volume.as_ref().map(|(v, _)| v.clone()))
            .collect()
    }

    /// Everything substep `s` of the frame starting at `t_frame` needs. Pins and colliders are
    /// placed at the substep's end time; turbulence is sampled at its start.
    pub fn substep_inputs(&self, t_frame: f64, s: u32) -> SubstepInputs {
        let h = self.substep_len();
        let t0 = t_frame + s as f64 * h;
        let t1 = t0 + h;
        let sc = &self.scene;
        let cs = &sc.constraints;
        let types = [&cs.structural, &cs.shear, &cs.bending];
        let h2 = (h * h) as f32;
        let mut p = SimParams {
            width: self.width,
            height: self.height,
            flags: self.flags,
            collider_count: self.colliders.len() as u32,
            h: h as f32,
            damping: (1.0 - (-(sc.physics.damping as f64) * h).exp()) as f32,
            omega: match sc.solver.method {
                SolverMethod::Jacobi => sc.solver.omega,
                SolverMethod::Colored => 1.0,
            },
            thickness: sc.collision.thickness,
            gravity: [
                sc.physics.gravity[0],
                sc.physics.gravity[1],
                sc.physics.gravity[2],
                0.0,
            ],
            stiffness: [
                types[0].stiffness,
                types[1].stiffness,
                types[2].stiffness,
                0.0,
            ],
            alpha: [-1.0; 4],
            spacing: self.spacing4(),
            limits: [
                cs.stretch_limit.unwrap_or(-1.0),
                sc.tearing.as_ref().map_or(-1.0, |t| t.threshold),
                1.0 + cs.tether_slack,
                0.0,
            ],
            world_count: 1,
            world_rows: self.height,
            ..SimParams::default()
        };
        for (k, t) in types.iter().enumerate() {
            if let Some(a) = t.compliance {
                p.alpha[k] = a / h2;
            }
        }
        if let Some(w) = &self.wind {
            p.wind = [w.velocity[0], w.velocity[1], w.velocity[2], 0.0];
            p.aero = [w.drag, w.lift, 0.0, 0.0];
            if let Some(t) = &w.turbulence {
                p.aero[2] = t.amplitude;
                for a in 0..3 {
                    p.turb_phase[a] =
                        (t.omega * t0 + t.phase0[a]).rem_euclid(std::f64::consts::TAU) as f32;
                    p.turb_kx[a] = t.kx[a];
                    p.turb_ky[a] = t.ky[a];
                }
            }
        }
        SubstepInputs {
            params: p,
            colliders: self.colliders_at(t1, h),
            pin_offsets: self.pin_offsets_at(t1),
        }
    }

    /// Whether anything scripted changes during `(t0, t1]`: a moving pin or collider, or a
    /// release. Turbulent wind always counts.
    pub fn scripted_activity(&self, t0: f64, t1: f64) -> bool {
        self.flags & flags::TURBULENCE != 0
            || self.pins.iter().any(|p| {
                scene::path_moves(&p.path, t0, t1)
                    || p.release_time.is_some_and(|r| r > t0 && r <= t1)
            })
            || self
                .colliders
                .iter()
                .any(|c| scene::path_moves(&c.path, t0, t1))
    }
}

/// Grid coordinates selected by a pin entry, deduplicated (a rope's two "corners" coincide).
fn pin_particles(
    sel: PinSelect,
    list: &[[u32; 2]],
    span: Option<[f32; 2]>,
    w: usize,
    h: usize,
) -> Vec<(usize, usize)> {
    // Indices k of a row/column of n whose position k / (n - 1) lies in the span.
    let part = |n: usize| -> Vec<usize> {
        let [a, b] = span.unwrap_or([0.0, 1.0]);
        (0..n)
            .filter(|&k| {
                let f = if n > 1 {
                    k as f32 / (n - 1) as f32
                } else {
                    0.0
                };
                f >= a - 1e-6 && f <= b + 1e-6
            })
            .collect()
    };
    let mut v: Vec<(usize, usize)> = match sel {
        PinSelect::TopCorners => vec![(0, 0), (w - 1, 0)],
        PinSelect::Corners => vec![(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)],
        PinSelect::TopRow => part(w).into_iter().map(|x| (x, 0)).collect(),
        PinSelect::BottomRow => part(w).into_iter().map(|x| (x, h - 1)).collect(),
        PinSelect::LeftColumn => part(h).into_iter().map(|y| (0, y)).collect(),
        PinSelect::RightColumn => part(h).into_iter().map(|y| (w - 1, y)).collect(),
        PinSelect::List => list
            .iter()
            .map(|a| (a[0] as usize, a[1] as usize))
            .filter(|&(x, y)| x < w && y < h)
            .collect(),
    };
    v.sort_unstable();
    v.dedup();
    v
}

/// The offsets of pin groups at time `t` (local, since offsets are translations); shared by the
/// grid and the mesh cloth.
pub(crate) fn pin_offsets(pins: &[PinGroup], t: f64) -> Vec<PinOffset> {
    pins.iter()
        .map(|p| {
            let o = scene::path_offset(&p.path, t);
            let held = p.release_time.is_none_or(|r| t < r);
            [
                o[0] as f32,
                o[1] as f32,
                o[2] as f32,
                if held { 1.0 } else { 0.0 },
            ]
        })
        .collect()
}

/// Colliders at time `t` relative to `origin`, with their displacement since `t - h`; shared
/// by the grid and the mesh cloth.
pub(crate) fn colliders_local(
    colliders: &[HostCollider],
    origin: [f64; 3],
    t: f64,
    h: f64,
) -> Vec<GpuCollider> {
    let o = origin;
    let local = |p: [f64; 3], off: [f64; 3]| {
        [
            ((p[0] + off[0]) - o[0]) as f32,
            ((p[1] + off[1]) - o[1]) as f32,
            ((p[2] + off[2]) - o[2]) as f32,
            0.0,
        ]
    };
    colliders
        .iter()
        .map(|c| {
            let t0 = (t - h).max(0.0);
            let off = scene::path_offset(&c.path, t);
            let before = scene::path_offset(&c.path, t0);
            let delta = [
                (off[0] - before[0]) as f32,
                (off[1] - before[1]) as f32,
                (off[2] - before[2]) as f32,
                0.0,
            ];
            let axis = match c.kind {
                collider_kind::CAPSULE => local(c.b, off),
                _ => [c.axis[0], c.axis[1], c.axis[2], 0.0],
            };
            let mut g = GpuCollider {
                kind: c.kind,
                friction: c.friction,
                radius: c.radius,
                _pad: 0,
                center: local(c.center, off),
                axis,
                rot: c.rot,
                delta,
                prev_rot: c.rot,
                ..GpuCollider::default()
            };
            if matches!(c.kind, collider_kind::ORIENTED_BOX | collider_kind::MESH) {
                let rot_at =
                    |t: f64| world_to_body(c.turn_axis, c.angle + scene::path_angle(&c.path, t));
                g.rot = rot_at(t);
                g.prev_rot = rot_at(t0);
                let c0 = local(c.center, before);
                for (row, c) in g.prev_rot.iter_mut().zip(c0) {
                    row[3] = c;
                }
            }
            if let Some((v, offset)) = &c.volume {
                (g.axis, g.grid, g.dims) = v.header(*offset);
            }
            g
        })
        .collect()
}

pub(crate) fn host_collider(c: &scene::ColliderSpec) -> HostCollider {
    let mut rot = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ];
    let norm = |v: [f32; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 {
            [v[0] / l, v[1] / l, v[2] / l]
        } else {
            [0.0, 1.0, 0.0]
        }
    };
    let (kind, center, b, axis) = match c.shape {
        ShapeKind::Sphere => (
            collider_kind::SPHERE,
            c.center.unwrap_or_default(),
            [0.0; 3],
            [0.0; 3],
        ),
        ShapeKind::Capsule => (
            collider_kind::CAPSULE,
            c.a.unwrap_or_default(),
            c.b.unwrap_or_default(),
            [0.0; 3],
        ),
        ShapeKind::Plane => (
            collider_kind::PLANE,
            c.point.unwrap_or_default(),
            [0.0; 3],
            norm(c.normal.unwrap_or([0.0, 1.0, 0.0])),
        ),
        ShapeKind::Box => (
            collider_kind::BOX,
            c.center.unwrap_or_default(),
            [0.0; 3],
            c.half_extents.unwrap_or([0.5; 3]),
        ),
        ShapeKind::OrientedBox => (
            collider_kind::ORIENTED_BOX,
            c.center.unwrap_or_default(),
            [0.0; 3],
            c.half_extents.unwrap_or([0.5; 3]),
        ),
        ShapeKind::Mesh => (
            collider_kind::MESH,
            c.center.unwrap_or_default(),
            [0.0; 3],
            [0.0; 3],
        ),
    };
    let turn_axis = norm(c.axis.unwrap_or([0.0, 1.0, 0.0])).map(|v| v as f64);
    let angle = c.angle.unwrap_or(0.0) as f64;
    if matches!(c.shape, ShapeKind::OrientedBox | ShapeKind::Mesh) {
        rot = world_to_body(turn_axis, angle);
    }
    HostCollider {
        kind,
        friction: c.friction,
        radius: c.radius.unwrap_or(0.0),
        center,
        b,
        axis,
        rot,
        path: c.path.clone(),
        turn_axis,
        angle,
        volume: None,
    }
}

/// Rows of the world-to-body rotation of a body turned by `degrees` about `axis` (unit), made
/// in f64: the body-to-world rotation's columns.
fn world_to_body(axis: [f64; 3], degrees: f64) -> [[f32; 4]; 3] {
    let q = glam::DQuat::from_axis_angle(glam::DVec3::from(axis), degrees.to_radians());
    let m = glam::DMat3::from_quat(q);
    [0, 1, 2].map(|r| {
        let col = m.col(r);
        [col.x as f32, col.y as f32, col.z as f32, 0.0]
    })
}

/// Exact nearest seed by straight-line rest distance (Felzenszwalb-Huttenlocher separable
/// distance transform, tracking the argmin), with the spacing `[dx, dy]` of each axis. O(N), so
/// tethers are affordable at 2048^2. Returns (anchor index or NONE, distance in metres); seeds
/// themselves get NONE.
fn nearest_seed(w: usize, h: usize, seed: &[bool], spacing: [f32; 2]) -> (Vec<u32>, Vec<f32>) {
    let n = w * h;
    const INF: f64 = 1e30;
    let [sx, sy] = spacing.map(|s| s as f64);
    // Squared weights of the axes in the search. A zero spacing makes every distance along its
    // axis zero and the envelope degenerate: then the grid distance picks the anchor (any seed is
    // a valid anchor; its distance below is the true one).
    let (ax, ay) = if sx > 0.0 && sy > 0.0 {
        (sx * sx, sy * sy)
    } else {
        (1.0, 1.0)
    };
    // Pass 1, columns: weighted squared vertical distance to the nearest seed in the column.
    let mut g = vec![INF; n];
    let mut gy = vec![usize::MAX; n];
    for x in 0..w {
        let mut last: Option<usize> = None;
        for y in 0..h {
            if seed[y * w + x] {
                last = Some(y);
            }
            if let Some(l) = last {
                g[y * w + x] = ((y - l) * (y - l)) as f64 * ay;
                gy[y * w + x] = l;
            }
        }
        let mut next: Option<usize> = None;
        for y in (0..h).rev() {
            if seed[y * w + x] {
                next = Some(y);
            }
            if let Some(nx) = next {
                let d = ((nx - y) * (nx - y)) as f64 * ay;
                if d < g[y * w + x] {
                    g[y * w + x] = d;
                    gy[y * w + x] = nx;
                }
            }
        }
    }
    // Pass 2, rows: lower envelope of parabolas ax (x - q)^2 + g(q).
    let mut anchor = vec![NONE; n];
    let mut dist = vec![0.0f32; n];
    let mut v = vec![0usize; w];
    let mut z = vec![0f64; w + 1];
    for y in 0..h {
        let f = |q: usize| g[y * w + q];
        let mut k: isize = -1;
        for q in 0..w {
            if f(q) >= INF {
                continue;
            }
            loop {
                if k < 0 {
                    k = 0;
                    v[0] = q;
                    z[0] = f64::NEG_INFINITY;
                    z[1] = f64::INFINITY;
                    break;
                }
                let p = v[k as usize];
                let s = ((f(q) + ax * (q * q) as f64) - (f(p) + ax * (p * p) as f64))
                    / (2.0 * ax * (q as f64 - p as f64));
                if s <= z[k as usize] {
                    k -= 1;
                    continue;
                }
                k += 1;
                v[k as usize] = q;
                z[k as usize] = s;
                z[k as usize + 1] = f64::INFINITY;
                break;
            }
        }
        if k < 0 {
            continue;
        }
        let mut j = 0usize;
        for x in 0..w {
            while z[j + 1] < x as f64 {
                j += 1;
            }
            let q = v[j];
            let i = y * w + x;
            if seed[i] {
                continue;
            }
            let qy = gy[y * w + q];
            anchor[i] = (qy * w + q) as u32;
            let (ex, ey) = ((x as f64 - q as f64) * sx, (y as f64 - qy as f64) * sy);
            dist[i] = (ex * ex + ey * ey).sqrt() as f32;
        }
    }
    (anchor, dist)
}

/// SplitMix64: a tiny, stable generator, so turbulence is identical across runs, platforms and
/// crate versions (rand's small generators do not promise a stable stream).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_pair_up() {
        for d in 0..DIRS {
            let (a, b) = (OFFSETS[d], OFFSETS[d ^ 1]);
            assert_eq!([a[0] + b[0], a[1] + b[1]], [0, 0], "direction {d}");
            assert_eq!(dir_type(d), dir_type(d ^ 1));
        }
    }

    #[test]
    fn masks_are_symmetric_and_counted() {
        let s = Scene::minimal(5, 4);
        let c = Cloth::build(&s).unwrap();
        assert!(c.topology_is_symmetric());
        // 5x4: structural 4*4 + 5*3 = 31, shear 2 * 4*3 = 24, bending 3*4 + 5*2 = 22.
        assert_eq!(c.alive_count(), [31, 24, 22]);
    }

    #[test]
    fn a_mask_bit_pointing_outside_the_grid_is_refused() {
        let mut c = Cloth::build(&Scene::minimal(5, 4)).unwrap();
        assert!(c.check_buffers().is_ok());
        // Particle (4, 1) is on the right edge: direction 8 reaches (6, 1).
        c.alive[5 + 4] |= 1 << 8;
        let e = c.check_buffers().unwrap_err().to_string();
        assert!(
            e.contains("alive bit 8 of particle (4, 1)") && e.contains("(6, 1)"),
            "{e}"
        );
    }

    #[test]
    fn nearest_seed_matches_brute_force() {
        let (w, h) = (13, 9);
        let mut seed = vec![false; w * h];
        for &(x, y) in &[(0, 0), (12, 0), (6, 5), (3, 8)] {
            seed[y * w + x] = true;
        }
        // Square cells, and cells 4 times taller than wide (where the nearest seed in metres is
        // not the nearest in grid steps).
        for spacing in [[0.5, 0.5], [0.1, 0.4]] {
            let (a, d) = nearest_seed(w, h, &seed, spacing);
            let metres = |j: usize, x: usize, y: usize| {
                let ex = ((j % w) as f64 - x as f64) * spacing[0] as f64;
                let ey = ((j / w) as f64 - y as f64) * spacing[1] as f64;
                (ex * ex + ey * ey).sqrt()
            };
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    if seed[i] {
                        assert_eq!(a[i], NONE);
                        continue;
                    }
                    let best = (0..w * h)
                        .filter(|&j| seed[j])
                        .map(|j| metres(j, x, y))
                        .fold(f64::INFINITY, f64::min);
                    let at = format!("at ({x},{y}), spacing {spacing:?}");
                    assert!((d[i] as f64 - best).abs() < 1e-5, "{at}");
                    let j = a[i] as usize;
                    assert!(seed[j], "{at}");
                    assert!((metres(j, x, y) - best).abs() < 1e-5, "{at}");
                }
            }
        }
    }

    #[test]
    fn rest_lengths_are_the_rest_distances_with_a_spacing_per_axis() {
        let mut s = Scene::minimal(5, 4);
        s.cloth.spacing = 0.1;
        s.cloth.spacing_y = Some(0.25);
        let c = Cloth::build(&s).unwrap();
        // The extent in metres: 4 x 0.1 across, 3 x 0.25 down.
        let (a, b) = (c.rest[0], c.rest[c.len() - 1]);
        assert!((b[0] - a[0] - 0.4).abs() < 1e-6 && (b[2] - a[2] - 0.75).abs() < 1e-6);
        let (w, h) = (c.width as usize, c.height as usize);
        for i in 0..c.len() {
            for (d, o) in OFFSETS.iter().enumerate() {
                if c.alive[i] & (1 << d) == 0 {
                    continue;
                }
                let (x, y) = ((i % w) as i32 + o[0], (i / w) as i32 + o[1]);
                assert!(x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h);
                let j = y as usize * w + x as usize;
                let r = (0..3)
                    .map(|k| (c.rest[j][k] - c.rest[i][k]).powi(2))
                    .sum::<f32>()
                    .sqrt();
                let want = rest_length(c.spacing4(), d);
                assert!(
                    (r - want).abs() < 1e-6,
                    "particle {i} dir {d}: {r} vs {want}"
                );
            }
        }
    }

    #[test]
    fn rest_layout_and_pins() {
        let mut s = Scene::minimal(3, 2);
        s.cloth.plane = Plane::Vertical;
        s.cloth.spacing = 1.0;
        s.cloth.mass = 6.0;
        s.pins.push(scene::PinSpec {
            select: PinSelect::TopCorners,
            particles: vec![],
            span: None,
            release_time: None,
            path: vec![],
        });
        let c = Cloth::build(&s).unwrap();
        assert_eq!(c.rest[0][..3], [-1.0, 0.5, 0.0]);
        assert_eq!(c.rest[5][..3], [1.0, -0.5, 0.0]);
        assert_eq!(c.pos[0][3], 0.0);
        assert_eq!(c.pos[2][3], 0.0);
        assert_eq!(c.pos[1][3], 1.0);
        assert_eq!(c.rest[0][3], 1.0);
    }
}
