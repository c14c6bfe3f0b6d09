// Accurate f32 sum (or sum of squares): an unevaluated pair hi + lo of f32s (about 48 bits of
// significand). Within a thread each element goes in by TwoSum, its rounding error into lo; across
// threads and levels pairs are added with TwoSum on both halves. No FastTwoSum anywhere: it needs
// |a| >= |b|, which cancellation breaks.
// Uses the overrides of reduce.wgsl: SQUARE, MEAN.

struct Acc { hi: f32, lo: f32 }

// Shader compilers may treat f32 arithmetic as real arithmetic: Mesa's NIR (lavapipe, RADV, ANV)
// marks SPIR-V float ops inexact unless decorated NoContraction, which naga does not emit, and then
// folds (a + b) - a to b, which turns TwoSum's error term into 0; it also splits fma() into a
// rounded multiply and an add. Passing a value through `opaque` (an xor with a zero read from a
// uniform) hides where it came from, so no identity can fold the expressions that use it; it costs
// one integer op. Needs fn opaque_zero() -> u32 from the including kernel.
fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ opaque_zero());
}

// Knuth's TwoSum: s + e == a + b exactly, s = fl(a + b).
fn two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = opaque(a + b);
    let bb = opaque(s - a);
    let e = (a - (s - bb)) + (b - bb);
    return vec2<f32>(s, e);
}

// Dekker's TwoProduct of x with itself: p + e == x * x exactly (barring overflow). The halves of
// the split have 12 significant bits, so every product is exact and fusing any of them into an
// fma changes nothing.
fn two_square(x: f32) -> vec2<f32> {
    let c = opaque(4097.0 * x);
    let d = opaque(c - x);
    let h = c - d;
    let l = x - h;
    let p = x * x;
    return vec2<f32>(p, ((h * h - p) + 2.0 * h * l) + l * l);
}

// Infinity or NaN, by its bits (a compiler that treats floats as reals may fold isinf-style
// float tests away, not integer ones).
fn nonfinite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u;
}

// Once hi is infinite or NaN (an infinite or NaN input, or overflow), lo is NaN (inf - inf in
// TwoSum's error term) and means nothing: settle, combine and value then keep IEEE's sum of the
// hi parts alone, so one +inf gives +inf, not NaN. hi stays non-finite through acc_push.
fn acc_identity() -> Acc {
    return Acc(0.0, 0.0);
}

fn acc_push(a: Acc, bits: u32, index: u32) -> Acc {
    let x = bitcast<f32>(bits);
    if SQUARE {
        let q = two_square(x);
        let s = two_sum(a.hi, q.x);
        return Acc(s.x, a.lo + (s.y + q.y));
    }
    let s = two_sum(a.hi, x);
    return Acc(s.x, a.lo + s.y);
}

fn acc_settle(a: Acc) -> Acc {
    if nonfinite(a.hi) {
        return Acc(a.hi, 0.0);
    }
    let r = two_sum(a.hi, a.lo);
    return Acc(r.x, r.y);
}

fn acc_combine(a: Acc, b: Acc) -> Acc {
    if nonfinite(a.hi) || nonfinite(b.hi) {
        return Acc(opaque(a.hi) + opaque(b.hi), 0.0);
    }
    let s = two_sum(a.hi, b.hi);
    let t = two_sum(a.lo, b.lo);
    let u = two_sum(s.x, s.y + t.x);
    let r = two_sum(u.x, u.y + t.y);
    return Acc(r.x, r.y);
}

fn acc_pack(a: Acc) -> vec4<u32> {
    return vec4<u32>(bitcast<u32>(a.hi), bitcast<u32>(a.lo), 0u, 0u);
}

fn acc_unpack(v: vec4<u32>) -> Acc {
    return Acc(bitcast<f32>(v.x), bitcast<f32>(v.y));
}

fn acc_value(a: Acc, count: u32) -> u32 {
    if nonfinite(a.hi) {
        return bitcast<u32>(a.hi);
    }
    if MEAN {
        return bitcast<u32>((a.hi + a.lo) / f32(count));
    }
    return bitcast<u32>(a.hi + a.lo);
}

fn acc_index(a: Acc) -> u32 {
    return 0u;
}
