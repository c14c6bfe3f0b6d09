// Exact integer sum (or sum of squares) in 96 bits, two's complement, as three u32 words: enough
// for 2^32 squares of 32-bit integers. Integer addition is associative, so the tree's shape does
// not matter.
// Uses the overrides of reduce.wgsl: ELEM (1 i32, 2 u32), SQUARE, MEAN.

struct Acc { w: vec3<u32> }

// Only sums of i32 can be negative.
override SIGNED: bool = ELEM == 1u && !SQUARE;

fn add96(a: vec3<u32>, b: vec3<u32>) -> vec3<u32> {
    let x = a.x + b.x;
    let cx = select(0u, 1u, x < a.x);
    let y0 = a.y + b.y;
    let cy0 = select(0u, 1u, y0 < a.y);
    let y = y0 + cx;
    let cy1 = select(0u, 1u, y < y0);
    return vec3<u32>(x, y, a.z + b.z + cy0 + cy1);
}

// The full 64-bit product of two u32s, as (lo, hi), from 16-bit halves.
fn mul_wide(a: u32, b: u32) -> vec2<u32> {
    let al = a & 0xffffu;
    let ah = a >> 16u;
    let bl = b & 0xffffu;
    let bh = b >> 16u;
    let ll = al * bl;
    let lh = al * bh;
    let hl = ah * bl;
    let hh = ah * bh;
    let mid = (ll >> 16u) + (lh & 0xffffu) + (hl & 0xffffu);
    let lo = (ll & 0xffffu) | (mid << 16u);
    let hi = hh + (lh >> 16u) + (hl >> 16u) + (mid >> 16u);
    return vec2<u32>(lo, hi);
}

fn acc_identity() -> Acc {
    return Acc(vec3<u32>(0u));
}

fn acc_push(a: Acc, bits: u32, index: u32) -> Acc {
    let negative = ELEM == 1u && (bits >> 31u) == 1u;
    if SQUARE {
        // |x| fits a u32 even for i32::MIN.
        let m = select(bits, 0u - bits, negative);
        let p = mul_wide(m, m);
        return Acc(add96(a.w, vec3<u32>(p.x, p.y, 0u)));
    }
    let ext = select(0u, 0xffffffffu, negative);
    return Acc(add96(a.w, vec3<u32>(bits, ext, ext)));
}

fn acc_combine(a: Acc, b: Acc) -> Acc {
    return Acc(add96(a.w, b.w));
}

fn acc_settle(a: Acc) -> Acc {
    return a;
}

fn acc_pack(a: Acc) -> vec4<u32> {
    return vec4<u32>(a.w, 0u);
}

fn acc_unpack(v: vec4<u32>) -> Acc {
    return Acc(v.xyz);
}

// The sum as the nearest-ish f32 (for kernels that consume the result on the GPU).
fn acc_value(a: Acc, count: u32) -> u32 {
    var m = a.w;
    let negative = SIGNED && (m.z >> 31u) == 1u;
    if negative {
        m = add96(~m, vec3<u32>(1u, 0u, 0u));
    }
    var v = f32(m.z) * 18446744073709551616.0 + f32(m.y) * 4294967296.0 + f32(m.x);
    if negative {
        v = -v;
    }
    if MEAN {
        v = v / f32(count);
    }
    return bitcast<u32>(v);
}

fn acc_index(a: Acc) -> u32 {
    return 0u;
}
