// The field's values, in one pass. Band voxels: their exact distance, signed by the
// pseudonormal of their nearest triangle's closest feature. The others: the distance to the
// triangle of their nearest band voxel (the EDT's feature), with that voxel's sign, found the
// same way from that voxel's centre.
#include "gpgpu/index.wgsl"
#include "distmap/sdf/common.wgsl"

@group(0) @binding(0) var<uniform> p: SdfParams;
@group(0) @binding(1) var<storage, read> corners: array<f32>;
// Seven unit normals a triangle, xyz and a pad each: face, corners a b c, edges ab bc ca.
@group(0) @binding(2) var<storage, read> normals: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dist: array<u32>;
@group(0) @binding(4) var<storage, read> ids: array<u32>;
@group(0) @binding(5) var<storage, read> feats: array<u32>;
@group(0) @binding(6) var<storage, read_write> out: array<f32>;

override WG: u32 = 256;

fn corner(t: u32, k: u32) -> vec3<f32> {
    let i = 9u * t + 3u * k;
    return vec3<f32>(corners[i], corners[i + 1u], corners[i + 2u]);
}
override SIGNED: bool = true;

// Whether q lies behind the pseudonormal of the feature of triangle t closest to it.
fn inside(q: vec3<f32>, t: u32) -> bool {
    let cp = sdf_closest(q, corner(t, 0u), corner(t, 1u), corner(t, 2u));
    return dot(q - cp.xyz, normals[7u * t + u32(cp.w)].xyz) < 0.0;
}

@compute @workgroup_size(WG)
fn finish(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lindex: u32,
) {
    let v = gpgpu_linear_index(wid, nwg, lindex, WG);
    if v >= p.voxels {
        return;
    }
    let q = sdf_centre(p, sdf_coord(p, v));
    let dv = dist[v];
    if dv == SDF_NONE {
        let s = feats[v];
        let t = ~ids[s];
        let cp = sdf_closest(q, corner(t, 0u), corner(t, 1u), corner(t, 2u));
        let d = length(q - cp.xyz);
        out[v] = select(d, -d, SIGNED && inside(sdf_centre(p, sdf_coord(p, s)), t));
        return;
    }
    let d = bitcast<f32>(~dv);
    out[v] = select(d, -d, SIGNED && inside(q, ~ids[v]));
}
