// Once per frame: save the state (so a non-finite frame can be undone), then reduce the frame's
// metrics on the GPU and update the sleep counter, with no readback in between.
#include "gpgpu/index.wgsl"
#include "cloth/inputs.wgsl"
#include "cloth/control.wgsl"

override WG: u32 = 64;
override COLLIDERS: bool = false;
const MWG: u32 = 256u;

@group(0) @binding(0) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> alive: array<u32>;
@group(0) @binding(3) var<storage, read_write> backup_pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> backup_prev: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> backup_alive: array<u32>;
@group(0) @binding(6) var<storage, read_write> partials: array<f32>;
@group(0) @binding(7) var<storage, read_write> ring: array<f32>;
@group(0) @binding(8) var<storage, read_write> state: array<u32>;
@group(0) @binding(9) var<storage, read> frame_flags: array<u32>;
@group(0) @binding(10) var<uniform> ctl: Control;
// Per-world parameters (step.wgsl's `worlds`): world k is particles k * ctl.world_len.. .
@group(0) @binding(11) var<storage, read> worlds: array<SimParams>;

// State word set once world k has gone non-finite (several worlds only; a lone cloth halts).
fn world_failed_word(k: u32) -> u32 { return ST_WORLDS + k; }

fn world_params(k: u32) -> SimParams {
    if ctl.worlds <= 1u { return p; }
    return worlds[k];
}

@compute @workgroup_size(WG)
fn save(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, WG);
    if i >= p.width * p.height { return; }
    // A failed world keeps the state it had at the start of the frame it failed in.
    if ctl.worlds > 1u && state[world_failed_word(i / ctl.world_len)] != 0u { return; }
    backup_pos[i] = pos[i];
    backup_prev[i] = prev[i];
    backup_alive[i] = alive[i];
}

// Slot layout (16 f32): 0-2 max strain per type, 3-5 strain sums, 6-8 constraint counts,
// 9 kinetic energy, 10 max speed, 11 max penetration, 12 non-finite count, 13 sleeping,
// 14 stepped, 15 alive constraints (owner ends).
var<workgroup> acc: array<array<f32, 16>, MWG>;

fn not_finite(v: f32) -> f32 {
    // Exponent all ones: inf or NaN. Bit test, since compilers may fold `v != v` away.
    return select(0.0, 1.0, (bitcast<u32>(v) & 0x7f800000u) == 0x7f800000u);
}

fn combine(a: ptr<function, array<f32, 16>>, b: array<f32, 16>) {
    for (var k = 0u; k < 3u; k++) { (*a)[k] = max((*a)[k], b[k]); }
    for (var k = 3u; k < 10u; k++) { (*a)[k] += b[k]; }
    (*a)[10] = max((*a)[10], b[10]);
    (*a)[11] = max((*a)[11], b[11]);
    (*a)[12] += b[12];
    (*a)[15] += b[15];
}

fn tree(li: u32, mine: array<f32, 16>) -> array<f32, 16> {
    acc[li] = mine;
    workgroupBarrier();
    for (var s = MWG / 2u; s > 0u; s >>= 1u) {
        if li < s {
            var a = acc[li];
            combine(&a, acc[li + s]);
            acc[li] = a;
        }
        workgroupBarrier();
    }
    return acc[0];
}

@compute @workgroup_size(MWG)
fn metrics_partial(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                   @builtin(local_invocation_index) li: u32) {
    // Each world reduces its own particles, in workgroups of MWG from its first one, so that a
    // world's metrics are the same whatever else the buffers hold.
    let g = gpgpu_group_index(wid, nwg);
    let world = g / ctl.n_partials;
    let local = (g % ctl.n_partials) * MWG + li;
    let i = world * ctl.world_len + local;
    let w = p.width;
    let hh = p.height;
    let q = world_params(world);
    var a: array<f32, 16>;
    if world < ctl.worlds && local < ctl.world_len {
        let pi = pos[i];
        let pq = prev[i];
        a[12] = not_finite(pi.x) + not_finite(pi.y) + not_finite(pi.z) + not_finite(pq.x) + not_finite(pq.y) + not_finite(pq.z);
        let x = i % w;
        let y = i / w;
        let m = alive[i];
        for (var d = 0u; d < DIRS; d += 2u) {
            if (m & (1u << d)) == 0u { continue; }
            a[15] += 1.0;
            let t = d >> 2u;
            let r = rest_len(q.spacing, d);
            if r <= 0.0 { continue; }
            let j = neighbour(x, y, d, w, hh);
            if j == NONE { continue; }
            let strain = max(length(pos[j].xyz - pi.xyz) - r, 0.0) / r;
            a[t] = max(a[t], strain);
            a[3u + t] += strain;
            a[6u + t] += 1.0;
        }
        if pi.w > 0.0 {
            let v = (pi.xyz - pq.xyz) / q.h;
            let v2 = dot(v, v);
            a[9] = 0.5 * v2 / pi.w;
            a[10] = sqrt(v2);
            if COLLIDERS {
                for (var k = 0u; k < q.collider_count; k++) {
                    a[11] = max(a[11], -collider_sdf(colliders[q.collider_first + k], pi.xyz).w);
                }
            }
        }
    }
    let t = tree(li, a);
    // A folded grid may hold a few more workgroups than partials.
    if li < 16u && world < ctl.worlds { partials[g * 16u + li] = t[li]; }
}

// One workgroup per world: its partials into its ring (`last_slot + 1` slots a world).
@compute @workgroup_size(MWG)
fn metrics_final(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                 @builtin(local_invocation_index) li: u32) {
    let world = gpgpu_group_index(wid, nwg);
    if world >= ctl.worlds { return; }
    let first = world * ctl.n_partials;
    var a: array<f32, 16>;
    for (var k = li; k < ctl.n_partials; k += MWG) {
        var b: array<f32, 16>;
        for (var c = 0u; c < 16u; c++) { b[c] = partials[(first + k) * 16u + c]; }
        combine(&a, b);
    }
    let t = tree(li, a);
    if li != 0u { return; }
    let s = state[ST_SLOT] - 1u;
    let base = world * (ctl.last_slot + 1u);
    var out = t;
    out[11] = max(out[11], 0.0);
    out[13] = 0.0;
    out[14] = 1.0;
    for (var c = 0u; c < 16u; c++) {
        ring[(base + s) * 16u + c] = out[c];
        ring[(base + ctl.last_slot) * 16u + c] = out[c];
    }
    if out[12] > 0.0 {
        // A lone cloth halts (the gate runs no more frames); one of several worlds is only
        // marked, and the others go on.
        if ctl.worlds <= 1u {
            state[ST_FAILED] = 1u;
        } else {
            state[world_failed_word(world)] = 1u;
        }
        return;
    }
    if ctl.sleep_enabled != 0u {
        let scripted = (frame_flags[s] & FLAG_SCRIPTED) != 0u;
        if out[10] < ctl.sleep_speed && !scripted {
            state[ST_CALM] = state[ST_CALM] + 1u;
        } else {
            state[ST_CALM] = 0u;
        }
        if state[ST_CALM] >= ctl.sleep_frames { state[ST_SLEEPING] = 1u; }
    }
}
