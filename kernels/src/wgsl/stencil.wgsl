// One step of a 5-point stencil on a W x H grid (row-major, x fastest):
//   out = center * u + neighbor * ((west + east) + (north + south))
// Heat diffusion is center = 1 - 4 alpha, neighbor = alpha; Jacobi relaxation of Laplace's
// equation is center = 0, neighbor = 1/4. Neighbours past the edge come from BOUNDARY:
// 0 clamp (the edge cell again: zero flux), 1 wrap (periodic), 2 fixed (the value p.fixed).
// Plain global loads: four of the five come from cache lines neighbouring invocations just read.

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

@group(0) @binding(0) var<storage, read> src: array<f32>;
@group(0) @binding(1) var<storage, read_write> dst: array<f32>;
@group(0) @binding(2) var<uniform> p: Params;

override WGX: u32 = 32;
override WGY: u32 = 8;
override BOUNDARY: u32 = 0;

fn at(x: i32, y: i32) -> f32 {
    let w = i32(p.w);
    let h = i32(p.h);
    var xx = x;
    var yy = y;
    if BOUNDARY == 0u {
        xx = clamp(x, 0, w - 1);
        yy = clamp(y, 0, h - 1);
    } else if BOUNDARY == 1u {
        xx = select(select(x, x - w, x >= w), x + w, x < 0);
        yy = select(select(y, y - h, y >= h), y + h, y < 0);
    } else if x < 0 || x >= w || y < 0 || y >= h {
        return p.fixed;
    }
    return src[u32(yy) * p.w + u32(xx)];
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
