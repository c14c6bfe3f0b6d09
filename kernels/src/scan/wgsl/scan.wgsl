// Prefix sums and stream compaction, two ways over tiles of TILE = WG * ITEMS elements:
//
// The input is `n / row_len` rows of `row_len` elements, each scanned on its own (one row: the
// whole input; several: NumPy's cumsum along the last axis). A row is cut into `row_tiles`
// tiles, the last one short, so no tile straddles two rows: workgroup g scans tile g % row_tiles
// of row g / row_tiles, and the tile sums form the next level's rows, of row_tiles elements.
//
// - Reduce-then-scan (any element type): `reduce_blocks` writes each tile's sum; those sums are
//   scanned (recursively, the top level in one workgroup) into per-tile carries; `downsweep`
//   scans each tile and adds its carry. No communication between the workgroups of a dispatch,
//   and a fixed order of additions, so f32 results repeat bit for bit.
// - A chained scan with decoupled look-back (integers only: the order in which a tile adds its
//   predecessors' sums depends on timing, which only an associative sum can ignore): `chained`
//   reads the input once and writes it once in one dispatch. Tiles are numbered in the order
//   their workgroups start, so a tile waits only on tiles already running; one that waits longer
//   than SPINS polls sums the tile it waits on itself, so nothing hangs without forward-progress
//   guarantees either.
//
// Every invocation owns ITEMS consecutive elements, loaded straight into registers (vec4 loads
// where ITEMS is a multiple of 4: a subgroup's loads then cover whole cache lines between them)
// and stored through workgroup memory, so that the stores stay coalesced. The kernel's spec
// includes an elem_* file (the element type E: f32, i32 or u32) and a wg_* file (Lane, wg_sum,
// wg_exclusive) before this one, and defines ITEMS and LOOK. i32 and u32 sums wrap, as integer addition does on the CPU with wrapping_add.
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
    // Whole vec4s in src (src4 covers those).
    n4: u32,
    // Elements per row (n for one row), and tiles per row (row_len / TILE rounded up).
    row_len: u32,
    row_tiles: u32,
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

// Invocations per workgroup; polls of an unpublished predecessor before a tile sums its
// elements itself.
override WG: u32;
override SPINS: u32;
// Elements a workgroup scans.
override TILE: u32 = WG * ITEMS;

@group(0) @binding(0) var<storage, read> src: array<E>;
@group(0) @binding(1) var<storage, read_write> dst: array<E>;
@group(0) @binding(2) var<storage, read> carry: array<E>;
// [total bits, indirect x, y, z]
@group(0) @binding(3) var<storage, read_write> totals: array<u32>;
@group(0) @binding(4) var<uniform> p: Params;
// Chained scan: [0] numbers the tiles; tile t's state is in words 1 + 2t (low 16 bits of its
// value) and 2 + 2t (high 16 bits), each with the state in its upper half. The halves are
// separate atomics, so a reader trusts a value only when both halves carry the same state.
@group(0) @binding(5) var<storage, read_write> status: array<atomic<u32>>;
// src's whole vec4s.
@group(0) @binding(6) var<storage, read> src4: array<vec4<E>>;

// Padded so that invocations reading ITEMS consecutive elements hit distinct banks.
override TILE_PADDED: u32 = TILE + TILE / 32u;
var<workgroup> tile: array<E, TILE_PADDED>;

// One past the last element the current tile may touch: the end of its row (set by each entry
// point before any load).
var<private> lim: u32;

// The first element of tile t.
fn tile_base(t: u32) -> u32 {
    return (t / p.row_tiles) * p.row_len + (t % p.row_tiles) * TILE;
}

// One past the last element of tile t's row.
fn row_end(t: u32) -> u32 {
    return (t / p.row_tiles + 1u) * p.row_len;
}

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

// The four elements from i, zeros past the row's end: one vec4 load where i is a multiple of 4
// and all four are in the row (always, for one row), else four scalar ones.
fn load4(i: u32) -> vec4<E> {
    var v = vec4<E>(E(0));
    if (i & 3u) == 0u && i + 4u <= lim && i / 4u < p.n4 {
        v = src4[i / 4u];
    } else {
        for (var j = 0u; j < 4u; j++) {
            if i + j < lim {
                v[j] = src[i + j];
            }
        }
    }
    if (p.flags & PREDICATE) != 0u {
        return select(vec4<E>(E(0)), vec4<E>(E(1)), v != vec4<E>(E(0)));
    }
    return v;
}

// Element i, zero past the row's end.
fn load_or_zero(i: u32) -> E {
    if i < lim {
        return load(i);
    }
    return E(0);
}

fn ceil_div(a: u32, b: u32) -> u32 {
    return a / b + select(0u, 1u, a % b != 0u);
}

// The sum of tile t's elements, by the whole workgroup (`reduce_blocks`, and the look-back's
// fallback).
fn tile_sum(t: u32, l: Lane) -> E {
    let first = tile_base(t) + l.lid * ITEMS;
    var s = E(0);
    if ITEMS % 4u == 0u {
        for (var k = 0u; k < ITEMS; k += 4u) {
            let v = load4(first + k);
            s = s + ((v.x + v.y) + (v.z + v.w));
        }
    } else {
        for (var j = 0u; j < ITEMS; j++) {
            s = s + load_or_zero(first + j);
        }
    }
    return wg_sum(s, l);
}

@compute @workgroup_size(WG)
fn reduce_blocks(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    lim = row_end(g);
    let t = tile_sum(g, l);
    if l.lid == 0u {
        dst[g] = t;
    }
}

// The per-invocation scan, shared by `downsweep` and `chained`: own[j] is the invocation's j-th
// element, run[j] its own prefix of its ITEMS elements.
var<private> own: array<E, ITEMS>;
var<private> run: array<E, ITEMS>;

// Loads the invocation's ITEMS elements of the tile at `base` into `own`.
fn load_own(base: u32, l: Lane) {
    let first = base + l.lid * ITEMS;
    if ITEMS % 4u == 0u {
        for (var k = 0u; k < ITEMS; k += 4u) {
            let v = load4(first + k);
            own[k] = v.x;
            own[k + 1u] = v.y;
            own[k + 2u] = v.z;
            own[k + 3u] = v.w;
        }
    } else {
        for (var j = 0u; j < ITEMS; j++) {
            own[j] = load_or_zero(first + j);
        }
    }
}

// Scans `own` into `run`; returns its sum.
fn scan_own() -> E {
    let inclusive = (p.flags & INCLUSIVE) != 0u;
    var t = E(0);
    for (var j = 0u; j < ITEMS; j++) {
        let x = own[j];
        if inclusive {
            t = t + x;
            run[j] = t;
        } else {
            run[j] = t;
            t = t + x;
        }
    }
    return t;
}

struct Own {
    // The invocation's ITEMS elements summed.
    sum: E,
    // Everything before them in the tile.
    before: E,
}

// Loads the tile at `base` and scans it: `run` holds each invocation's own prefixes.
fn scan_tile(base: u32, l: Lane) -> Own {
    load_own(base, l);
    let t = scan_own();
    return Own(t, wg_exclusive(t, l));
}

// Writes the tile at `base` with `off` (everything before the invocation's first element) added,
// or, compacting, each set element's index; the last tile also writes the grand total.
fn finish(base: u32, last: bool, off: E, t: E, l: Lane) {
    let first = l.lid * ITEMS;
    if (p.flags & COMPACT) != 0u {
        for (var j = 0u; j < ITEMS; j++) {
            let i = base + first + j;
            if i < lim && own[j] != E(0) {
                dst[u32(off + run[j])] = E(i);
            }
        }
    } else {
        // No barrier first: nothing reads `tile` before this.
        for (var j = 0u; j < ITEMS; j++) {
            tile[slot(first + j)] = off + run[j];
        }
        workgroupBarrier();
        for (var k = 0u; k < ITEMS; k++) {
            let j = k * WG + l.lid;
            if base + j < lim {
                dst[base + j] = tile[slot(j)];
            }
        }
    }

    if (p.flags & TOTAL) != 0u && last && l.lid == WG - 1u {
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

@compute @workgroup_size(WG)
fn downsweep(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    let base = tile_base(g);
    lim = row_end(g);
    let own = scan_tile(base, l);
    let t = own.sum;
    let before = own.before;
    var c = E(0);
    if (p.flags & CARRY) != 0u {
        c = carry[g];
    }
    finish(base, true, c + before, t, l);
}

const ST_AGG: u32 = 1u; // the tile's own sum is published
const ST_INC: u32 = 2u; // the sum of the tile and all before it is published

struct Look {
    state: u32,
    bits: u32,
}

var<workgroup> wg_word: u32;
// The look-back window's end: 2 i for the first tile not ready (at distance i + 1), 2 i + 1 for
// the first inclusive sum; the smallest wins.
var<workgroup> wg_stop: atomic<u32>;

fn publish(t: u32, state: u32, bits: u32) {
    atomicStore(&status[1u + 2u * t], (state << 16u) | (bits & 0xffffu));
    atomicStore(&status[2u + 2u * t], (state << 16u) | (bits >> 16u));
}

// Tile t's state and value; halves caught between two states read as not ready.
fn peek(t: u32) -> Look {
    let lo = atomicLoad(&status[1u + 2u * t]);
    let hi = atomicLoad(&status[2u + 2u * t]);
    if (lo >> 16u) != (hi >> 16u) {
        return Look(0u, 0u);
    }
    return Look(lo >> 16u, (hi << 16u) | (lo & 0xffffu));
}

@compute @workgroup_size(WG)
fn chained(l: Lane) {
    if l.lid == 0u {
        wg_word = atomicAdd(&status[0], 1u);
    }
    let g = workgroupUniformLoad(&wg_word);
    // A folded grid has a few workgroups more than tiles.
    if g >= p.groups {
        return;
    }
    // One row: the tiles are numbered as they start, and every tile's bound is the input's end.
    let base = g * TILE;
    lim = p.n;
    let own = scan_tile(base, l);
    let t = own.sum;
    let before = own.before;
    if l.lid == WG - 1u {
        wg_word = bitcast<u32>(before + t);
    }
    let agg = bitcast<E>(workgroupUniformLoad(&wg_word));

    // Everything before this tile: predecessors' published sums, back to the first inclusive one.
    var excl = E(0);
    if g == 0u {
        if l.lid == 0u {
            publish(0u, ST_INC, bitcast<u32>(agg));
        }
    } else {
        if l.lid == 0u {
            publish(g, ST_AGG, bitcast<u32>(agg));
        }
        // Windows of LOOK * WG predecessors at a time, LOOK per invocation (the tile at distance
        // p + 1 read by invocation p % WG): the sums up to the nearest inclusive one are added; a
        // tile not ready yet ends the window, and is polled again.
        var k = g;
        var spins = 0u;
        loop {
            if l.lid == 0u {
                atomicStore(&wg_stop, 2u * WG * LOOK);
            }
            workgroupBarrier();
            var looks: array<u32, LOOK>;
            for (var m = 0u; m < LOOK; m++) {
                let pos = m * WG + l.lid;
                if pos < k {
                    let look = peek(k - 1u - pos);
                    looks[m] = look.bits;
                    if look.state == ST_INC {
                        atomicMin(&wg_stop, 2u * pos + 1u);
                    } else if look.state != ST_AGG {
                        atomicMin(&wg_stop, 2u * pos);
                    }
                } else {
                    atomicMin(&wg_stop, 2u * pos);
                }
            }
            workgroupBarrier();
            if l.lid == 0u {
                wg_word = atomicLoad(&wg_stop);
            }
            let stop = workgroupUniformLoad(&wg_word);
            let count = (stop >> 1u) + (stop & 1u);
            if count > 0u {
                var mine = E(0);
                for (var m = 0u; m < LOOK; m++) {
                    if m * WG + l.lid < count {
                        mine = mine + bitcast<E>(looks[m]);
                    }
                }
                excl = excl + wg_sum(mine, l);
                k -= count;
                spins = 0u;
            } else {
                spins += 1u;
                if spins > SPINS {
                    excl = excl + tile_sum(k - 1u, l);
                    k -= 1u;
                    spins = 0u;
                }
            }
            if (stop & 1u) == 1u || k == 0u {
                break;
            }
        }
        if l.lid == 0u {
            publish(g, ST_INC, bitcast<u32>(excl + agg));
        }
    }
    finish(base, g + 1u == p.groups, excl + before, t, l);
}
