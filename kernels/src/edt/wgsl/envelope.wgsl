// The exact transform's later passes: along one axis, each element takes the site (an element of
// its line, valued by the squared distance to that element's seed) minimising
// value + w * (y - p)^2, ties to the smaller p. That is the lower envelope of parabolas.
//
// A workgroup takes K lines with TPL invocations each (the header defines K, TPL, CAP, NODES, WG
// and FLOAT). Each invocation builds the envelope of its band of P.band sites with a
// Meijster-style stack. The bands' envelopes are then merged up a binary tree: because a site
// to the right of another beats it on a half-line to the right, the union of a left and a right
// group is won by the left up to one split point and by the right from there, so a node needs
// only that split, found by binary search. An element's winner is a descent from the root.
//
// Wrapped axes add each band's images a period to either side (3 * TPL leaves); images farther
// than half a period from the line cannot win and are left out.
//
// Values compare as u32 (integers, or non-negative f32 bits). Positions within a line fit u16.

@group(0) @binding(5) var<storage, read> in_feat: array<u32>;

struct Line {
    k: u32,     // slot in the workgroup
    l: u32,     // line index
    base: u32,  // element index of position 0
}

struct Win {
    f: u32,     // value at the query
    c: u32,     // site coordinate
}

var<workgroup> scnt: array<u32, K * TPL>;
var<workgroup> snode: array<u32, K * NODES>;

fn site_value(ln: Line, p: u32) -> u32 {
    let f = in_feat[ln.base + p * P.stride];
    if (f == NONE) {
        return VNONE;
    }
    let xyz = line_xyz(ln.l, p);
    return dist2_code(xyz.x, xyz.y, xyz.z, f);
}

// The axis term (s d)^2; in float mode from the table, which covers offsets up to twice the axis.
fn term(d: i32) -> u32 {
    let a = u32(abs(d));
    if (FLOAT) {
        return bitcast<u32>(tables[P.taxis + a]);
    }
    return a * a;
}

fn fval(v: u32, y: i32, p: i32) -> u32 {
    return vadd(v, term(y - p));
}

fn beats_at(vr: u32, pr: i32, cr: u32, vl: u32, pl: i32, cl: u32, y: i32) -> bool {
    let fr = fval(vr, y, pr);
    let fl = fval(vl, y, pl);
    return fr < fl || (fr == fl && cr < cl);
}

// floor(a / b) for b > 0, dividing only non-negative numbers (GLSL leaves negative ones undefined).
fn floor_div(a: i32, b: i32) -> i32 {
    if (a >= 0) {
        return a / b;
    }
    return -((b - 1 - a) / b);
}

// The first y in [lo, hi] where site r (right of l) beats l; hi means never.
fn start_of(vr: u32, pr: i32, cr: u32, vl: u32, pl: i32, cl: u32, lo: i32, hi: i32) -> i32 {
    let d = pr - pl;
    if (FLOAT) {
        let est = (bitcast<f32>(vr) - bitcast<f32>(vl)) / (2.0 * P.waxis * f32(d))
            + f32(pr + pl) * 0.5;
        let guess = clamp(i32(floor(clamp(est, f32(lo) - 2.0, f32(hi) + 1.0))) + 1, lo, hi);
        // The estimate only narrows the search: bisect for where the predicate flips, inside a
        // window round the guess when the window brackets it, else over [lo, hi].
        var a = max(guess - 16, lo);
        var b = min(guess + 16, hi);
        if ((a > lo && beats_at(vr, pr, cr, vl, pl, cl, a))
            || (b < hi && !beats_at(vr, pr, cr, vl, pl, cl, b))) {
            a = lo;
            b = hi;
        }
        while (a < b) {
            let m = a + (b - a) / 2;
            if (beats_at(vr, pr, cr, vl, pl, cl, m)) {
                b = m;
            } else {
                a = m + 1;
            }
        }
        return b;
    }
    let num = i32(vr) - i32(vl) + d * d;
    let den = 2 * d;
    var u: i32;
    if (cr < cl) {
        u = -floor_div(-num, den);
    } else {
        u = floor_div(num, den) + 1;
    }
    return clamp(pl + u, lo, hi);
}

// The query range of a band's envelope: the line, plus a period to either side where it wraps.
fn qlo() -> i32 {
    return select(0, -i32(P.n), wraps(P.axis));
}
fn qhi() -> i32 {
    return select(i32(P.n), 2 * i32(P.n), wraps(P.axis));
}

fn build_stack(ln: Line, t: u32) {
    let p0 = t * P.band;
    let p1 = min(p0 + P.band, P.n);
    let lo = qlo();
    let hi = qhi();
    let reg = t * P.band;
    var cnt = 0u;
    var stop = lo;
    for (var p = p0; p < p1; p++) {
        let vr = getv(ln, p);
        if (vr == VNONE) {
            continue;
        }
        let pr = i32(p);
        loop {
            if (cnt == 0u) {
                setst(ln, reg, p);
                cnt = 1u;
                stop = lo;
                break;
            }
            let pt = getst(ln, reg + cnt - 1u);
            let vt = getv(ln, pt);
            if (beats_at(vr, pr, p, vt, i32(pt), pt, stop)) {
                cnt -= 1u;
                if (cnt >= 2u) {
                    let a = getst(ln, reg + cnt - 1u);
                    let b = getst(ln, reg + cnt - 2u);
                    stop = start_of(getv(ln, a), i32(a), a, getv(ln, b), i32(b), b, lo, hi);
                } else {
                    stop = lo;
                }
                continue;
            }
            let s = max(start_of(vr, pr, p, vt, i32(pt), pt, lo, hi), stop + 1);
            if (s < hi) {
                setst(ln, reg + cnt, p);
                cnt += 1u;
                stop = s;
            }
            break;
        }
    }
    scnt[ln.k * TPL + t] = cnt;
}

// The position winning band t's envelope at y (unshifted): entry k beats entry k - 1 exactly
// from entry k's start on, so a binary search on that predicate finds the last started entry.
fn leaf_lookup(ln: Line, t: u32, y: i32) -> u32 {
    let reg = t * P.band;
    var lo = 0u;
    var hi = max(scnt[ln.k * TPL + t], 1u) - 1u;
    while (lo < hi) {
        let mid = hi - (hi - lo) / 2u;
        let a = getst(ln, reg + mid);
        let b = getst(ln, reg + mid - 1u);
        if (beats_at(getv(ln, a), i32(a), a, getv(ln, b), i32(b), b, y)) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    return getst(ln, reg + lo);
}

fn leaf_empty(ln: Line, j: u32) -> bool {
    if (j >= P.leaves) {
        return true;
    }
    let t = j % TPL;
    if (scnt[ln.k * TPL + t] == 0u) {
        return true;
    }
    if (!wraps(P.axis)) {
        return false;
    }
    let sh = i32(j / TPL) - 1;
    let n = i32(P.n);
    let p0 = i32(t * P.band);
    let p1 = min(p0 + i32(P.band), n);
    if (sh < 0) {
        return p1 - n <= -(n / 2) - 2;
    }
    if (sh > 0) {
        return p0 + n >= n + n / 2 + 2;
    }
    return false;
}

fn node_empty(ln: Line, m: u32) -> bool {
    if (m >= P.l2) {
        return leaf_empty(ln, m - P.l2);
    }
    return snode[ln.k * NODES + m] == NONE;
}

// The winner of node m's subtree at y. Splits steer round empty children, so the descent only
// reaches nonempty leaves.
fn eval_at(ln: Line, node: u32, y: i32) -> Win {
    var m = node;
    while (m < P.l2) {
        let s = snode[ln.k * NODES + m];
        m = 2u * m + select(0u, 1u, y >= i32(s));
    }
    let j = m - P.l2;
    let t = j % TPL;
    let off = (i32(j / TPL) - select(0, 1, wraps(P.axis))) * i32(P.n);
    let p = leaf_lookup(ln, t, y - off);
    return Win(fval(getv(ln, p), y - off, i32(p)), p);
}

// The first y in [0, n) where node m's right subtree beats its left one (n: never; 0: the left
// one is empty; NONE: both are).
fn split_of(ln: Line, m: u32) -> u32 {
    let a = 2u * m;
    let b = a + 1u;
    let ea = node_empty(ln, a);
    let eb = node_empty(ln, b);
    if (ea && eb) {
        return NONE;
    }
    if (ea) {
        return 0u;
    }
    if (eb) {
        return P.n;
    }
    var lo = 0u;
    var hi = P.n;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        let wr = eval_at(ln, b, i32(mid));
        let wl = eval_at(ln, a, i32(mid));
        if (wr.f < wl.f || (wr.f == wl.f && wr.c < wl.c)) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

@compute @workgroup_size(WG)
fn envelope(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let g = gpgpu_group_index(wid, nwg);
    load_values(g, li);
    workgroupBarrier();

    let k = li / TPL;
    let t = li % TPL;
    let l = g * K + k;
    let live = l < P.nlines;
    let ln = Line(k, l, line_base(l));
    if (live) {
        build_stack(ln, t);
    }
    sync();

    var half = P.l2 / 2u;
    loop {
        if (half == 0u) {
            break;
        }
        if (live) {
            for (var m = half + t; m < 2u * half; m += TPL) {
                snode[k * NODES + m] = split_of(ln, m);
            }
        }
        workgroupBarrier();
        half = half / 2u;
    }

    for (var e = li; e < K * P.n; e += WG) {
        var kk: u32;
        var p: u32;
        if (P.axis == 0u) {
            kk = e / P.n;
            p = e % P.n;
        } else {
            kk = e % K;
            p = e / K;
        }
        let l2 = g * K + kk;
        if (l2 >= P.nlines) {
            continue;
        }
        let lk = Line(kk, l2, line_base(l2));
        var f = NONE;
        if (!node_empty(lk, 1u)) {
            let c = eval_at(lk, 1u, i32(p)).c;
            f = in_feat[lk.base + c * P.stride];
        }
        let xyz = line_xyz(l2, p);
        emit(lk.base + p * P.stride, xyz.x, xyz.y, xyz.z, f);
    }
}
