// The exact transform's later passes: along one axis, each element takes the site (an element of
// its line, valued by the squared distance to that element's seed) minimising
// value + w * (y - p)^2, ties to the smaller p. That is the lower envelope of parabolas.
//
// A workgroup takes K lines with TPL invocations each (K, TPL, WG, the padded per-line strides
// CSTRIDE, NODES, VSTRIDE and SSTRIDE, and PARALLEL are overrides). Each
// invocation builds the envelope of its band of P.band sites with a Meijster-style stack. The
// bands' envelopes are then merged up a binary tree: because a site to the right of another
// beats it on a half-line to the right, the union of a left and a right group is won by the
// left up to one split point and by the right from there, so a node needs only that split.
// Levels with at least as many nodes as invocations bisect one node per invocation; the upper
// levels (PARALLEL) probe each node's interval with all its TPL / nodes invocations at once.
// Finally each invocation walks its band's positions in order, descending from the root only
// when the winner leaves the leaf that owned the previous position.
//
// Wrapped axes add each band's images a period to either side (3 * TPL leaves); images farther
// than half a period from the line cannot win and are left out.
//
// Values compare as u32 (integers, or non-negative f32 bits). Positions within a line fit u16.
//
// Before all that (BRUTE > 0), each element tries the sites at offsets 1, 2, ... BRUTE to either
// side, stopping once the axis term alone exceeds the best value found: a seed d elements away
// costs about d probes, not a tree search. A workgroup any of whose elements is left unproven
// after BRUTE offsets builds the envelopes instead, and writes every element again.

override K: u32;
override TPL: u32;
override WG: u32;
override VSTRIDE: u32;
override SSTRIDE: u32;
override CSTRIDE: u32;
override NODES: u32;
override PARALLEL: bool;
override BRUTE: u32;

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

override SCNT_LEN: u32 = K * CSTRIDE;
override SNODE_LEN: u32 = K * NODES;
var<workgroup> scnt: array<u32, SCNT_LEN>;
var<workgroup> snode: array<u32, SNODE_LEN>;
// A node's search interval [snode, shi] while its level is searched in parallel, and the first
// of its probes that found the right subtree winning.
var<workgroup> shi: array<u32, SNODE_LEN>;
var<workgroup> sfirst: array<atomic<u32>, SNODE_LEN>;
// Set where an element's brute-force search ran out of offsets; then read uniformly.
var<workgroup> sunproven: atomic<u32>;
var<workgroup> sfallback: u32;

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
    scnt[ln.k * CSTRIDE + t] = cnt;
}

// The position winning band t's envelope at y (unshifted): entry k beats entry k - 1 exactly
// from entry k's start on, so a binary search on that predicate finds the last started entry.
fn leaf_index(ln: Line, t: u32, y: i32) -> u32 {
    let reg = t * P.band;
    var lo = 0u;
    var hi = max(scnt[ln.k * CSTRIDE + t], 1u) - 1u;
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
    return lo;
}

fn leaf_lookup(ln: Line, t: u32, y: i32) -> u32 {
    return getst(ln, t * P.band + leaf_index(ln, t, y));
}

fn leaf_empty(ln: Line, j: u32) -> bool {
    if (j >= P.leaves) {
        return true;
    }
    let t = j % TPL;
    if (scnt[ln.k * CSTRIDE + t] == 0u) {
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
fn descend(ln: Line, node: u32, y: i32) -> u32 {
    var m = node;
    while (m < P.l2) {
        let s = snode[ln.k * NODES + m];
        m = 2u * m + select(0u, 1u, y >= i32(s));
    }
    return m - P.l2;
}

// Leaf j's offset: its images lie a period to the left (first TPL leaves), none, or to the right.
fn leaf_offset(j: u32) -> i32 {
    return (i32(j / TPL) - select(0, 1, wraps(P.axis))) * i32(P.n);
}

fn eval_at(ln: Line, node: u32, y: i32) -> Win {
    let j = descend(ln, node, y);
    let off = leaf_offset(j);
    let p = leaf_lookup(ln, j % TPL, y - off);
    return Win(fval(getv(ln, p), y - off, i32(p)), p);
}

// The end of the positions leaf j wins: the smallest split of the ancestors it lies left of.
fn owned_end(ln: Line, j: u32) -> u32 {
    var m = j + P.l2;
    var end = P.n;
    loop {
        if (m <= 1u) {
            break;
        }
        if ((m & 1u) == 0u) {
            end = min(end, snode[ln.k * NODES + (m >> 1u)]);
        }
        m = m >> 1u;
    }
    return end;
}

// Whether subtree b (right of subtree a) wins at y.
fn right_wins(ln: Line, a: u32, b: u32, y: u32) -> bool {
    let wr = eval_at(ln, b, i32(y));
    let wl = eval_at(ln, a, i32(y));
    return wr.f < wl.f || (wr.f == wl.f && wr.c < wl.c);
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
        if (right_wins(ln, a, b, mid)) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

// Sets node m up for a parallel search: the interval [lo, hi] holding its split (the whole
// line, or a single point where a child is empty; NONE where both are).
fn search_init(ln: Line, m: u32) {
    let ea = node_empty(ln, 2u * m);
    let eb = node_empty(ln, 2u * m + 1u);
    var lo = 0u;
    var hi = P.n;
    if (ea && eb) {
        lo = NONE;
        hi = NONE;
    } else if (ea) {
        hi = 0u;
    } else if (eb) {
        lo = P.n;
    }
    snode[ln.k * NODES + m] = lo;
    shi[ln.k * NODES + m] = hi;
}

// Probe r of g, splitting [lo, hi) into g + 1 parts.
fn probe(lo: u32, hi: u32, r: u32, g: u32) -> u32 {
    return lo + ((r + 1u) * (hi - lo)) / (g + 1u);
}

// A level with fewer nodes than invocations: g = TPL / half invocations per node probe g points
// of its interval at once and keep the part where the right subtree starts to win; about
// log(n) / log(g + 1) rounds instead of log2(n) bisection steps by one invocation.
fn parallel_level(ln: Line, live: bool, t: u32, half: u32) {
    let g = TPL / half;
    let m = half + t / g;
    let r = t % g;
    let at = ln.k * NODES + m;
    if (live && r == 0u) {
        search_init(ln, m);
        atomicStore(&sfirst[at], g);
    }
    workgroupBarrier();
    var rounds = 2u;
    var span = g + 1u;
    loop {
        if (span > P.n) {
            break;
        }
        span = span * (g + 1u);
        rounds += 1u;
    }
    for (var i = 0u; i < rounds; i++) {
        if (live) {
            let lo = snode[at];
            let hi = shi[at];
            if (lo < hi && right_wins(ln, 2u * m, 2u * m + 1u, probe(lo, hi, r, g))) {
                atomicMin(&sfirst[at], r);
            }
        }
        workgroupBarrier();
        if (live && r == 0u) {
            let lo = snode[at];
            let hi = shi[at];
            if (lo < hi) {
                // The split lies after the last probe that lost and at or before the first that won.
                let j = atomicExchange(&sfirst[at], g);
                if (j < g) {
                    shi[at] = probe(lo, hi, j, g);
                    if (j > 0u) {
                        snode[at] = probe(lo, hi, j - 1u, g) + 1u;
                    }
                } else {
                    snode[at] = probe(lo, hi, g - 1u, g) + 1u;
                }
            }
        }
        workgroupBarrier();
    }
    // The rounds suffice; bisecting what they might leave keeps the result exact regardless.
    if (live && r == 0u) {
        var lo = snode[at];
        var hi = shi[at];
        while (lo < hi) {
            let mid = lo + (hi - lo) / 2u;
            if (right_wins(ln, 2u * m, 2u * m + 1u, mid)) {
                hi = mid;
            } else {
                lo = mid + 1u;
            }
        }
        snode[at] = lo;
    }
    workgroupBarrier();
}

// b, or site p (its value plus the axis term t) where that is less; ties go to the smaller
// position.
fn take_site(ln: Line, p: u32, t: u32, b: Win) -> Win {
    let v = getv(ln, p);
    if (v == VNONE) {
        return b;
    }
    let f = vadd(v, t);
    if (f < b.f || (f == b.f && p < b.c)) {
        return Win(f, p);
    }
    return b;
}

// Element y of line ln by brute force over the sites at most BRUTE away (wrapped images at
// their nearer offset): writes it and returns true, or returns false where a nearer value than
// the best found might still lie farther out.
fn brute_at(ln: Line, y: u32) -> bool {
    let n = P.n;
    let wrap = wraps(P.axis);
    // The largest offset at which any site lies: half a period where the line wraps.
    let reach = select(max(y, n - 1u - y), n / 2u, wrap);
    let lim = min(BRUTE, reach);
    var b = take_site(ln, y, term(0), Win(VNONE, NONE));
    var proven = lim == reach;
    for (var r = 1u; r <= lim; r++) {
        let t = term(i32(r));
        if (t > b.f) {
            proven = true;
            break;
        }
        // Left, then right.
        var pl = i32(y) - i32(r);
        if (wrap && pl < 0) {
            pl += i32(n);
        }
        if (pl >= 0) {
            b = take_site(ln, u32(pl), t, b);
        }
        var pr = y + r;
        if (wrap && pr >= n) {
            pr -= n;
        }
        if (pr < n) {
            b = take_site(ln, pr, t, b);
        }
    }
    if (!proven) {
        return false;
    }
    var f = NONE;
    if (b.c != NONE) {
        f = in_feat[ln.base + b.c * P.stride];
    }
    let xyz = line_xyz(ln.l, y);
    emit(ln.base + y * P.stride, xyz.x, xyz.y, xyz.z, f);
    return true;
}

// The brute-force phase: invocation t takes positions t, t + TPL, ... (adjacent invocations,
// adjacent elements), stopping early once any element of the workgroup is unproven. Returns
// whether the workgroup must build the envelopes.
fn brute_phase(ln: Line, live: bool, t: u32, li: u32) -> bool {
    if (live) {
        for (var y = t; y < P.n; y += TPL) {
            if (atomicLoad(&sunproven) != 0u) {
                break;
            }
            if (!brute_at(ln, y)) {
                atomicStore(&sunproven, 1u);
                break;
            }
        }
    }
    workgroupBarrier();
    if (li == 0u) {
        sfallback = atomicLoad(&sunproven);
    }
    return workgroupUniformLoad(&sfallback) != 0u;
}

@compute @workgroup_size(WG)
fn envelope(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let g = gpgpu_group_index(wid, nwg);
    if (BRUTE > 0u && li == 0u) {
        atomicStore(&sunproven, 0u);
    }
    load_values(g, li);
    workgroupBarrier();

    // Along y and z the invocations of a warp take adjacent lines (adjacent in memory) at the same
    // band, so that their writes coalesce; along x the bands of one line.
    var k = li / TPL;
    var t = li % TPL;
    if (P.axis != 0u) {
        k = li % K;
        t = li / K;
    }
    let l = g * K + k;
    let live = l < P.nlines;
    let ln = Line(k, l, line_base(l));
    if (BRUTE > 0u) {
        if (!brute_phase(ln, live, t, li)) {
            return;
        }
    }
    if (live) {
        build_stack(ln, t);
    }
    sync();

    var half = P.l2 / 2u;
    loop {
        if (half == 0u) {
            break;
        }
        if (half >= TPL || !PARALLEL) {
            if (live) {
                for (var m = half + t; m < 2u * half; m += TPL) {
                    snode[k * NODES + m] = split_of(ln, m);
                }
            }
            workgroupBarrier();
        } else {
            parallel_level(ln, live, t, half);
        }
        half = half / 2u;
    }

    // Each invocation writes its band's positions in order. The winner only moves right along a
    // line: within the positions its leaf owns it is the next stack entry or the same one, and
    // only on leaving them does it take a new descent.
    let p0 = t * P.band;
    let p1 = min(p0 + P.band, P.n);
    if (live && p0 < P.n) {
        if (node_empty(ln, 1u)) {
            for (var y = p0; y < p1; y++) {
                let xyz = line_xyz(l, y);
                emit(ln.base + y * P.stride, xyz.x, xyz.y, xyz.z, NONE);
            }
        } else {
            var j = descend(ln, 1u, i32(p0));
            var off = leaf_offset(j);
            var reg = (j % TPL) * P.band;
            var cnt = scnt[k * CSTRIDE + j % TPL];
            var i = leaf_index(ln, j % TPL, i32(p0) - off);
            var end = owned_end(ln, j);
            for (var y = p0; y < p1; y++) {
                if (y >= end) {
                    j = descend(ln, 1u, i32(y));
                    off = leaf_offset(j);
                    reg = (j % TPL) * P.band;
                    cnt = scnt[k * CSTRIDE + j % TPL];
                    i = leaf_index(ln, j % TPL, i32(y) - off);
                    end = owned_end(ln, j);
                } else {
                    loop {
                        if (i + 1u >= cnt) {
                            break;
                        }
                        let a = getst(ln, reg + i + 1u);
                        let b = getst(ln, reg + i);
                        if (!beats_at(getv(ln, a), i32(a), a, getv(ln, b), i32(b), b, i32(y) - off)) {
                            break;
                        }
                        i += 1u;
                    }
                }
                let c = getst(ln, reg + i);
                let xyz = line_xyz(l, y);
                emit(ln.base + y * P.stride, xyz.x, xyz.y, xyz.z, in_feat[ln.base + c * P.stride]);
            }
        }
    }
}
