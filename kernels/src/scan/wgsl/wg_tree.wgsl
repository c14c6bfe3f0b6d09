// Workgroup sum and exclusive scan through workgroup memory, for adapters without subgroups.
// Needs from the header: E (the element type) and WG (a power of two).

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

// Array lengths that depend on overrides are overrides of their own (see the layer's docs).
override WG2: u32 = 2u * WG;
var<workgroup> wg_scan: array<E, WG2>;

// Sum of x over the workgroup, in a fixed tree order; every invocation gets it.
fn wg_sum(x: E, l: Lane) -> E {
    wg_scan[l.lid] = x;
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        if l.lid < s {
            wg_scan[l.lid] = wg_scan[l.lid] + wg_scan[l.lid + s];
        }
        workgroupBarrier();
    }
    let r = wg_scan[0];
    workgroupBarrier();
    return r;
}

// Sum of x over the invocations before this one (Hillis-Steele, double-buffered).
fn wg_exclusive(x: E, l: Lane) -> E {
    wg_scan[l.lid] = x;
    workgroupBarrier();
    var cur = 0u;
    for (var d = 1u; d < WG; d <<= 1u) {
        var v = wg_scan[cur * WG + l.lid];
        if l.lid >= d {
            v = wg_scan[cur * WG + l.lid - d] + v;
        }
        cur = 1u - cur;
        wg_scan[cur * WG + l.lid] = v;
        workgroupBarrier();
    }
    // Shifting the inclusive scan by one, rather than subtracting x, keeps f32 results exact to
    // the additions made.
    var r = E(0);
    if l.lid > 0u {
        r = wg_scan[cur * WG + l.lid - 1u];
    }
    workgroupBarrier();
    return r;
}
