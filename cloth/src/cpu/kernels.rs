//! The passes of a substep, one function each, over the flat buffers of [`crate::Cloth`].
//!
//! Each is written as the GPU will run it: one invocation per particle (or per cell), reading
//! only its inputs and writing only its own outputs, so a WGSL port is line by line. Passes that
//! read neighbours read one buffer and write the other (ping-pong); passes that touch only the
//! particle itself work in place. Rows are the unit of CPU parallelism.
//!
//! The slices must be those of one [`crate::Cloth`] (lengths as [`crate::Cloth::check_buffers`]
//! checks) and `p` must be its [`SimParams`]: like the shaders, the passes index without
//! further checks. [`crate::CpuSolver`] guarantees both. Per-particle passes run over the
//! particle slots and find each constraint's far end through the cloth's [`Links`] (the grid
//! neighbour, or on a torn sheet the particle holding that end), remade whenever the masks
//! change.

// Loops index by grid coordinate on purpose: each body is one GPU invocation at (x, y).
#![allow(clippy::needless_range_loop)]

use glam::Vec3;
use rayon::prelude::*;

use crate::geometry::{EPS_LEN, EPS_LEN2, collider_motion, collider_sdf, neighbour, v3};
use crate::model::{DIRS, GpuCollider, NONE, PinOffset, SimParams, dir_type, rest_length};
use crate::topology::{self, Links, NE, NW, SE, SW};

/// Below this many items a pass runs on one thread: rayon's fork-join costs more than it saves.
const PAR_MIN: usize = 1 << 14;

#[inline]
fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// Run `f(row, chunk)` over rows of `out`, in parallel for large buffers.
fn rows<T: Send>(out: &mut [T], row_len: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    if row_len == 0 {
        return;
    }
    if out.len() >= PAR_MIN {
        out.par_chunks_mut(row_len)
            .enumerate()
            .for_each(|(y, r)| f(y, r));
    } else {
        out.chunks_mut(row_len)
            .enumerate()
            .for_each(|(y, r)| f(y, r));
    }
}

/// Like [`rows`] over two outputs chunked in step; `b` may be empty (no XPBD), then each row
/// gets an empty slice.
fn rows2<A: Send, B: Send>(
    a: &mut [A],
    la: usize,
    b: &mut [B],
    lb: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync + Send,
) {
    if b.is_empty() {
        rows(a, la, |y, r| f(y, r, &mut []));
        return;
    }
    if la == 0 || lb == 0 {
        return;
    }
    if a.len() >= PAR_MIN {
        a.par_chunks_mut(la)
            .zip(b.par_chunks_mut(lb))
            .enumerate()
            .for_each(|(y, (ra, rb))| f(y, ra, rb));
    } else {
        a.chunks_mut(la)
            .zip(b.chunks_mut(lb))
            .enumerate()
            .for_each(|(y, (ra, rb))| f(y, ra, rb));
    }
}

/// The position correction particle `i` gets from the distance constraint to `j`, and the
/// change of the constraint's XPBD multiplier.
///
/// With `n = (xj - xi) / |xj - xi|`, `C = |xj - xi| - rest` and the split inverse masses
/// `Wi = ki wi`, `Wj = kj wj` (see [`jacobi`]; `ki = kj = 1` for Gauss-Seidel), the correction
/// is `wi s n` with `s = k C / (Wi + Wj)` (PBD, `alpha < 0`) or
/// `s = (C + alpha lambda) / (Wi + Wj + alpha)` (XPBD, `alpha = compliance / h^2`; then
/// `d_lambda = -s`). A stretch limit raises `s` to at least what brings the length back to
/// `rest * (1 + limit)`. The formula is symmetric in `i, j`, so both ends compute bit-identical
/// `s` and the mask and `lambda` stay symmetric.
///
/// `omega` over-relaxes the position change (Jacobi; 1 for Gauss-Seidel). For XPBD it is blended
/// to `1 + (omega - 1) (Wi + Wj) / (Wi + Wj + alpha)`: full over-relaxation where the constraint
/// is stiff and the split solve converges slowly, none where it is compliant and the single
/// step is already the exact XPBD one (over-relaxing it would make a soft material stiffer).
/// `lambda` moves by the same over-relaxed amount as the positions, so it stays the impulse
/// actually applied and the converged state is XPBD's, whatever `omega`.
// Each input of the constraint formula is an argument, as in the WGSL `correction` it mirrors:
// a struct would only rename them.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn correction(
    xi: Vec3,
    wi: f32,
    ki: f32,
    xj: Vec3,
    wj: f32,
    kj: f32,
    rest: f32,
    stiffness: f32,
    alpha: f32,
    lambda: f32,
    stretch_limit: f32,
    omega: f32,
) -> (Vec3, f32) {
    let wsum = ki * wi + kj * wj;
    let d = xj - xi;
    let d2 = d.length_squared();
    if wsum <= 0.0 || d2.is_nan() || d2 <= EPS_LEN2 {
        return (Vec3::ZERO, 0.0);
    }
    // One reciprocal square root for the length and the direction, as on the GPU: its
    // constraint pass is bound by the instructions it issues, and the twin keeps its arithmetic.
    let r = 1.0 / d2.sqrt();
    if alpha < 0.0 && stretch_limit < 0.0 {
        // n wi s with n = d / len and s = omega stiffness (len - rest) / wsum.
        return (d * (wi * omega * stiffness / wsum * (1.0 - rest * r)), 0.0);
    }
    let len = d2 * r;
    let n = d * r;
    let c = len - rest;
    let (mut s, dl) = if alpha < 0.0 {
        (omega * stiffness * c / wsum, 0.0)
    } else {
        let om = 1.0 + (omega - 1.0) * wsum / (wsum + alpha);
        let s = om * (c + alpha * lambda) / (wsum + alpha);
        (s, -s)
    };
    if stretch_limit >= 0.0 {
        let excess = len - rest * (1.0 + stretch_limit);
        if excess > 0.0 {
            s = s.max(excess / wsum);
        }
    }
    (n * (wi * s), dl)
}

/// Bits of each constraint type in an `alive` mask.
const TYPE_MASK: [u32; 3] = [0x00F, 0x0F0, 0xF00];

/// The mass-splitting count of a particle for [`jacobi`]: its alive constraints weighted by
/// stiffness (1 for XPBD types), at least 1.
#[inline]
pub fn split_count(p: &SimParams, mask: u32) -> f32 {
    let mut k = 0.0;
    for t in 0..3 {
        let n = (mask & TYPE_MASK[t]).count_ones() as f32;
        k += n * if p.alpha[t] >= 0.0 {
            1.0
        } else {
            p.stiffness[t]
        };
    }
    k.max(1.0)
}

/// Pass "wind": per grid cell, aerodynamic forces of its two triangles, split in thirds to the
/// cell's corners. `out[cell * 4 + k]` for corners k = 0: (x, y), 1: (x+1, y), 2: (x, y+1),
/// 3: (x+1, y+1); cell = cy * (W - 1) + cx. The corners are the particles holding them
/// ([`Links::corner`]), so a torn cloth's cells keep their force on each side of a crack.
pub fn wind_cells(
    p: &SimParams,
    pos: &[[f32; 4]],
    prev: &[[f32; 4]],
    links: &Links,
    out: &mut [[f32; 4]],
) {
    let (w, h) = (p.width as usize, p.height as usize);
    if w < 2 || h < 2 {
        return;
    }
    let cw = w - 1;
    let inv_h = 1.0 / p.h;
    let wind = v3(p.wind);
    let (drag, lift, amp) = (p.aero[0], p.aero[1], p.aero[2]);
    let [sx, sy, _, _] = p.spacing;
    let turbulent = p.flags & crate::model::flags::TURBULENCE != 0;
    rows(out, cw * 4, |cy, row| {
        for cx in 0..cw {
            let n00 = cy * w + cx;
            let i00 = links.corner(n00, SE);
            let i10 = links.corner(n00 + 1, SW);
            let i01 = links.corner(n00 + w, NE);
            let i11 = links.corner(n00 + w + 1, NW);
            let mut wv = wind;
            if turbulent {
                let u = (cx as f32 + 0.5) * sx;
                let v = (cy as f32 + 0.5) * sy;
                wv += Vec3::new(
                    amp * (p.turb_phase[0] + p.turb_kx[0] * u + p.turb_ky[0] * v).sin(),
                    amp * (p.turb_phase[1] + p.turb_kx[1] * u + p.turb_ky[1] * v).sin(),
                    amp * (p.turb_phase[2] + p.turb_kx[2] * u + p.turb_ky[2] * v).sin(),
                );
            }
            let x = |i: usize| v3(pos[i]);
            let vel = |i: usize| (v3(pos[i]) - v3(prev[i])) * inv_h;
            let f1 = aero(
                x(i00),
                x(i10),
                x(i11),
                (vel(i00) + vel(i10) + vel(i11)) / 3.0,
                wv,
                drag,
                lift,
            );
            let f2 = aero(
                x(i00),
                x(i11),
                x(i01),
                (vel(i00) + vel(i11) + vel(i01)) / 3.0,
                wv,
                drag,
                lift,
            );
            let third = 1.0 / 3.0;
            let o = &mut row[cx * 4..cx * 4 + 4];
            o[0] = v4((f1 + f2) * third, 0.0);
            o[1] = v4(f1 * third, 0.0);
            o[2] = v4(f2 * third, 0.0);
            o[3] = v4((f1 + f2) * third, 0.0);
        }
    });
}

/// Aerodynamic force on one triangle moving at `vel` in wind `wind` (flat-plate model).
///
/// With `u = vel - wind`, unit normal `n`, area `A` and `un = u . n`:
/// drag `-drag A |un| u` (magnitude ~ |u|^2 |cos|, against the relative flow) and
/// lift `lift A |u| (-un) (n - un u / |u|^2)` (magnitude ~ |u|^2 |cos sin|, across the flow).
/// The coefficients carry half the air density.
#[inline]
pub fn aero(a: Vec3, b: Vec3, c: Vec3, vel: Vec3, wind: Vec3, drag: f32, lift: f32) -> Vec3 {
    let cr = (b - a).cross(c - a);
    let area2 = cr.length();
    if area2.is_nan() || area2 <= 1e-20 {
        return Vec3::ZERO;
    }
    let n = cr / area2;
    let area = 0.5 * area2;
    let u = vel - wind;
    let u2 = u.length_squared();
    if u2.is_nan() || u2 <= 1e-20 {
        return Vec3::ZERO;
    }
    let un = u.dot(n);
    let f_drag = u * (-drag * area * un.abs());
    let f_lift = (n - u * (un / u2)) * (lift * area * u2.sqrt() * -un);
    f_drag + f_lift
}

/// Pass "integrate" (per particle, in place): position Verlet with gravity and wind, or follow
/// the pin path. `x' = x + (x - x_prev)(1 - damping) + a h^2`, then `x_prev = x`.
/// A pinned particle moves to `rest + offset` with `w = 0`; a released one gets `rest.w` back.
/// `cell_force` is empty when the scene has no wind; a particle gathers the force of the cells
/// whose corner it holds. Unused slots stay where they are.
// One slice per buffer the GPU pass binds, so the twin and the shader take the same inputs.
#[allow(clippy::too_many_arguments)]
pub fn integrate(
    p: &SimParams,
    links: &Links,
    pin_offsets: &[PinOffset],
    rest: &[[f32; 4]],
    pin_group: &[u32],
    cell_force: &[[f32; 4]],
    pos: &mut [[f32; 4]],
    prev: &mut [[f32; 4]],
) {
    let (w, h) = (p.width as usize, p.height as usize);
    let g = v3(p.gravity);
    let h2 = p.h * p.h;
    let keep = 1.0 - p.damping;
    let cw = w.saturating_sub(1);
    let wind = !cell_force.is_empty() && w >= 2 && h >= 2;
    rows2(pos, w, prev, w, |row, prow, qrow| {
        for col in 0..w {
            let i = row * w + col;
            let held = links.held[i];
            if held == 0 {
                continue;
            }
            let n = links.node(i);
            let (x, y) = (n % w, n / w);
            let r = rest[i];
            let old = v3(prow[col]);
            let pin = match pin_group[i] {
                NONE => None,
                grp => pin_offsets.get(grp as usize).filter(|o| o[3] > 0.0),
            };
            if let Some(o) = pin {
                prow[col] = [r[0] + o[0], r[1] + o[1], r[2] + o[2], 0.0];
                qrow[col] = v4(old, 0.0);
                continue;
            }
            let wi = r[3];
            let mut f = Vec3::ZERO;
            if wind {
                // Fixed gather order: the cells right-below, left-below, right-above, left-above.
                let has = |q: u32| held & (1 << q) != 0;
                if x < cw && y < h - 1 && has(SE) {
                    f += v3(cell_force[(y * cw + x) * 4]);
                }
                if x > 0 && y < h - 1 && has(SW) {
                    f += v3(cell_force[(y * cw + x - 1) * 4 + 1]);
                }
                if x < cw && y > 0 && has(NE) {
                    f += v3(cell_force[((y - 1) * cw + x) * 4 + 2]);
                }
                if x > 0 && y > 0 && has(NW) {
                    f += v3(cell_force[((y - 1) * cw + x - 1) * 4 + 3]);
                }
            }
            let a = g + f * wi;
            let v = old - v3(qrow[col]);
            // Small terms first: one rounding at the magnitude of the position, not two.
            let new = old + (v * keep + a * h2);
            prow[col] = v4(new, wi);
            qrow[col] = v4(old, 0.0);
        }
    });
}

/// Pass "split counts" (per particle, `alive -> split`; Jacobi only, once per substep before
/// the iterations): [`split_count`] of every particle, so the iterations read one float per
/// neighbour instead of re-deriving it from the neighbour's mask.
pub fn split_counts(p: &SimParams, links: &Links, split: &mut [f32]) {
    let w = p.width as usize;
    rows(split, w, |y, row| {
        for (x, k) in row.iter_mut().enumerate() {
            *k = split_count(p, links.mask[y * w + x]);
        }
    });
}

/// Pass "jacobi" (per particle, `input -> out`): one Jacobi-gather iteration.
///
/// Each particle reads its alive neighbours from the *previous* iterate and sums the
/// corrections of their constraints, solved with *mass splitting*: a particle in `K` constraints
/// is treated as `K` copies of mass `m / K`, one per constraint, whose positions are then
/// averaged. For PBD constraints and uniform `K` this is exactly "sum the corrections and divide
/// by the constraint count"; unlike plain averaging it leaves XPBD's compliant limit intact
/// (`s -> -C / alpha` as `alpha` grows), so a soft material does not get softer with the
/// constraint count, and the XPBD fixed point is the same as Gauss-Seidel's.
///
/// `K` counts constraints weighted by stiffness (1 for XPBD types), at least 1: soft bending
/// constraints then do not dilute the stiff structural ones (about 30% less peak strain on
/// `hang`), and a particle with only soft constraints is not amplified.
///
/// The averaged update is a convex combination of per-constraint projections (Cimmino's
/// simultaneous projection method), which cannot overshoot the way the plain Jacobi sum does
/// when a particle has 12 constraints; such a method converges for relaxation factors `omega` in
/// (0, 2). The default 1.5 cuts the strain left after a fixed number of passes by about a third
/// against 1.0 (measured on `hang`) while leaving a margin below 2 for the nonlinearity.
pub fn jacobi(
    p: &SimParams,
    links: &Links,
    split: &[f32],
    input: &[[f32; 4]],
    out: &mut [[f32; 4]],
    lambda: &mut [f32],
) {
    let w = p.width as usize;
    let xpbd = !lambda.is_empty();
    rows2(out, w, lambda, w * DIRS, |y, orow, lrow| {
        for x in 0..w {
            let i = y * w + x;
            let pi = input[i];
            let wi = pi[3];
            if wi == 0.0 {
                orow[x] = pi;
                continue;
            }
            let xi = v3(pi);
            let m = links.mask[i];
            let ki = split[i];
            let mut sum = Vec3::ZERO;
            for d in 0..DIRS {
                if m & (1 << d) == 0 {
                    continue;
                }
                let Some(j) = links.partner(i, d) else {
                    continue;
                };
                let pj = input[j];
                let t = dir_type(d);
                let lam = if xpbd { lrow[x * DIRS + d] } else { 0.0 };
                let (dx, dl) = correction(
                    xi,
                    wi,
                    ki,
                    v3(pj),
                    pj[3],
                    split[j],
                    rest_length(p.spacing, d),
                    p.stiffness[t],
                    p.alpha[t],
                    lam,
                    p.limits[0],
                    p.omega,
                );
                if xpbd && p.alpha[t] >= 0.0 {
                    lrow[x * DIRS + d] = lam + dl;
                }
                sum += dx;
            }
            orow[x] = v4(xi + sum, wi);
        }
    });
}

/// Pass "stretch clamp" (per particle, `input -> out`; only with a stretch limit), after the
/// relaxation iterations: every constraint longer than `rest * (1 + limit)` is projected back to
/// that length, averaging only over the *violated* constraints of the particle. Inside the
/// iterations the limit already acts through [`correction`], but there its push is averaged with
/// all the particle's constraints; here one violated constraint is corrected in full.
pub fn stretch_clamp(p: &SimParams, links: &Links, input: &[[f32; 4]], out: &mut [[f32; 4]]) {
    let w = p.width as usize;
    let limit = p.limits[0];
    rows(out, w, |y, orow| {
        for x in 0..w {
            let i = y * w + x;
            let pi = input[i];
            orow[x] = pi;
            let wi = pi[3];
            if wi == 0.0 || limit < 0.0 {
                continue;
            }
            let xi = v3(pi);
            let m = links.mask[i];
            let mut sum = Vec3::ZERO;
            let mut count = 0u32;
            for d in 0..DIRS {
                if m & (1 << d) == 0 {
                    continue;
                }
                let Some(j) = links.partner(i, d) else {
                    continue;
                };
                let pj = input[j];
                let wsum = wi + pj[3];
                let dv = v3(pj) - xi;
                let len = dv.length();
                let max_len = rest_length(p.spacing, d) * (1.0 + limit);
                if wsum > 0.0 && len > max_len && len > EPS_LEN {
                    sum += dv * (wi * (len - max_len) / (wsum * len));
                    count += 1;
                }
            }
            if count > 0 {
                orow[x] = v4(xi + sum / count as f32, wi);
            }
        }
    });
}

/// The 12 independent batches of the coloured solver, in processing order: (owner direction,
/// class). A constraint (i, d) with even `d` belongs to batch (d, class(i, d)); no particle is in
/// two constraints of one batch.
pub const BATCHES: [(usize, u32); 12] = [
    (0, 0),
    (0, 1),
    (2, 0),
    (2, 1),
    (4, 0),
    (4, 1),
    (6, 0),
    (6, 1),
    (8, 0),
    (8, 1),
    (10, 0),
    (10, 1),
];

/// Class of the constraint owned by `(x, y)` in even direction `d`: x parity for horizontal and
/// diagonal ones, y parity for vertical ones, bit 1 of x or y (x mod 4 in {0,1} vs {2,3}) for
/// bending, whose ends are two apart.
#[inline]
pub fn batch_class(x: usize, y: usize, d: usize) -> u32 {
    match d {
        0 | 4 | 6 => (x & 1) as u32,
        2 => (y & 1) as u32,
        8 => ((x >> 1) & 1) as u32,
        _ => ((y >> 1) & 1) as u32,
    }
}

/// Pass "colored" (per particle, `input -> out`): one batch of Gauss-Seidel.
///
/// Written as a gather: a particle finds the one constraint of this batch it belongs to (as the
/// owner end or the partner end) and applies its full correction. Because the batch is an
/// independent set and [`correction`] is symmetric, this equals the constraint-centric update
/// (one thread per constraint writing both ends); the GPU may use either form.
pub fn colored_batch(
    p: &SimParams,
    batch: usize,
    links: &Links,
    input: &[[f32; 4]],
    out: &mut [[f32; 4]],
    lambda: &mut [f32],
) {
    let w = p.width as usize;
    let Some(&(d, class)) = BATCHES.get(batch) else {
        out.copy_from_slice(input);
        return;
    };
    let xpbd = !lambda.is_empty();
    let t = dir_type(d);
    rows2(out, w, lambda, w * DIRS, |y, orow, lrow| {
        for x in 0..w {
            let i = y * w + x;
            let pi = input[i];
            orow[x] = pi;
            let wi = pi[3];
            if wi == 0.0 {
                continue;
            }
            let m = links.mask[i];
            let node = links.node(i);
            let (nx, ny) = (node % w, node / w);
            // Owner end: our own constraint in direction d, if it is in this batch.
            let mut found = None;
            if m & (1 << d) != 0
                && batch_class(nx, ny, d) == class
                && let Some(j) = links.partner(i, d)
            {
                found = Some((j, d));
            }
            // Partner end: the constraint owned by the node at (x, y) - offset(d).
            if found.is_none()
                && m & (1 << (d ^ 1)) != 0
                && let Some(j) = links.partner(i, d ^ 1)
            {
                let o = links.node(j);
                if batch_class(o % w, o / w, d) == class {
                    found = Some((j, d ^ 1));
                }
            }
            let Some((j, dir)) = found else {
                continue;
            };
            let pj = input[j];
            let lam = if xpbd { lrow[x * DIRS + dir] } else { 0.0 };
            let (dx, dl) = correction(
                v3(pi),
                wi,
                1.0,
                v3(pj),
                pj[3],
                1.0,
                rest_length(p.spacing, d),
                p.stiffness[t],
                p.alpha[t],
                lam,
                p.limits[0],
                1.0,
            );
            if xpbd && p.alpha[t] >= 0.0 {
                lrow[x * DIRS + dir] = lam + dl;
            }
            orow[x] = v4(v3(pi) + dx, wi);
        }
    });
}

/// Push one particle out of every collider (in order) to `thickness` from the surface, then
/// apply Coulomb friction to its displacement this substep relative to the collider: the
/// tangential part is removed up to `friction * penetration` (static when smaller), the
/// position-based form of `|f_t| <= mu |f_n|`. As this runs after the relaxation, friction has
/// the last word in a substep: with large substeps (h >~ 1/60 s) and one iteration the per-substep
/// pull of a stretched constraint can stay under the friction cap, and a stretched region resting
/// on a collider then stays stretched.
#[inline]
pub fn collide_point(
    p: &SimParams,
    colliders: &[GpuCollider],
    volumes: &[f32],
    x: Vec3,
    prev: Vec3,
) -> Vec3 {
    let turning = p.flags & crate::model::flags::TURNING != 0;
    collide_at(p.thickness, colliders, volumes, turning, x, prev)
}

/// [`collide_point`] with the thickness (and whether a collider turns) given, for solvers
/// without a [`SimParams`] (the mesh cloth's).
#[inline]
pub fn collide_at(
    thickness: f32,
    colliders: &[GpuCollider],
    volumes: &[f32],
    turning: bool,
    x: Vec3,
    prev: Vec3,
) -> Vec3 {
    let mut x = x;
    for c in colliders {
        let (sd, n) = collider_sdf(c, volumes, x);
        if sd < thickness {
            let pen = thickness - sd;
            x += n * pen;
            if c.friction > 0.0 {
                let rel = (x - prev) - collider_motion(c, turning, x);
                let tan = rel - n * rel.dot(n);
                let tl = tan.length();
                if tl > EPS_LEN {
                    x -= tan * (c.friction * pen / tl).min(1.0);
                }
            }
        }
    }
    x
}

/// Pass "constrain" (per particle, `input -> out`): tethers, then collisions. Tether anchors are
/// pinned, so reading them from `input` is the same as reading them after this pass. `volumes`
/// is the cloth's volume data ([`crate::Cloth::volume_data`]).
#[allow(clippy::too_many_arguments)]
pub fn tethers_and_collisions(
    p: &SimParams,
    colliders: &[GpuCollider],
    volumes: &[f32],
    tether_anchor: &[u32],
    tether_length: &[f32],
    prev: &[[f32; 4]],
    input: &[[f32; 4]],
    out: &mut [[f32; 4]],
) {
    let w = p.width as usize;
    let tethers = p.flags & crate::model::flags::TETHERS != 0;
    let factor = p.limits[2];
    rows(out, w, |y, orow| {
        for x in 0..w {
            let i = y * w + x;
            let pi = input[i];
            if pi[3] == 0.0 {
                orow[x] = pi;
                continue;
            }
            let mut xi = v3(pi);
            if tethers {
                let a = tether_anchor[i];
                if let Some(pa) = (a != NONE).then(|| input.get(a as usize)).flatten() {
                    let anchor = v3(*pa);
                    let len = tether_length[i] * factor;
                    let d = xi - anchor;
                    let l = d.length();
                    if l > len && l > EPS_LEN {
                        xi = anchor + d * (len / l);
                    }
                }
            }
            if !colliders.is_empty() {
                xi = collide_point(p, colliders, volumes, xi, v3(prev[i]));
            }
            orow[x] = v4(xi, pi[3]);
        }
    });
}

/// No tearable constraint of the particle is past the threshold (in [`tear_mark`]'s output).
pub const NO_DIR: u32 = 0xF;

/// Pass "tear mark" (per node, `alive -> marks`): find the node's most strained structural
/// constraint, if its strain exceeds the threshold. `marks[n]` is `alive[n] | dir << 16` with
/// `dir = NO_DIR` when none; ties go to the lower direction. Zero rest lengths never tear (they
/// have no strain). Shear diagonals lie inside a cell, which a crack never cuts
/// ([`topology`]), so they do not tear.
pub fn tear_mark(p: &SimParams, links: &Links, pos: &[[f32; 4]], alive: &[u32], marks: &mut [u32]) {
    let w = p.width as usize;
    let threshold = p.limits[1];
    rows(marks, w, |y, orow| {
        for x in 0..w {
            let n = y * w + x;
            let m = alive[n] & 0xFFF;
            let mut best = NO_DIR;
            let mut best_strain = threshold;
            for d in 0..4 {
                if m & (1 << d) == 0 {
                    continue;
                }
                let rest = rest_length(p.spacing, d);
                if rest <= 0.0 {
                    continue;
                }
                // A link along a crack has a copy on each side: the more strained one counts.
                for (i, j) in links.ends(n, d) {
                    let strain = ((v3(pos[j]) - v3(pos[i])).length() - rest) / rest;
                    if strain > best_strain {
                        best_strain = strain;
                        best = d as u32;
                    }
                }
            }
            orow[x] = m | (best << 16);
        }
    });
}

/// Pass "tear apply" (per particle, `marks -> alive`): constraint (i, d) breaks when it is the
/// marked constraint at *both* ends. Both ends read the same two marks, so both clear their bit
/// and the mask stays symmetric without atomics; and a particle loses at most one tearable
/// constraint per substep, so a crack runs as a line instead of shredding the strained region.
/// A bending constraint is cleared with either structural link it spans, so a cut really
/// separates the cloth.
pub fn tear_apply(p: &SimParams, marks: &[u32], alive_out: &mut [u32]) {
    let (w, h) = (p.width as usize, p.height as usize);
    let mark = |i: usize| marks[i] >> 16;
    let breaks = |x: usize, y: usize, d: usize| -> bool {
        let i = y * w + x;
        mark(i) == d as u32 && neighbour(x, y, d, w, h).is_some_and(|j| mark(j) == (d ^ 1) as u32)
    };
    // Structural link from (x, y) in direction s survives this pass.
    let link = |x: usize, y: usize, s: usize| -> bool {
        marks[y * w + x] & (1 << s) != 0 && !breaks(x, y, s)
    };
    rows(alive_out, w, |y, orow| {
        for x in 0..w {
            let i = y * w + x;
            let mut m = marks[i] & 0xFFF;
            let md = mark(i) as usize;
            if md < 8 && breaks(x, y, md) {
                m &= !(1 << md);
            }
            // Bending bit d (8..12) spans two structural steps in direction s = d - 8.
            for d in 8..12 {
                if m & (1 << d) == 0 {
                    continue;
                }
                let s = d - 8;
                let ok = link(x, y, s)
                    && neighbour(x, y, s, w, h).is_some_and(|j| link(j % w, j / w, s));
                if !ok {
                    m &= !(1 << d);
                }
            }
            orow[x] = m;
        }
    });
}

/// Pass "split" (after [`tear_apply`], where the cloth splits; on the host): the nodes that a
/// crack now runs through become several particles.
///
/// First a bending constraint whose middle node the crack separates (its two halves leave the
/// middle through different particles) is cleared, at both ends. Then each new particle, a
/// spare slot that `before` did not use, starts as a copy of the particle that held its
/// quadrants (position and previous position, so its velocity too) but free of any pin, which
/// stays with the node's own slot; and every node that split shares its mass among its
/// particles by the number of cells each holds, so the total mass and momentum are kept.
/// Returns the links of the new state.
pub fn split(
    before: &Links,
    alive: &mut [u32],
    pos: &mut [[f32; 4]],
    prev: &mut [[f32; 4]],
    rest: &mut [[f32; 4]],
) -> Links {
    let (w, h) = (before.w, before.h);
    let mut links = Links::new(w, h, true, alive);
    let mut cleared = false;
    for y in 0..h {
        for x in 0..w {
            let mid = y * w + x;
            let quads = topology::quadrants(x, y, w, h);
            // s: the structural step along the bending constraint (0: +x, 2: +y).
            for s in [0usize, 2] {
                let (Some(a), Some(b)) = (neighbour(x, y, s ^ 1, w, h), neighbour(x, y, s, w, h))
                else {
                    continue;
                };
                let bend = s + 8;
                if alive[a] & (1 << bend) == 0 {
                    continue;
                }
                let back = links.corner(mid, topology::end_quadrant(s ^ 1, quads));
                let on = links.corner(mid, topology::end_quadrant(s, quads));
                if back != on {
                    alive[a] &= !(1 << bend);
                    alive[b] &= !(1 << (bend ^ 1));
                    cleared = true;
                }
            }
        }
    }
    if cleared {
        links = Links::new(w, h, true, alive);
    }
    let nodes = w * h;
    let node_slots = |n: usize| [n, nodes + 3 * n, nodes + 3 * n + 1, nodes + 3 * n + 2];
    for n in 0..nodes {
        let ss = node_slots(n);
        if ss.iter().all(|&s| links.held[s] == before.held[s]) {
            continue;
        }
        let mut mass = 0.0f64;
        for &s in &ss {
            if before.used(s) && rest[s][3] > 0.0 {
                mass += 1.0 / rest[s][3] as f64;
            }
        }
        let cells = ss.iter().map(|&s| links.held[s].count_ones()).sum::<u32>() as f64;
        for &s in &ss {
            let g = links.held[s];
            if g == 0 {
                continue;
            }
            let was_free = if before.used(s) {
                pos[s][3] != 0.0
            } else {
                let from = before.corner(n, g.trailing_zeros());
                pos[s] = pos[from];
                prev[s] = prev[from];
                true
            };
            let inv = if mass > 0.0 {
                (cells / (mass * g.count_ones() as f64)) as f32
            } else {
                0.0
            };
            rest[s][3] = inv;
            pos[s][3] = if was_free { inv } else { 0.0 };
        }
    }
    links
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Cloth;
    use crate::scene::Scene;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    /// A 7 x 6 cloth (odd and even sides) with random masses, a pin and random positions.
    fn jumbled(xpbd: bool) -> (Cloth, SimParams) {
        let mut s = Scene::minimal(7, 6);
        s.constraints.bending.stiffness = 0.7;
        if xpbd {
            s.constraints.structural.compliance = Some(1e-4);
        }
        let mut c = Cloth::build(&s).unwrap();
        let mut rng = StdRng::seed_from_u64(7);
        for p in c.pos.iter_mut() {
            for v in &mut p[..3] {
                *v += rng.random_range(-0.02..0.02);
            }
            p[3] = rng.random_range(0.5..20.0);
        }
        c.pos[3][3] = 0.0;
        let params = c.substep_inputs(0.0, 0).params;
        (c, params)
    }

    #[test]
    fn batches_partition_constraints_into_independent_sets() {
        let (c, _) = jumbled(false);
        let (w, h) = (c.width as usize, c.height as usize);
        let mut seen = vec![0u32; c.len() * DIRS];
        for &(d, class) in &BATCHES {
            let mut touched = vec![false; c.len()];
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    if c.alive[i] & (1 << d) == 0 || batch_class(x, y, d) != class {
                        continue;
                    }
                    let j = neighbour(x, y, d, w, h).unwrap();
                    assert!(
                        !touched[i] && !touched[j],
                        "batch ({d},{class}) touches twice"
                    );
                    touched[i] = true;
                    touched[j] = true;
                    seen[i * DIRS + d] += 1;
                }
            }
        }
        // Every constraint, counted from its owner (even) end, is in exactly one batch.
        for i in 0..c.len() {
            for d in (0..DIRS).step_by(2) {
                let expect = u32::from(c.alive[i] & (1 << d) != 0);
                assert_eq!(seen[i * DIRS + d], expect, "particle {i} dir {d}");
            }
        }
    }

    /// The gather form of a coloured batch equals the constraint-centric form (one thread per
    /// constraint writing both ends), bit for bit, positions and lambda.
    #[test]
    fn colored_gather_equals_constraint_centric() {
        for xpbd in [false, true] {
            let (c, p) = jumbled(xpbd);
            let (w, h) = (c.width as usize, c.height as usize);
            let mut lam_g = vec![0.0f32; if xpbd { c.len() * DIRS } else { 0 }];
            let mut rng = StdRng::seed_from_u64(3);
            for l in lam_g.iter_mut() {
                *l = rng.random_range(-1e-3..1e-3);
            }
            // Make lambda symmetric, as the solver keeps it.
            for y in (0..h).filter(|_| xpbd) {
                for x in 0..w {
                    for d in (0..DIRS).step_by(2) {
                        if let Some(j) = neighbour(x, y, d, w, h) {
                            lam_g[j * DIRS + (d ^ 1)] = lam_g[(y * w + x) * DIRS + d];
                        }
                    }
                }
            }
            let mut lam_c = lam_g.clone();
            let mut gather = c.pos.clone();
            let mut centric = c.pos.clone();
            for b in 0..BATCHES.len() {
                let mut out = vec![[0.0; 4]; c.len()];
                colored_batch(&p, b, &c.links(), &gather, &mut out, &mut lam_g);
                gather = out;

                let (d, class) = BATCHES[b];
                let t = dir_type(d);
                for y in 0..h {
                    for x in 0..w {
                        let i = y * w + x;
                        if c.alive[i] & (1 << d) == 0 || batch_class(x, y, d) != class {
                            continue;
                        }
                        let j = neighbour(x, y, d, w, h).unwrap();
                        let (pi, pj) = (centric[i], centric[j]);
                        let li = if xpbd { lam_c[i * DIRS + d] } else { 0.0 };
                        let solve = |a: [f32; 4], bb: [f32; 4]| {
                            correction(
                                v3(a),
                                a[3],
                                1.0,
                                v3(bb),
                                bb[3],
                                1.0,
                                rest_length(p.spacing, d),
                                p.stiffness[t],
                                p.alpha[t],
                                li,
                                p.limits[0],
                                1.0,
                            )
                        };
                        let (dxi, dl) = solve(pi, pj);
                        let (dxj, _) = solve(pj, pi);
                        if pi[3] > 0.0 {
                            centric[i] = v4(v3(pi) + dxi, pi[3]);
                        }
                        if pj[3] > 0.0 {
                            centric[j] = v4(v3(pj) + dxj, pj[3]);
                        }
                        if xpbd && p.alpha[t] >= 0.0 {
                            // The gather form skips a pinned end's slot; mirror that.
                            if pi[3] > 0.0 {
                                lam_c[i * DIRS + d] = li + dl;
                            }
                            if pj[3] > 0.0 {
                                lam_c[j * DIRS + (d ^ 1)] = li + dl;
                            }
                        }
                    }
                }
            }
            assert_eq!(gather, centric, "xpbd = {xpbd}");
            assert_eq!(lam_g, lam_c, "xpbd = {xpbd}");
        }
    }

    #[test]
    fn jacobi_keeps_lambda_symmetric_and_pins_fixed() {
        let (c, p) = jumbled(true);
        let (w, h) = (c.width as usize, c.height as usize);
        let mut split = vec![0.0; c.len()];
        let links = c.links();
        split_counts(&p, &links, &mut split);
        let mut lam = vec![0.0; c.len() * DIRS];
        let mut a = c.pos.clone();
        let mut b = vec![[0.0; 4]; c.len()];
        for _ in 0..5 {
            jacobi(&p, &links, &split, &a, &mut b, &mut lam);
            std::mem::swap(&mut a, &mut b);
        }
        assert_eq!(a[3], c.pos[3], "pinned particle moved");
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                for d in 0..4 {
                    let Some(j) = neighbour(x, y, d, w, h) else {
                        continue;
                    };
                    if a[i][3] > 0.0 && a[j][3] > 0.0 {
                        assert_eq!(lam[i * DIRS + d], lam[j * DIRS + (d ^ 1)]);
                        assert!(lam[i * DIRS + d] != 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn correction_is_symmetric_and_safe_at_zero_length() {
        let xi = Vec3::new(0.1, 0.2, -0.3);
        let xj = Vec3::new(0.4, -0.1, 0.0);
        let (a, _) = correction(xi, 2.0, 3.0, xj, 5.0, 4.0, 0.3, 0.8, -1.0, 0.0, 0.1, 1.5);
        let (b, _) = correction(xj, 5.0, 4.0, xi, 2.0, 3.0, 0.3, 0.8, -1.0, 0.0, 0.1, 1.5);
        // Equal and opposite impulses: wi^-1 dxi = -wj^-1 dxj.
        assert!((a / 2.0 + b / 5.0).length() < 1e-6);
        // Zero length and zero mass give nothing, never NaN.
        let (z, l) = correction(xi, 1.0, 1.0, xi, 1.0, 1.0, 0.0, 1.0, 0.5, 0.0, 0.1, 1.5);
        assert_eq!((z, l), (Vec3::ZERO, 0.0));
        let (z, _) = correction(xi, 0.0, 1.0, xj, 0.0, 1.0, 0.3, 1.0, -1.0, 0.0, -1.0, 1.5);
        assert_eq!(z, Vec3::ZERO);
    }

    #[test]
    fn aero_drag_opposes_normal_flow_and_lift_is_across_it() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Z);
        // Horizontal triangle, area 1/2, normal -y (b-a x c-a = x cross z = -y).
        let wind = Vec3::new(0.0, 2.0, 0.0);
        let f = aero(a, b, c, Vec3::ZERO, wind, 1.0, 1.0);
        // Head-on: pure drag along the wind, |F| = drag A |u.n| |u| = 1 * 0.5 * 2 * 2.
        assert!((f - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6, "{f}");
        // Wind along the sheet: no force.
        assert_eq!(aero(a, b, c, Vec3::ZERO, Vec3::X, 1.0, 1.0), Vec3::ZERO);
        // At 45 degrees: lift is perpendicular to the flow.
        let wind = Vec3::new(1.0, 1.0, 0.0);
        let lift = aero(a, b, c, Vec3::ZERO, wind, 0.0, 1.0);
        assert!(lift.dot(wind).abs() < 1e-6 && lift.length() > 0.1, "{lift}");
    }
}
