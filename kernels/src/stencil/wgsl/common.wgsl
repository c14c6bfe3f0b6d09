// What both stencil kernels share: the parameters, the overrides, and where a neighbour past
// the edge comes from. BOUNDARY: 0 clamp (the edge cell again: zero flux), 1 wrap (periodic),
// 2 fixed (the value p.fixed).

struct Params {
    w: u32,
    h: u32,
    center: f32,
    neighbor: f32,
    fixed: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(2) var<uniform> p: Params;

override WGX: u32 = 32;
override WGY: u32 = 8;
override BOUNDARY: u32 = 0;

// Coordinate v of an axis of n cells, clamped or wrapped onto it (fixed boundaries: unchanged).
fn edge(v: i32, n: i32) -> i32 {
    if BOUNDARY == 0u {
        return clamp(v, 0, n - 1);
    }
    if BOUNDARY == 1u {
        return select(select(v, v - n, v >= n), v + n, v < 0);
    }
    return v;
}

// Whether v is past the edge of a fixed boundary, where the value is p.fixed.
fn fixed_at(v: i32, n: i32) -> bool {
    return BOUNDARY == 2u && (v < 0 || v >= n);
}
