// Reduce by key: one result per run of equal keys, from the runs' numbers (ids, counting from
// 1, as runs.wgsl makes them). Tiles of TILE = WG * ITEMS elements, ITEMS consecutive ones an
// invocation: `reduce_tiles` reduces every run that starts and ends inside its tile and leaves,
// for the runs that cross a tile's edges, the part before the tile's first run start (pre) and
// the part from its last run start (post); `fixup` has one invocation per tile whose last run
// continues into the next tile combine its post with the following tiles' pre, in order. A run
// spanning k tiles costs its invocation k steps.
//
// Values are bits; KIND (0 u32, 1 i32, 2 f32) and OP (0 sum, 1 min, 2 max) are overrides. Min
// and max order as reduce does (f32 by total order), and keep the first of equal values.
#include "gpgpu/index.wgsl"
#include "kernels/sort/keys.wgsl"

struct Params {
    n: u32,
    tiles: u32,
    pad0: u32,
    pad1: u32,
}

override WG: u32;
override KIND: u32;
override OP: u32;
override TILE: u32;

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> ids: array<u32>;
@group(0) @binding(2) var<storage, read> vals: array<u32>;
@group(0) @binding(3) var<storage, read_write> out: array<u32>;
@group(0) @binding(4) var<storage, read_write> pre: array<u32>;
@group(0) @binding(5) var<storage, read_write> post: array<u32>;

struct Index {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

fn identity() -> u32 {
    if OP == 0u {
        // -0.0 is f32's additive identity (x + -0.0 == x, also for x = -0.0).
        return select(0u, 0x80000000u, KIND == 2u);
    }
    // The largest (min) or smallest (max) value of the order.
    let top = select(0x7fffffffu, 0xffffffffu, KIND == 0u);
    let bottom = select(0u, select(0x80000000u, 0xffffffffu, KIND == 2u), KIND != 0u);
    return select(bottom, top, OP == 1u);
}

fn combine(a: u32, b: u32) -> u32 {
    if OP == 0u {
        if KIND == 2u {
            return bitcast<u32>(bitcast<f32>(a) + bitcast<f32>(b));
        }
        return a + b;
    }
    let ka = total_order_of(a, KIND);
    let kb = total_order_of(b, KIND);
    if OP == 1u {
        return select(a, b, kb < ka);
    }
    return select(a, b, kb > ka);
}

fn is_head(i: u32) -> bool {
    return i == 0u || ids[i] != ids[i - 1u];
}

// The segmented scan's double buffers: a head seen (1) and the value since it.
var<workgroup> wg_flag: array<u32, 512>;
var<workgroup> wg_val: array<u32, 512>;

@compute @workgroup_size(WG)
fn reduce_tiles(x: Index) {
    let t = gpgpu_group_index(x.wid, x.nwg);
    if t >= p.tiles {
        return;
    }
    let base = t * TILE;
    let end = min(base + TILE, p.n);
    let first = base + x.lid * ITEMS;
    // This invocation's part: a head among its elements, and the value since its last head.
    var f = 0u;
    var v = identity();
    for (var j = 0u; j < ITEMS; j++) {
        let i = first + j;
        if i < end {
            if is_head(i) {
                f = 1u;
                v = vals[i];
            } else {
                v = combine(v, vals[i]);
            }
        }
    }
    // Exclusive segmented scan of the parts over the workgroup (Hillis-Steele).
    wg_flag[x.lid] = f;
    wg_val[x.lid] = v;
    workgroupBarrier();
    var cur = 0u;
    for (var d = 1u; d < WG; d <<= 1u) {
        var cf = wg_flag[cur * WG + x.lid];
        var cv = wg_val[cur * WG + x.lid];
        if x.lid >= d {
            let pf = wg_flag[cur * WG + x.lid - d];
            let pv = wg_val[cur * WG + x.lid - d];
            if cf == 0u {
                cv = combine(pv, cv);
            }
            cf |= pf;
        }
        cur = 1u - cur;
        wg_flag[cur * WG + x.lid] = cf;
        wg_val[cur * WG + x.lid] = cv;
        workgroupBarrier();
    }
    var run_f = 0u;
    var run_v = identity();
    if x.lid > 0u {
        run_f = wg_flag[cur * WG + x.lid - 1u];
        run_v = wg_val[cur * WG + x.lid - 1u];
    }
    for (var j = 0u; j < ITEMS; j++) {
        let i = first + j;
        if i < end {
            if is_head(i) {
                run_f = 1u;
                run_v = vals[i];
            } else {
                run_v = combine(run_v, vals[i]);
            }
            let run_ends = i + 1u == p.n || is_head(i + 1u);
            if run_ends && run_f == 1u {
                out[ids[i] - 1u] = run_v;
            } else if run_ends || i + 1u == end {
                if run_f == 1u {
                    post[t] = run_v;
                } else {
                    pre[t] = run_v;
                }
            }
        }
    }
}

// Whether tile t (elements b .. e) holds a run start.
fn tile_has_head(t: u32) -> bool {
    let b = t * TILE;
    let e = min(b + TILE, p.n) - 1u;
    return b == 0u || ids[e] != ids[b - 1u];
}

@compute @workgroup_size(WG)
fn fixup(x: Index) {
    let t = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if t + 1u >= p.tiles || !tile_has_head(t) || is_head((t + 1u) * TILE) {
        return;
    }
    var acc = post[t];
    var k = t + 1u;
    loop {
        acc = combine(acc, pre[k]);
        if tile_has_head(k) || k + 1u == p.tiles || is_head((k + 1u) * TILE) {
            break;
        }
        k += 1u;
    }
    out[ids[(t + 1u) * TILE - 1u] - 1u] = acc;
}
