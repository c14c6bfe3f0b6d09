// Workgroup reduction with subgroup shuffles: a butterfly within each subgroup (shuffle-xor, so the
// order is fixed by the subgroup size and results repeat bit for bit), then rounds of the same over
// the per-subgroup partials until one is left. Needs the SUBGROUP feature (naga 30 takes subgroup
// builtins as they are and refuses `enable subgroups;` as unimplemented), WG a multiple of the
// subgroup size (both powers of two), and Acc with its functions.

struct Lane {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
    @builtin(subgroup_id) sg: u32,
    @builtin(num_subgroups) count: u32,
}

var<workgroup> wg_acc: array<vec4<u32>, WG>;

fn sg_reduce(a: Acc, size: u32) -> Acc {
    var x = a;
    for (var m = 1u; m < size; m <<= 1u) {
        x = acc_combine(x, acc_unpack(subgroupShuffleXor(acc_pack(x), m)));
    }
    return x;
}

fn wg_reduce(a: Acc, l: Lane) -> Acc {
    let s = sg_reduce(a, l.size);
    if l.lane == 0u {
        wg_acc[l.sg] = acc_pack(s);
    }
    var n = l.count;
    loop {
        workgroupBarrier();
        if n <= 1u {
            break;
        }
        var x = acc_identity();
        if l.size == 1u {
            // Subgroups of one combine nothing: each invocation takes a pair of partials, so
            // that n still halves (and the loop ends) on an adapter that runs them.
            if 2u * l.lid < n {
                x = acc_unpack(wg_acc[2u * l.lid]);
                if 2u * l.lid + 1u < n {
                    x = acc_combine(x, acc_unpack(wg_acc[2u * l.lid + 1u]));
                }
            }
        } else if l.lid < n {
            x = acc_unpack(wg_acc[l.lid]);
        }
        workgroupBarrier();
        x = sg_reduce(x, l.size);
        let fan = max(l.size, 2u);
        if l.lane == 0u && l.sg * fan < n {
            wg_acc[l.sg] = acc_pack(x);
        }
        n = (n + fan - 1u) / fan;
    }
    return acc_unpack(wg_acc[0]);
}
