// Workgroup sum and exclusive scan with subgroup shuffles (xor butterflies and shuffle-up scans,
// so the order of additions is fixed by the subgroup size), joined across subgroups through
// workgroup memory. Needs the SUBGROUP feature (naga 30 refuses `enable subgroups;`), E, and WG a
// multiple of the subgroup size.

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
    @builtin(subgroup_id) sg: u32,
    @builtin(num_subgroups) count: u32,
}

var<workgroup> wg_part: array<E, WG>;

fn wg_sum(x: E, l: Lane) -> E {
    var v = x;
    for (var m = 1u; m < l.size; m <<= 1u) {
        v = v + subgroupShuffleXor(v, m);
    }
    if l.lane == 0u {
        wg_part[l.sg] = v;
    }
    workgroupBarrier();
    var t = E(0);
    for (var s = 0u; s < l.count; s++) {
        t = t + wg_part[s];
    }
    workgroupBarrier();
    return t;
}

fn wg_exclusive(x: E, l: Lane) -> E {
    var v = x;
    for (var d = 1u; d < l.size; d <<= 1u) {
        let y = subgroupShuffleUp(v, d);
        if l.lane >= d {
            v = y + v;
        }
    }
    if l.lane == l.size - 1u {
        wg_part[l.sg] = v;
    }
    let before = subgroupShuffleUp(v, 1u);
    workgroupBarrier();
    var pre = E(0);
    for (var s = 0u; s < l.sg; s++) {
        pre = pre + wg_part[s];
    }
    workgroupBarrier();
    if l.lane == 0u {
        return pre;
    }
    return pre + before;
}
