// One jump-flooding pass of step P.step: each element keeps the nearest of its own seed and its
// 3^d neighbours' seeds at offsets of -step, 0, +step per axis (one-element axes take only 0),
// ties to the smaller code. The including source defines FROM_MASK (the first pass reads seeds
// from the mask) and RX, RY, RZ besides FLOAT, WRAP, BY and BZ.

@group(0) @binding(5) var<storage, read> in_feat: array<u32>;

// Coordinate c + o * step (o in -1, 0, 1) along an axis of n elements, km = step % n: wrapped,
// or -1 outside. No remainder of a negative number (GLSL leaves those undefined).
fn tap(c: u32, o: i32, n: u32, km: u32, wrap: bool) -> i32 {
    if (o == 0) {
        return i32(c);
    }
    if (wrap) {
        if (o > 0) {
            let t = c + km;
            return i32(select(t, t - n, t >= n));
        }
        let t = c + n - km;
        return i32(select(t, t - n, t >= n));
    }
    let t = i32(c) + o * i32(P.step);
    return select(-1, t, t >= 0 && t < i32(n));
}

// The seed code at a tap (NONE outside the grid or without a seed). The load is unconditional
// (element 0 stands in for a tap outside), so an unrolled pass issues all its loads at once
// instead of waiting on each in turn.
fn fetch(nx: i32, ny: i32, nz: i32) -> u32 {
    let ok = nx >= 0 && ny >= 0 && nz >= 0;
    let q = select(0u, (u32(nz) * P.h + u32(ny)) * P.w + u32(nx), ok);
    if (FROM_MASK) {
        return select(NONE, code_of(u32(nx), u32(ny), u32(nz)), ok && is_seed(q));
    }
    return select(NONE, in_feat[q], ok);
}

@compute @workgroup_size(64, 4, 1)
fn jfa_pass(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x = gid.x;
    let y = gid.y;
    let z = gid.z;
    if (x >= P.w || y >= P.h || z >= P.d) {
        return;
    }
    let q = (z * P.h + y) * P.w + x;
    // No seed yet: VNONE is past every squared distance, so the first seed found wins.
    var best = NONE;
    var bestv = VNONE;
    // RX, RY, RZ (header constants, 0 for one-element axes) fix the trip counts, and the body
    // has no branches, so the taps unroll into straight-line code.
    for (var oz = -RZ; oz <= RZ; oz++) {
        let nz = tap(z, oz, P.d, P.kz, wraps(2u));
        for (var oy = -RY; oy <= RY; oy++) {
            let ny = tap(y, oy, P.h, P.ky, wraps(1u));
            for (var ox = -RX; ox <= RX; ox++) {
                let f = fetch(tap(x, ox, P.w, P.kx, wraps(0u)), ny, nz);
                let v = dist2_code(x, y, z, f);
                let take = f != NONE && f != best && (v < bestv || (v == bestv && f < best));
                best = select(best, f, take);
                bestv = select(bestv, v, take);
            }
        }
    }
    emit(q, x, y, z, best);
}
