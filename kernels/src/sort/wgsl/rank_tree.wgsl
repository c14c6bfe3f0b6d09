// Stable ranking of a tile by digit in workgroup memory alone (no subgroups): invocation i owns
// the tile's elements i * ITEMS .. (i + 1) * ITEMS. The 8-bit digit is ranked as two 4-bit
// digits, low then high (LSD within the tile), each by counting: every invocation counts its
// own elements per 4-bit digit in a column of its own (no atomics), an exclusive scan of the
// counts in (digit, invocation) order gives every invocation's first rank per digit, and an
// element's rank is that plus the elements of its digit before it in its own column. The second
// step ranks the tile as the first one ordered it, and an element's rank is the composition.
//
// Counts are 16-bit, digits d and d + 8 in one word (d in the low half): scanning the words
// half by half in (d mod 8, invocation) order gives the low digits' prefixes as they are and
// the high digits' short of the low digits' total, which is added.

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

// 8 words per invocation.
override CNT: u32;
var<workgroup> rk_cnt: array<u32, CNT>;
var<private> first: array<u32, ITEMS>;
var<private> seen: array<u32, ITEMS>;

fn tile_pos(j: u32, l: Lane) -> u32 {
    return l.lid * ITEMS + j;
}

// Ranks the items by digit bits sh .. sh + 4 of digs into ranks.
fn split4(sh: u32, l: Lane) {
    for (var q = 0u; q < 8u; q++) {
        rk_cnt[q * WG + l.lid] = 0u;
    }
    for (var j = 0u; j < ITEMS; j++) {
        let q = (digs[j] >> sh) & 15u;
        let w = (q & 7u) * WG + l.lid;
        let hs = (q >> 3u) * 16u;
        seen[j] = (rk_cnt[w] >> hs) & 0xffffu;
        rk_cnt[w] += 1u << hs;
    }
    workgroupBarrier();
    var own: array<u32, 8>;
    var s = 0u;
    for (var k = 0u; k < 8u; k++) {
        own[k] = rk_cnt[l.lid * 8u + k];
        s += own[k];
    }
    var run = wg_exscan(s, l.lid);
    let low = wg_total & 0xffffu;
    for (var k = 0u; k < 8u; k++) {
        rk_cnt[l.lid * 8u + k] = run;
        run += own[k];
    }
    workgroupBarrier();
    for (var j = 0u; j < ITEMS; j++) {
        let q = (digs[j] >> sh) & 15u;
        let w = (q & 7u) * WG + l.lid;
        let hs = (q >> 3u) * 16u;
        ranks[j] = ((rk_cnt[w] >> hs) & 0xffffu) + select(0u, low, q >= 8u) + seen[j];
    }
    workgroupBarrier();
}

// Ranks every item (digs -> ranks); leaves each digit's start in wg_start and returns the count
// of digit lid in the tile, padding included. Overwrites digs.
fn rank_tile(l: Lane) -> u32 {
    atomicStore(&wg_hist[l.lid], 0u);
    workgroupBarrier();
    for (var j = 0u; j < ITEMS; j++) {
        atomicAdd(&wg_hist[digs[j]], 1u);
    }
    split4(0u, l);
    for (var j = 0u; j < ITEMS; j++) {
        first[j] = ranks[j];
        wg_tile[ranks[j]] = digs[j];
    }
    workgroupBarrier();
    for (var j = 0u; j < ITEMS; j++) {
        digs[j] = wg_tile[l.lid * ITEMS + j];
    }
    split4(4u, l);
    for (var j = 0u; j < ITEMS; j++) {
        wg_tile[l.lid * ITEMS + j] = ranks[j];
    }
    workgroupBarrier();
    for (var j = 0u; j < ITEMS; j++) {
        ranks[j] = wg_tile[first[j]];
    }
    let c = atomicLoad(&wg_hist[l.lid]);
    let start = wg_exscan(c, l.lid);
    wg_start[l.lid] = start;
    workgroupBarrier();
    return c;
}
