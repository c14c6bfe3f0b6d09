// Shared by every distance-transform pass: parameters, feature codes, the metric, and the
// output of a run's last pass. Its overrides select the metric and the code layout, so each
// variant compiles only its own metric and decodes codes with constant shifts.
//
// Feature codes pack a seed's coordinates as x << (by + bz) | y << bz | z, so comparing codes
// compares seeds by (x, y, z): the tie rule. Squared distances travel as u32 bits: integers, or
// f32 bits when the spacings differ (non-negative floats order like their bits).

struct Params {
    w: u32, h: u32, d: u32, n: u32,
    bx: u32, by: u32, bz: u32, axis: u32,
    stride: u32, nlines: u32, band: u32, nbands: u32,
    wrap: u32, flags: u32, step: u32, leaves: u32,
    l2: u32, tx: u32, ty: u32, tz: u32,
    scale: f32, maxd: f32, waxis: f32, inf: f32,
    taxis: u32, kx: u32, ky: u32, kz: u32,
    ry: u32, jy: u32, rz: u32, jz: u32,
}

// Squared distances in f32 summed from per-axis tables (unequal spacings), else in integers.
override FLOAT: bool;
// Bit a: axis a is periodic.
override WRAP: u32;
// The feature code's bits of y and z.
override BY: u32;
override BZ: u32;

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> mask: array<u32>;
@group(0) @binding(2) var<storage, read> tables: array<f32>;
@group(0) @binding(3) var<storage, read_write> out_feat: array<u32>;
@group(0) @binding(4) var<storage, read_write> dist: array<f32>;

const NONE: u32 = 0xffffffffu;
const VNONE: u32 = 0xffffffffu;

const F_LAST: u32 = 1u;      // the run's last pass: write distances and linear features
const F_NEG: u32 = 2u;       // second signed run: write only its non-seeds, negated
const F_SEED_NZ: u32 = 4u;   // seeds are the nonzero elements (else the zero ones)
const F_CLAMP: u32 = 16u;    // clamp distances at P.maxd
const F_BACK: u32 = 32u;     // jump flooding: workgroups last to first (jfa4.wgsl)

fn mask_byte(q: u32) -> u32 {
    return (mask[q >> 2u] >> ((q & 3u) * 8u)) & 0xffu;
}

fn is_seed(q: u32) -> bool {
    return (mask_byte(q) != 0u) == ((P.flags & F_SEED_NZ) != 0u);
}

fn wraps(axis: u32) -> bool {
    return ((WRAP >> axis) & 1u) != 0u;
}

// Jump flooding: coordinate c + o * step (o in -1, 0, 1) along an axis of n elements, km =
// step % n: wrapped, or -1 outside. No remainder of a negative number (GLSL leaves those undefined).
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

fn code_of(x: u32, y: u32, z: u32) -> u32 {
    return (x << (BY + BZ)) | (y << BZ) | z;
}
fn code_x(c: u32) -> u32 {
    return c >> (BY + BZ);
}
fn code_y(c: u32) -> u32 {
    return (c >> BZ) & ((1u << BY) - 1u);
}
fn code_z(c: u32) -> u32 {
    return c & ((1u << BZ) - 1u);
}

fn adelta(a: u32, b: u32, n: u32, wrap: bool) -> u32 {
    var d = select(b - a, a - b, a >= b);
    if (wrap) {
        d = min(d, n - d);
    }
    return d;
}

fn vadd(a: u32, b: u32) -> u32 {
    if (FLOAT) {
        return bitcast<u32>(bitcast<f32>(a) + bitcast<f32>(b));
    }
    return a + b;
}

// Squared distance between an element and a seed; in float mode a sum of table terms in x, y, z
// order (no multiply left to fuse into an add), so the CPU twin repeats it bit for bit.
fn dist2(x: u32, y: u32, z: u32, fx: u32, fy: u32, fz: u32) -> u32 {
    if (!FLOAT && WRAP == 0u) {
        // Wrapping differences square to the same value as their magnitudes (mod 2^32). The
        // seed's coordinate first: it is a shift of the code, which a compiler can fold into
        // the subtraction, one instruction fewer in the passes' innermost work.
        let ex = fx - x;
        let ey = fy - y;
        let ez = fz - z;
        return ex * ex + ey * ey + ez * ez;
    }
    let dx = adelta(x, fx, P.w, wraps(0u));
    let dy = adelta(y, fy, P.h, wraps(1u));
    let dz = adelta(z, fz, P.d, wraps(2u));
    if (FLOAT) {
        return bitcast<u32>((tables[P.tx + dx] + tables[P.ty + dy]) + tables[P.tz + dz]);
    }
    return dx * dx + dy * dy + dz * dz;
}

fn dist2_code(x: u32, y: u32, z: u32, c: u32) -> u32 {
    return dist2(x, y, z, code_x(c), code_y(c), code_z(c));
}

fn to_dist(v: u32) -> f32 {
    if (FLOAT) {
        return sqrt(bitcast<f32>(v)) * P.scale;
    }
    return sqrt(f32(v)) * P.scale;
}

// What the run's last pass writes for an element whose seed is f: its distance and the linear
// index of its seed.
struct Final {
    d: f32,
    lin: u32,
}

fn final_of(x: u32, y: u32, z: u32, f: u32) -> Final {
    var d = P.inf;
    var lin = NONE;
    if (f != NONE) {
        let fx = code_x(f);
        let fy = code_y(f);
        let fz = code_z(f);
        d = to_dist(dist2(x, y, z, fx, fy, fz));
        lin = (fz * P.h + fy) * P.w + fx;
    }
    if ((P.flags & F_CLAMP) != 0u) {
        d = min(d, P.maxd);
    }
    if ((P.flags & F_NEG) != 0u) {
        d = -d;
    }
    return Final(d, lin);
}

// Writes element q's result: the code for the next pass, or, in the last pass, its distance and
// the linear index of its seed.
fn emit(q: u32, x: u32, y: u32, z: u32, f: u32) {
    if ((P.flags & F_LAST) == 0u) {
        out_feat[q] = f;
        return;
    }
    if ((P.flags & F_NEG) != 0u && is_seed(q)) {
        return;
    }
    let o = final_of(x, y, z, f);
    out_feat[q] = o.lin;
    dist[q] = o.d;
}

// Lines of a pass along P.axis: the first element of line l, and element p's coordinates.
fn line_base(l: u32) -> u32 {
    if (P.axis == 0u) {
        return l * P.w;
    }
    if (P.axis == 1u) {
        return (l / P.w) * (P.w * P.h) + l % P.w;
    }
    return l;
}

fn line_xyz(l: u32, p: u32) -> vec3<u32> {
    if (P.axis == 0u) {
        return vec3<u32>(p, l % P.h, l / P.h);
    }
    if (P.axis == 1u) {
        return vec3<u32>(l % P.w, p, l / P.w);
    }
    return vec3<u32>(l % P.w, l / P.w, p);
}
