// Reductions over 32-bit elements in passes of per-workgroup partials.
//
// The kernel's spec includes the accumulator (Acc, acc_*) and wg_reduce with its Lane struct of
// builtins before this file, and defines ITEMS (vec4 loads per invocation per tile in the first
// pass). Elements come in as raw u32 bits; the accumulator
// knows their type. Partials are packed accumulators, one vec4<u32> each. The pass that is left
// with one workgroup writes the result record instead:
//   dst[0] = (value bits, index, element count, 0), dst[1] = packed accumulator.
#include "gpgpu/index.wgsl"

// Invocations per workgroup.
override WG: u32;
// Partials per invocation in the later passes.
override CITEMS: u32;
// The element type: 0 f32, 1 i32, 2 u32.
override ELEM: u32;
// Sums of squares, maxima (rather than minima), means.
override SQUARE: bool;
override MAXIMUM: bool;
override MEAN: bool;

struct Params {
    // First pass: elements of this chunk. Later passes: partials to read.
    n: u32,
    // First pass: whole vec4s in this chunk.
    n4: u32,
    // First pass: index of this chunk's first element in the whole input.
    base: u32,
    // Where this dispatch writes its first partial.
    out_at: u32,
    // Elements in the whole input (for the mean).
    count: u32,
    // 1: this dispatch is one workgroup and writes the result record.
    write_result: u32,
    // Workgroups that do work (a folded grid may have a few more).
    groups: u32,
    // Always 0; the compiler cannot know that (see acc_dfsum.wgsl).
    zero: u32,
}

@group(0) @binding(0) var<storage, read> src4: array<vec4<u32>>;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<vec4<u32>>;
@group(0) @binding(3) var<uniform> p: Params;

fn opaque_zero() -> u32 {
    return p.zero;
}

fn finish(a: Acc, g: u32, lid: u32) {
    if lid == 0u {
        if p.write_result != 0u {
            dst[0] = vec4<u32>(acc_value(a, p.count), acc_index(a), p.count, 0u);
            dst[1] = acc_pack(a);
        } else {
            dst[p.out_at + g] = acc_pack(a);
        }
    }
}

@compute @workgroup_size(WG)
fn first(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    // One accumulator per vec4 lane: four independent chains instead of one long one.
    var a0 = acc_identity();
    var a1 = acc_identity();
    var a2 = acc_identity();
    var a3 = acc_identity();
    // Whole tiles g, g + groups, ... (one each where there are as many groups as tiles): every
    // load of a tile issued before the arithmetic that waits on them.
    let whole = p.n4 / (WG * ITEMS);
    var t = g;
    loop {
        if t >= whole {
            break;
        }
        let start = t * (WG * ITEMS);
        var v: array<vec4<u32>, ITEMS>;
        for (var k = 0u; k < ITEMS; k++) {
            v[k] = src4[start + k * WG + l.lid];
        }
        for (var k = 0u; k < ITEMS; k++) {
            let i = p.base + (start + k * WG + l.lid) * 4u;
            a0 = acc_push(a0, v[k].x, i);
            a1 = acc_push(a1, v[k].y, i + 1u);
            a2 = acc_push(a2, v[k].z, i + 2u);
            a3 = acc_push(a3, v[k].w, i + 3u);
        }
        t += p.groups;
    }
    // The tile cut short by the end of the input falls to the group whose turn comes next.
    if t == whole {
        let start = t * (WG * ITEMS);
        for (var k = 0u; k < ITEMS; k++) {
            let j = start + k * WG + l.lid;
            if j < p.n4 {
                let v = src4[j];
                let i = p.base + j * 4u;
                a0 = acc_push(a0, v.x, i);
                a1 = acc_push(a1, v.y, i + 1u);
                a2 = acc_push(a2, v.z, i + 2u);
                a3 = acc_push(a3, v.w, i + 3u);
            }
        }
    }
    var a = acc_combine(acc_combine(a0, a1), acc_combine(a2, a3));
    // The last n % 4 elements, which no vec4 covers.
    if g == 0u && l.lid == 0u {
        for (var i = p.n4 * 4u; i < p.n; i++) {
            a = acc_push(a, src[i], p.base + i);
        }
    }
    finish(wg_reduce(acc_settle(a), l), g, l.lid);
}

@compute @workgroup_size(WG)
fn combine(l: Lane) {
    let g = gpgpu_group_index(l.wid, l.nwg);
    if g >= p.groups {
        return;
    }
    let start = g * (WG * CITEMS);
    var a = acc_identity();
    for (var k = 0u; k < CITEMS; k++) {
        let j = start + k * WG + l.lid;
        if j < p.n {
            a = acc_combine(a, acc_unpack(src4[j]));
        }
    }
    finish(wg_reduce(a, l), g, l.lid);
}
