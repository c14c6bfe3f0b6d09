// The field's values. Band voxels (FAR false): their exact distance, signed by the pseudonormal
// of their nearest triangle's closest feature. The others (FAR true): the distance to the
// triangle of their nearest band voxel (the EDT's feature), with that voxel's sign.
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
override FAR: bool = false;
override SIGNED: bool = true;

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
    let banded = dist[v] != SDF_NONE;
    if banded == FAR {
        return;
    }
    let q = sdf_centre(p, sdf_coord(p, v));
    if FAR {
        let s = feats[v];
        let t = ~ids[s];
        let cp = sdf_closest(q, corner(t, 0u), corner(t, 1u), corner(t, 2u));
        let d = length(q - cp.xyz);
        out[v] = select(d, -d, SIGNED && out[s] < 0.0);
        return;
    }
    let d = bitcast<f32>(~dist[v]);
    if !SIGNED {
        out[v] = d;
        return;
    }
    let t = ~ids[v];
    let cp = sdf_closest(q, corner(t, 0u), corner(t, 1u), corner(t, 2u));
    let n = normals[7u * t + u32(cp.w)].xyz;
    out[v] = select(d, -d, dot(q - cp.xyz, n) < 0.0);
}
