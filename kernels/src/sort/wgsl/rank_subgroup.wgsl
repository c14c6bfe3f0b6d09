// Stable ranking of a tile by digit with subgroup ballots (as Onesweep's warp-level multi-split),
// for any subgroup size from 4 to 128 (a ballot is 128 bits). Subgroup s owns the tile's
// elements s * size * ITEMS .. (s + 1) * size * ITEMS, item j of lane i at j * size + i among
// them (loads coalesce), so tile order is (subgroup, item, lane). For each item, the lanes
// holding the same digit find each other with 8 ballots; the lowest of them adds their number to
// the subgroup's count of that digit, and each lane's rank within the subgroup is that count
// before the add plus the matching lanes below it. The subgroups' counts are then scanned per
// digit (earlier subgroups first) and the digits' starts in the tile added.
//
// Counts are 16-bit, two digits a word (a tile has fewer than 2^16 elements): CNT = 128 words for
// each of the WG / smallest-subgroup-size subgroups. Needs the SUBGROUP feature and WG a multiple
// of every subgroup size, so that the workgroup is whole subgroups. With NARROW (no subgroup has
// more than 32 lanes) a ballot is its first word alone: a quarter of the mask arithmetic.

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
    @builtin(subgroup_id) sg: u32,
    @builtin(num_subgroups) count: u32,
}

override CNT: u32;
override NARROW: bool;
var<workgroup> rk_cnt: array<atomic<u32>, CNT>;

// Item j's position in the tile.
fn tile_pos(j: u32, l: Lane) -> u32 {
    return (l.sg * ITEMS + j) * l.size + l.lane;
}

fn popcount4(m: vec4<u32>) -> u32 {
    let c = countOneBits(m);
    return c.x + c.y + c.z + c.w;
}

// The lowest lane set in m (m is not empty).
fn lowest_lane(m: vec4<u32>) -> u32 {
    for (var w = 0u; w < 3u; w++) {
        if m[w] != 0u {
            return w * 32u + firstTrailingBit(m[w]);
        }
    }
    return 96u + firstTrailingBit(m[3]);
}

// Ranks every item (digs -> ranks); leaves each digit's start in wg_start and returns the count
// of digit lid in the tile, padding included.
fn rank_tile(l: Lane) -> u32 {
    for (var w = l.lid; w < l.count * 128u; w += WG) {
        atomicStore(&rk_cnt[w], 0u);
    }
    var below = vec4<u32>(0u);
    for (var w = 0u; w < 4u; w++) {
        let lo = w * 32u;
        if l.lane >= lo + 32u {
            below[w] = 0xffffffffu;
        } else if l.lane > lo {
            below[w] = (1u << (l.lane - lo)) - 1u;
        }
    }
    workgroupBarrier();
    let row = l.sg * 128u;
    for (var j = 0u; j < ITEMS; j++) {
        let d = digs[j];
        var leader: u32;
        var same: u32;
        var same_below: u32;
        if NARROW {
            var m = subgroupBallot(true).x;
            for (var b = 0u; b < 8u; b++) {
                let on = ((d >> b) & 1u) == 1u;
                let bal = subgroupBallot(on).x;
                m &= select(~bal, bal, on);
            }
            leader = firstTrailingBit(m);
            same = countOneBits(m);
            same_below = countOneBits(m & below.x);
        } else {
            var m = subgroupBallot(true);
            for (var b = 0u; b < 8u; b++) {
                let on = ((d >> b) & 1u) == 1u;
                let bal = subgroupBallot(on);
                m &= select(~bal, bal, on);
            }
            leader = lowest_lane(m);
            same = popcount4(m);
            same_below = popcount4(m & below);
        }
        var old = 0u;
        if l.lane == leader {
            let sh = (d & 1u) * 16u;
            old = (atomicAdd(&rk_cnt[row + (d >> 1u)], same << sh) >> sh) & 0xffffu;
        }
        ranks[j] = subgroupShuffle(old, leader) + same_below;
    }
    workgroupBarrier();
    // Per pair of digits, the subgroups' counts become their exclusive prefixes (the 16-bit
    // halves add without carries).
    if l.lid < 128u {
        var run = 0u;
        for (var s = 0u; s < l.count; s++) {
            let w = atomicLoad(&rk_cnt[s * 128u + l.lid]);
            atomicStore(&rk_cnt[s * 128u + l.lid], run);
            run += w;
        }
        wg_start[2u * l.lid] = run & 0xffffu;
        wg_start[2u * l.lid + 1u] = run >> 16u;
    }
    workgroupBarrier();
    let c = wg_start[l.lid];
    let start = wg_exscan(c, l.lid);
    wg_start[l.lid] = start;
    workgroupBarrier();
    for (var j = 0u; j < ITEMS; j++) {
        let d = digs[j];
        let w = atomicLoad(&rk_cnt[row + (d >> 1u)]);
        ranks[j] += wg_start[d] + ((w >> ((d & 1u) * 16u)) & 0xffffu);
    }
    return c;
}
