// Per-pixel visibility from the G-buffer: a technique's (`mode` 0, written) or one reference
// map's hard test (`mode` 1, `weight` of it added), the maps' eye `off` from the light's centre.
#include "raster/shadow.wgsl"

struct Args {
    mode: u32,
    width: u32,
    height: u32,
    weight: f32,
    off_x: f32,
    off_y: f32,
}

@group(0) @binding(0) var<uniform> F: Frame;
@group(0) @binding(1) var shadow_map: texture_2d<u32>;
@group(0) @binding(2) var gpos: texture_2d<u32>;
@group(0) @binding(3) var gnrm: texture_2d<u32>;
@group(0) @binding(4) var<storage, read_write> vis: array<f32>;
@group(0) @binding(5) var<uniform> args: Args;

@compute @workgroup_size(8, 8)
fn visibility_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= args.width || id.y >= args.height {
        return;
    }
    let i = id.y * args.width + id.x;
    let g = bitcast<vec4<f32>>(textureLoad(gpos, vec2<i32>(id.xy), 0));
    let n = bitcast<vec4<f32>>(textureLoad(gnrm, vec2<i32>(id.xy), 0)).xyz;
    if args.mode == 0u {
        vis[i] = select(1.0, visibility(g.xyz, n, vec2<f32>(id.xy) + 0.5), g.w > 0.0);
        return;
    }
    if g.w > 0.0 {
        let r = receiver(g.xyz, n, vec2<f32>(args.off_x, args.off_y));
        vis[i] += args.weight * vis_hard(r);
    } else {
        vis[i] += args.weight;
    }
}
