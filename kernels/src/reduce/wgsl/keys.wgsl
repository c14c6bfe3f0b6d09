// Order-preserving u32 keys, so that min and max of every element type are unsigned integer min
// and max: exact, associative, and indifferent to how the compiler treats NaN. f32 keys follow
// IEEE 754 totalOrder (Rust's f32::total_cmp): -NaN < -inf < ... < -0 < +0 < ... < +inf < +NaN.
// Uses the overrides of reduce.wgsl: ELEM (0 f32, 1 i32, 2 u32).

fn key_of(bits: u32) -> u32 {
    if ELEM == 0u {
        return select(bits | 0x80000000u, ~bits, (bits >> 31u) == 1u);
    }
    if ELEM == 1u {
        return bits ^ 0x80000000u;
    }
    return bits;
}

fn bits_of(key: u32) -> u32 {
    if ELEM == 0u {
        return select(~key, key & 0x7fffffffu, (key >> 31u) == 1u);
    }
    if ELEM == 1u {
        return key ^ 0x80000000u;
    }
    return key;
}
