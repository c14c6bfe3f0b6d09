// Prefix sums by reduce-then-scan, and stream compaction.
//
// A level is scanned in tiles of TILE = WG * ITEMS elements: `reduce_blocks` writes each tile's
// sum; those sums are scanned (recursively, the top level in one workgroup) into per-tile carries;
// `downsweep` scans each tile and adds its carry. Every invocation owns ITEMS consecutive elements,
// staged through workgroup memory so that global loads and stores stay coalesced. No inter-
// workgroup communication within a dispatch, so no forward-progress assumption.
//
// The header defines E (f32, i32 or u32), WG, ITEMS, and includes a wg_* file (Lane, wg_sum,
// wg_exclusive). i32 and u32 sums wrap, as integer addition does on the CPU with wrapping_add.
#include "gpgpu/index.wgsl"

struct Params {
    // Elements at this level.
    n: u32,
    flags: u32,
    // Compaction: workgroup size of the kernel the indirect arguments are for (0: no arguments).
    group_size: u32,
    // max_compute_workgroups_per_dimension, for folding the indirect arguments.
    max_dim: u32,
    // Workgroups that do work (a folded grid may have a few more).
    groups: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Write the inclusive scan (else exclusive).
const INCLUSIVE: u32 = 1u;
// Add carry[workgroup] to the tile.
const CARRY: u32 = 2u;
// This is the top level (one workgroup): write the grand total to totals[0].
const TOTAL: u32 = 4u;
// Elements count as 1 if non-zero, else 0 (flags for compaction).
const PREDICATE: u32 = 8u;
// Instead of the scan, write each set element's index at its exclusive prefix.
const COMPACT: u32 = 16u;

const TILE: u32 = WG * ITEMS;

@group(0) @binding(0) var<storage, read> src: array<E>;
@group(0) @binding(1) var<storage, read_write> dst: array<E>;
@group(0) @binding(2) var<storage, read> carry: array<E>;
// [total bits, indirect x, y, z]
@group(0) @binding(3) var<storage, read_write> totals: array<u32>;
@group(0) @binding(4) var<uniform> p: Params;

// Padded so that invocations reading ITEMS consecutive elements hit distinct banks.
var<workgroup> tile: array<E, TILE + TILE / 32u>;

fn slot(i: u32) -> u32 {
    return i + (i >> 5u);
}

fn load(i: u32) -> E {
    let v = src[i];
    if (p.flags & PREDICATE) != 0u {
        return select(E(0), E(1), v != E(0));
    }
    return v;
}

fn ceil_div(a: u32, b: u32) -> u32 {
    return a / b + select(0u, 1u, a % b != 0u);
}

@compute @workgroup_size(WG)
fn reduce_blocks(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    let base = g * TILE;
    var s = E(0);
    for (var k = 0u; k < ITEMS; k++) {
        let i = base + k * WG + l.lid;
        if i < p.n {
            s = s + load(i);
        }
    }
    let t = wg_sum(s, l);
    if l.lid == 0u {
        dst[g] = t;
    }
}

@compute @workgroup_size(WG)
fn downsweep(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    let base = g * TILE;
    for (var k = 0u; k < ITEMS; k++) {
        let j = k * WG + l.lid;
        var v = E(0);
        if base + j < p.n {
            v = load(base + j);
        }
        tile[slot(j)] = v;
    }
    workgroupBarrier();

    let first = l.lid * ITEMS;
    let inclusive = (p.flags & INCLUSIVE) != 0u;
    var run: array<E, ITEMS>;
    var t = E(0);
    for (var j = 0u; j < ITEMS; j++) {
        let x = tile[slot(first + j)];
        if inclusive {
            t = t + x;
            run[j] = t;
        } else {
            run[j] = t;
            t = t + x;
        }
    }
    let before = wg_exclusive(t, l);
    var c = E(0);
    if (p.flags & CARRY) != 0u {
        c = carry[g];
    }
    let off = c + before;

    if (p.flags & COMPACT) != 0u {
        for (var j = 0u; j < ITEMS; j++) {
            let i = base + first + j;
            if i < p.n && tile[slot(first + j)] != E(0) {
                dst[u32(off + run[j])] = E(i);
            }
        }
    } else {
        workgroupBarrier();
        for (var j = 0u; j < ITEMS; j++) {
            tile[slot(first + j)] = off + run[j];
        }
        workgroupBarrier();
        for (var k = 0u; k < ITEMS; k++) {
            let j = k * WG + l.lid;
            if base + j < p.n {
                dst[base + j] = tile[slot(j)];
            }
        }
    }

    if (p.flags & TOTAL) != 0u && l.lid == WG - 1u {
        let total = off + t;
        totals[0] = bitcast<u32>(total);
        if p.group_size != 0u {
            // Indirect arguments for one invocation per set element, folded into 2D past the
            // per-dimension limit like Recorder::dispatch_1d does.
            let groups = ceil_div(u32(total), p.group_size);
            var args = vec3<u32>(groups, 1u, 1u);
            if groups > p.max_dim {
                let y = ceil_div(groups, p.max_dim);
                args = vec3<u32>(ceil_div(groups, y), y, 1u);
            }
            totals[1] = args.x;
            totals[2] = args.y;
            totals[3] = args.z;
        }
    }
}
