// One step of a 3x3 box blur of a w x h image (edges clamped), from src into dst.
struct Args { w: u32, h: u32 }
@group(0) @binding(0) var<storage, read> src: array<f32>;
@group(0) @binding(1) var<storage, read_write> dst: array<f32>;
@group(0) @binding(2) var<uniform> args: Args;

@compute @workgroup_size(16, 16)
fn blur(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= args.w || id.y >= args.h { return; }
    var sum = 0.0;
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let x = u32(clamp(i32(id.x) + dx, 0, i32(args.w) - 1));
            let y = u32(clamp(i32(id.y) + dy, 0, i32(args.h) - 1));
            sum += src[y * args.w + x];
        }
    }
    dst[id.y * args.w + id.x] = sum / 9.0;
}
