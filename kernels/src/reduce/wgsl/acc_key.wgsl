// min or max over order-preserving keys.
// Uses the overrides of reduce.wgsl: ELEM, MAXIMUM.
#include "kernels/reduce/keys.wgsl"

struct Acc { k: u32 }

fn acc_identity() -> Acc {
    return Acc(select(0xffffffffu, 0u, MAXIMUM));
}

fn acc_combine(a: Acc, b: Acc) -> Acc {
    if MAXIMUM {
        return Acc(max(a.k, b.k));
    }
    return Acc(min(a.k, b.k));
}

fn acc_push(a: Acc, bits: u32, index: u32) -> Acc {
    return acc_combine(a, Acc(key_of(bits)));
}

fn acc_settle(a: Acc) -> Acc {
    return a;
}

fn acc_pack(a: Acc) -> vec4<u32> {
    return vec4<u32>(a.k, 0u, 0u, 0u);
}

fn acc_unpack(v: vec4<u32>) -> Acc {
    return Acc(v.x);
}

fn acc_value(a: Acc, count: u32) -> u32 {
    return bits_of(a.k);
}

fn acc_index(a: Acc) -> u32 {
    return 0u;
}
