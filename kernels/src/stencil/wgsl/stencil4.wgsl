// The 5-point step of stencil.wgsl, four cells of a row per invocation, for widths that are a
// multiple of 4: the centre and the rows above and below come as vec4 loads and the result goes
// out as one vec4 store, as the copy kernel moves memory; west and east of the four are two
// scalar reads from lines the neighbouring invocations load anyway. The additions are the scalar
// kernel's, in its order: out = center * u + neighbor * ((west + east) + (north + south)).
#include "kernels/stencil/common.wgsl"

@group(0) @binding(0) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> dst: array<vec4<f32>>;

// Cell x of row y (y on the grid), x past either edge taken from the boundary.
fn cell(x: i32, y: u32) -> f32 {
    if fixed_at(x, i32(p.w)) {
        return p.fixed;
    }
    let i = y * p.w + u32(edge(x, i32(p.w)));
    return src[i >> 2u][i & 3u];
}

// The four cells of vec4 column c in row y, y past either edge taken from the boundary.
fn quad(c: u32, y: i32) -> vec4<f32> {
    if fixed_at(y, i32(p.h)) {
        return vec4<f32>(p.fixed);
    }
    return src[u32(edge(y, i32(p.h))) * (p.w >> 2u) + c];
}

@compute @workgroup_size(WGX, WGY)
fn step4(@builtin(global_invocation_id) gid: vec3<u32>) {
    let w4 = p.w >> 2u;
    if gid.x >= w4 || gid.y >= p.h {
        return;
    }
    let y = i32(gid.y);
    let x0 = i32(gid.x * 4u);
    let i = gid.y * w4 + gid.x;
    let u = src[i];
    let west = vec4<f32>(cell(x0 - 1, gid.y), u.x, u.y, u.z);
    let east = vec4<f32>(u.y, u.z, u.w, cell(x0 + 4, gid.y));
    let s = (west + east) + (quad(gid.x, y - 1) + quad(gid.x, y + 1));
    dst[i] = p.center * u + p.neighbor * s;
}
