// The EDT's mask from the band: a zero byte (a seed) for every voxel with a distance, one for
// the rest. Four voxels a word.
#include "gpgpu/index.wgsl"
#include "distmap/sdf/common.wgsl"

@group(0) @binding(0) var<uniform> p: SdfParams;
@group(0) @binding(1) var<storage, read> dist: array<u32>;
@group(0) @binding(2) var<storage, read_write> mask: array<u32>;

override WG: u32 = 256;

@compute @workgroup_size(WG)
fn seeds(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lindex: u32,
) {
    let j = gpgpu_linear_index(wid, nwg, lindex, WG);
    if j >= (p.voxels + 3u) / 4u {
        return;
    }
    var word = 0u;
    for (var k = 0u; k < 4u; k++) {
        let v = 4u * j + k;
        if v < p.voxels && dist[v] == SDF_NONE {
            word |= 1u << (8u * k);
        }
    }
    mask[j] = word;
}
