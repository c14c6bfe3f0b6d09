// argmin or argmax: (key, index), ties going to the smaller index, so the result is the first
// extreme whatever order partials meet in.
// Uses the overrides of reduce.wgsl: ELEM, MAXIMUM.
#include "kernels/reduce/keys.wgsl"

struct Acc { k: u32, i: u32 }

fn acc_identity() -> Acc {
    return Acc(select(0xffffffffu, 0u, MAXIMUM), 0xffffffffu);
}

fn acc_combine(a: Acc, b: Acc) -> Acc {
    var better: bool;
    if MAXIMUM {
        better = b.k > a.k;
    } else {
        better = b.k < a.k;
    }
    if better || (b.k == a.k && b.i < a.i) {
        return b;
    }
    return a;
}

fn acc_push(a: Acc, bits: u32, index: u32) -> Acc {
    return acc_combine(a, Acc(key_of(bits), index));
}

fn acc_settle(a: Acc) -> Acc {
    return a;
}

fn acc_pack(a: Acc) -> vec4<u32> {
    return vec4<u32>(a.k, a.i, 0u, 0u);
}

fn acc_unpack(v: vec4<u32>) -> Acc {
    return Acc(v.x, v.y);
}

fn acc_value(a: Acc, count: u32) -> u32 {
    return bits_of(a.k);
}

fn acc_index(a: Acc) -> u32 {
    return a.i;
}
