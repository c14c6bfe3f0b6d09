// Workgroup reduction through workgroup memory, for adapters without subgroup operations.
// Uses the overrides of reduce.wgsl: WG (a power of two); from the accumulator: Acc and its functions.

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

var<workgroup> wg_acc: array<vec4<u32>, WG>;

// The workgroup's accumulators combined in a fixed order; every invocation gets the result.
fn wg_reduce(a: Acc, l: Lane) -> Acc {
    wg_acc[l.lid] = acc_pack(a);
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        if l.lid < s {
            wg_acc[l.lid] = acc_pack(acc_combine(acc_unpack(wg_acc[l.lid]), acc_unpack(wg_acc[l.lid + s])));
        }
        workgroupBarrier();
    }
    return acc_unpack(wg_acc[0]);
}
