// LSD radix sort of 32-bit radix keys (keys.wgsl), 8-bit digits, with optional u32 values.
//
// A tile is TILE = WG * ITEMS consecutive elements. Every pass ranks each tile stably by the
// pass's digit in workgroup memory (rank_subgroup.wgsl or rank_tree.wgsl, included before this
// file: they define Lane, tile_pos and rank_tile), then scatters it: element i of the locally
// sorted tile goes to (where its digit's elements start in the output) + (how many elements of
// that digit earlier tiles hold) + (i - where the digit starts in the tile). The middle term
// comes one of two ways:
//
// - `onesweep` (a chained scan with decoupled look-back over the tiles' 256 digit counts, as
//   Onesweep does): tiles are numbered in the order their workgroups start; each publishes its
//   counts, then walks back over its predecessors' published counts (one digit per invocation)
//   to the nearest inclusive ones. A predecessor that stays unpublished for SPINS polls is
//   counted by this workgroup from its keys, so no tile waits on a workgroup that is not
//   scheduled: adapters without forward-progress guarantees cannot hang. The digits' starts in
//   the output come from `global_hist`, one read of the keys before the first pass that counts
//   every pass's digits at once.
// - `upsweep` + a scan + `downsweep` (reduce-then-scan): `upsweep` writes each tile's digit
//   counts digit-major (count of digit d in tile t at d * tiles + t), whose exclusive scan
//   (kernels::scan) is exactly the middle and first terms together; no workgroup waits on another.
//
// Elements past n pad the last tile with digit 255, after every real element, so they rank last
// and are never written. Defines: ITEMS, GH_ITEMS. The keys of the first pass are the caller's
// (mapped to radix keys on load), those of the last are mapped back on store.
#include "gpgpu/index.wgsl"
#include "kernels/sort/keys.wgsl"

struct Params {
    // Elements.
    n: u32,
    // Tiles with elements.
    tiles: u32,
    // This pass's digit: bits shift .. shift + width of the radix key (width 1 to 8).
    shift: u32,
    width: u32,
    flags: u32,
    // RADIX_U32, RADIX_I32 or RADIX_F32.
    kind: u32,
    // global_hist: digits counted, from bit `begin` up to bit `end`, 8 bits each.
    passes: u32,
    begin: u32,
    end: u32,
    // onesweep: this pass's row of the global histogram.
    row: u32,
    // global_hist: workgroups of the grid-stride loop.
    groups: u32,
    pad: u32,
}

// The source keys are the caller's: map them to radix keys.
const MAP_IN: u32 = 1u;
// Map the keys written back to the caller's.
const MAP_OUT: u32 = 2u;
// The values are the elements' input indices (an argsort): src_vals is not read.
const IOTA: u32 = 4u;
// Descending: radix keys are inverted.
const DESC: u32 = 8u;

// Look-back states: the count of the tile alone, or of the tile and all before it.
const ST_AGG: u32 = 0x40000000u;
const ST_INC: u32 = 0x80000000u;
const ST_VALUE: u32 = 0x3fffffffu;

// 256: one invocation per digit.
override WG: u32;
override TILE: u32;
override SPINS: u32;
// Values travel with the keys.
override KV: bool;

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;
@group(0) @binding(3) var<storage, read> src_vals: array<u32>;
@group(0) @binding(4) var<storage, read_write> dst_vals: array<u32>;
// onesweep: [0] numbers the tiles, tile t's state for digit d at 1 + 256 t + d (cleared before
// every pass). global_hist: the histograms of every pass, 256 words each.
@group(0) @binding(5) var<storage, read_write> status: array<atomic<u32>>;
// onesweep: the global histograms; downsweep: the scanned tile counts.
@group(0) @binding(6) var<storage, read> table: array<u32>;
// upsweep: the tile counts, digit-major.
@group(0) @binding(7) var<storage, read_write> counts: array<u32>;

// The tile's elements (this invocation's ITEMS of them, in the order rank_tile defines), their
// digits (255 for padding), their ranks in the tile, and where they are written.
var<private> keys: array<u32, ITEMS>;
var<private> vals: array<u32, ITEMS>;
var<private> digs: array<u32, ITEMS>;
var<private> ranks: array<u32, ITEMS>;

// Digit counts (rank_tree.wgsl, the upsweep, the look-back's fallback).
var<workgroup> wg_hist: array<atomic<u32>, 256>;
// Where each digit starts in the ranked tile (rank_tile's output).
var<workgroup> wg_start: array<u32, 256>;
// Where each digit's elements of this tile go, less wg_start.
var<workgroup> wg_off: array<u32, 256>;
// wg_exscan's double buffer and total.
var<workgroup> wg_scan: array<u32, 512>;
var<workgroup> wg_total: u32;
// The staged tile, keys then values.
var<workgroup> wg_tile: array<u32, TILE>;
var<workgroup> wg_word: u32;
var<workgroup> wg_flag: atomic<u32>;

fn desc() -> bool {
    return (p.flags & DESC) != 0u;
}

fn key_at(i: u32) -> u32 {
    let k = src[i];
    if (p.flags & MAP_IN) != 0u {
        return radix_of(k, p.kind, desc());
    }
    return k;
}

fn digit(r: u32) -> u32 {
    return (r >> p.shift) & ((1u << p.width) - 1u);
}

// Exclusive sum of x over the workgroup's invocations (one per digit), in index order; the
// total goes to wg_total.
fn wg_exscan(x: u32, lid: u32) -> u32 {
    wg_scan[lid] = x;
    workgroupBarrier();
    var cur = 0u;
    for (var d = 1u; d < WG; d <<= 1u) {
        var v = wg_scan[cur * WG + lid];
        if lid >= d {
            v += wg_scan[cur * WG + lid - d];
        }
        cur = 1u - cur;
        wg_scan[cur * WG + lid] = v;
        workgroupBarrier();
    }
    let inclusive = wg_scan[cur * WG + lid];
    if lid == WG - 1u {
        wg_total = inclusive;
    }
    workgroupBarrier();
    return inclusive - x;
}

// Counts of every pass's digits, all at once: workgroups loop over the keys in chunks of
// WG * GH_ITEMS, count in workgroup memory, and add their counts to the global ones.
var<workgroup> gh: array<atomic<u32>, 1024>;

@compute @workgroup_size(WG)
fn global_hist(l: Lane) {
    for (var i = l.lid; i < 1024u; i += WG) {
        atomicStore(&gh[i], 0u);
    }
    workgroupBarrier();
    let g = gpgpu_group_index(l.wid, l.nwg);
    let chunk = WG * GH_ITEMS;
    if g < p.groups {
        for (var base = g * chunk; base < p.n; base += p.groups * chunk) {
            for (var j = 0u; j < GH_ITEMS; j++) {
                let i = base + j * WG + l.lid;
                if i < p.n {
                    let r = key_at(i);
                    for (var q = 0u; q < p.passes; q++) {
                        let s = p.begin + 8u * q;
                        let w = min(8u, p.end - s);
                        atomicAdd(&gh[q * 256u + ((r >> s) & ((1u << w) - 1u))], 1u);
                    }
                }
            }
            // Past 2^32 - the stride: the loop's last chunk.
            if base > 0xffffffffu - p.groups * chunk {
                break;
            }
        }
    }
    workgroupBarrier();
    for (var i = l.lid; i < p.passes * 256u; i += WG) {
        let c = atomicLoad(&gh[i]);
        if c != 0u {
            atomicAdd(&status[i], c);
        }
    }
}

@compute @workgroup_size(WG)
fn upsweep(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.tiles {
        return;
    }
    atomicStore(&wg_hist[l.lid], 0u);
    workgroupBarrier();
    let base = g * TILE;
    for (var j = 0u; j < ITEMS; j++) {
        let i = base + j * WG + l.lid;
        if i < p.n {
            atomicAdd(&wg_hist[digit(key_at(i))], 1u);
        }
    }
    workgroupBarrier();
    counts[l.lid * p.tiles + g] = atomicLoad(&wg_hist[l.lid]);
}

// Loads tile g: every invocation's ITEMS elements at tile_pos, digits, values.
fn load_tile(g: u32, l: Lane) {
    let base = g * TILE;
    for (var j = 0u; j < ITEMS; j++) {
        let i = base + tile_pos(j, l);
        if i < p.n {
            let r = key_at(i);
            keys[j] = r;
            digs[j] = digit(r);
            if KV {
                if (p.flags & IOTA) != 0u {
                    vals[j] = i;
                } else {
                    vals[j] = src_vals[i];
                }
            }
        } else {
            keys[j] = 0u;
            digs[j] = 255u;
        }
    }
}

// The count of digit lid in full tile t, counted by the whole workgroup (the look-back's
// fallback for a predecessor that has not published).
fn count_tile(t: u32, l: Lane) -> u32 {
    atomicStore(&wg_hist[l.lid], 0u);
    workgroupBarrier();
    let base = t * TILE;
    for (var j = 0u; j < ITEMS; j++) {
        atomicAdd(&wg_hist[digit(key_at(base + j * WG + l.lid))], 1u);
    }
    workgroupBarrier();
    let c = atomicLoad(&wg_hist[l.lid]);
    workgroupBarrier();
    return c;
}

// Publishes tile g's count c of digit lid and returns the count of that digit in tiles 0..g.
// Each invocation first walks back over its own digit alone, with no barrier per step, for at
// most SPINS polls of unpublished states in all; if any digit ran out of polls, the whole
// workgroup walks back again in step (look_back_in_step), which can count a silent
// predecessor's keys itself.
fn look_back(g: u32, c: u32, l: Lane) -> u32 {
    let d = l.lid;
    if g == 0u {
        atomicStore(&status[1u + d], ST_INC | c);
        return 0u;
    }
    atomicStore(&status[1u + g * 256u + d], ST_AGG | c);
    var excl = 0u;
    var k = g;
    var polls = 0u;
    var stuck = false;
    loop {
        let s = atomicLoad(&status[1u + (k - 1u) * 256u + d]);
        if (s & (ST_AGG | ST_INC)) == 0u {
            polls += 1u;
            if polls > SPINS {
                stuck = true;
                break;
            }
            continue;
        }
        excl += s & ST_VALUE;
        k -= 1u;
        if (s & ST_INC) != 0u || k == 0u {
            break;
        }
    }
    if l.lid == 0u {
        atomicStore(&wg_flag, 0u);
    }
    workgroupBarrier();
    if stuck {
        atomicOr(&wg_flag, 1u);
    }
    workgroupBarrier();
    if l.lid == 0u {
        wg_word = atomicLoad(&wg_flag);
    }
    if workgroupUniformLoad(&wg_word) != 0u {
        excl = look_back_in_step(g, l);
    }
    atomicStore(&status[1u + g * 256u + d], ST_INC | (excl + c));
    return excl;
}

// The count of digit lid in tiles 0..g, the workgroup stepping back one tile at a time
// together, so that a predecessor unpublished for SPINS polls can be counted by all of it.
fn look_back_in_step(g: u32, l: Lane) -> u32 {
    let d = l.lid;
    var excl = 0u;
    var k = g;
    var done = false;
    var spins = 0u;
    loop {
        if l.lid == 0u {
            atomicStore(&wg_flag, 0u);
        }
        workgroupBarrier();
        // Bit 0: a digit still needed is unpublished in tile k - 1; bit 1: a digit still
        // needs tiles before k - 1.
        var s = 0u;
        if !done {
            s = atomicLoad(&status[1u + (k - 1u) * 256u + d]);
            if (s & (ST_AGG | ST_INC)) == 0u {
                atomicOr(&wg_flag, 1u);
            } else if (s & ST_INC) == 0u {
                atomicOr(&wg_flag, 2u);
            }
        }
        workgroupBarrier();
        if l.lid == 0u {
            wg_word = atomicLoad(&wg_flag);
        }
        let f = workgroupUniformLoad(&wg_word);
        if (f & 1u) == 0u {
            if !done {
                excl += s & ST_VALUE;
                done = (s & ST_INC) != 0u;
            }
            k -= 1u;
            spins = 0u;
            if (f & 2u) == 0u || k == 0u {
                break;
            }
        } else {
            spins += 1u;
            if spins > SPINS {
                let h = count_tile(k - 1u, l);
                if !done {
                    excl += h;
                }
                k -= 1u;
                spins = 0u;
                if k == 0u {
                    break;
                }
            }
        }
    }
    return excl;
}

// Ranks tile g, finds where its digits go (by the look-back or the scanned counts) and scatters
// it, keys then values, through workgroup memory.
fn sort_tile(g: u32, chained: bool, l: Lane) {
    let base = g * TILE;
    let valid = min(TILE, p.n - base);
    load_tile(g, l);
    var c = rank_tile(l);
    if l.lid == 255u {
        c -= TILE - valid;
    }
    if chained {
        let before = wg_exscan(table[p.row * 256u + l.lid], l.lid);
        let excl = look_back(g, c, l);
        wg_off[l.lid] = before + excl - wg_start[l.lid];
    } else {
        wg_off[l.lid] = table[l.lid * p.tiles + g] - wg_start[l.lid];
    }
    for (var j = 0u; j < ITEMS; j++) {
        wg_tile[ranks[j]] = keys[j];
    }
    workgroupBarrier();
    let map = (p.flags & MAP_OUT) != 0u;
    for (var k = 0u; k < ITEMS; k++) {
        let i = k * WG + l.lid;
        if i < valid {
            let r = wg_tile[i];
            let a = wg_off[digit(r)] + i;
            dst[a] = select(r, radix_inverse(r, p.kind, desc()), map);
            // The destination, kept for the values.
            keys[k] = a;
        }
    }
    if KV {
        workgroupBarrier();
        for (var j = 0u; j < ITEMS; j++) {
            wg_tile[ranks[j]] = vals[j];
        }
        workgroupBarrier();
        for (var k = 0u; k < ITEMS; k++) {
            let i = k * WG + l.lid;
            if i < valid {
                dst_vals[keys[k]] = wg_tile[i];
            }
        }
    }
}

@compute @workgroup_size(WG)
fn onesweep(l: Lane) {
    if l.lid == 0u {
        wg_word = atomicAdd(&status[0], 1u);
    }
    let g = workgroupUniformLoad(&wg_word);
    // A folded grid has a few workgroups more than tiles.
    if g >= p.tiles {
        return;
    }
    sort_tile(g, true, l);
}

@compute @workgroup_size(WG)
fn downsweep(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.tiles {
        return;
    }
    sort_tile(g, false, l);
}
