// Fast f32 sum (or sum of squares): one f32 per accumulator, a plain f32 tree.
// Uses the overrides of reduce.wgsl: SQUARE, MEAN.

struct Acc { s: f32 }

fn acc_identity() -> Acc {
    return Acc(0.0);
}

fn acc_push(a: Acc, bits: u32, index: u32) -> Acc {
    let x = bitcast<f32>(bits);
    if SQUARE {
        return Acc(a.s + x * x);
    }
    return Acc(a.s + x);
}

fn acc_combine(a: Acc, b: Acc) -> Acc {
    return Acc(a.s + b.s);
}

fn acc_settle(a: Acc) -> Acc {
    return a;
}

fn acc_pack(a: Acc) -> vec4<u32> {
    return vec4<u32>(bitcast<u32>(a.s), 0u, 0u, 0u);
}

fn acc_unpack(v: vec4<u32>) -> Acc {
    return Acc(bitcast<f32>(v.x));
}

fn acc_value(a: Acc, count: u32) -> u32 {
    if MEAN {
        return bitcast<u32>(a.s / f32(count));
    }
    return bitcast<u32>(a.s);
}

fn acc_index(a: Acc) -> u32 {
    return 0u;
}
