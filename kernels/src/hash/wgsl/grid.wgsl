// Building the grid: each point's cell (`cells_of`), then (after the sort of (cell, index)
// pairs) each cell's range of sorted points (`ranges_of`, into cleared ranges) and the points in
// sorted order (`gather`).
#include "gpgpu/index.wgsl"
#include "kernels/hash/neighbors.wgsl"

override WG: u32;

@group(0) @binding(0) var<uniform> grid: HashGrid;
@group(0) @binding(1) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> keys: array<u32>;
@group(0) @binding(3) var<storage, read> order: array<u32>;
@group(0) @binding(4) var<storage, read_write> hash_ranges: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read_write> sorted: array<vec4<f32>>;

struct Index {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

@compute @workgroup_size(WG)
fn cells_of(x: Index) {
    let i = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if i < grid.n {
        keys[i] = hash_cell_of(grid, points[i].xyz);
    }
}

@compute @workgroup_size(WG)
fn ranges_of(x: Index) {
    let i = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if i < grid.n {
        let c = keys[i];
        if i == 0u || keys[i - 1u] != c {
            hash_ranges[c].x = i;
        }
        if i + 1u == grid.n || keys[i + 1u] != c {
            hash_ranges[c].y = i + 1u;
        }
    }
}

@compute @workgroup_size(WG)
fn gather(x: Index) {
    let i = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if i < grid.n {
        sorted[i] = points[order[i]];
    }
}
