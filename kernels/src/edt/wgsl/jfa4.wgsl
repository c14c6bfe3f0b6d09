// jfa.wgsl's pass with four consecutive elements along x per quad, for grids whose width is a
// multiple of 4. Four neighbours along x share every tap but the x offset: one vec4 load brings
// a tap's four candidates, and the y and z taps are worked out once for all four. Steps that
// are multiples of 4 keep a tap's quad aligned (a tap is in the grid for the whole quad or for
// none of it); the steps 1 and 2 (SMALL) take the x taps from the quads to the left and right.
// Candidates come in jfa.wgsl's order (z, then y, then x offsets) and an element keeps the
// first of its nearest, as jfa.wgsl does.
//
// Overrides: FROM_MASK, RX, RY, RZ, SMALL (0, or the step when it is 1 or 2), USE_FAR and the
// workgroup's shape WGX x WGY (quads by rows), besides common.wgsl's.
//
// With USE_FAR the passes carry "no seed yet" as FAR, a seed outside the grid that every seed
// in it beats (see Edt::jfa_kernel for the bounds), so that a candidate takes no test for
// "no seed". The run's last pass writes NONE for it.
//
// A large pass is bound by the instructions it issues, not by memory: with every tap read from
// L1 it takes little less than with taps from memory, and well more than a plain copy of its
// input (BENCHMARKS.md has the H100 figures). So the code below saves instructions; loading
// every tap up front (rows outside the grid taken from the element's own, so no branch parts
// the loads) and two quads an invocation, which save branches or loads instead, were slower.

@group(0) @binding(5) var<storage, read> in_feat4: array<vec4<u32>>;
// Vector views of bindings 3 and 4 (the same buffers): a quad's results in one store each.
@group(0) @binding(6) var<storage, read_write> out_feat4: array<vec4<u32>>;
@group(0) @binding(7) var<storage, read_write> dist4: array<vec4<f32>>;

override FROM_MASK: bool;
override RX: i32;
override RY: i32;
override RZ: i32;
override SMALL: u32;
override USE_FAR: bool;
override WGX: u32;
override WGY: u32;

const FAR_X: u32 = 60000u;
override FAR: u32 = FAR_X << (BY + BZ);
// What a pass stores for "no seed yet".
override NO_SEED: u32 = select(NONE, FAR, USE_FAR);

// A quad's best codes so far and their values (u32 bits in both metrics).
struct Best4 {
    f: vec4<u32>,
    v: vec4<u32>,
}

// A tap quad's four candidates (element k's in f[k]) and, in the first pass, which are seeds.
struct Cands {
    f: vec4<u32>,
    seed: vec4<bool>,
}

// The quad at x takes the candidates c where they are nearer. Branch-free: a pass is bound by
// the instructions it issues, and the four elements of a quad seldom agree on skipping a
// candidate, so a skip saved nothing. No seed (NONE) gets the largest value, VNONE, which never
// beats a value: a quad starts at VNONE. The first pass knows every candidate's value without
// decoding it: the tap's offset, `tap_v`, for a seed and VNONE for none.
fn consider4(b: Best4, c: Cands, tap_v: u32, x: u32, y: u32, z: u32) -> Best4 {
    var v: vec4<u32>;
    if (FROM_MASK) {
        v = select(vec4<u32>(VNONE), vec4<u32>(tap_v), c.seed);
    } else {
        if (!FLOAT && WRAP == 0u) {
            // dist2's integer metric on the four candidates at once, the seed's coordinate
            // first (see dist2), which saves an instruction a candidate.
            let ex = (c.f >> vec4<u32>(BY + BZ)) - vec4<u32>(x, x + 1u, x + 2u, x + 3u);
            let ey = ((c.f >> vec4<u32>(BZ)) & vec4<u32>((1u << BY) - 1u)) - vec4<u32>(y);
            let ez = (c.f & vec4<u32>((1u << BZ) - 1u)) - vec4<u32>(z);
            v = ex * ex + ey * ey + ez * ez;
        } else {
            // NONE decodes to coordinates far outside the grid, whose table entries (unequal
            // spacings) do not exist: decode a seed of 0 in its place, whose value the select
            // below drops.
            let f = select(c.f, vec4<u32>(0u), c.f == vec4<u32>(NONE));
            v = vec4<u32>(
                dist2_code(x, y, z, f.x),
                dist2_code(x + 1u, y, z, f.y),
                dist2_code(x + 2u, y, z, f.z),
                dist2_code(x + 3u, y, z, f.w),
            );
        }
        if (!USE_FAR) {
            v = select(v, vec4<u32>(VNONE), c.f == vec4<u32>(NONE));
        }
    }
    let better = v < b.v;
    return Best4(select(b.f, c.f, better), select(b.v, v, better));
}

// The seeds among the mask bytes of quad qx on the row starting at element `row`: bit 7 of byte
// k for element k. Bit 7 of (b & 0x7f) + 0x7f, or of b, is set where b is nonzero, and no carry
// crosses a byte.
fn seed_word(row: u32, qx: u32) -> u32 {
    let m = mask[row / 4u + qx];
    let nonzero = (((m & 0x7f7f7f7fu) + 0x7f7f7f7fu) | m) & 0x80808080u;
    return nonzero ^ select(0x80808080u, 0u, (P.flags & F_SEED_NZ) != 0u);
}

fn seed_flags(w: u32) -> vec4<bool> {
    return (vec4<u32>(w) & vec4<u32>(0x80u, 0x8000u, 0x800000u, 0x80000000u)) != vec4<u32>(0u);
}

// The candidates of quad qx on the row starting at element `row` (a multiple of 4).
fn quad(row: u32, qx: u32, ny: u32, nz: u32) -> Cands {
    if (FROM_MASK) {
        let seed = seed_flags(seed_word(row, qx));
        let f = vec4<u32>(code_of(4u * qx, ny, nz)) + (vec4<u32>(0u, 1u, 2u, 3u) << vec4<u32>(BY + BZ));
        return Cands(f, seed);
    }
    return Cands(in_feat4[row / 4u + qx], vec4<bool>(true));
}

// No candidates: taps outside the grid.
fn no_cands() -> Cands {
    return Cands(vec4<u32>(NO_SEED), vec4<bool>(false));
}

// The quads holding quad qx's left and right x taps, and whether they are in the grid (the quad
// itself where they are not).
struct XTaps {
    lq: u32,
    rq: u32,
    lok: bool,
    rok: bool,
}

fn x_taps(qx: u32, nq: u32) -> XTaps {
    let x = 4u * qx;
    if (SMALL == 0u) {
        let l = tap(x, -1, P.w, P.kx, wraps(0u));
        let r = tap(x, 1, P.w, P.kx, wraps(0u));
        return XTaps(select(qx, u32(l) / 4u, l >= 0), select(qx, u32(r) / 4u, r >= 0), l >= 0, r >= 0);
    }
    if (wraps(0u)) {
        return XTaps(select(qx - 1u, nq - 1u, qx == 0u), select(qx + 1u, 0u, qx + 1u == nq), true, true);
    }
    let lok = qx > 0u;
    let rok = qx + 1u < nq;
    return XTaps(select(qx, qx - 1u, lok), select(qx, qx + 1u, rok), lok, rok);
}

// The value of a seed at the tap offsets (ox, oy, oz) times the step, for the first pass: the
// same for every element (wrapped offsets included), so it needs no decoding.
fn tap_value(ox: i32, oy: i32, oz: i32) -> u32 {
    return dist2(0u, 0u, 0u, select(0u, P.kx, ox != 0), select(0u, P.ky, oy != 0), select(0u, P.kz, oz != 0));
}

// Quad qx's candidates on the tap row starting at element `row` (row ny of plane nz, offsets
// oy and oz).
fn row_candidates(b: Best4, row: u32, qx: u32, t: XTaps, ny: u32, nz: u32, oy: i32, oz: i32, y: u32, z: u32) -> Best4 {
    let x = 4u * qx;
    let c = quad(row, qx, ny, nz);
    var l: Cands;
    var r: Cands;
    if (SMALL == 0u) {
        // Aligned taps: a quad's left or right tap is in the grid for all four elements or for
        // none. One outside loads the quad itself, whose candidates then come again right before
        // or after themselves, with the same value or (first pass) a larger one, which changes
        // no first-of-the-nearest. Branching around them instead would keep the loads from
        // being in flight together, which measured slower.
        l = quad(row, t.lq, ny, nz);
        r = quad(row, t.rq, ny, nz);
    } else {
        // The small steps take each element's left and right candidates across quads; those
        // outside the grid are dropped.
        l = no_cands();
        r = no_cands();
        if (t.lok) {
            l = quad(row, t.lq, ny, nz);
        }
        if (t.rok) {
            r = quad(row, t.rq, ny, nz);
        }
        if (SMALL == 1u) {
            l = Cands(vec4<u32>(l.f.w, c.f.xyz), vec4<bool>(l.seed.w, c.seed.xyz));
            r = Cands(vec4<u32>(c.f.yzw, r.f.x), vec4<bool>(c.seed.yzw, r.seed.x));
        } else {
            l = Cands(vec4<u32>(l.f.zw, c.f.xy), vec4<bool>(l.seed.zw, c.seed.xy));
            r = Cands(vec4<u32>(c.f.zw, r.f.xy), vec4<bool>(c.seed.zw, r.seed.xy));
        }
    }
    let lv = consider4(b, l, tap_value(-1, oy, oz), x, y, z);
    return consider4(consider4(lv, c, tap_value(0, oy, oz), x, y, z), r, tap_value(1, oy, oz), x, y, z);
}

// Block i of the dispatch in the order of residue classes of stride r (0: the natural order)
// with 2^s blocks a class: blocks i = 0, 1, 2, ... visit r0, r0 + r, r0 + 2r, ... of residue
// r0 = i >> s before the next residue, so the rows a pass reads at +-step come in consecutively
// and each is fetched from memory about once, not three times (large steps otherwise revisit a
// row only after the L2 cache has let it go). Past the grid for the tail of a class.
fn reorder(i: u32, r: u32, s: u32) -> u32 {
    if (r == 0u) {
        return i;
    }
    return (i & ((1u << s) - 1u)) * r + (i >> s);
}

// The first pass of a 2D grid with integer distances and no wrap: a seed at tap offset o is
// step^2 |o|^2 away, so an element's first of the nearest is the first seed in the order of
// |o|^2, then of the taps. Going through the taps the other way round, each seed found replaces
// the one before: a test and a select a candidate, no distance.
override PRIORITY: bool = FROM_MASK && !FLOAT && WRAP == 0u && RZ == 0;

// A tap row's seed words as the quad's elements see them: bit 8k + 7 of word ox + 1 is element
// k's candidate at x offset ox (an x tap outside the grid: none for the small steps, the quad
// itself for the others, as in row_candidates).
fn row_words(row: u32, qx: u32, t: XTaps) -> vec3<u32> {
    let c = seed_word(row, qx);
    var l = seed_word(row, t.lq);
    var r = seed_word(row, t.rq);
    if (SMALL != 0u) {
        l = select(0u, l, t.lok);
        r = select(0u, r, t.rok);
    }
    if (SMALL == 1u) {
        l = (c << 8u) | (l >> 24u);
        r = (c >> 8u) | (r << 24u);
    } else if (SMALL == 2u) {
        l = (c << 16u) | (l >> 16u);
        r = (c >> 16u) | (r << 16u);
    }
    return vec3<u32>(l, c, r);
}

// f, where w holds a seed for an element, becomes that seed's code.
fn pick(f: vec4<u32>, w: u32, code: vec4<u32>) -> vec4<u32> {
    return select(f, code, seed_flags(w));
}

fn first_pass(qx: u32, y: u32, t: XTaps) -> vec4<u32> {
    var wm = vec3<u32>(0u);
    var wp = vec3<u32>(0u);
    var ym = y;
    var yp = y;
    if (RY != 0) {
        let m = tap(y, -1, P.h, P.ky, false);
        let p = tap(y, 1, P.h, P.ky, false);
        if (m >= 0) {
            wm = row_words(u32(m) * P.w, qx, t);
            ym = u32(m);
        }
        if (p >= 0) {
            wp = row_words(u32(p) * P.w, qx, t);
            yp = u32(p);
        }
    }
    let wo = row_words(y * P.w, qx, t);
    // Codes: the elements' own x, the tap's x offset and its row.
    let x = 4u * qx;
    let base = (vec4<u32>(x) + vec4<u32>(0u, 1u, 2u, 3u)) << vec4<u32>(BY + BZ);
    // A small step's left and right candidates lie step away whether or not the quad's
    // neighbours are in the grid (those outside have no seeds); a large step's x tap outside
    // the grid is the element itself.
    let dl = select(0u, 0u - P.step, t.lok || SMALL != 0u) << (BY + BZ);
    let dr = select(0u, P.step, t.rok || SMALL != 0u) << (BY + BZ);
    let rm = vec4<u32>(ym << BZ);
    let ro = vec4<u32>(y << BZ);
    let rp = vec4<u32>(yp << BZ);
    var f = vec4<u32>(NO_SEED);
    // |o|^2 = 2, last tap first.
    f = pick(f, wp.z, base + rp + vec4<u32>(dr));
    f = pick(f, wp.x, base + rp + vec4<u32>(dl));
    f = pick(f, wm.z, base + rm + vec4<u32>(dr));
    f = pick(f, wm.x, base + rm + vec4<u32>(dl));
    // |o|^2 = 1.
    f = pick(f, wp.y, base + rp);
    f = pick(f, wo.z, base + ro + vec4<u32>(dr));
    f = pick(f, wo.x, base + ro + vec4<u32>(dl));
    f = pick(f, wm.y, base + rm);
    // The element itself.
    return pick(f, wo.y, base + ro);
}

@compute @workgroup_size(WGX, WGY, 1)
fn jfa_pass4(
    @builtin(workgroup_id) id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
) {
    // A backward pass (natural order only) takes the workgroups last to first, starting on the
    // rows the pass before wrote last, still in L2.
    let wid = select(id, groups - vec3<u32>(1u) - id, (P.flags & F_BACK) != 0u);
    let nq = P.w / 4u;
    let qx = wid.x * WGX + lid.x;
    let y = reorder(wid.y, P.ry, P.jy) * WGY + lid.y;
    let z = reorder(wid.z, P.rz, P.jz);
    if (qx >= nq || y >= P.h || z >= P.d) {
        return;
    }
    let q = (z * P.h + y) * P.w + 4u * qx;
    let t = x_taps(qx, nq);
    if (PRIORITY) {
        emit4(q, 4u * qx, y, z, seed_out(first_pass(qx, y, t)));
        return;
    }
    var b = Best4(vec4<u32>(NO_SEED), vec4<u32>(VNONE));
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
            b = row_candidates(b, row, qx, t, u32(ny), u32(nz), oy, oz, y, z);
        }
    }
    emit4(q, 4u * qx, y, z, seed_out(b.f));
}

// What a pass writes for the seeds it kept: FAR stays FAR between passes; the last pass writes
// NONE for it.
fn seed_out(f: vec4<u32>) -> vec4<u32> {
    if (USE_FAR && (P.flags & F_LAST) != 0u) {
        return select(f, vec4<u32>(NONE), f == vec4<u32>(FAR));
    }
    return f;
}

// emit() for the quad at element q: one vector store per output. The negated run of a signed
// transform leaves its seeds' results alone, so it stores element by element.
fn emit4(q: u32, x: u32, y: u32, z: u32, f: vec4<u32>) {
    if ((P.flags & F_LAST) == 0u) {
        out_feat4[q / 4u] = f;
        return;
    }
    if ((P.flags & F_NEG) != 0u) {
        emit(q, x, y, z, f.x);
        emit(q + 1u, x + 1u, y, z, f.y);
        emit(q + 2u, x + 2u, y, z, f.z);
        emit(q + 3u, x + 3u, y, z, f.w);
        return;
    }
    let o0 = final_of(x, y, z, f.x);
    let o1 = final_of(x + 1u, y, z, f.y);
    let o2 = final_of(x + 2u, y, z, f.z);
    let o3 = final_of(x + 3u, y, z, f.w);
    out_feat4[q / 4u] = vec4<u32>(o0.lin, o1.lin, o2.lin, o3.lin);
    dist4[q / 4u] = vec4<f32>(o0.d, o1.d, o2.d, o3.d);
}
