// One jump-flooding pass of step P.step: each element keeps the nearest of its own seed and its
// 3^d neighbours' seeds at offsets of -step, 0, +step per axis (one-element axes take only 0),
// the first of the nearest in tap order (z, then y, then x offsets, each from -step to +step).
// The including source defines FROM_MASK (the first pass reads seeds from the mask) and RX, RY,
// RZ besides FLOAT, WRAP, BY and BZ. A neighbour holding the seed
// already kept costs one compare: in the later passes most of them do. Taps outside the grid are
// skipped, loads included: a branch-free variant that loaded every tap measured slower, most of
// all in 3D, where large steps leave most taps outside.

@group(0) @binding(5) var<storage, read> in_feat: array<u32>;

@compute @workgroup_size(64, 4, 1)
fn jfa_pass(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x = gid.x;
    let y = gid.y;
    let z = gid.z;
    if (x >= P.w || y >= P.h || z >= P.d) {
        return;
    }
    let q = (z * P.h + y) * P.w + x;
    var best = NONE;
    var bestv = 0u;
    // RX, RY, RZ (header constants, 0 for one-element axes) fix the trip counts, so the taps
    // unroll and their loads can be in flight together.
    for (var oz = -RZ; oz <= RZ; oz++) {
        let nz = tap(z, oz, P.d, P.kz, wraps(2u));
        if (nz < 0) {
            continue;
        }
        for (var oy = -RY; oy <= RY; oy++) {
            let ny = tap(y, oy, P.h, P.ky, wraps(1u));
            if (ny < 0) {
                continue;
            }
            let row = (u32(nz) * P.h + u32(ny)) * P.w;
            for (var ox = -RX; ox <= RX; ox++) {
                let nx = tap(x, ox, P.w, P.kx, wraps(0u));
                if (nx < 0) {
                    continue;
                }
                let nq = row + u32(nx);
                var f = NONE;
                if (FROM_MASK) {
                    if (is_seed(nq)) {
                        f = code_of(u32(nx), u32(ny), u32(nz));
                    }
                } else {
                    f = in_feat[nq];
                }
                if (f == NONE || f == best) {
                    continue;
                }
                let v = dist2_code(x, y, z, f);
                if (best == NONE || v < bestv) {
                    best = f;
                    bestv = v;
                }
            }
        }
    }
    emit(q, x, y, z, best);
}
