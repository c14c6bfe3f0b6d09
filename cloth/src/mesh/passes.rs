//! The substep passes of the mesh cloth on the CPU: the twins of `wgsl/mesh.wgsl`'s entry
//! points, one function each, taking the buffers the GPU pass binds.
//!
//! Per substep: [`integrate`], the lambdas zeroed, `iterations` times either every stretch
//! colour ([`stretch_colour`]) then every bending colour ([`bend_colour`]) (Gauss-Seidel), or
//! one [`jacobi`] pass (`pos -> out`, copied back), then [`collide`] where there are colliders.

use glam::Vec3;

use super::bending::{angle_diff, dihedral};
use super::model::{Bend, Constraints, Edge, MeshParams};
use crate::cpu::kernels::{collide_at, correction};
use crate::geometry::EPS_LEN2;
use crate::model::{GpuCollider, NONE, PinOffset};

#[inline]
fn v3(p: [f32; 4]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

#[inline]
fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// Position Verlet with gravity and damping for free particles, `x' = x + (x - prev)(1 -
/// damping) + g h^2`, `prev = x`; a held one goes to `rest + offset` with w = 0, a released
/// one gets `rest.w` back (the grid cloth's `integrate`).
pub fn integrate(
    p: &MeshParams,
    pins: &[PinOffset],
    rest: &[[f32; 4]],
    pin_group: &[u32],
    pos: &mut [[f32; 4]],
    prev: &mut [[f32; 4]],
) {
    let g = v3(p.gravity);
    let h2 = p.h * p.h;
    let keep = 1.0 - p.damping;
    for i in 0..pos.len() {
        let r = rest[i];
        let old = v3(pos[i]);
        let pin = match pin_group[i] {
            NONE => None,
            grp => pins.get(grp as usize).filter(|o| o[3] > 0.0),
        };
        if let Some(o) = pin {
            pos[i] = [r[0] + o[0], r[1] + o[1], r[2] + o[2], 0.0];
            prev[i] = v4(old, 0.0);
            continue;
        }
        let v = old - v3(prev[i]);
        pos[i] = v4(old + (v * keep + g * h2), r[3]);
        prev[i] = v4(old, 0.0);
    }
}

/// One stretch colour, Gauss-Seidel XPBD: each edge of `edges[first..first + count]` moves
/// its two ends (no two edges of a colour share one) and updates its lambda.
pub fn stretch_colour(
    p: &MeshParams,
    edges: &[Edge],
    range: [u32; 2],
    pos: &mut [[f32; 4]],
    lambda: &mut [f32],
) {
    for k in range[0] as usize..(range[0] + range[1]) as usize {
        let e = edges[k];
        let (pi, pj) = (pos[e.i as usize], pos[e.j as usize]);
        let wsum = pi[3] + pj[3];
        let d = v3(pj) - v3(pi);
        let d2 = d.length_squared();
        if wsum <= 0.0 || d2.is_nan() || d2 <= EPS_LEN2 {
            continue;
        }
        let r = 1.0 / d2.sqrt();
        let alpha = e.compliance * p.inv_h2;
        let c = d2 * r - e.rest;
        let s = (c + alpha * lambda[k]) / (wsum + alpha);
        let n = d * r;
        pos[e.i as usize] = v4(v3(pi) + n * (pi[3] * s), pi[3]);
        pos[e.j as usize] = v4(v3(pj) - n * (pj[3] * s), pj[3]);
        lambda[k] -= s;
    }
}

/// The XPBD step of one hinge: `dlambda` and the gradient, with the inverse masses `w` (each
/// scaled by its split count for Jacobi) and `omega`'s over-relaxation; `None` where the hinge
/// is degenerate or all its particles are held.
#[inline]
pub fn bend_step(
    x: [Vec3; 4],
    w: [f32; 4],
    b: &Bend,
    alpha: f32,
    lambda: f32,
    omega: f32,
) -> Option<(f32, [Vec3; 4])> {
    let (theta, g) = dihedral(x)?;
    let wsum: f32 = (0..4).map(|k| w[k] * g[k].length_squared()).sum();
    if wsum.is_nan() || wsum <= 0.0 {
        return None;
    }
    let c = angle_diff(theta, b.rest);
    let om = 1.0 + (omega - 1.0) * wsum / (wsum + alpha);
    Some((om * (-c - alpha * lambda) / (wsum + alpha), g))
}

/// One bending colour, Gauss-Seidel XPBD: each hinge of the range moves its four particles.
pub fn bend_colour(
    p: &MeshParams,
    bends: &[Bend],
    range: [u32; 2],
    pos: &mut [[f32; 4]],
    lambda: &mut [f32],
) {
    for k in range[0] as usize..(range[0] + range[1]) as usize {
        let b = bends[k];
        let ps = b.v.map(|i| pos[i as usize]);
        let Some((dl, g)) = bend_step(
            ps.map(v3),
            ps.map(|q| q[3]),
            &b,
            b.compliance * p.inv_h2,
            lambda[k],
            1.0,
        ) else {
            continue;
        };
        for r in 0..4 {
            let q = ps[r];
            pos[b.v[r] as usize] = v4(v3(q) + g[r] * (q[3] * dl), q[3]);
        }
        lambda[k] += dl;
    }
}

/// One Jacobi iteration (`input -> out`): each particle sums the corrections of its edges
/// (the grid cloth's [`correction`], mass-split) and its hinges from the previous iterate.
/// `lambda_e` and `lambda_b` hold one multiplier per adjacency entry, so each end keeps its
/// own copy (both copies take the same values).
// `a` indexes the adjacency and its lambdas alike, as the WGSL loop does.
#[allow(clippy::needless_range_loop)]
pub fn jacobi(
    p: &MeshParams,
    c: &Constraints,
    input: &[[f32; 4]],
    out: &mut [[f32; 4]],
    lambda_e: &mut [f32],
    lambda_b: &mut [f32],
) {
    for i in 0..input.len() {
        let pi = input[i];
        let wi = pi[3];
        if wi == 0.0 {
            out[i] = pi;
            continue;
        }
        let xi = v3(pi);
        let ki = c.split[i];
        let mut sum = Vec3::ZERO;
        for a in c.edge_adj_start[i] as usize..c.edge_adj_start[i + 1] as usize {
            let [j, e] = c.edge_adj[a];
            let pj = input[j as usize];
            let edge = c.edges[e as usize];
            let (dx, dl) = correction(
                xi,
                wi,
                ki,
                v3(pj),
                pj[3],
                c.split[j as usize],
                edge.rest,
                1.0,
                edge.compliance * p.inv_h2,
                lambda_e[a],
                -1.0,
                p.omega,
            );
            lambda_e[a] += dl;
            sum += dx;
        }
        for a in c.bend_adj_start[i] as usize..c.bend_adj_start[i + 1] as usize {
            let (k, r) = ((c.bend_adj[a] / 4) as usize, (c.bend_adj[a] % 4) as usize);
            let b = c.bends[k];
            let ps = b.v.map(|v| input[v as usize]);
            let w = std::array::from_fn(|m| ps[m][3] * c.split[b.v[m] as usize]);
            if let Some((dl, g)) = bend_step(
                ps.map(v3),
                w,
                &b,
                b.compliance * p.inv_h2,
                lambda_b[a],
                p.omega,
            ) {
                lambda_b[a] += dl;
                sum += g[r] * (wi * dl);
            }
        }
        out[i] = v4(xi + sum, wi);
    }
}

/// Collisions (in place): each free particle pushed out of every collider to the thickness,
/// with Coulomb friction on its motion since `prev` (the grid cloth's `collide_point`).
pub fn collide(p: &MeshParams, colliders: &[GpuCollider], prev: &[[f32; 4]], pos: &mut [[f32; 4]]) {
    for i in 0..pos.len() {
        let q = pos[i];
        if q[3] == 0.0 {
            continue;
        }
        pos[i] = v4(
            collide_at(p.thickness, colliders, &[], false, v3(q), v3(prev[i])),
            q[3],
        );
    }
}
