// The exact transform's first pass: each element's nearest seed along one axis (ties to the
// smaller coordinate), in bands of P.band elements, one invocation per (line, band). Adjacent
// invocations take adjacent lines, which along y and z are adjacent in memory.
//
// `summarize` records each band's first and last seed; `fill` finds the seeds before and after
// its band from those records, sweeps its band backward (stashing the next seed of each element
// in `temp`) and forward (choosing between the previous and the next).

@group(0) @binding(5) var<storage, read_write> summ: array<u32>;
@group(0) @binding(6) var<storage, read_write> temp: array<u32>;

const WG1: u32 = 128u;

@compute @workgroup_size(128)
fn summarize(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let id = gpgpu_linear_index(wid, nwg, li, WG1);
    if (id >= P.nlines * P.nbands) {
        return;
    }
    let l = id % P.nlines;
    let b = id / P.nlines;
    let base = line_base(l);
    let p0 = b * P.band;
    let p1 = min(p0 + P.band, P.n);
    var first = NONE;
    var last = NONE;
    for (var p = p0; p < p1; p++) {
        if (is_seed(base + p * P.stride)) {
            if (first == NONE) {
                first = p;
            }
            last = p;
        }
    }
    summ[2u * id] = first;
    summ[2u * id + 1u] = last;
}

@compute @workgroup_size(128)
fn fill(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let id = gpgpu_linear_index(wid, nwg, li, WG1);
    if (id >= P.nlines * P.nbands) {
        return;
    }
    let l = id % P.nlines;
    let b = id / P.nlines;
    let nb = P.nbands;
    let n = i32(P.n);
    let base = line_base(l);
    let p0 = b * P.band;
    let p1 = min(p0 + P.band, P.n);

    // Seeds outside the band, as positions that may lie a period away where the axis wraps.
    var prev = 0;
    var has_prev = false;
    var next = 0;
    var has_next = false;
    if (wraps(P.axis)) {
        for (var i = 1u; i <= nb; i++) {
            let bb = (b + nb - i) % nb;
            let s = summ[2u * (bb * P.nlines + l) + 1u];
            if (s != NONE) {
                prev = i32(s) - select(0, n, i > b);
                has_prev = true;
                break;
            }
        }
        for (var i = 1u; i <= nb; i++) {
            let bb = (b + i) % nb;
            let s = summ[2u * (bb * P.nlines + l)];
            if (s != NONE) {
                next = i32(s) + select(0, n, b + i >= nb);
                has_next = true;
                break;
            }
        }
    } else {
        for (var bb = i32(b) - 1; bb >= 0; bb--) {
            let s = summ[2u * (u32(bb) * P.nlines + l) + 1u];
            if (s != NONE) {
                prev = i32(s);
                has_prev = true;
                break;
            }
        }
        for (var bb = b + 1u; bb < nb; bb++) {
            let s = summ[2u * (bb * P.nlines + l)];
            if (s != NONE) {
                next = i32(s);
                has_next = true;
                break;
            }
        }
    }

    var cur = select(NONE, u32(next), has_next);
    for (var p = p1; p > p0; p--) {
        let e = p - 1u;
        let q = base + e * P.stride;
        if (is_seed(q)) {
            cur = e;
        }
        temp[q] = cur;
    }

    var cp = prev;
    var hp = has_prev;
    for (var e = p0; e < p1; e++) {
        let q = base + e * P.stride;
        if (is_seed(q)) {
            cp = i32(e);
            hp = true;
        }
        let t = temp[q];
        var c = NONE;
        if (hp && t != NONE) {
            let dp = i32(e) - cp;
            let dn = i32(t) - i32(e);
            let cpc = u32((cp + n) % n);
            let cnc = t % P.n;
            if (dp < dn || (dp == dn && cpc <= cnc)) {
                c = cpc;
            } else {
                c = cnc;
            }
        } else if (hp) {
            c = u32((cp + n) % n);
        } else if (t != NONE) {
            c = t % P.n;
        }
        var xyz = line_xyz(l, e);
        var f = NONE;
        if (c != NONE) {
            xyz[P.axis] = c;
            f = code_of(xyz.x, xyz.y, xyz.z);
            xyz[P.axis] = e;
        }
        emit(q, xyz.x, xyz.y, xyz.z, f);
    }
}
