// Radix keys: the u32 image of a 32-bit key whose unsigned order is the key's order, so that a
// radix sort of the images sorts the keys. u32 keys are their own images; i32 keys flip the sign
// bit; f32 keys flip the sign bit of positives and every bit of negatives, which orders them as
// f32::total_cmp does (-NaN < -inf < ... < -0.0 < +0.0 < ... < +inf < +NaN), then rotate the
// images down by F32_ROTATE so that the NaNs with the sign bit set come after the others, as
// NumPy puts every NaN last: -inf < ... < -0.0 < +0.0 < ... < +inf < +NaN < -NaN. A descending
// sort inverts the image; a stable sort of inverted images keeps equal keys in input order.

const RADIX_U32: u32 = 0u;
const RADIX_I32: u32 = 1u;
const RADIX_F32: u32 = 2u;
// The total-order image of -inf: the negative NaNs' images lie below it.
const F32_ROTATE: u32 = 0x007fffffu;

// The image of the key with bits `k` of type `kind` in its total order (f32 as
// f32::total_cmp, negative NaNs first), without NumPy's NaN rotation.
fn total_order_of(k: u32, kind: u32) -> u32 {
    if kind == RADIX_I32 {
        return k ^ 0x80000000u;
    }
    if kind == RADIX_F32 {
        return select(k ^ 0x80000000u, ~k, (k >> 31u) == 1u);
    }
    return k;
}

// The image of the key with bits `k` of type `kind`, inverted when `desc`.
fn radix_of(k: u32, kind: u32, desc: bool) -> u32 {
    let r = total_order_of(k, kind) - select(0u, F32_ROTATE, kind == RADIX_F32);
    return select(r, ~r, desc);
}

// The key whose image is `r`: radix_inverse(radix_of(k, kind, desc), kind, desc) == k.
fn radix_inverse(r0: u32, kind: u32, desc: bool) -> u32 {
    let r = select(r0, ~r0, desc);
    if kind == RADIX_I32 {
        return r ^ 0x80000000u;
    }
    if kind == RADIX_F32 {
        let t = r + F32_ROTATE;
        return select(~t, t ^ 0x80000000u, (t >> 31u) == 1u);
    }
    return r;
}
