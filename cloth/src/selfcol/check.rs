//! The invariant's checker: how many pairs of triangles that share no vertex intersect, and
//! the smallest distance between triangles that are not rest neighbours.
//!
//! The intersection test is Guigue and Devillers' (2003), built only on orientation signs,
//! which come from Shewchuk's adaptive exact predicates (the `robust` crate): for the f64
//! inputs it is exact, touching counts as intersecting, and coplanar pairs (a flat cloth's
//! every pair) are tested exactly in 2D. Distances are plain f64 (Ericson's closest points).
//! The broadphase is a uniform grid of triangle boxes; [`check_brute`] tests every pair and is
//! what the grid is checked against.

use glam::DVec3;
use robust::{Coord, Coord3D, orient2d, orient3d};
use std::collections::HashMap;

/// What the checker found in one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckReport {
    /// Pairs of triangles that share no vertex and intersect (touching included).
    pub intersections: u64,
    /// Smallest distance between two triangles none of whose vertex pairs is `near`, among the
    /// pairs closer than the cutoff; infinite when there is none.
    pub min_distance: f64,
}

/// `det[b - a, c - a, d - a]`, sign exact: positive when `d` is on the side of `(b - a) x (c - a)`.
fn o3(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let k = |p: DVec3| Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    };
    -orient3d(k(a), k(b), k(c), k(d))
}

/// Twice the signed area of the 2D triangle, sign exact (positive: counter-clockwise).
fn o2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let k = |p: [f64; 2]| Coord { x: p[0], y: p[1] };
    orient2d(k(a), k(b), k(c))
}

/// Whether two closed triangles intersect (exact for the given coordinates).
pub fn triangles_intersect(t1: [DVec3; 3], t2: [DVec3; 3]) -> bool {
    let [p1, q1, r1] = t1;
    let [p2, q2, r2] = t2;
    let (dp1, dq1, dr1) = (o3(p2, q2, r2, p1), o3(p2, q2, r2, q1), o3(p2, q2, r2, r1));
    if (dp1 > 0.0 && dq1 > 0.0 && dr1 > 0.0) || (dp1 < 0.0 && dq1 < 0.0 && dr1 < 0.0) {
        return false;
    }
    let (dp2, dq2, dr2) = (o3(p1, q1, r1, p2), o3(p1, q1, r1, q2), o3(p1, q1, r1, r2));
    if (dp2 > 0.0 && dq2 > 0.0 && dr2 > 0.0) || (dp2 < 0.0 && dq2 < 0.0 && dr2 < 0.0) {
        return false;
    }
    // Permute t1 so that p1 is alone on its side of t2's plane (and t2's orientation with it).
    let tt = |a: [DVec3; 3], b: [DVec3; 3], d: [f64; 3]| tri_tri_3d(a, b, d, t1, t2);
    let (a, b) = ([p2, q2, r2], [p2, r2, q2]);
    let (da, db) = ([dp2, dq2, dr2], [dp2, dr2, dq2]);
    if dp1 > 0.0 {
        if dq1 > 0.0 {
            tt([r1, p1, q1], b, db)
        } else if dr1 > 0.0 {
            tt([q1, r1, p1], b, db)
        } else {
            tt([p1, q1, r1], a, da)
        }
    } else if dp1 < 0.0 {
        if dq1 < 0.0 {
            tt([r1, p1, q1], a, da)
        } else if dr1 < 0.0 {
            tt([q1, r1, p1], a, da)
        } else {
            tt([p1, q1, r1], b, db)
        }
    } else if dq1 < 0.0 {
        if dr1 >= 0.0 {
            tt([q1, r1, p1], b, db)
        } else {
            tt([p1, q1, r1], a, da)
        }
    } else if dq1 > 0.0 {
        if dr1 > 0.0 {
            tt([p1, q1, r1], b, db)
        } else {
            tt([q1, r1, p1], a, da)
        }
    } else if dr1 > 0.0 {
        tt([r1, p1, q1], a, da)
    } else if dr1 < 0.0 {
        tt([r1, p1, q1], b, db)
    } else {
        coplanar(t1, t2)
    }
}

fn tri_tri_3d(
    t1: [DVec3; 3],
    t2: [DVec3; 3],
    d2: [f64; 3],
    orig1: [DVec3; 3],
    orig2: [DVec3; 3],
) -> bool {
    let [p1, q1, r1] = t1;
    let [p2, q2, r2] = t2;
    let [dp2, dq2, dr2] = d2;
    let cmm = |a: [DVec3; 3], b: [DVec3; 3]| check_min_max(a, b);
    if dp2 > 0.0 {
        if dq2 > 0.0 {
            cmm([p1, r1, q1], [r2, p2, q2])
        } else if dr2 > 0.0 {
            cmm([p1, r1, q1], [q2, r2, p2])
        } else {
            cmm([p1, q1, r1], [p2, q2, r2])
        }
    } else if dp2 < 0.0 {
        if dq2 < 0.0 {
            cmm([p1, q1, r1], [r2, p2, q2])
        } else if dr2 < 0.0 {
            cmm([p1, q1, r1], [q2, r2, p2])
        } else {
            cmm([p1, r1, q1], [p2, q2, r2])
        }
    } else if dq2 < 0.0 {
        if dr2 >= 0.0 {
            cmm([p1, r1, q1], [q2, r2, p2])
        } else {
            cmm([p1, q1, r1], [p2, q2, r2])
        }
    } else if dq2 > 0.0 {
        if dr2 > 0.0 {
            cmm([p1, r1, q1], [p2, q2, r2])
        } else {
            cmm([p1, q1, r1], [q2, r2, p2])
        }
    } else if dr2 > 0.0 {
        cmm([p1, q1, r1], [r2, p2, q2])
    } else if dr2 < 0.0 {
        cmm([p1, r1, q1], [r2, p2, q2])
    } else {
        coplanar(orig1, orig2)
    }
}

/// The interval test on the line where the two planes meet, as two orientation signs.
fn check_min_max(t1: [DVec3; 3], t2: [DVec3; 3]) -> bool {
    let [p1, q1, r1] = t1;
    let [p2, q2, r2] = t2;
    !(o3(q1, p2, p1, q2) > 0.0 || o3(p1, p2, r1, r2) > 0.0)
}

/// Two coplanar triangles, projected onto the axis plane their normal is most along (an exact
/// projection: it drops a coordinate) and tested there.
fn coplanar(t1: [DVec3; 3], t2: [DVec3; 3]) -> bool {
    let n = (t1[1] - t1[0]).cross(t1[2] - t1[0]).abs() + (t2[1] - t2[0]).cross(t2[2] - t2[0]).abs();
    let (a, b) = if n.x >= n.y && n.x >= n.z {
        (1, 2)
    } else if n.y >= n.z {
        (0, 2)
    } else {
        (0, 1)
    };
    let pr = |t: [DVec3; 3]| t.map(|p| [p[a], p[b]]);
    triangles_intersect_2d(pr(t1), pr(t2))
}

/// Closed 2D triangles (any orientation, degenerate ones as their segments).
fn triangles_intersect_2d(t1: [[f64; 2]; 3], t2: [[f64; 2]; 3]) -> bool {
    for i in 0..3 {
        for j in 0..3 {
            if segments_intersect_2d(t1[i], t1[(i + 1) % 3], t2[j], t2[(j + 1) % 3]) {
                return true;
            }
        }
    }
    point_in_triangle_2d(t1[0], t2) || point_in_triangle_2d(t2[0], t1)
}

fn point_in_triangle_2d(p: [f64; 2], t: [[f64; 2]; 3]) -> bool {
    let s = [o2(t[0], t[1], p), o2(t[1], t[2], p), o2(t[2], t[0], p)];
    let area = o2(t[0], t[1], t[2]);
    area != 0.0 && (s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0))
}

fn segments_intersect_2d(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (d1, d2) = (o2(c, d, a), o2(c, d, b));
    let (d3, d4) = (o2(a, b, c), o2(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let within = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    (d1 == 0.0 && within(c, d, a))
        || (d2 == 0.0 && within(c, d, b))
        || (d3 == 0.0 && within(a, b, c))
        || (d4 == 0.0 && within(a, b, d))
}

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: DVec3, t: [DVec3; 3]) -> DVec3 {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate triangle: the nearest of its edges.
        return [(a, b), (b, c), (c, a)]
            .iter()
            .map(|&(u, v)| closest_on_segment(p, u, v))
            .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
            .unwrap_or(a);
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let ab = b - a;
    let l = ab.length_squared();
    if l <= 0.0 {
        return a;
    }
    a + ab * ((p - a).dot(ab) / l).clamp(0.0, 1.0)
}

/// The distance between segments `p1 q1` and `p2 q2` (Ericson 5.1.9).
pub fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    let (s, t);
    if a <= f64::MIN_POSITIVE && e <= f64::MIN_POSITIVE {
        return p1.distance(p2);
    }
    if a <= f64::MIN_POSITIVE {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(r);
        if e <= f64::MIN_POSITIVE {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let s0 = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    (p1 + d1 * s).distance(p2 + d2 * t)
}

/// The distance between two triangles: 0 where they intersect, else the smallest of the six
/// vertex-triangle and nine edge-edge distances.
pub fn triangle_distance(t1: [DVec3; 3], t2: [DVec3; 3]) -> f64 {
    if triangles_intersect(t1, t2) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for k in 0..3 {
        d = d.min(t1[k].distance(closest_on_triangle(t1[k], t2)));
        d = d.min(t2[k].distance(closest_on_triangle(t2[k], t1)));
        for j in 0..3 {
            d = d.min(segment_distance(
                t1[k],
                t1[(k + 1) % 3],
                t2[j],
                t2[(j + 1) % 3],
            ));
        }
    }
    d
}

/// One pair's contribution to a report.
fn visit(
    pos: &[DVec3],
    tris: &[[u32; 3]],
    a: usize,
    b: usize,
    near: &impl Fn(u32, u32) -> bool,
    cutoff: f64,
    rep: &mut CheckReport,
) {
    let (ta, tb) = (tris[a], tris[b]);
    let shares = ta.iter().any(|v| tb.contains(v));
    if shares {
        return;
    }
    let (pa, pb) = (ta.map(|v| pos[v as usize]), tb.map(|v| pos[v as usize]));
    let hit = triangles_intersect(pa, pb);
    if hit {
        rep.intersections += 1;
    }
    let neighbours = ta.iter().any(|&u| tb.iter().any(|&v| near(u, v)));
    if !neighbours {
        let d = if hit { 0.0 } else { triangle_distance(pa, pb) };
        if d < cutoff {
            rep.min_distance = rep.min_distance.min(d);
        }
    }
}

/// Check every pair of triangles by brute force, O(n^2): what [`check`] is tested against.
/// `near(u, v)`: vertices `u` and `v` are rest neighbours (pairs with such a vertex pair are
/// left out of the distance).
pub fn check_brute(
    positions: &[[f64; 3]],
    tris: &[[u32; 3]],
    near: impl Fn(u32, u32) -> bool,
    cutoff: f64,
) -> CheckReport {
    let pos: Vec<DVec3> = positions.iter().map(|&p| DVec3::from(p)).collect();
    let mut rep = CheckReport {
        intersections: 0,
        min_distance: f64::INFINITY,
    };
    for a in 0..tris.len() {
        for b in a + 1..tris.len() {
            visit(&pos, tris, a, b, &near, cutoff, &mut rep);
        }
    }
    rep
}

/// Check every pair of triangles whose boxes, grown by `cutoff`, overlap, through a uniform
/// grid of cells at least as large as any grown box (so each box covers at most 2 cells per
/// axis, and each pair is visited once: in the cell of the overlap's lowest corner).
pub fn check(
    positions: &[[f64; 3]],
    tris: &[[u32; 3]],
    near: impl Fn(u32, u32) -> bool + Sync,
    cutoff: f64,
) -> CheckReport {
    use rayon::prelude::*;
    let pos: Vec<DVec3> = positions.iter().map(|&p| DVec3::from(p)).collect();
    let grow = if cutoff.is_finite() {
        cutoff * 0.5
    } else {
        0.0
    };
    let boxes: Vec<(DVec3, DVec3)> = tris
        .iter()
        .map(|t| {
            let p = t.map(|v| pos[v as usize]);
            (
                p[0].min(p[1]).min(p[2]) - DVec3::splat(grow),
                p[0].max(p[1]).max(p[2]) + DVec3::splat(grow),
            )
        })
        .collect();
    let mut empty = CheckReport {
        intersections: 0,
        min_distance: f64::INFINITY,
    };
    if boxes
        .iter()
        .any(|(lo, hi)| !(lo.is_finite() && hi.is_finite()))
    {
        // Non-finite positions: nothing a grid can bin; the caller's NaN check reports them.
        return check_brute(positions, tris, near, cutoff);
    }
    let Some(cell) = boxes
        .iter()
        .map(|(lo, hi)| (*hi - *lo).max_element())
        .reduce(f64::max)
    else {
        return empty;
    };
    let cell = cell.max(1e-9);
    let key = |p: DVec3| (p / cell).floor().as_ivec3().to_array();
    let mut grid: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
    for (i, (lo, hi)) in boxes.iter().enumerate() {
        let (a, b) = (key(*lo), key(*hi));
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    grid.entry([x, y, z]).or_default().push(i as u32);
                }
            }
        }
    }
    let cells: Vec<(&[i32; 3], &Vec<u32>)> = grid.iter().collect();
    let parts: Vec<CheckReport> = cells
        .par_iter()
        .map(|(c, list)| {
            let mut rep = empty;
            for (k, &a) in list.iter().enumerate() {
                for &b in &list[k + 1..] {
                    let (ba, bb) = (boxes[a as usize], boxes[b as usize]);
                    let lo = ba.0.max(bb.0);
                    let hi = ba.1.min(bb.1);
                    if lo.cmpgt(hi).any() || key(lo) != **c {
                        continue;
                    }
                    let (a, b) = (a.min(b) as usize, a.max(b) as usize);
                    visit(&pos, tris, a, b, &near, cutoff, &mut rep);
                }
            }
            rep
        })
        .collect();
    for p in parts {
        empty.intersections += p.intersections;
        empty.min_distance = empty.min_distance.min(p.min_distance);
    }
    empty
}
