// The passes of one substep, one invocation per particle (or per cell), ported line by line from
// cloth::cpu::kernels. Feature switches are overrides, so a scene compiles only what it uses.
// The kernel spec defines TILE_W and TILE_H, integrate_jacobi's tile (cloth::gpu::Tuning), as
// `const`s: SLOTS, made from them, sizes function-scope arrays, which an override cannot.
#include "gpgpu/index.wgsl"
#include "cloth/inputs.wgsl"

override WG: u32 = 64;
override WIND: bool = false;
override TURBULENCE: bool = false;
override PINS: bool = false;
override XPBD: bool = false;
// The scene has a stretch limit (p.limits.x >= 0).
override STRETCH: bool = false;
override TETHERS: bool = false;
override COLLIDERS: bool = false;
// Several worlds share the buffers: parameters are read per world (params_at).
override WORLDS: bool = false;
// integrate_jacobi also applies tethers and collisions (the substep's last pass then).
override FUSE_CONSTRAIN: bool = false;
// end_frame: the bindings (0 pos_in, 1 pos_out, 2 prev) that hold the first and the second
// buffer, where the current and the previous positions go.
override NORM_CUR: u32 = 0u;
override NORM_PREV: u32 = 2u;

@group(0) @binding(0) var<storage, read_write> pos_in: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> rest: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> alive: array<u32>;
@group(0) @binding(5) var<storage, read_write> marks: array<u32>;
@group(0) @binding(6) var<storage, read> pin_group: array<u32>;
@group(0) @binding(7) var<storage, read> tether_anchor: array<u32>;
@group(0) @binding(8) var<storage, read> tether_length: array<f32>;
@group(0) @binding(9) var<storage, read_write> lambda: array<f32>;
@group(0) @binding(10) var<storage, read_write> cell_force: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> split: array<f32>;
// Per-world parameters where the buffers hold several worlds (cloth::worlds), world k being rows
// k * p.world_rows.. of the grid; unread for a lone cloth, whose parameters are `p`.
@group(0) @binding(12) var<storage, read> worlds: array<SimParams>;

// The parameters of the world that row y belongs to.
fn params_of_row(y: u32) -> SimParams {
    if !WORLDS || p.world_count <= 1u { return p; }
    return worlds[y / p.world_rows];
}

// The parameters of particle i's world.
fn params_at(i: u32) -> SimParams {
    if !WORLDS || p.world_count <= 1u { return p; }
    return worlds[i / (p.width * p.world_rows)];
}

// Coloured Gauss-Seidel batch: owner direction and class.
struct Batch { dir: u32, cls: u32 }
@group(2) @binding(0) var<uniform> batch: Batch;

fn particle(wid: vec3<u32>, nwg: vec3<u32>, li: u32) -> u32 {
    let i = gpgpu_linear_index(wid, nwg, li, WG);
    if i >= p.width * p.height { return NONE; }
    return i;
}

@compute @workgroup_size(WG)
fn wind_cells(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_index) li: u32) {
    let w = p.width;
    let cw = w - 1u;
    let cell = gpgpu_linear_index(wid, nwg, li, WG);
    if p.width < 2u || p.height < 2u || cell >= cw * (p.height - 1u) { return; }
    let cx = cell % cw;
    let cy = cell / cw;
    let i00 = cy * w + cx;
    let i10 = i00 + 1u;
    let i01 = i00 + w;
    let i11 = i00 + w + 1u;
    let m00 = alive[i00];
    let diag = (m00 & (1u << 4u)) != 0u;
    let t1 = diag && (m00 & 1u) != 0u && (alive[i10] & (1u << 2u)) != 0u;
    let t2 = diag && (alive[i11] & (1u << 1u)) != 0u && (alive[i01] & (1u << 3u)) != 0u;
    let q = params_of_row(cy);
    var wv = q.wind.xyz;
    if TURBULENCE {
        // Rows count from the world's first (a lone cloth's world is the whole grid).
        let u = (f32(cx) + 0.5) * q.spacing.x;
        let v = (f32(cy % p.world_rows) + 0.5) * q.spacing.y;
        let amp = q.aero.z;
        wv += amp * sin(q.turb_phase.xyz + q.turb_kx.xyz * u + q.turb_ky.xyz * v);
    }
    let inv_h = 1.0 / q.h;
    let x00 = pos_in[i00].xyz; let x10 = pos_in[i10].xyz; let x01 = pos_in[i01].xyz; let x11 = pos_in[i11].xyz;
    let v00 = (x00 - prev[i00].xyz) * inv_h;
    let v10 = (x10 - prev[i10].xyz) * inv_h;
    let v01 = (x01 - prev[i01].xyz) * inv_h;
    let v11 = (x11 - prev[i11].xyz) * inv_h;
    var f1 = vec3<f32>(0.0);
    var f2 = vec3<f32>(0.0);
    if t1 { f1 = aero(x00, x10, x11, (v00 + v10 + v11) / 3.0, wv, q.aero); }
    if t2 { f2 = aero(x00, x11, x01, (v00 + v11 + v01) / 3.0, wv, q.aero); }
    let third = 1.0 / 3.0;
    cell_force[cell * 4u] = vec4<f32>((f1 + f2) * third, 0.0);
    cell_force[cell * 4u + 1u] = vec4<f32>(f1 * third, 0.0);
    cell_force[cell * 4u + 2u] = vec4<f32>(f2 * third, 0.0);
    cell_force[cell * 4u + 3u] = vec4<f32>((f1 + f2) * third, 0.0);
}

fn aero(a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, vel: vec3<f32>, wind: vec3<f32>,
        coef: vec4<f32>) -> vec3<f32> {
    let cr = cross(b - a, c - a);
    let area2 = length(cr);
    if !(area2 > 1e-20) { return vec3<f32>(0.0); }
    let n = cr / area2;
    let area = 0.5 * area2;
    let u = vel - wind;
    let u2 = dot(u, u);
    if !(u2 > 1e-20) { return vec3<f32>(0.0); }
    let un = dot(u, n);
    let f_drag = u * (-coef.x * area * abs(un));
    let f_lift = (n - u * (un / u2)) * (coef.y * area * sqrt(u2) * -un);
    return f_drag + f_lift;
}

// What the Verlet step makes of particle i (w: its inverse mass), read from the state before it:
// the integrate pass stores it, integrate_jacobi recomputes it for each neighbour instead.
// A particle in no pin group keeps its inverse mass in pos.w (set when the state is uploaded),
// which saves reading `rest` for it: a sixth of the fused pass's memory traffic.
fn predict(i: u32) -> vec4<f32> {
    let cur = pos_in[i];
    let old = cur.xyz;
    var wi = cur.w;
    if PINS {
        let g = pin_group[i];
        if g != NONE {
            let r = rest[i];
            wi = r.w;
            if g < arrayLength(&pins) {
                let o = pins[g];
                if o.w > 0.0 { return vec4<f32>(r.xyz + o.xyz, 0.0); }
            }
        }
    }
    var f = vec3<f32>(0.0);
    let w = p.width;
    let hh = p.height;
    if WIND && w >= 2u && hh >= 2u {
        let x = i % w;
        let y = i / w;
        let cw = w - 1u;
        if x < cw && y < hh - 1u { f += cell_force[(y * cw + x) * 4u].xyz; }
        if x > 0u && y < hh - 1u { f += cell_force[(y * cw + x - 1u) * 4u + 1u].xyz; }
        if x < cw && y > 0u { f += cell_force[((y - 1u) * cw + x) * 4u + 2u].xyz; }
        if x > 0u && y > 0u { f += cell_force[((y - 1u) * cw + x - 1u) * 4u + 3u].xyz; }
    }
    let q = params_at(i);
    let a = q.gravity.xyz + f * wi;
    let v = old - prev[i].xyz;
    let h2 = q.h * q.h;
    return vec4<f32>(old + (v * (1.0 - q.damping) + a * h2), wi);
}

fn clear_lambda(i: u32) {
    if XPBD {
        for (var d = 0u; d < DIRS; d++) { lambda[i * DIRS + d] = 0.0; }
    }
}

@compute @workgroup_size(WG)
fn integrate(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    clear_lambda(i);
    let old = pos_in[i].xyz;
    pos_in[i] = predict(i);
    prev[i] = vec4<f32>(old, 0.0);
}

// Integrate and the first Jacobi iteration in one pass (and tethers and collisions, where
// FUSE_CONSTRAIN): the same arithmetic as integrate then jacobi, with each neighbour's
// predicted position computed rather than stored and read back. A workgroup takes a tile of
// TILE_W x TILE_H particles: it predicts the tile and a ring of HALO particles around it once
// into workgroup memory, and every particle reads its neighbours there (instead of each
// recomputing up to 12 of them from global memory). Writes the new iterate to pos_out and
// leaves pos_in (the next substep's previous positions) and prev as they are.
// Bending constraints reach two particles away.
const HALO: u32 = 2u;
const SPAN_W: u32 = TILE_W + 2u * HALO;
const SPAN_H: u32 = TILE_H + 2u * HALO;
const SPAN: u32 = SPAN_W * SPAN_H;
// Span slots each invocation fills.
const SLOTS: u32 = (SPAN + TILE_W * TILE_H - 1u) / (TILE_W * TILE_H);

// A slot's predicted position (xyz) and its split count times its inverse mass (w): all that a
// neighbour's constraint needs of it. The slot's own inverse mass, which only the particle itself
// needs, is kept apart.
var<workgroup> tile_pred: array<vec4<f32>, SPAN>;
var<workgroup> tile_w: array<f32, SPAN>;

// The particle at slot k of the span whose corner is (x0, y0), or NONE outside the cloth.
fn span_index(x0: i32, y0: i32, k: u32) -> u32 {
    let gx = x0 + i32(k % SPAN_W);
    let gy = y0 + i32(k / SPAN_W);
    if gx < 0 || gy < 0 || gx >= i32(p.width) || gy >= i32(p.height) { return NONE; }
    return u32(gy) * p.width + u32(gx);
}

@compute @workgroup_size(TILE_W * TILE_H)
fn integrate_jacobi(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                    @builtin(local_invocation_index) li: u32) {
    let w = p.width;
    let hh = p.height;
    let tiles_x = (w + TILE_W - 1u) / TILE_W;
    let tile = gpgpu_group_index(wid, nwg);
    if tile >= tiles_x * ((hh + TILE_H - 1u) / TILE_H) { return; }
    let x0 = i32((tile % tiles_x) * TILE_W) - i32(HALO);
    let y0 = i32((tile / tiles_x) * TILE_H) - i32(HALO);
    let lx = li % TILE_W + HALO;
    let ly = li / TILE_W + HALO;
    let x = u32(x0 + i32(lx));
    let y = u32(y0 + i32(ly));
    let inside = x < w && y < hh;
    let i = y * w + x;
    // The particle's own inputs are read before the barrier, so their loads overlap the tile's
    // (a small cloth's substep is all latency).
    var m = 0u;
    var pv = vec3<f32>(0.0);
    if inside {
        m = alive[i];
        if FUSE_CONSTRAIN { pv = pos_in[i].xyz; }
    }
    // Each invocation fills span slots li, li + the tile, ...: every slot's loads are issued
    // before any slot is stored (one round trip to memory, not SLOTS of them).
    var js: array<u32, SLOTS>;
    var preds: array<vec4<f32>, SLOTS>;
    var splits: array<f32, SLOTS>;
    for (var s = 0u; s < SLOTS; s++) {
        let k = li + s * TILE_W * TILE_H;
        js[s] = select(NONE, span_index(x0, y0, k), k < SPAN);
        if js[s] != NONE {
            preds[s] = predict(js[s]);
            splits[s] = split[js[s]];
        }
    }
    for (var s = 0u; s < SLOTS; s++) {
        if js[s] != NONE {
            let k = li + s * TILE_W * TILE_H;
            tile_pred[k] = vec4<f32>(preds[s].xyz, splits[s] * preds[s].w);
            tile_w[k] = preds[s].w;
        }
    }
    workgroupBarrier();
    if !inside { return; }
    clear_lambda(i);
    let c = ly * SPAN_W + lx;
    let wi = tile_w[c];
    let own = tile_pred[c];
    if wi == 0.0 {
        pos_out[i] = vec4<f32>(own.xyz, 0.0);
        return;
    }
    let pi = vec4<f32>(own.xyz, wi);
    // jacobi_sum's loop, with the neighbours read from the tile, written out direction by
    // direction (dir_offset's table): constant offsets, and twelve independent corrections the
    // compiler can interleave instead of a loop of dependent iterations. A skipped direction
    // adds +0.0, which leaves the sum's bits as they are (it is never -0.0).
    let kwi = own.w;
    let q = params_at(i);
    var sum = vec3<f32>(0.0);
    sum += tile_correction(0u, 1, 0, m, c, i, pi, kwi, q);
    sum += tile_correction(1u, -1, 0, m, c, i, pi, kwi, q);
    sum += tile_correction(2u, 0, 1, m, c, i, pi, kwi, q);
    sum += tile_correction(3u, 0, -1, m, c, i, pi, kwi, q);
    sum += tile_correction(4u, 1, 1, m, c, i, pi, kwi, q);
    sum += tile_correction(5u, -1, -1, m, c, i, pi, kwi, q);
    sum += tile_correction(6u, 1, -1, m, c, i, pi, kwi, q);
    sum += tile_correction(7u, -1, 1, m, c, i, pi, kwi, q);
    sum += tile_correction(8u, 2, 0, m, c, i, pi, kwi, q);
    sum += tile_correction(9u, -2, 0, m, c, i, pi, kwi, q);
    sum += tile_correction(10u, 0, 2, m, c, i, pi, kwi, q);
    sum += tile_correction(11u, 0, -2, m, c, i, pi, kwi, q);
    var xi = pi.xyz + sum;
    if FUSE_CONSTRAIN { xi = constrain_at(i, xi, pv, true, q); }
    pos_out[i] = vec4<f32>(xi, pi.w);
}

// Particle i's correction (at span slot c, predicted at pi, split count times inverse mass kwi)
// from its constraint in direction d, whose grid offset is (ox, oy) = dir_offset(d); zero where
// the constraint is gone. No bit of an alive mask points outside the cloth
// (Cloth::check_buffers), so its bit alone says whether slot cj holds a particle.
fn tile_correction(d: u32, ox: i32, oy: i32, m: u32, c: u32, i: u32, pi: vec4<f32>,
                   kwi: f32, q: SimParams) -> vec3<f32> {
    let cj = u32(i32(c) + oy * i32(SPAN_W) + ox);
    let pj = tile_pred[cj];
    let t = d >> 2u;
    if !XPBD && !STRETCH {
        // No branch: a dead constraint's slot may hold anything (workgroup memory is not
        // zeroed), and the one select drops it.
        return pbd_correction(pi.xyz, pi.w, kwi, pj.xyz, pj.w, rest_len(q.spacing, d), q.stiffness[t],
                              q.omega, (m & (1u << d)) != 0u);
    }
    if (m & (1u << d)) == 0u { return vec3<f32>(0.0); }
    let cr = correction(pi.xyz, pi.w, kwi, pj.xyz, pj.w, rest_len(q.spacing, d), q.stiffness[t],
                        q.alpha[t], 0.0, q.limits.x, q.omega);
    if XPBD && q.alpha[t] >= 0.0 { lambda[i * DIRS + d] = cr.w; }
    return cr.xyz;
}

// correction() for a constraint with no XPBD multiplier and no stretch limit, without branches
// (the same value where correction() does not return zero, and zero where not `live`): n wi s
// with n = dv / len and s = omega stiffness (len - rest) / wsum, from one reciprocal square root.
fn pbd_correction(xi: vec3<f32>, wi: f32, kwi: f32, xj: vec3<f32>, kwj: f32, rest: f32,
                  stiffness: f32, omega: f32, live: bool) -> vec3<f32> {
    let wsum = kwi + kwj;
    let dv = xj - xi;
    let d2 = dot(dv, dv);
    let v = dv * (wi * omega * stiffness / wsum * (1.0 - rest * inverseSqrt(d2)));
    return select(vec3<f32>(0.0), v, live && wsum > 0.0 && d2 > 1e-24);
}

// Correction of particle i (inverse mass wi) from its constraint to j (xyz) and the XPBD
// multiplier change (w). kwi and kwj are each end's split count times its inverse mass.
fn correction(xi: vec3<f32>, wi: f32, kwi: f32, xj: vec3<f32>, kwj: f32, rest: f32,
              stiffness: f32, alpha: f32, lambda: f32, stretch_limit: f32, omega: f32) -> vec4<f32> {
    if alpha < 0.0 && stretch_limit < 0.0 {
        return vec4<f32>(pbd_correction(xi, wi, kwi, xj, kwj, rest, stiffness, omega, true), 0.0);
    }
    let wsum = kwi + kwj;
    let dv = xj - xi;
    let d2 = dot(dv, dv);
    // 1e-24 is EPS_LEN squared, written out (here and in pbd_correction): with it as a named
    // constant, llvmpipe's OpenGL compiler (LLVM 15) takes minutes over the passes that call this.
    if wsum <= 0.0 || !(d2 > 1e-24) { return vec4<f32>(0.0); }
    // One reciprocal square root gives the length and the direction (the CPU twin does the
    // same): the constraint pass is bound by the instructions it issues.
    let r = inverseSqrt(d2);
    let len = d2 * r;
    let n = dv * r;
    let c = len - rest;
    var s: f32;
    var dl = 0.0;
    if alpha < 0.0 {
        s = omega * stiffness * c / wsum;
    } else {
        let om = 1.0 + (omega - 1.0) * wsum / (wsum + alpha);
        s = om * (c + alpha * lambda) / (wsum + alpha);
        dl = -s;
    }
    if stretch_limit >= 0.0 {
        let excess = len - rest * (1.0 + stretch_limit);
        if excess > 0.0 { s = max(s, excess / wsum); }
    }
    return vec4<f32>(n * (wi * s), dl);
}

fn split_count(m: u32, q: SimParams) -> f32 {
    var k = 0.0;
    for (var t = 0u; t < 3u; t++) {
        let n = f32(countOneBits(m & (0xfu << (4u * t))));
        k += n * select(q.stiffness[t], 1.0, q.alpha[t] >= 0.0);
    }
    return max(k, 1.0);
}

@compute @workgroup_size(WG)
fn split_counts(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    split[i] = split_count(alive[i], params_at(i));
}

// The sum of particle i's Jacobi corrections (pi: its position, w its inverse mass, not 0),
// with its neighbours at the last iterate (integrate_jacobi has its own, from the tile).
fn jacobi_sum(i: u32, pi: vec4<f32>) -> vec3<f32> {
    let w = p.width;
    let x = i % w;
    let y = i / w;
    let m = alive[i];
    let ki = split[i];
    let q = params_at(i);
    var sum = vec3<f32>(0.0);
    for (var d = 0u; d < DIRS; d++) {
        if (m & (1u << d)) == 0u { continue; }
        let j = neighbour(x, y, d, w, p.height);
        if j == NONE { continue; }
        let pj = pos_in[j];
        let t = d >> 2u;
        var lam = 0.0;
        if XPBD { lam = lambda[i * DIRS + d]; }
        let c = correction(pi.xyz, pi.w, ki * pi.w, pj.xyz, split[j] * pj.w, rest_len(q.spacing, d),
                           q.stiffness[t], q.alpha[t], lam, q.limits.x, q.omega);
        if XPBD && q.alpha[t] >= 0.0 { lambda[i * DIRS + d] = lam + c.w; }
        sum += c.xyz;
    }
    return sum;
}

@compute @workgroup_size(WG)
fn jacobi(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let pi = pos_in[i];
    if pi.w == 0.0 {
        pos_out[i] = pi;
        return;
    }
    pos_out[i] = vec4<f32>(pi.xyz + jacobi_sum(i, pi), pi.w);
}

fn batch_class(x: u32, y: u32, d: u32) -> u32 {
    switch d {
        case 0u, 4u, 6u: { return x & 1u; }
        case 2u: { return y & 1u; }
        case 8u: { return (x >> 1u) & 1u; }
        default: { return (y >> 1u) & 1u; }
    }
}

@compute @workgroup_size(WG)
fn colored(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let pi = pos_in[i];
    pos_out[i] = pi;
    let wi = pi.w;
    if wi == 0.0 { return; }
    let w = p.width;
    let hh = p.height;
    let x = i % w;
    let y = i / w;
    let d = batch.dir;
    let cls = batch.cls;
    let m = alive[i];
    var j = NONE;
    var dir = 0u;
    // Classes count rows from the world's first, as the world alone does (a constraint's ends
    // are in one world).
    let wr = p.world_rows;
    if (m & (1u << d)) != 0u && batch_class(x, y % wr, d) == cls {
        j = neighbour(x, y, d, w, hh);
        dir = d;
    }
    if j == NONE && (m & (1u << (d ^ 1u))) != 0u {
        let o = dir_offset(d);
        let ox = i32(x) - o.x;
        let oy = i32(y) - o.y;
        if ox >= 0 && oy >= 0 && ox < i32(w) && oy < i32(hh) && batch_class(u32(ox), u32(oy) % wr, d) == cls {
            j = u32(oy) * w + u32(ox);
            dir = d ^ 1u;
        }
    }
    if j == NONE { return; }
    let pj = pos_in[j];
    let t = d >> 2u;
    var lam = 0.0;
    if XPBD { lam = lambda[i * DIRS + dir]; }
    let q = params_at(i);
    let c = correction(pi.xyz, wi, wi, pj.xyz, pj.w, rest_len(q.spacing, d), q.stiffness[t], q.alpha[t],
                       lam, q.limits.x, 1.0);
    if XPBD && q.alpha[t] >= 0.0 { lambda[i * DIRS + dir] = lam + c.w; }
    pos_out[i] = vec4<f32>(pi.xyz + c.xyz, wi);
}

@compute @workgroup_size(WG)
fn stretch_clamp(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let pi = pos_in[i];
    pos_out[i] = pi;
    let wi = pi.w;
    let q = params_at(i);
    let limit = q.limits.x;
    if wi == 0.0 || limit < 0.0 { return; }
    let w = p.width;
    let x = i % w;
    let y = i / w;
    let m = alive[i];
    var sum = vec3<f32>(0.0);
    var count = 0u;
    for (var d = 0u; d < DIRS; d++) {
        if (m & (1u << d)) == 0u { continue; }
        let j = neighbour(x, y, d, w, p.height);
        if j == NONE { continue; }
        let pj = pos_in[j];
        let wsum = wi + pj.w;
        let dv = pj.xyz - pi.xyz;
        let len = length(dv);
        let max_len = rest_len(q.spacing, d) * (1.0 + limit);
        if wsum > 0.0 && len > max_len && len > EPS_LEN {
            sum += dv * (wi * (len - max_len) / (wsum * len));
            count += 1u;
        }
    }
    if count > 0u { pos_out[i] = vec4<f32>(pi.xyz + sum / f32(count), wi); }
}

// Tethers, then collisions with friction, of particle i at xi (pv: its position before the
// substep). Tether anchors are permanent pins, which no iteration moves: their position is the
// predicted one where `predicted` (the fused pass), the last iterate's otherwise.
fn constrain_at(i: u32, xi_in: vec3<f32>, pv: vec3<f32>, predicted: bool, q: SimParams) -> vec3<f32> {
    var xi = xi_in;
    if TETHERS {
        let a = tether_anchor[i];
        if a != NONE && a < p.width * p.height {
            var anchor: vec3<f32>;
            if predicted { anchor = predict(a).xyz; } else { anchor = pos_in[a].xyz; }
            let len = tether_length[i] * q.limits.z;
            let dv = xi - anchor;
            let l = length(dv);
            if l > len && l > EPS_LEN { xi = anchor + dv * (len / l); }
        }
    }
    if COLLIDERS {
        for (var k = 0u; k < q.collider_count; k++) {
            let c = colliders[q.collider_first + k];
            let s = collider_sdf(c, xi);
            if s.w < q.thickness {
                let pen = q.thickness - s.w;
                let n = s.xyz;
                xi += n * pen;
                if c.friction > 0.0 {
                    let rel = (xi - pv) - collider_motion(c, xi);
                    let tan = rel - n * dot(rel, n);
                    let tl = length(tan);
                    if tl > EPS_LEN { xi -= tan * min(c.friction * pen / tl, 1.0); }
                }
            }
        }
    }
    return xi;
}

@compute @workgroup_size(WG)
fn constrain(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let pi = pos_in[i];
    if pi.w == 0.0 {
        pos_out[i] = pi;
        return;
    }
    pos_out[i] = vec4<f32>(constrain_at(i, pi.xyz, prev[i].xyz, false, params_at(i)), pi.w);
}

const NO_DIR: u32 = 0xfu;

@compute @workgroup_size(WG)
fn tear_mark(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let w = p.width;
    let x = i % w;
    let y = i / w;
    let m = alive[i] & 0xfffu;
    var best = NO_DIR;
    let q = params_at(i);
    var best_strain = q.limits.y;
    let xi = pos_in[i].xyz;
    for (var d = 0u; d < 8u; d++) {
        if (m & (1u << d)) == 0u { continue; }
        let j = neighbour(x, y, d, w, p.height);
        if j == NONE { continue; }
        let r = rest_len(q.spacing, d);
        if r <= 0.0 { continue; }
        let strain = (length(pos_in[j].xyz - xi) - r) / r;
        if strain > best_strain {
            best_strain = strain;
            best = d;
        }
    }
    marks[i] = m | (best << 16u);
}

fn mark_of(i: u32) -> u32 { return marks[i] >> 16u; }

fn breaks(x: u32, y: u32, d: u32) -> bool {
    let w = p.width;
    let i = y * w + x;
    if mark_of(i) != d { return false; }
    let j = neighbour(x, y, d, w, p.height);
    return j != NONE && mark_of(j) == (d ^ 1u);
}

fn link(x: u32, y: u32, s: u32) -> bool {
    return (marks[y * p.width + x] & (1u << s)) != 0u && !breaks(x, y, s);
}

@compute @workgroup_size(WG)
fn tear_apply(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let w = p.width;
    let x = i % w;
    let y = i / w;
    var m = marks[i] & 0xfffu;
    let md = mark_of(i);
    if md < 8u && breaks(x, y, md) { m &= ~(1u << md); }
    for (var d = 8u; d < 12u; d++) {
        if (m & (1u << d)) == 0u { continue; }
        let s = d - 8u;
        var ok = link(x, y, s);
        if ok {
            let j = neighbour(x, y, s, w, p.height);
            ok = j != NONE && link(j % w, j / w, s);
        }
        if !ok { m &= ~(1u << d); }
    }
    alive[i] = m;
}

fn put(binding: u32, i: u32, v: vec4<f32>) {
    switch binding {
        case 0u: { pos_in[i] = v; }
        case 1u: { pos_out[i] = v; }
        default: { prev[i] = v; }
    }
}

// Ends a frame whose passes left the current and previous positions in other buffers than the
// first and the second (where the frame passes, the host and a skipped frame expect them).
// Each invocation reads both values before it writes, so buffers may trade places.
@compute @workgroup_size(WG)
fn end_frame(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == NONE { return; }
    let cur = pos_in[i];
    let old = prev[i];
    put(NORM_CUR, i, cur);
    put(NORM_PREV, i, old);
}
