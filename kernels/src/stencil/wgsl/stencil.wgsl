// One step of a 5-point stencil on a W x H grid (row-major, x fastest):
//   out = center * u + neighbor * ((west + east) + (north + south))
// Heat diffusion is center = 1 - 4 alpha, neighbor = alpha; Jacobi relaxation of Laplace's
// equation is center = 0, neighbor = 1/4. Neighbours past the edge come from BOUNDARY
// (stencil/common.wgsl). Plain global loads: four of the five come from cache lines neighbouring
// invocations just read.
#include "kernels/stencil/common.wgsl"

@group(0) @binding(0) var<storage, read> src: array<f32>;
@group(0) @binding(1) var<storage, read_write> dst: array<f32>;

fn at(x: i32, y: i32) -> f32 {
    let w = i32(p.w);
    let h = i32(p.h);
    if fixed_at(x, w) || fixed_at(y, h) {
        return p.fixed;
    }
    return src[u32(edge(y, h)) * p.w + u32(edge(x, w))];
}

@compute @workgroup_size(WGX, WGY)
fn step(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= p.w || gid.y >= p.h {
        return;
    }
    let x = i32(gid.x);
    let y = i32(gid.y);
    let i = gid.y * p.w + gid.x;
    let s = (at(x - 1, y) + at(x + 1, y)) + (at(x, y - 1) + at(x, y + 1));
    dst[i] = p.center * src[i] + p.neighbor * s;
}
