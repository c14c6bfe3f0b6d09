//! The dihedral angle across an interior edge and its gradient, for the bending constraint
//! (Bridson, Marino and Fedkiw 2003, "Simulation of clothing with folds and wrinkles"; the
//! XPBD form of Macklin, Mueller and Chentanez 2016). `mesh.wgsl`'s `dihedral` is its twin.
//!
//! The four vertices are `[e0, e1, a, b]`: the edge from `e0` to `e1`, `a` the third corner of
//! the triangle `(e0, e1, a)`, `b` that of `(e1, e0, b)`. With the normals
//! `na = (e1 - e0) x (a - e0)` and `nb = (e0 - e1) x (b - e1)` the angle is
//! `atan2((na x nb) . e / |e|, na . nb)`: 0 where the two triangles are flat, positive where
//! they fold towards `na`'s side... in whichever sense, the constraint keeps the rest value.

use glam::Vec3;

/// Below this squared normal length (m^4) or edge length squared (m^2) a hinge has no
/// direction and is skipped, as a zero-length edge is.
pub const EPS_HINGE: f32 = 1e-24;

/// The dihedral angle of the hinge `[e0, e1, a, b]` and its gradient with respect to each of
/// the four vertices (the gradients sum to zero); `None` for a degenerate hinge.
#[inline]
pub fn dihedral(x: [Vec3; 4]) -> Option<(f32, [Vec3; 4])> {
    let [x0, x1, xa, xb] = x;
    let e = x1 - x0;
    let na = e.cross(xa - x0);
    let nb = (x0 - x1).cross(xb - x1);
    let (la, lb, le2) = (na.length_squared(), nb.length_squared(), e.length_squared());
    if la.is_nan() || lb.is_nan() || la <= EPS_HINGE || lb <= EPS_HINGE || le2 <= EPS_HINGE {
        return None;
    }
    let le = le2.sqrt();
    let theta = (nb.cross(na).dot(e) / le).atan2(na.dot(nb));
    let (ua, ub) = (na / la, nb / lb);
    let ga = ua * le;
    let gb = ub * le;
    let g0 = ua * ((xa - x1).dot(e) / le) + ub * ((xb - x1).dot(e) / le);
    let g1 = -(ua * ((xa - x0).dot(e) / le) + ub * ((xb - x0).dot(e) / le));
    Some((theta, [g0, g1, ga, gb]))
}

/// `a - b` wrapped into `(-pi, pi]`: the bending constraint's value, so a hinge that passes
/// through a full fold does not jump by 2 pi.
#[inline]
pub fn angle_diff(a: f32, b: f32) -> f32 {
    let pi = std::f32::consts::PI;
    let mut d = a - b;
    if d > pi {
        d -= 2.0 * pi;
    } else if d <= -pi {
        d += 2.0 * pi;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gradient is the angle's: central differences of the angle along random directions
    /// match it, on hinges folded from -150 to 150 degrees.
    #[test]
    fn gradient_matches_finite_differences() {
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        };
        for fold in [-150.0f32, -90.0, -20.0, 0.0, 10.0, 60.0, 150.0] {
            let f = fold.to_radians();
            let x = [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.1, 0.0),
                Vec3::new(0.4, 0.9, 0.1),
                Vec3::new(0.5, -0.8 * f.cos(), 0.8 * f.sin()),
            ];
            let (t0, g) = dihedral(x).unwrap();
            assert!(t0.abs() < 3.1);
            for _ in 0..8 {
                let d: [Vec3; 4] = std::array::from_fn(|_| Vec3::new(rnd(), rnd(), rnd()));
                let h = 1e-3;
                let at = |s: f32| {
                    dihedral(std::array::from_fn(|k| x[k] + d[k] * s))
                        .unwrap()
                        .0
                };
                let fd = angle_diff(at(h), at(-h)) / (2.0 * h);
                let an: f32 = (0..4).map(|k| g[k].dot(d[k])).sum();
                assert!(
                    (fd - an).abs() < 2e-3 * (1.0 + an.abs()),
                    "fold {fold}: {fd} vs {an}"
                );
            }
            let sum: Vec3 = g.iter().copied().sum();
            assert!(sum.length() < 1e-4, "{sum}");
        }
    }

    #[test]
    fn flat_hinge_is_zero_and_wrap_stays_in_range() {
        let x = [Vec3::ZERO, Vec3::X, Vec3::Y, -Vec3::Y];
        assert!(dihedral(x).unwrap().0.abs() < 1e-6);
        assert!(dihedral([Vec3::ZERO, Vec3::ZERO, Vec3::Y, -Vec3::Y]).is_none());
        let pi = std::f32::consts::PI;
        assert!((angle_diff(3.0, -3.0) - (6.0 - 2.0 * pi)).abs() < 1e-6);
        assert!((angle_diff(-3.0, 3.0) + (6.0 - 2.0 * pi)).abs() < 1e-6);
    }
}
