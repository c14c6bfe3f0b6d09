// The camera passes: the G-buffer (world position and face normal per pixel as f32 bits in
// Rgba32Uint targets, no multisampling,
// what visibility images and the reference are computed from) and the shaded image (Lambert,
// a little Blinn-Phong specular, ambient; the shadow from `visibility` or, for the reference,
// the per-pixel visibility the reference maps accumulated).
#include "raster/shadow.wgsl"

@group(0) @binding(0) var<uniform> F: Frame;
@group(0) @binding(1) var shadow_map: texture_2d<u32>;
@group(0) @binding(2) var<storage, read> ref_vis: array<f32>;

// One draw's surface.
struct Material {
    // Linear albedo of front faces; w: 1 to use the vertex normals, 0 for face normals.
    front: vec4<f32>,
    // Linear albedo of back faces; w: checker cell size (0: none).
    back: vec4<f32>,
}

@group(1) @binding(0) var<uniform> mat: Material;
// The mesh's positions (w ignored) and normals, read by vertex index: a kernel's buffer, bound
// as it is (a mesh without normals binds its positions again; `mat.front.w` says which).
@group(2) @binding(0) var<storage, read> positions: array<vec4<f32>>;
@group(2) @binding(1) var<storage, read> normals: array<vec4<f32>>;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs_scene(@builtin(vertex_index) vi: u32) -> VOut {
    let pos = positions[vi];
    let nrm = normals[vi];
    var o: VOut;
    o.clip = camera_matrix(F) * vec4<f32>(pos.xyz, 1.0);
    o.world = pos.xyz;
    o.normal = nrm.xyz;
    return o;
}

fn face_normal(world: vec3<f32>) -> vec3<f32> {
    let n = cross(dpdx(world), dpdy(world));
    let l = length(n);
    return select(vec3<f32>(0.0, 1.0, 0.0), n / l, l > 0.0);
}

struct GOut {
    @location(0) pos: vec4<u32>,
    @location(1) nrm: vec4<u32>,
}

@fragment
fn fs_gbuffer(i: VOut) -> GOut {
    var o: GOut;
    o.pos = bitcast<vec4<u32>>(vec4<f32>(i.world, 1.0));
    o.nrm = bitcast<vec4<u32>>(vec4<f32>(face_normal(i.world), 0.0));
    return o;
}

fn to_linear_checker(world: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    let cell = mat.back.w;
    if cell <= 0.0 {
        return albedo;
    }
    let c = floor(world.xz / cell);
    let odd = (i32(c.x) + i32(c.y)) & 1;
    return select(albedo, albedo * 0.8, odd == 1);
}

@fragment
fn fs_shade(i: VOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let fnrm = face_normal(i.world);
    var n = fnrm;
    if mat.front.w > 0.5 && length(i.normal) > 0.0 {
        n = normalize(i.normal);
    }
    let to_eye = normalize(F.eye.xyz - i.world);
    n = select(n, -n, dot(n, to_eye) < 0.0);
    var vis = 1.0;
    if F.counts.x == 4u {
        let px = vec2<u32>(i.clip.xy);
        vis = ref_vis[px.y * F.counts.w + px.x];
    } else {
        vis = visibility(i.world, fnrm, i.clip.xy);
    }
    let l = normalize(F.ldir.xyz);
    let albedo = to_linear_checker(i.world, select(mat.back.xyz, mat.front.xyz, front));
    let ambient = F.eye.w;
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + to_eye);
    let spec = F.ldir.w * pow(max(dot(n, h), 0.0), 48.0) * select(0.0, 1.0, diffuse > 0.0);
    let c = albedo * (ambient + (1.0 - ambient) * vis * diffuse) + vec3<f32>(spec * vis);
    return vec4<f32>(c, 1.0);
}
