//! Point-to-triangle geometry, the same f32 arithmetic as `wgsl/common.wgsl`: the closest point
//! of a triangle to a point and which feature (the face, an edge or a corner) it lies on.

use glam::Vec3;

/// Where on a triangle the closest point lies: 0 the face, 1 to 3 the corners a, b, c, 4 to 6
/// the edges ab, bc, ca.
pub type Feature = u32;

/// The closest point of triangle `abc` to `p` and its feature (Ericson, Real-Time Collision
/// Detection, 5.1.5: the Voronoi regions of the corners, then of the edges, then the face).
pub fn closest_point(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, 1);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, 2);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, 4);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, 3);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, 6);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), 5);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, 0)
}

/// The distance from `p` to triangle `abc`.
pub fn distance(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (q, _) = closest_point(p, a, b, c);
    (p - q).length()
}
