// One jump-flooding pass of step P.step: each element keeps the nearest of its own seed and its
// 3^d neighbours' seeds at offsets of -step, 0, +step per axis (one-element axes take only 0),
// ties to the smaller code. The first pass reads seeds from the mask.

@group(0) @binding(5) var<storage, read> in_feat: array<u32>;

const WGJ: u32 = 256u;

// The neighbour coordinate c (at least -P.step) along an axis of n elements: wrapped, or -1
// outside. Remainders take only non-negative operands (GLSL leaves negative ones undefined).
fn nb(c: i32, n: u32, axis: u32) -> i32 {
    let ni = i32(n);
    if (wraps(axis)) {
        return (c + ni * (i32(P.step) / ni + 1)) % ni;
    }
    if (c < 0 || c >= ni) {
        return -1;
    }
    return c;
}

@compute @workgroup_size(256)
fn jfa_pass(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let q = gpgpu_linear_index(wid, nwg, li, WGJ);
    if (q >= P.w * P.h * P.d) {
        return;
    }
    let x = q % P.w;
    let y = (q / P.w) % P.h;
    let z = q / (P.w * P.h);
    let k = i32(P.step);
    let from_mask = (P.flags & F_FROM_MASK) != 0u;
    let rx = select(0, 1, P.w > 1u);
    let ry = select(0, 1, P.h > 1u);
    let rz = select(0, 1, P.d > 1u);
    var best = NONE;
    var bestv = 0u;
    for (var oz = -rz; oz <= rz; oz++) {
        let nz = nb(i32(z) + oz * k, P.d, 2u);
        if (nz < 0) {
            continue;
        }
        for (var oy = -ry; oy <= ry; oy++) {
            let ny = nb(i32(y) + oy * k, P.h, 1u);
            if (ny < 0) {
                continue;
            }
            for (var ox = -rx; ox <= rx; ox++) {
                let nx = nb(i32(x) + ox * k, P.w, 0u);
                if (nx < 0) {
                    continue;
                }
                let nq = (u32(nz) * P.h + u32(ny)) * P.w + u32(nx);
                var f = NONE;
                if (from_mask) {
                    if (is_seed(nq)) {
                        f = code_of(u32(nx), u32(ny), u32(nz));
                    }
                } else {
                    f = in_feat[nq];
                }
                if (f == NONE) {
                    continue;
                }
                let v = dist2_code(x, y, z, f);
                if (best == NONE || v < bestv || (v == bestv && f < best)) {
                    best = f;
                    bestv = v;
                }
            }
        }
    }
    emit(q, x, y, z, best);
}
