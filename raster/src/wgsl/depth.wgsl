// The shadow map pass: every triangle from one map's eye (the light's centre, moved by `map.off`
// across its axis), both faces, writing the forward depth's f32 bits to an R32Uint target.
#include "raster/types.wgsl"

@group(0) @binding(0) var<uniform> F: Frame;
@group(1) @binding(0) var<uniform> map: MapOffset;
// The mesh's positions (w ignored), read by vertex index: a kernel's buffer, bound as it is.
@group(2) @binding(0) var<storage, read> positions: array<vec4<f32>>;

struct Out {
    @builtin(position) clip: vec4<f32>,
    @location(0) depth: f32,
}

@vertex
fn vs_depth(@builtin(vertex_index) vi: u32) -> Out {
    let pos = positions[vi];
    let v = (light_matrix(F) * vec4<f32>(pos.xyz, 1.0)).xyz - vec3<f32>(map.off.xy, 0.0);
    let z = -v.z;
    let near = F.lmap.y;
    let far = F.lmap.z;
    var o: Out;
    // A perspective projection of half angle atan(lmap.x), depth 0 at near and 1 at far.
    o.clip = vec4<f32>(v.x / F.lmap.x, v.y / F.lmap.x, (z - near) * far / (far - near), z);
    o.depth = z;
    return o;
}

@fragment
fn fs_depth(i: Out) -> @location(0) vec4<u32> {
    return vec4<u32>(bitcast<u32>(i.depth), 0u, 0u, 0u);
}
