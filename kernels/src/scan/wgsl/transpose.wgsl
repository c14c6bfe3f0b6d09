// Batched transposes, for scans along an axis other than the last: src holds `batch` matrices of
// rows x cols elements one after the other (C order), dst gets each one transposed (cols x
// rows). A workgroup moves a 16 x 16 tile through workgroup memory, so that its reads and its
// writes both run along rows (coalesced). The spec includes an elem_* file (the element type E)
// before this one.
#include "gpgpu/index.wgsl"

struct Dims {
    rows: u32,
    cols: u32,
    // Tiles along the rows and along the columns of one matrix.
    tiles_r: u32,
    tiles_c: u32,
    // Workgroups that do work: batch * tiles_r * tiles_c (a folded grid may have a few more).
    groups: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(0) var<storage, read> src: array<E>;
@group(0) @binding(1) var<storage, read_write> dst: array<E>;
@group(0) @binding(2) var<uniform> d: Dims;

const SIDE: u32 = 16u;
// Padded by a column, so that reading a tile's column hits distinct banks.
var<workgroup> block: array<E, 272>;

@compute @workgroup_size(16, 16)
fn transpose(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let g = gpgpu_group_index(wid, nwg);
    if g >= d.groups {
        return;
    }
    let per = d.tiles_r * d.tiles_c;
    let matrix = (g / per) * d.rows * d.cols;
    let tr = (g % per) / d.tiles_c;
    let tc = (g % per) % d.tiles_c;
    let r = tr * SIDE + lid.y;
    let c = tc * SIDE + lid.x;
    if r < d.rows && c < d.cols {
        block[lid.y * (SIDE + 1u) + lid.x] = src[matrix + r * d.cols + c];
    }
    workgroupBarrier();
    // Element (r2, c2) of the tile, written to (c2, r2) of the transpose: consecutive
    // invocations write consecutive elements of its rows.
    let c2 = tc * SIDE + lid.y;
    let r2 = tr * SIDE + lid.x;
    if r2 < d.rows && c2 < d.cols {
        dst[matrix + c2 * d.rows + r2] = block[lid.x * (SIDE + 1u) + lid.y];
    }
}
