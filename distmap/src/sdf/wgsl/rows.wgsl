// Each triangle's count of voxel rows in its grown box: the work the splat passes share out.
#include "gpgpu/index.wgsl"
#include "distmap/sdf/common.wgsl"

@group(0) @binding(0) var<uniform> p: SdfParams;
@group(0) @binding(1) var<storage, read> corners: array<f32>;
@group(0) @binding(2) var<storage, read_write> rows: array<u32>;

override WG: u32 = 256;

fn corner(t: u32, k: u32) -> vec3<f32> {
    let i = 9u * t + 3u * k;
    return vec3<f32>(corners[i], corners[i + 1u], corners[i + 2u]);
}

@compute @workgroup_size(WG)
fn count_rows(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lindex: u32,
) {
    let t = gpgpu_linear_index(wid, nwg, lindex, WG);
    if t >= p.tris {
        return;
    }
    let r = sdf_range(p, corner(t, 0u), corner(t, 1u), corner(t, 2u));
    rows[t] = sdf_rows(r);
}
