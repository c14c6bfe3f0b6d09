// Histograms with workgroup-privatised atomics: a fixed number of workgroups loop over the
// values (vec4 loads, grid stride), each counting into REPS copies of the bins in workgroup
// memory (copy lid % REPS, bin b at b * REPS + copy: neighbouring invocations that hit one bin
// hit neighbouring words), then adding its counts to the global bins once. Bins that do not fit
// SH words of workgroup memory (REPS = 0) are counted with global atomics directly.
//
// u32 values count in bin v (v < bins) or as above; f32 values in bin
// min(u32((x - lo) * scale), bins - 1) for lo <= x < hi, else below, above or NaN.
#include "gpgpu/index.wgsl"

struct Params {
    n: u32,
    // Whole vec4s of the values.
    n4: u32,
    bins: u32,
    // Copies of the bins per workgroup; 0: global atomics.
    reps: u32,
    // 0: u32 values; 1: f32 values.
    kind: u32,
    lo: f32,
    hi: f32,
    // bins / (hi - lo), rounded to f32.
    scale: f32,
    // Workgroups of the grid-stride loop.
    groups: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

override WG: u32;
// Words of workgroup memory for the copies of the bins.
override SH: u32;

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read> src4: array<vec4<u32>>;
// The bins, then below, above and NaN.
@group(0) @binding(3) var<storage, read_write> out: array<atomic<u32>>;

var<workgroup> sh: array<atomic<u32>, SH>;
var<workgroup> outside: array<atomic<u32>, 3>;

// The bin of the value with bits v, or bins + 0, 1, 2 for below, above, NaN.
fn bin_of(v: u32) -> u32 {
    if p.kind == 0u {
        return select(p.bins + 1u, v, v < p.bins);
    }
    // NaN by its bits: compilers may fold x != x to false.
    if (v & 0x7fffffffu) > 0x7f800000u {
        return p.bins + 2u;
    }
    let x = bitcast<f32>(v);
    if x < p.lo {
        return p.bins;
    }
    if x >= p.hi {
        return p.bins + 1u;
    }
    return min(u32((x - p.lo) * p.scale), p.bins - 1u);
}

fn count(v: u32, copy: u32) {
    let b = bin_of(v);
    if b >= p.bins {
        atomicAdd(&outside[b - p.bins], 1u);
    } else if p.reps == 0u {
        atomicAdd(&out[b], 1u);
    } else {
        atomicAdd(&sh[b * p.reps + copy], 1u);
    }
}

@compute @workgroup_size(WG)
fn histogram(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let words = p.bins * p.reps;
    for (var i = lid; i < words; i += WG) {
        atomicStore(&sh[i], 0u);
    }
    if lid < 3u {
        atomicStore(&outside[lid], 0u);
    }
    workgroupBarrier();
    let g = gpgpu_group_index(wid, nwg);
    let copy = lid % max(p.reps, 1u);
    if g < p.groups {
        for (var i = g * WG + lid; i < p.n4; i += p.groups * WG) {
            let v = src4[i];
            count(v.x, copy);
            count(v.y, copy);
            count(v.z, copy);
            count(v.w, copy);
        }
        // The tail past the whole vec4s.
        if g == 0u && 4u * p.n4 + lid < p.n {
            count(src[4u * p.n4 + lid], copy);
        }
    }
    workgroupBarrier();
    for (var b = lid; b < words / max(p.reps, 1u); b += WG) {
        var c = 0u;
        for (var r = 0u; r < p.reps; r++) {
            c += atomicLoad(&sh[b * p.reps + r]);
        }
        if c != 0u {
            atomicAdd(&out[b], c);
        }
    }
    if lid < 3u {
        let c = atomicLoad(&outside[lid]);
        if c != 0u {
            atomicAdd(&out[p.bins + lid], c);
        }
    }
}
