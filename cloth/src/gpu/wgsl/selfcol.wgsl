// Self-collision passes, ported line by line from cloth::selfcol (the CPU twin), one invocation
// per particle. The grid is kernels::hash's, built over `built` in the same submit.
#include "gpgpu/index.wgsl"
#include "kernels/hash/neighbors.wgsl"

override WG: u32 = 64;
// selfcol::RAMP.
const RAMP: f32 = 20.0;

struct SelfParams {
    width: u32,
    sheet_rows: u32,
    n: u32,
    rebuild: u32,
    thickness: f32,
    filter_dist: f32,
    max_step: f32,
    cell: f32,
    static_friction: f32,
    kinetic_friction: f32,
    iterations: u32,
    pad: u32,
}

@group(0) @binding(0) var<storage, read_write> pos_in: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> rest: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> built: array<vec4<f32>>;
@group(0) @binding(5) var<uniform> sp: SelfParams;
@group(0) @binding(6) var<uniform> grid: HashGrid;
@group(0) @binding(7) var<storage, read> hash_ranges: array<vec2<u32>>;
@group(0) @binding(8) var<storage, read> hash_order: array<u32>;

fn particle(wid: vec3<u32>, nwg: vec3<u32>, li: u32) -> u32 {
    let i = gpgpu_linear_index(wid, nwg, li, WG);
    if i >= sp.n { return 0xffffffffu; }
    return i;
}

// selfcol::clamp_steps, in place on pos_in.
@compute @workgroup_size(WG)
fn self_clamp(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
              @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == 0xffffffffu { return; }
    let p = pos_in[i];
    if p.w == 0.0 { return; }
    let q = prev[i];
    let d = vec3<f32>(p.x - q.x, p.y - q.y, p.z - q.z);
    let l2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if l2 > sp.max_step * sp.max_step {
        let e = d * (sp.max_step / sqrt(l2));
        pos_in[i] = vec4<f32>(q.x + e.x, q.y + e.y, q.z + e.z, p.w);
    }
}

// The points the grid is built from: the substep's start positions.
@compute @workgroup_size(WG)
fn self_bin(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
            @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == 0xffffffffu { return; }
    built[i] = prev[i];
}

fn neighbours(i: u32, j: u32) -> bool {
    let rows = sp.width * sp.sheet_rows;
    if i / rows != j / rows { return false; }
    let a = rest[i];
    let b = rest[j];
    let d = vec3<f32>(a.x - b.x, a.y - b.y, a.z - b.z);
    return d.x * d.x + d.y * d.y + d.z * d.z < sp.filter_dist * sp.filter_dist;
}

// selfcol::collide.
fn collide(i: u32, friction: bool) {
    let pi = pos_in[i];
    pos_out[i] = pi;
    let wi = pi.w;
    if wi == 0.0 { return; }
    let h = sp.thickness;
    let xi = pi.xyz;
    let di = xi - prev[i].xyz;
    let c = hash_cell_coord(grid, built[i].xyz);
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var k = 0u; k < 27u; k++) {
        let r = hash_neighbor_range(grid, c, k);
        for (var jj = r.x; jj < r.y; jj++) {
            let j = hash_order[jj];
            if j == i || neighbours(i, j) { continue; }
            let pj = pos_in[j];
            let d = xi - pj.xyz;
            let l2 = d.x * d.x + d.y * d.y + d.z * d.z;
            let wsum = wi + pj.w;
            if l2 >= h * h || l2 <= 1e-24 || wsum <= 0.0 { continue; }
            let l = sqrt(l2);
            let n = d / l;
            let overlap = h - l;
            let share = wi / wsum;
            var corr = n * (overlap * share);
            if friction {
                let dj = pj.xyz - prev[j].xyz;
                let rel = di - dj;
                let tang = rel - n * dot(rel, n);
                let tl = length(tang);
                if tl > 0.0 {
                    var f = 1.0;
                    if tl > sp.static_friction * overlap {
                        f = min(sp.kinetic_friction * overlap / tl, 1.0);
                    }
                    corr -= tang * (f * share);
                }
            }
            sum += corr;
            weight += min(overlap * RAMP / h, 1.0);
        }
    }
    if weight > 0.0 {
        pos_out[i] = vec4<f32>(xi + sum / max(weight, 1.0), wi);
    }
}

@compute @workgroup_size(WG)
fn self_collide(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
                @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == 0xffffffffu { return; }
    collide(i, false);
}

@compute @workgroup_size(WG)
fn self_collide_friction(@builtin(workgroup_id) wid: vec3<u32>,
                         @builtin(num_workgroups) nwg: vec3<u32>,
                         @builtin(local_invocation_index) li: u32) {
    let i = particle(wid, nwg, li);
    if i == 0xffffffffu { return; }
    collide(i, true);
}
