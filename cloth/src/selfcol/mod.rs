//! Self-collision and collision between sheets: a particle model, its CPU twin pass, and the
//! checker of the invariant (no triangle passes through another, [`check`]).
//!
//! # The model, and why it cannot let a triangle through
//!
//! Every particle keeps at least the thickness `h` from every particle that is not its rest
//! neighbour (same sheet and closer than `filter * h` at rest; particles of two sheets are
//! never neighbours). The grid is fine enough for particles alone to do it:
//!
//! - **No intersection while the distances hold.** Under the stretch limit `s` no edge of a
//!   triangle is longer than `L = (1 + s) * diagonal`, so every point of a triangle is within
//!   `L / sqrt(3)` of one of its corners, and every point of an edge within `L / 2` of one of
//!   its ends. Two triangles that intersect have an edge of one through the other, and that
//!   point gives a particle of each within `reach = L (1/2 + 1/sqrt(3))`
//!   ([`crate::scene::ClothSpec::contact_reach`]). The thickness must exceed `reach` (the scene
//!   is refused otherwise); its default is twice `reach`.
//! - **No tunnelling between substeps.** Each free particle moves at most
//!   `max_step = 0.9 (h - reach) / 2` in a substep (the pass clamps `pos - prev` first). For two
//!   triangles to come to intersect during the substep, some pair of their particles must come
//!   within `reach` of each other at that moment, so it started the substep closer than
//!   `reach + 2 max_step < h`, which the previous substep's pass did not leave.
//! - **The broadphase sees every pair that can come within `h`.** The hash grid
//!   ([`kernels::hash`]) is built from the substep's start positions every `rebuild` substeps;
//!   by the next build no particle is farther than `rebuild * max_step` from where it was
//!   binned, so cells of `h + 2 rebuild max_step` hold, in a particle's 27 cells, every
//!   particle that can come within `h` of it meanwhile.
//!
//! The distances are kept by Jacobi passes (the corrections of a particle's contacts
//! averaged), so they hold to the extent the passes converge: the checker counts what is left,
//! and the tests require zero intersecting pairs at every frame of every self-collision scene.
//!
//! # Passes per substep (after tethers and colliders)
//!
//! 1. `clamp_steps`: `pos` of free particles to within `max_step` of `prev`.
//! 2. Every `rebuild` substeps: `built = prev`, the hash grid of `built`.
//! 3. `iterations` times `collide` (`pos -> pos_b`, swap): per particle, over the 27 cells
//!    around its binned cell, each non-neighbour closer than `h` pushes it out by its inverse
//!    mass share of the overlap along their line, averaged over the contacts ([`RAMP`]);
//!    in the last pass also Coulomb friction on
//!    their relative displacement over the substep (static: the tangential part undone within
//!    `static_friction * overlap`; kinetic: reduced by `kinetic_friction * overlap`).

pub mod check;

pub use check::CheckReport;

use crate::model::Cloth;
use glam::{DVec3, Vec3};
use kernels::hash::{GridSpec, cpu as hash};

gpgpu_core::host_struct! {
    /// Self-collision settings as the passes read them (48 bytes): the twin of
    /// selfcol.wgsl's `SelfParams`.
    #[derive(Debug, Default, PartialEq)]
    pub struct SelfParams {
        /// Grid width and rows per sheet (sheet of particle i: `i / width / sheet_rows`).
        pub width: u32,
        pub sheet_rows: u32,
        /// Particles.
        pub n: u32,
        /// Substeps between rebuilds of the grid.
        pub rebuild: u32,
        /// Distance kept between non-neighbours, m.
        pub thickness: f32,
        /// Same-sheet particles closer than this at rest are neighbours, m.
        pub filter_dist: f32,
        /// Largest displacement of a free particle in one substep, m.
        pub max_step: f32,
        /// Grid cell size, m.
        pub cell: f32,
        pub static_friction: f32,
        pub kinetic_friction: f32,
        /// Passes per substep.
        pub iterations: u32,
        pub pad: u32,
    }
}

impl SelfParams {
    /// The settings of a built cloth whose scene turns self-collision on.
    pub fn of(cloth: &Cloth) -> Option<SelfParams> {
        let scene = cloth.scene();
        let sc = scene.self_collision.as_ref()?;
        let limit = scene.constraints.stretch_limit?;
        let reach = scene.cloth.contact_reach(limit);
        let h = sc.thickness_for(reach);
        let max_step = 0.9 * (h - reach) * 0.5;
        Some(SelfParams {
            width: cloth.width,
            sheet_rows: cloth.sheet_rows,
            n: cloth.len() as u32,
            rebuild: sc.rebuild,
            thickness: h,
            filter_dist: sc.filter * h,
            max_step,
            // A little over the reach, so f32 rounding of the cell coordinates cannot split a
            // pair at exactly that distance two cells apart.
            cell: (h + 2.0 * sc.rebuild as f32 * max_step) * 1.001,
            static_friction: sc.static_friction,
            kinetic_friction: sc.kinetic_friction,
            iterations: sc.iterations,
            pad: 0,
        })
    }

    /// The hash grid the passes use: hashed (unbounded), cells of [`SelfParams::cell`].
    pub fn grid_spec(&self) -> GridSpec {
        GridSpec::hashed([0.0; 3], self.cell, self.n as usize)
    }

    /// Whether particles `i` and `j` are rest neighbours (never collide).
    #[inline]
    pub fn neighbours(&self, rest: &[[f32; 4]], i: usize, j: usize) -> bool {
        let rows = (self.width * self.sheet_rows) as usize;
        if i / rows != j / rows {
            return false;
        }
        let (a, b) = (rest[i], rest[j]);
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < self.filter_dist * self.filter_dist
    }
}

/// Pass 1: clamp each free particle's displacement over the substep to `max_step`.
pub fn clamp_steps(sp: &SelfParams, prev: &[[f32; 4]], pos: &mut [[f32; 4]]) {
    for (p, q) in pos.iter_mut().zip(prev) {
        if p[3] == 0.0 {
            continue;
        }
        let d = Vec3::new(p[0] - q[0], p[1] - q[1], p[2] - q[2]);
        let l2 = d.length_squared();
        if l2 > sp.max_step * sp.max_step {
            let d = d * (sp.max_step / l2.sqrt());
            *p = [q[0] + d.x, q[1] + d.y, q[2] + d.z, p[3]];
        }
    }
}

/// The broadphase of the CPU twin: the positions binned and their grid.
#[derive(Clone, Debug)]
pub struct Broadphase {
    pub spec: GridSpec,
    /// Positions the grid was built from.
    pub built: Vec<[f32; 4]>,
    pub grid: hash::Grid,
}

impl Broadphase {
    /// Pass 2: bin `points` (the substep's start positions).
    pub fn build(sp: &SelfParams, points: &[[f32; 4]]) -> Broadphase {
        let spec = sp.grid_spec();
        Broadphase {
            spec,
            built: points.to_vec(),
            grid: hash::build(points, &spec),
        }
    }
}

/// A contact counts fully in a particle's average once its overlap is `h / RAMP`, and in
/// proportion below: a pair a pass left exactly `h` apart then weighs nothing in the next, so
/// the average does not jump with the rounding of that distance.
pub const RAMP: f32 = 20.0;

/// Pass 3, one Jacobi pass: `input -> out`, friction only when `friction`. The corrections
/// are averaged over the contacts' weights (at least 1: a lone shallow contact is not
/// amplified).
pub fn collide(
    sp: &SelfParams,
    bp: &Broadphase,
    rest: &[[f32; 4]],
    prev: &[[f32; 4]],
    input: &[[f32; 4]],
    out: &mut [[f32; 4]],
    friction: bool,
) {
    use rayon::prelude::*;
    let h = sp.thickness;
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let pi = input[i];
        *o = pi;
        let wi = pi[3];
        if wi == 0.0 {
            return;
        }
        let xi = Vec3::new(pi[0], pi[1], pi[2]);
        let di = xi - Vec3::new(prev[i][0], prev[i][1], prev[i][2]);
        let b = bp.built[i];
        let c = hash::cell_coord(&bp.spec, [b[0], b[1], b[2]]);
        let mut sum = Vec3::ZERO;
        let mut weight = 0.0f32;
        for e in hash::neighbor_entries(&bp.spec, c) {
            let [s, t] = bp.grid.ranges[e as usize];
            for k in s..t {
                let j = bp.grid.order[k as usize] as usize;
                if j == i || sp.neighbours(rest, i, j) {
                    continue;
                }
                let pj = input[j];
                let d = xi - Vec3::new(pj[0], pj[1], pj[2]);
                let l2 = d.length_squared();
                let wsum = wi + pj[3];
                if l2 >= h * h || l2 <= 1e-24 || wsum <= 0.0 {
                    continue;
                }
                let l = l2.sqrt();
                let n = d / l;
                let overlap = h - l;
                let share = wi / wsum;
                let mut corr = n * (overlap * share);
                if friction {
                    let dj = Vec3::new(pj[0], pj[1], pj[2])
                        - Vec3::new(prev[j][0], prev[j][1], prev[j][2]);
                    let rel = di - dj;
                    let tang = rel - n * rel.dot(n);
                    let tl = tang.length();
                    if tl > 0.0 {
                        let k = if tl <= sp.static_friction * overlap {
                            1.0
                        } else {
                            (sp.kinetic_friction * overlap / tl).min(1.0)
                        };
                        corr -= tang * (k * share);
                    }
                }
                sum += corr;
                weight += (overlap * RAMP / h).min(1.0);
            }
        }
        if weight > 0.0 {
            let x = xi + sum / weight.max(1.0);
            *o = [x.x, x.y, x.z, wi];
        }
    });
}

/// The checker's view of a cloth: local positions (exact in f64), its mesh's triangles, and
/// which vertex pairs are rest neighbours.
pub struct CheckMesh {
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    particle: Vec<usize>,
}

impl CheckMesh {
    pub fn of(cloth: &Cloth) -> CheckMesh {
        let particle = cloth.particles();
        let positions = particle
            .iter()
            .map(|&i| {
                let p = cloth.pos[i];
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64).to_array()
            })
            .collect();
        CheckMesh {
            positions,
            triangles: crate::Mesh::from_cloth(cloth).triangles,
            particle,
        }
    }
}

/// Run the checker ([`check::check`]) on a cloth: intersecting pairs of triangles that share no
/// vertex, and the smallest distance (below the thickness; infinite when none) between
/// triangles with no rest-neighbour vertex pair. `None` when self-collision is off.
pub fn check_cloth(cloth: &Cloth) -> Option<CheckReport> {
    let sp = SelfParams::of(cloth)?;
    let m = CheckMesh::of(cloth);
    let near =
        |u: u32, v: u32| sp.neighbours(&cloth.rest, m.particle[u as usize], m.particle[v as usize]);
    Some(check::check(
        &m.positions,
        &m.triangles,
        near,
        sp.thickness as f64,
    ))
}

#[cfg(test)]
mod tests;
