// The band: every row of every triangle's grown box (found by a binary search of the scanned
// row counts), each voxel of the row measured against the triangle. Pass 0 keeps the smallest
// distance within the band per voxel; pass 1 (IDS) the lowest triangle id at that distance.
// A fixed grid of invocations strides over the rows, whose number only the GPU knows.
#include "distmap/sdf/common.wgsl"

@group(0) @binding(0) var<uniform> p: SdfParams;
@group(0) @binding(1) var<storage, read> corners: array<f32>;
// Inclusive scan of the rows per triangle.
@group(0) @binding(2) var<storage, read> ends: array<u32>;
@group(0) @binding(3) var<storage, read_write> dist: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> ids: array<atomic<u32>>;

override WG: u32 = 256;

fn corner(t: u32, k: u32) -> vec3<f32> {
    let i = 9u * t + 3u * k;
    return vec3<f32>(corners[i], corners[i + 1u], corners[i + 2u]);
}
override IDS: bool = false;

@compute @workgroup_size(WG)
fn splat(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let total = ends[p.tris - 1u];
    let stride = nwg.x * WG;
    for (var w = gid.x; w < total; w += stride) {
        // The first triangle whose rows end after w.
        var lo = 0u;
        var hi = p.tris - 1u;
        while lo < hi {
            let mid = (lo + hi) / 2u;
            if ends[mid] > w {
                hi = mid;
            } else {
                lo = mid + 1u;
            }
        }
        let t = lo;
        var row = w;
        if t > 0u {
            row = w - ends[t - 1u];
        }
        let a = corner(t, 0u);
        let b = corner(t, 1u);
        let c = corner(t, 2u);
        let r = sdf_range(p, a, b, c);
        let ny = u32(r.last.y - r.first.y + 1);
        let y = u32(r.first.y) + row % ny;
        let z = u32(r.first.z) + row / ny;
        for (var x = u32(r.first.x); x <= u32(r.last.x); x++) {
            let q = sdf_centre(p, vec3<u32>(x, y, z));
            let d = length(q - sdf_closest(q, a, b, c).xyz);
            if d <= p.band {
                let v = x + p.nx * (y + p.ny * z);
                let code = ~bitcast<u32>(d);
                if IDS {
                    if atomicLoad(&dist[v]) == code {
                        atomicMax(&ids[v], ~t);
                    }
                } else {
                    atomicMax(&dist[v], code);
                }
            }
        }
    }
}
