//! The geometry the CPU twin's passes and the metrics share: grid neighbours, collider distance
//! functions, and the length under which a direction is undefined. The GPU's WGSL mirrors it
//! (`gpu/wgsl/types.wgsl`).

use glam::Vec3;

use crate::model::{GpuCollider, OFFSETS, collider_kind};

/// Lengths below this are treated as zero: the constraint has no direction and is skipped, which
/// is what keeps zero-length constraints (spacing 0) free of NaN.
pub const EPS_LEN: f32 = 1e-12;
/// [`EPS_LEN`] squared, for tests on a squared length.
pub const EPS_LEN2: f32 = 1e-24;

/// The xyz of a `vec4` position.
#[inline]
pub(crate) fn v3(p: [f32; 4]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

/// Neighbour of `(x, y)` in direction `d`, if inside the grid.
#[inline]
pub(crate) fn neighbour(x: usize, y: usize, d: usize, w: usize, h: usize) -> Option<usize> {
    let o = OFFSETS[d];
    let nx = x as i64 + o[0] as i64;
    let ny = y as i64 + o[1] as i64;
    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
        None
    } else {
        Some(ny as usize * w + nx as usize)
    }
}

/// Signed distance from `x` to a collider's surface and the outward unit normal there; a mesh
/// collider samples its field in `volumes` (the cloth's volume data).
#[inline]
pub fn collider_sdf(c: &GpuCollider, volumes: &[f32], x: Vec3) -> (f32, Vec3) {
    match c.kind {
        collider_kind::SPHERE => round_sdf(x - v3(c.center), c.radius),
        collider_kind::CAPSULE => {
            let a = v3(c.center);
            let ab = v3(c.axis) - a;
            let l2 = ab.length_squared();
            let t = if l2 > 1e-20 {
                ((x - a).dot(ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            round_sdf(x - (a + ab * t), c.radius)
        }
        collider_kind::PLANE => {
            let n = v3(c.axis);
            ((x - v3(c.center)).dot(n), n)
        }
        collider_kind::BOX => box_sdf(x - v3(c.center), v3(c.axis)),
        collider_kind::ORIENTED_BOX => {
            let r0 = v3(c.rot[0]);
            let r1 = v3(c.rot[1]);
            let r2 = v3(c.rot[2]);
            let q = x - v3(c.center);
            let (sd, nl) = box_sdf(Vec3::new(r0.dot(q), r1.dot(q), r2.dot(q)), v3(c.axis));
            (sd, r0 * nl.x + r1 * nl.y + r2 * nl.z)
        }
        collider_kind::MESH => {
            let (r0, r1, r2) = (v3(c.rot[0]), v3(c.rot[1]), v3(c.rot[2]));
            let q = x - v3(c.center);
            let (sd, nb) =
                crate::volume::sample(c, volumes, Vec3::new(r0.dot(q), r1.dot(q), r2.dot(q)));
            (sd - c.radius, r0 * nb.x + r1 * nb.y + r2 * nb.z)
        }
        _ => (f32::INFINITY, Vec3::Y),
    }
}

/// How far the collider's surface at `x` moved over the substep: where a collider of the scene
/// `turning` ([`crate::model::flags::TURNING`]), a body (oriented box, mesh) moves each point
/// differently (the body point at `x` now was at `R0^T R1 (x - c1) + c0`); the others, and
/// every collider of a scene where none turns, by their `delta`.
#[inline]
pub fn collider_motion(c: &GpuCollider, turning: bool, x: Vec3) -> Vec3 {
    if !turning || !matches!(c.kind, collider_kind::ORIENTED_BOX | collider_kind::MESH) {
        return v3(c.delta);
    }
    let q = x - v3(c.center);
    let b = Vec3::new(
        v3(c.rot[0]).dot(q),
        v3(c.rot[1]).dot(q),
        v3(c.rot[2]).dot(q),
    );
    let c0 = Vec3::new(c.prev_rot[0][3], c.prev_rot[1][3], c.prev_rot[2][3]);
    let was = v3(c.prev_rot[0]) * b.x + v3(c.prev_rot[1]) * b.y + v3(c.prev_rot[2]) * b.z + c0;
    x - was
}

#[inline]
fn round_sdf(d: Vec3, r: f32) -> (f32, Vec3) {
    let l = d.length();
    if l.is_nan() || l <= EPS_LEN {
        (-r, Vec3::Y)
    } else {
        (l - r, d / l)
    }
}

/// Box centred at the origin with half extents `e`: exact distance outside, distance to the
/// nearest face inside (negative), with that face's normal.
#[inline]
fn box_sdf(q: Vec3, e: Vec3) -> (f32, Vec3) {
    let a = q.abs() - e;
    let sign = Vec3::new(
        if q.x < 0.0 { -1.0 } else { 1.0 },
        if q.y < 0.0 { -1.0 } else { 1.0 },
        if q.z < 0.0 { -1.0 } else { 1.0 },
    );
    if a.x > 0.0 || a.y > 0.0 || a.z > 0.0 {
        let m = a.max(Vec3::ZERO);
        let l = m.length();
        if l.is_nan() || l <= EPS_LEN {
            return (0.0, Vec3::Y);
        }
        (l, sign * m / l)
    } else if a.x >= a.y && a.x >= a.z {
        (a.x, Vec3::new(sign.x, 0.0, 0.0))
    } else if a.y >= a.z {
        (a.y, Vec3::new(0.0, sign.y, 0.0))
    } else {
        (a.z, Vec3::new(0.0, 0.0, sign.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_sdf_inside_outside_and_edges() {
        let e = Vec3::new(1.0, 2.0, 3.0);
        let (d, n) = box_sdf(Vec3::new(0.0, 1.5, 0.0), e);
        assert_eq!((d, n), (-0.5, Vec3::Y));
        let (d, n) = box_sdf(Vec3::new(-2.0, 0.0, 0.0), e);
        assert_eq!((d, n), (1.0, -Vec3::X));
        let (d, n) = box_sdf(Vec3::new(2.0, 3.0, 0.0), e);
        assert!((d - 2f32.sqrt()).abs() < 1e-6);
        assert!((n - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
    }
}
