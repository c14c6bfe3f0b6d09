use super::check::*;
use glam::DVec3;
use rand::{Rng, SeedableRng, rngs::StdRng};

fn t(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [DVec3; 3] {
    [DVec3::from(a), DVec3::from(b), DVec3::from(c)]
}

/// An independent test for non-coplanar pairs: two triangles intersect iff an edge of one
/// meets the other triangle (segment against triangle, by signed volumes in f64).
fn reference(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    let seg_tri = |p: DVec3, q: DVec3, t: [DVec3; 3]| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let (dp, dq) = (n.dot(p - t[0]), n.dot(q - t[0]));
        if dp * dq > 0.0 || dp == dq {
            return false;
        }
        let x = p + (q - p) * (dp / (dp - dq));
        let s = [
            (t[1] - t[0]).cross(x - t[0]).dot(n),
            (t[2] - t[1]).cross(x - t[1]).dot(n),
            (t[0] - t[2]).cross(x - t[2]).dot(n),
        ];
        s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
    };
    (0..3).any(|k| seg_tri(a[k], a[(k + 1) % 3], b) || seg_tri(b[k], b[(k + 1) % 3], a))
}

fn random_tri(rng: &mut StdRng, size: f64) -> [DVec3; 3] {
    let c = DVec3::new(rng.random(), rng.random(), rng.random());
    let mut v = || c + (DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5) * size;
    [v(), v(), v()]
}

#[test]
fn known_pairs() {
    let base = t([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    // Piercing, separated, touching at a vertex, along an edge.
    assert!(triangles_intersect(
        base,
        t([0.2, 0.2, -1.0], [0.2, 0.2, 1.0], [0.3, 0.5, 1.0])
    ));
    assert!(!triangles_intersect(
        base,
        t([0.2, 0.2, 0.1], [0.2, 0.2, 1.0], [0.3, 0.5, 1.0])
    ));
    assert!(triangles_intersect(
        base,
        t([0.25, 0.25, 0.0], [0.2, 0.2, 1.0], [0.3, 0.5, 1.0])
    ));
    assert!(triangles_intersect(
        base,
        t([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    ));
    // Coplanar: overlapping, inside, disjoint, touching at a point.
    assert!(triangles_intersect(
        base,
        t([0.5, 0.5, 0.0], [-0.5, 0.2, 0.0], [0.2, -0.5, 0.0])
    ));
    assert!(triangles_intersect(
        base,
        t([0.1, 0.1, 0.0], [0.2, 0.1, 0.0], [0.1, 0.2, 0.0])
    ));
    assert!(!triangles_intersect(
        base,
        t([1.0, 1.0, 0.0], [2.0, 1.0, 0.0], [1.0, 2.0, 0.0])
    ));
    assert!(triangles_intersect(
        base,
        t([0.5, 0.5, 0.0], [2.0, 1.0, 0.0], [1.0, 2.0, 0.0])
    ));
    // A grid's cells two apart in the plane: apart by 1/sqrt(2).
    let far = t([-1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]);
    let a = t([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
    assert!(!triangles_intersect(a, far));
    assert!((triangle_distance(a, far) - 0.5f64.sqrt()).abs() < 1e-12);
}

#[test]
fn intersection_is_symmetric_order_free_and_matches_the_reference() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut hits = 0;
    for _ in 0..20_000 {
        let a = random_tri(&mut rng, 1.0);
        let b = random_tri(&mut rng, 1.0);
        let want = reference(a, b);
        let got = triangles_intersect(a, b);
        assert_eq!(got, want, "{a:?} {b:?}");
        assert_eq!(triangles_intersect(b, a), got);
        let perms = [
            [0, 1, 2],
            [1, 2, 0],
            [2, 0, 1],
            [0, 2, 1],
            [2, 1, 0],
            [1, 0, 2],
        ];
        for p in perms {
            assert_eq!(triangles_intersect(p.map(|k| a[k]), b), got);
            assert_eq!(triangles_intersect(a, p.map(|k| b[k])), got);
        }
        hits += got as u32;
        if !got {
            assert!(triangle_distance(a, b) > 0.0);
        }
    }
    assert!(
        hits > 1000 && hits < 19_000,
        "{hits} of 20000 pairs intersect"
    );
}

#[test]
fn distances_match_sampling() {
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..200 {
        let tri = random_tri(&mut rng, 1.0);
        let p = DVec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - 0.5;
        let d = p.distance(closest_on_triangle(p, tri));
        let mut best = f64::INFINITY;
        let k = 200;
        for i in 0..=k {
            for j in 0..=k - i {
                let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
                let q = tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v;
                best = best.min(p.distance(q));
            }
        }
        assert!(d <= best + 1e-12 && best - d < 0.02, "{d} {best}");
        let (a, b) = (random_tri(&mut rng, 1.0), random_tri(&mut rng, 1.0));
        let s = segment_distance(a[0], a[1], b[0], b[1]);
        let mut best = f64::INFINITY;
        for i in 0..=k {
            for j in 0..=k {
                let x = a[0] + (a[1] - a[0]) * (i as f64 / k as f64);
                let y = b[0] + (b[1] - b[0]) * (j as f64 / k as f64);
                best = best.min(x.distance(y));
            }
        }
        assert!(s <= best + 1e-12 && best - s < 0.02, "{s} {best}");
    }
}

/// A crumpled grid mesh: `w x h` nodes with random heights, or random soup.
fn crumpled(rng: &mut StdRng, w: usize, h: usize, amp: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    for y in 0..h {
        for x in 0..w {
            pos.push([
                x as f64 * 0.1 + rng.random::<f64>() * amp,
                rng.random::<f64>() * amp * 2.0,
                y as f64 * 0.1 + rng.random::<f64>() * amp,
            ]);
        }
    }
    let mut tris = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let i = (y * w + x) as u32;
            let (w32, i1) = (w as u32, i + 1);
            tris.push([i, i1, i1 + w32]);
            tris.push([i, i1 + w32, i + w32]);
        }
    }
    (pos, tris)
}

#[test]
fn the_grid_checker_agrees_with_brute_force() {
    let mut rng = StdRng::seed_from_u64(11);
    let mut total = 0;
    for case in 0..12 {
        let (pos, tris) = match case % 3 {
            // A crumpled sheet with self-intersections, a flat one, random soup.
            0 => crumpled(&mut rng, 9, 8, 0.15),
            1 => crumpled(&mut rng, 10, 7, 0.0),
            _ => {
                let mut pos = Vec::new();
                let mut tris = Vec::new();
                for k in 0..150u32 {
                    for p in random_tri(&mut rng, 0.15) {
                        pos.push(p.to_array());
                    }
                    tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
                }
                (pos, tris)
            }
        };
        // Rest neighbours: vertices fewer than 2 apart in index (an arbitrary relation, the
        // same for both).
        let near = |u: u32, v: u32| u.abs_diff(v) < 2;
        for cutoff in [0.05, 0.2] {
            let a = check(&pos, &tris, near, cutoff);
            let b = check_brute(&pos, &tris, near, cutoff);
            assert_eq!(a.intersections, b.intersections, "case {case}");
            assert_eq!(a.min_distance, b.min_distance, "case {case}");
            total += a.intersections;
            if case % 3 == 1 {
                assert_eq!(a.intersections, 0, "a flat grid intersects nowhere");
            }
        }
    }
    assert!(total > 20, "the crumpled cases intersect: {total}");
}
