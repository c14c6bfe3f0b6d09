// The mesh cloth's substep passes, one invocation per particle or per constraint of a colour,
// ported line by line from cloth::mesh::passes (see there for the why of each formula).
#include "gpgpu/index.wgsl"
#include "cloth/types.wgsl"

// A mesh cloth takes no mesh colliders (its scene refuses them: this module has no storage
// binding left within GL's 16), so the fields' data is an empty stand-in; its friction takes
// every collider's motion as its `delta` (TURNING left off, as the CPU twin's passes do).
var<private> volume_data: array<f32, 1>;
#include "cloth/collide.wgsl"

override WG: u32 = 64;

struct MeshParams {
    n: u32, collider_count: u32, h: f32, damping: f32,
    omega: f32, thickness: f32, inv_h2: f32, pad0: u32,
    gravity: vec4<f32>,
}

struct Edge { i: u32, j: u32, rest: f32, compliance: f32 }
struct Bend { v: vec4<u32>, rest: f32, compliance: f32, pad0: f32, pad1: f32 }
// The items of one dispatch: a colour's constraints, or all particles; `fresh` is 1 in a
// substep's first iteration, whose lambdas count as 0 (so no pass clears them).
struct Range { first: u32, count: u32, fresh: u32, pad0: u32 }

@group(0) @binding(0) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> rest: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> pin_group: array<u32>;
@group(0) @binding(5) var<storage, read> edges: array<Edge>;
@group(0) @binding(6) var<storage, read> bends: array<Bend>;
@group(0) @binding(7) var<storage, read> edge_adj_start: array<u32>;
@group(0) @binding(8) var<storage, read> edge_adj: array<vec2<u32>>;
@group(0) @binding(9) var<storage, read> bend_adj_start: array<u32>;
@group(0) @binding(10) var<storage, read> bend_adj: array<u32>;
@group(0) @binding(11) var<storage, read> split: array<f32>;
@group(0) @binding(12) var<storage, read_write> lambda_e: array<f32>;
@group(0) @binding(13) var<storage, read_write> lambda_b: array<f32>;

@group(1) @binding(0) var<uniform> p: MeshParams;
@group(1) @binding(1) var<storage, read> colliders: array<Collider>;
@group(1) @binding(2) var<storage, read> pins: array<vec4<f32>>;
@group(1) @binding(3) var<uniform> sel: Range;

fn item(wid: vec3<u32>, nwg: vec3<u32>, li: u32) -> u32 {
    return gpgpu_linear_index(wid, nwg, li, WG);
}

@compute @workgroup_size(WG)
fn integrate(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = item(wid, nwg, li);
    if i >= p.n { return; }
    let r = rest[i];
    let old = pos[i].xyz;
    let g = pin_group[i];
    if g != NONE && g < arrayLength(&pins) {
        let o = pins[g];
        if o.w > 0.0 {
            pos[i] = vec4<f32>(r.xyz + o.xyz, 0.0);
            prev[i] = vec4<f32>(old, 0.0);
            return;
        }
    }
    let v = old - prev[i].xyz;
    let h2 = p.h * p.h;
    pos[i] = vec4<f32>(old + (v * (1.0 - p.damping) + p.gravity.xyz * h2), r.w);
    prev[i] = vec4<f32>(old, 0.0);
}

@compute @workgroup_size(WG)
fn stretch_colour(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                  @builtin(local_invocation_index) li: u32) {
    let t = item(wid, nwg, li);
    if t >= sel.count { return; }
    let k = sel.first + t;
    let e = edges[k];
    let pi = pos[e.i];
    let pj = pos[e.j];
    let wsum = pi.w + pj.w;
    let d = pj.xyz - pi.xyz;
    let d2 = dot(d, d);
    if wsum <= 0.0 || !(d2 > 1e-24) { return; }
    let r = 1.0 / sqrt(d2);
    let alpha = e.compliance * p.inv_h2;
    let c = d2 * r - e.rest;
    let lam = select(lambda_e[k], 0.0, sel.fresh == 1u);
    let s = (c + alpha * lam) / (wsum + alpha);
    let n = d * r;
    pos[e.i] = vec4<f32>(pi.xyz + n * (pi.w * s), pi.w);
    pos[e.j] = vec4<f32>(pj.xyz - n * (pj.w * s), pj.w);
    lambda_e[k] = lam - s;
}

// The dihedral angle of the hinge (e0, e1, a, b) and its gradients (cloth::mesh::bending):
// its four gradients and the angle, `ok` false for a degenerate hinge.
struct Hinge { ok: bool, theta: f32, g0: vec3<f32>, g1: vec3<f32>, ga: vec3<f32>, gb: vec3<f32> }

fn dihedral(x0: vec3<f32>, x1: vec3<f32>, xa: vec3<f32>, xb: vec3<f32>) -> Hinge {
    var h: Hinge;
    h.ok = false;
    let e = x1 - x0;
    let na = cross(e, xa - x0);
    let nb = cross(x0 - x1, xb - x1);
    let la = dot(na, na);
    let lb = dot(nb, nb);
    let le2 = dot(e, e);
    if !(la > 1e-24) || !(lb > 1e-24) || !(le2 > 1e-24) { return h; }
    let le = sqrt(le2);
    h.theta = atan2(dot(cross(nb, na), e) / le, dot(na, nb));
    let ua = na / la;
    let ub = nb / lb;
    h.ga = ua * le;
    h.gb = ub * le;
    h.g0 = ua * (dot(xa - x1, e) / le) + ub * (dot(xb - x1, e) / le);
    h.g1 = -(ua * (dot(xa - x0, e) / le) + ub * (dot(xb - x0, e) / le));
    h.ok = true;
    return h;
}

fn angle_diff(a: f32, b: f32) -> f32 {
    let pi = 3.14159265358979;
    var d = a - b;
    if d > pi { d -= 2.0 * pi; } else if d <= -pi { d += 2.0 * pi; }
    return d;
}

// dlambda of a hinge with inverse masses w (split-scaled for Jacobi); NaN-free 0 when degenerate.
fn bend_dl(h: Hinge, w: vec4<f32>, b: Bend, alpha: f32, lambda: f32, omega: f32) -> f32 {
    let wsum = w.x * dot(h.g0, h.g0) + w.y * dot(h.g1, h.g1) + w.z * dot(h.ga, h.ga)
        + w.w * dot(h.gb, h.gb);
    if !(wsum > 0.0) { return 0.0; }
    let c = angle_diff(h.theta, b.rest);
    let om = 1.0 + (omega - 1.0) * wsum / (wsum + alpha);
    return om * (-c - alpha * lambda) / (wsum + alpha);
}

@compute @workgroup_size(WG)
fn bend_colour(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) li: u32) {
    let t = item(wid, nwg, li);
    if t >= sel.count { return; }
    let k = sel.first + t;
    let b = bends[k];
    let p0 = pos[b.v.x];
    let p1 = pos[b.v.y];
    let pa = pos[b.v.z];
    let pb = pos[b.v.w];
    let h = dihedral(p0.xyz, p1.xyz, pa.xyz, pb.xyz);
    if !h.ok { return; }
    let w = vec4<f32>(p0.w, p1.w, pa.w, pb.w);
    let wsum = w.x * dot(h.g0, h.g0) + w.y * dot(h.g1, h.g1) + w.z * dot(h.ga, h.ga)
        + w.w * dot(h.gb, h.gb);
    if !(wsum > 0.0) { return; }
    let lam = select(lambda_b[k], 0.0, sel.fresh == 1u);
    let dl = bend_dl(h, w, b, b.compliance * p.inv_h2, lam, 1.0);
    pos[b.v.x] = vec4<f32>(p0.xyz + h.g0 * (p0.w * dl), p0.w);
    pos[b.v.y] = vec4<f32>(p1.xyz + h.g1 * (p1.w * dl), p1.w);
    pos[b.v.z] = vec4<f32>(pa.xyz + h.ga * (pa.w * dl), pa.w);
    pos[b.v.w] = vec4<f32>(pb.xyz + h.gb * (pb.w * dl), pb.w);
    lambda_b[k] = lam + dl;
}

// The grid cloth's XPBD correction (step.wgsl's `correction`, PBD and stretch-limit paths
// dropped: every mesh constraint is XPBD), kwi = ki wi and kwj = kj wj.
fn correction(xi: vec3<f32>, wi: f32, kwi: f32, xj: vec3<f32>, kwj: f32, rest_len: f32,
              alpha: f32, lambda: f32, omega: f32) -> vec4<f32> {
    let wsum = kwi + kwj;
    let dv = xj - xi;
    let d2 = dot(dv, dv);
    if wsum <= 0.0 || !(d2 > 1e-24) { return vec4<f32>(0.0); }
    let r = inverseSqrt(d2);
    let len = d2 * r;
    let n = dv * r;
    let c = len - rest_len;
    let om = 1.0 + (omega - 1.0) * wsum / (wsum + alpha);
    let s = om * (c + alpha * lambda) / (wsum + alpha);
    return vec4<f32>(n * (wi * s), -s);
}

@compute @workgroup_size(WG)
fn jacobi(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_index) li: u32) {
    let i = item(wid, nwg, li);
    if i >= p.n { return; }
    let pi = pos[i];
    let wi = pi.w;
    if wi == 0.0 { pos_out[i] = pi; return; }
    let ki = split[i];
    var sum = vec3<f32>(0.0);
    for (var a = edge_adj_start[i]; a < edge_adj_start[i + 1u]; a++) {
        let jk = edge_adj[a];
        let pj = pos[jk.x];
        let e = edges[jk.y];
        let lam = select(lambda_e[a], 0.0, sel.fresh == 1u);
        let r = correction(pi.xyz, wi, ki * wi, pj.xyz, split[jk.x] * pj.w, e.rest,
                           e.compliance * p.inv_h2, lam, p.omega);
        lambda_e[a] = lam + r.w;
        sum += r.xyz;
    }
    for (var a = bend_adj_start[i]; a < bend_adj_start[i + 1u]; a++) {
        let k = bend_adj[a] / 4u;
        let role = bend_adj[a] % 4u;
        let b = bends[k];
        let p0 = pos[b.v.x];
        let p1 = pos[b.v.y];
        let pa = pos[b.v.z];
        let pb = pos[b.v.w];
        let h = dihedral(p0.xyz, p1.xyz, pa.xyz, pb.xyz);
        if !h.ok { continue; }
        let w = vec4<f32>(p0.w * split[b.v.x], p1.w * split[b.v.y], pa.w * split[b.v.z],
                          pb.w * split[b.v.w]);
        let wsum = w.x * dot(h.g0, h.g0) + w.y * dot(h.g1, h.g1) + w.z * dot(h.ga, h.ga)
            + w.w * dot(h.gb, h.gb);
        if !(wsum > 0.0) { continue; }
        let lam = select(lambda_b[a], 0.0, sel.fresh == 1u);
        let dl = bend_dl(h, w, b, b.compliance * p.inv_h2, lam, p.omega);
        lambda_b[a] = lam + dl;
        var g = h.g0;
        if role == 1u { g = h.g1; } else if role == 2u { g = h.ga; } else if role == 3u { g = h.gb; }
        sum += g * (wi * dl);
    }
    pos_out[i] = vec4<f32>(pi.xyz + sum, wi);
}

@compute @workgroup_size(WG)
fn collide(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_index) li: u32) {
    let i = item(wid, nwg, li);
    if i >= p.n { return; }
    let q = pos[i];
    if q.w == 0.0 { return; }
    var x = q.xyz;
    let pv = prev[i].xyz;
    for (var c = 0u; c < p.collider_count; c++) {
        let col = colliders[c];
        let s = collider_sdf(col, x);
        if s.w < p.thickness {
            let pen = p.thickness - s.w;
            let n = s.xyz;
            x += n * pen;
            if col.friction > 0.0 {
                let rel = (x - pv) - collider_motion(col, x);
                let tan = rel - n * dot(rel, n);
                let tl = length(tan);
                if tl > EPS_LEN { x -= tan * min(col.friction * pen / tl, 1.0); }
            }
        }
    }
    pos[i] = vec4<f32>(x, q.w);
}
