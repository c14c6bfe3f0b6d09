// jfa.wgsl's pass with four consecutive elements along x per invocation, for grids whose width
// is a multiple of 4. A pass's cost follows the taps it handles, not the bytes it moves (run 12
// in BENCHMARKS.md), and four neighbours along x share every tap but the x offset: one vec4
// load brings a tap's four candidates, and the y and z taps are worked out once for all four.
// Steps that are multiples of 4 keep a tap's quad aligned (a tap is in the grid for the whole
// quad or for none of it); the steps 1 and 2 (SMALL) take the x taps from the quads to the left
// and right. Every element keeps the least (squared distance, code) of its candidates, so the
// result is jfa_pass's whatever order the candidates come in.
//
// The including source defines FROM_MASK, RY, RZ, SMALL (0, or the step when it is 1 or 2) and
// USE_FAR besides FLOAT, WRAP, BY and BZ.
//
// With USE_FAR the passes carry "no seed yet" as FAR, a seed outside the grid that every seed
// in it beats (see EdtPlan's jfa_kernel for the bounds), so that a candidate takes no test for
// "no seed": the pass is bound by the integer instructions its candidates issue. The run's
// last pass writes NONE for it.

@group(0) @binding(5) var<storage, read> in_feat4: array<vec4<u32>>;

const FAR_X: u32 = 60000u;
const FAR: u32 = FAR_X << (BY + BZ);
// What a pass stores for "no seed yet".
const NO_SEED: u32 = select(NONE, FAR, USE_FAR);

struct Best {
    f: u32,
    v: u32,
}

// Keeps the least (value, code) of b and candidate f. Branch-free: a pass is bound by the
// instructions it issues, and the four elements of a quad seldom agree on skipping a
// candidate, so a skip saved nothing. No seed (NONE) gets the largest value, VNONE, which never
// beats b, whose value starts at VNONE with the code NONE.
fn consider(b: Best, x: u32, y: u32, z: u32, f: u32) -> Best {
    var v = dist2_code(x, y, z, f);
    if (!USE_FAR) {
        v = select(v, VNONE, f == NONE);
    }
    let better = (v < b.v) | ((v == b.v) & (f < b.f));
    return Best(select(b.f, f, better), select(b.v, v, better));
}

// The four codes of quad qx on the row starting at element `row` (a multiple of 4).
fn quad(row: u32, qx: u32, ny: u32, nz: u32) -> vec4<u32> {
    if (FROM_MASK) {
        let m = mask[row / 4u + qx];
        let nz_seeds = (P.flags & F_SEED_NZ) != 0u;
        var c = vec4<u32>(NO_SEED);
        for (var k = 0u; k < 4u; k++) {
            if ((((m >> (8u * k)) & 0xffu) != 0u) == nz_seeds) {
                c[k] = code_of(4u * qx + k, ny, nz);
            }
        }
        return c;
    }
    return in_feat4[row / 4u + qx];
}

@compute @workgroup_size(64, 4, 1)
fn jfa_pass4(@builtin(global_invocation_id) gid: vec3<u32>) {
    let qx = gid.x;
    let y = gid.y;
    let z = gid.z;
    let nq = P.w / 4u;
    if (qx >= nq || y >= P.h || z >= P.d) {
        return;
    }
    let x = 4u * qx;
    // The quads holding the left and right x taps (the quad itself when they fall outside the
    // grid: `lok` and `rok` then drop them).
    var lq = qx;
    var rq = qx;
    var lok = true;
    var rok = true;
    if (SMALL == 0u) {
        let l = tap(x, -1, P.w, P.kx, wraps(0u));
        let r = tap(x, 1, P.w, P.kx, wraps(0u));
        lok = l >= 0;
        rok = r >= 0;
        lq = select(qx, u32(l) / 4u, lok);
        rq = select(qx, u32(r) / 4u, rok);
    } else {
        if (wraps(0u)) {
            lq = select(qx - 1u, nq - 1u, qx == 0u);
            rq = select(qx + 1u, 0u, qx + 1u == nq);
        } else {
            lok = qx > 0u;
            rok = qx + 1u < nq;
            lq = select(qx, qx - 1u, lok);
            rq = select(qx, qx + 1u, rok);
        }
    }
    var b0 = Best(NONE, VNONE);
    var b1 = Best(NONE, VNONE);
    var b2 = Best(NONE, VNONE);
    var b3 = Best(NONE, VNONE);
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
            let c = quad(row, qx, u32(ny), u32(nz));
            var l = quad(row, lq, u32(ny), u32(nz));
            var r = quad(row, rq, u32(ny), u32(nz));
            // A quad's x taps outside the grid load the quad itself (lq, rq): with steps of 4 or
            // more, element k's left or right candidate is then its own centre one again, which
            // changes no minimum. The small steps shift those candidates across elements, so
            // there the taps outside are dropped.
            if (SMALL != 0u && !lok) {
                l = vec4<u32>(NO_SEED);
            }
            if (SMALL != 0u && !rok) {
                r = vec4<u32>(NO_SEED);
            }
            // Each element's left and right candidates.
            if (SMALL == 1u) {
                l = vec4<u32>(l.w, c.x, c.y, c.z);
                r = vec4<u32>(c.y, c.z, c.w, r.x);
            } else if (SMALL == 2u) {
                l = vec4<u32>(l.z, l.w, c.x, c.y);
                r = vec4<u32>(c.z, c.w, r.x, r.y);
            }
            b0 = consider(consider(consider(b0, x, y, z, l.x), x, y, z, c.x), x, y, z, r.x);
            b1 = consider(consider(consider(b1, x + 1u, y, z, l.y), x + 1u, y, z, c.y), x + 1u, y, z, r.y);
            b2 = consider(consider(consider(b2, x + 2u, y, z, l.z), x + 2u, y, z, c.z), x + 2u, y, z, r.z);
            b3 = consider(consider(consider(b3, x + 3u, y, z, l.w), x + 3u, y, z, c.w), x + 3u, y, z, r.w);
        }
    }
    let q = (z * P.h + y) * P.w + x;
    emit(q, x, y, z, seed_out(b0.f));
    emit(q + 1u, x + 1u, y, z, seed_out(b1.f));
    emit(q + 2u, x + 2u, y, z, seed_out(b2.f));
    emit(q + 3u, x + 3u, y, z, seed_out(b3.f));
}

// What a pass writes for the seed it kept: FAR stays FAR between passes; the last pass writes
// NONE for it.
fn seed_out(f: u32) -> u32 {
    if (USE_FAR && (P.flags & F_LAST) != 0u && f == FAR) {
        return NONE;
    }
    return f;
}
