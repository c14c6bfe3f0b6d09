// Runs of equal keys (same bits): `heads` flags each run's first element; the flags' inclusive
// scan (kernels::scan) numbers the runs from 1 (ids) and counts them (totals[0]); `scatter`
// writes each run's first index and key at its number; `lengths` its length.
#include "gpgpu/index.wgsl"

struct Params {
    n: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

override WG: u32;

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> keys: array<u32>;
@group(0) @binding(2) var<storage, read_write> flags: array<u32>;
@group(0) @binding(3) var<storage, read> ids: array<u32>;
@group(0) @binding(4) var<storage, read> totals: array<u32>;
@group(0) @binding(5) var<storage, read_write> starts: array<u32>;
@group(0) @binding(6) var<storage, read_write> unique: array<u32>;
@group(0) @binding(7) var<storage, read_write> lengths: array<u32>;

struct Index {
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
}

@compute @workgroup_size(WG)
fn heads(x: Index) {
    let i = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if i < p.n {
        flags[i] = select(0u, 1u, i == 0u || keys[i] != keys[i - 1u]);
    }
}

@compute @workgroup_size(WG)
fn scatter(x: Index) {
    let i = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    if i < p.n && (i == 0u || ids[i] != ids[i - 1u]) {
        starts[ids[i] - 1u] = i;
        unique[ids[i] - 1u] = keys[i];
    }
}

@compute @workgroup_size(WG)
fn lengths_of_runs(x: Index) {
    let r = gpgpu_linear_index(x.wid, x.nwg, x.lid, WG);
    let count = totals[0];
    if r < count {
        let end = select(p.n, starts[r + 1u], r + 1u < count);
        lengths[r] = end - starts[r];
    }
}
