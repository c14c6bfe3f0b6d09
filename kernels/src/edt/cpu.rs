//! CPU twins: the exact separable EDT (rayon), jump flooding exactly as the GPU runs it, the
//! displacement-mapping demo's Danielsson-style vector propagation, and a brute-force oracle.
//!
//! All of them return the same [`Transform`] layout and follow the module's conventions
//! (SciPy's: the distance of each nonzero element to the nearest zero element).

use rayon::prelude::*;

use gpgpu_core::Result;

use super::geo::{Geo, Site, VNONE};
use super::{JfaVariant, Mask, Method, NONE, Options, Transform, jfa_steps};

/// Runs `method` on the CPU.
pub fn run(mask: &Mask, method: Method, opts: &Options) -> Result<Transform> {
    match method {
        Method::Exact => exact(mask, opts),
        Method::Jfa(v) => jfa(mask, v, opts),
        Method::Danielsson => danielsson(mask, opts),
    }
}

/// The exact EDT and feature transform: separable passes along z, y, then x (a nearest-seed
/// scan, then lower envelopes of parabolas, Meijster-style), lines in parallel.
pub fn exact(mask: &Mask, opts: &Options) -> Result<Transform> {
    let geo = Geo::new(mask.grid(), opts)?;
    Ok(assemble(&geo, mask, opts.signed, |seed_nz| {
        exact_codes(&geo, mask.data(), seed_nz)
    }))
}

/// Jump flooding with `variant`'s steps, pass for pass and tie for tie as the GPU does it.
pub fn jfa(mask: &Mask, variant: JfaVariant, opts: &Options) -> Result<Transform> {
    let geo = Geo::new(mask.grid(), opts)?;
    let steps = jfa_steps(mask.grid(), opts, variant);
    Ok(assemble(&geo, mask, opts.signed, |seed_nz| {
        jfa_codes(&geo, mask.data(), seed_nz, &steps)
    }))
}

/// The demo's vector propagation: every element keeps its nearest seed so far and takes its
/// face neighbours' seeds in raster sweeps, forward and backward along z and, within each slice,
/// along y with both x directions per row (Danielsson's 4SED, extended to 3D). Wrapped axes are
/// swept twice round. Approximate: it can miss the nearest seed, never reports a nearer one.
pub fn danielsson(mask: &Mask, opts: &Options) -> Result<Transform> {
    let geo = Geo::new(mask.grid(), opts)?;
    Ok(assemble(&geo, mask, opts.signed, |seed_nz| {
        danielsson_codes(&geo, mask.data(), seed_nz)
    }))
}

/// The oracle: every element against every seed, ties as the convention says. O(n * seeds);
/// for tests and small grids.
pub fn brute_force(mask: &Mask, opts: &Options) -> Result<Transform> {
    let geo = Geo::new(mask.grid(), opts)?;
    Ok(assemble(&geo, mask, opts.signed, |seed_nz| {
        let seeds: Vec<u32> = (0..geo.len())
            .filter(|&q| is_seed(mask.data()[q], seed_nz))
            .map(|q| geo.code(geo.xyz(q)))
            .collect();
        (0..geo.len())
            .into_par_iter()
            .map(|q| {
                let p = geo.xyz(q);
                let mut best = (VNONE, NONE);
                for &c in &seeds {
                    let v = geo.dist2_code(p, c);
                    if best.1 == NONE || (v, c) < best {
                        best = (v, c);
                    }
                }
                best.1
            })
            .collect()
    }))
}

pub(crate) fn is_seed(byte: u8, seed_nz: bool) -> bool {
    (byte != 0) == seed_nz
}

/// Builds the transform from one run (seeds = zero elements) or, signed, two.
fn assemble(geo: &Geo, mask: &Mask, signed: bool, run: impl Fn(bool) -> Vec<u32>) -> Transform {
    let zeros = run(false);
    let ones = signed.then(|| run(true));
    let n = geo.len();
    let w = geo.n[0] as usize;
    let mut dist = vec![0f32; n];
    let mut features = vec![NONE; n];
    let h = geo.n[1] as usize;
    dist.par_chunks_mut(w)
        .zip(features.par_chunks_mut(w))
        .enumerate()
        .for_each(|(row, (d, f))| {
            let (y, z) = ((row % h) as u32, (row / h) as u32);
            for x in 0..w {
                let q = row * w + x;
                let p = [x as u32, y, z];
                let (v, lin) = match &ones {
                    Some(ones) if mask.data()[q] == 0 => geo.finish(p, ones[q], true),
                    _ => geo.finish(p, zeros[q], false),
                };
                d[x] = v;
                f[x] = lin;
            }
        });
    Transform {
        shape: mask.shape().to_vec(),
        grid: mask.grid(),
        dist,
        features,
    }
}

/// Lines gathered and processed together (of `u32` codes: one 64-byte cache line).
const BLOCK: usize = 16;

/// Strides of the axes of a layout given outermost first.
fn strides(layout: [usize; 3], n: [u32; 3]) -> [usize; 3] {
    let mut s = [0usize; 3];
    s[layout[2]] = 1;
    s[layout[1]] = n[layout[2]] as usize;
    s[layout[0]] = n[layout[2]] as usize * n[layout[1]] as usize;
    s
}

/// Nearest-seed codes of the exact transform, `[z][y][x]`.
///
/// Each pass writes its lines contiguously (layout `[b][c][axis]`, with `c` the innermost axis
/// of its input, so that the gathers of a block of lines read consecutive elements), and the last
/// pass (x, or whatever remains) lands in `[z][y][x]` order.
fn exact_codes(geo: &Geo, mask: &[u8], seed_nz: bool) -> Vec<u32> {
    let n = geo.n;
    let len = geo.len();
    let mut layout = [2usize, 1, 0];
    let mut cur: Vec<u32> = Vec::new();
    for (i, &a) in geo.passes().iter().enumerate() {
        let (b, c) = if layout[2] == a {
            (layout[0], layout[1])
        } else {
            let c = layout[2];
            let b = layout.into_iter().find(|&x| x != a && x != c).unwrap_or(a);
            (b, c)
        };
        let sin = strides(layout, n);
        let (nc, na) = (n[c] as usize, n[a] as usize);
        let first = i == 0;
        let input = &cur;
        // Every element is written below; zeroed memory is the cheapest to get.
        let mut out = vec![0u32; len];
        // A block's gathers read `block` consecutive elements: a cache line of mask bytes, or of
        // codes.
        let block = if first { 4 * BLOCK } else { BLOCK };
        out.par_chunks_mut(na * block)
            .enumerate()
            .for_each(|(j, chunk)| {
                let lanes = chunk.len() / na;
                // Each lane's first input element and its coordinates with the axis at 0.
                let lane_info: Vec<(usize, [u32; 3])> = (0..lanes)
                    .map(|lane| {
                        let l = j * block + lane;
                        let mut xyz = [0u32; 3];
                        xyz[b] = (l / nc) as u32;
                        xyz[c] = (l % nc) as u32;
                        ((l / nc) * sin[b] + (l % nc) * sin[c], xyz)
                    })
                    .collect();
                let sa = sin[a];
                if first {
                    let mut seeds = vec![false; lanes * na];
                    for p in 0..na {
                        for (lane, &(base, _)) in lane_info.iter().enumerate() {
                            seeds[lane * na + p] = is_seed(mask[base + p * sa], seed_nz);
                        }
                    }
                    for (lane, &(_, xyz0)) in lane_info.iter().enumerate() {
                        let o = &mut chunk[lane * na..(lane + 1) * na];
                        nearest_line(&seeds[lane * na..(lane + 1) * na], geo.wrap[a], o);
                        for v in o.iter_mut() {
                            if *v != NONE {
                                let mut xyz = xyz0;
                                xyz[a] = *v;
                                *v = geo.code(xyz);
                            }
                        }
                    }
                } else {
                    let mut codes = vec![NONE; lanes * na];
                    for p in 0..na {
                        for (lane, &(base, _)) in lane_info.iter().enumerate() {
                            codes[lane * na + p] = input[base + p * sa];
                        }
                    }
                    let mut vals = vec![VNONE; na];
                    let mut stack = Vec::new();
                    let mut starts = Vec::new();
                    for (lane, &(_, xyz0)) in lane_info.iter().enumerate() {
                        let lc = &codes[lane * na..(lane + 1) * na];
                        let mut xyz = xyz0;
                        for (p, v) in vals.iter_mut().enumerate() {
                            xyz[a] = p as u32;
                            *v = if lc[p] == NONE {
                                VNONE
                            } else {
                                geo.dist2_code(xyz, lc[p])
                            };
                        }
                        let o = &mut chunk[lane * na..(lane + 1) * na];
                        envelope_line(geo, a, &vals, o, &mut stack, &mut starts);
                        for v in o.iter_mut() {
                            if *v != NONE {
                                *v = lc[*v as usize];
                            }
                        }
                    }
                }
            });
        cur = out;
        layout = [b, c, a];
    }
    // Axes of one element can sit anywhere in a layout; only the order of the others matters.
    let live: Vec<usize> = layout.into_iter().filter(|&x| n[x] > 1).collect();
    let want: Vec<usize> = [2, 1, 0].into_iter().filter(|&x| n[x] > 1).collect();
    if live == want {
        return cur;
    }
    let s = strides(layout, n);
    (0..len)
        .into_par_iter()
        .map(|q| {
            let p = geo.xyz(q);
            cur[p[0] as usize * s[0] + p[1] as usize * s[1] + p[2] as usize * s[2]]
        })
        .collect()
}

/// For each position of a line, the coordinate of its nearest seed (ties to the smaller
/// coordinate), or NONE.
pub(crate) fn nearest_line(seed: &[bool], wrap: bool, out: &mut [u32]) {
    let n = seed.len() as i64;
    let (Some(first), Some(last)) = (seed.iter().position(|&s| s), seed.iter().rposition(|&s| s))
    else {
        out.fill(NONE);
        return;
    };
    // Backward: the next seed at or after each position, stashed in `out`.
    let mut next = wrap.then_some(first as i64 + n);
    for p in (0..seed.len()).rev() {
        if seed[p] {
            next = Some(p as i64);
        }
        out[p] = next.map_or(NONE, |v| v as u32);
    }
    let mut prev = wrap.then_some(last as i64 - n);
    for p in 0..seed.len() {
        if seed[p] {
            prev = Some(p as i64);
        }
        let next = (out[p] != NONE).then_some(out[p] as i64);
        let pe = p as i64;
        out[p] = match (prev, next) {
            (None, None) => NONE,
            (Some(a), None) => a.rem_euclid(n) as u32,
            (None, Some(b)) => b.rem_euclid(n) as u32,
            (Some(a), Some(b)) => {
                let (dp, dn) = (pe - a, b - pe);
                let (ca, cb) = (a.rem_euclid(n) as u32, b.rem_euclid(n) as u32);
                if dp < dn || (dp == dn && ca <= cb) {
                    ca
                } else {
                    cb
                }
            }
        };
    }
}

/// The lower envelope of one line's sites (value `v[p]` at position `p`, VNONE for none) over
/// `[0, n)`: for each position, the coordinate of the site that wins there, or NONE.
/// Wrapped lines add each site's images one period to either side (those within half a period
/// of the line, which are all that can win).
pub(crate) fn envelope_line(
    geo: &Geo,
    axis: usize,
    v: &[u32],
    out: &mut [u32],
    stack: &mut Vec<Site>,
    starts: &mut Vec<i64>,
) {
    let n = v.len() as i64;
    stack.clear();
    starts.clear();
    let wrap = geo.wrap[axis];
    let shifts: &[i64] = if wrap { &[-1, 0, 1] } else { &[0] };
    let (keep_lo, keep_hi) = (-(n / 2) - 2, n + n / 2 + 2);
    for &s in shifts {
        for (p, &vp) in v.iter().enumerate() {
            let ext = p as i64 + s * n;
            if vp == VNONE || (wrap && (ext < keep_lo || ext >= keep_hi)) {
                continue;
            }
            let r = Site {
                ext,
                v: vp,
                c: p as u32,
            };
            loop {
                let (Some(top), Some(&s_top)) = (stack.last(), starts.last()) else {
                    stack.push(r);
                    starts.push(0);
                    break;
                };
                if geo.beats(axis, &r, top, s_top) {
                    stack.pop();
                    starts.pop();
                    continue;
                }
                let st = geo.start(axis, &r, top, 0, n).max(s_top + 1);
                if st < n {
                    stack.push(r);
                    starts.push(st);
                }
                break;
            }
        }
    }
    let mut k = 0usize;
    for (y, o) in out.iter_mut().enumerate() {
        while k + 1 < stack.len() && starts[k + 1] <= y as i64 {
            k += 1;
        }
        *o = stack.get(k).map_or(NONE, |s| s.c);
    }
}

/// The neighbour `c` along an axis of `n` elements: wrapped, or None outside.
fn neighbour(c: i64, n: u32, wrap: bool) -> Option<u32> {
    let n = n as i64;
    if wrap {
        Some(c.rem_euclid(n) as u32)
    } else if (0..n).contains(&c) {
        Some(c as u32)
    } else {
        None
    }
}

/// One element of one jump-flooding pass: the first of the nearest of its own and its 3^d
/// neighbours' seeds at offsets of `k`, in tap order (z, then y, then x offsets, each from `-k`
/// to `k`). A first-in-order tie needs one compare a candidate where a smallest-code tie needs
/// three, and the GPU passes are bound by their candidates' instructions.
fn jfa_element(
    geo: &Geo,
    mask: &[u8],
    prev: &[u32],
    from_mask: bool,
    seed_nz: bool,
    p: [u32; 3],
    k: i64,
) -> u32 {
    let r = geo.n.map(|d| i64::from(d > 1));
    let mut best = NONE;
    let mut bestv = 0u32;
    for oz in -r[2]..=r[2] {
        let Some(nz) = neighbour(p[2] as i64 + oz * k, geo.n[2], geo.wrap[2]) else {
            continue;
        };
        for oy in -r[1]..=r[1] {
            let Some(ny) = neighbour(p[1] as i64 + oy * k, geo.n[1], geo.wrap[1]) else {
                continue;
            };
            for ox in -r[0]..=r[0] {
                let Some(nx) = neighbour(p[0] as i64 + ox * k, geo.n[0], geo.wrap[0]) else {
                    continue;
                };
                let q = geo.lin([nx, ny, nz]) as usize;
                let f = if from_mask {
                    if is_seed(mask[q], seed_nz) {
                        geo.code([nx, ny, nz])
                    } else {
                        NONE
                    }
                } else {
                    prev[q]
                };
                if f == NONE {
                    continue;
                }
                let v = geo.dist2_code(p, f);
                if best == NONE || v < bestv {
                    best = f;
                    bestv = v;
                }
            }
        }
    }
    best
}

fn jfa_codes(geo: &Geo, mask: &[u8], seed_nz: bool, steps: &[u32]) -> Vec<u32> {
    let w = geo.n[0] as usize;
    let h = geo.n[1] as usize;
    let mut cur: Vec<u32> = Vec::new();
    for (i, &k) in steps.iter().enumerate() {
        let mut next = vec![NONE; geo.len()];
        let prev = &cur;
        next.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
            let (y, z) = ((row % h) as u32, (row / h) as u32);
            for (x, o) in out.iter_mut().enumerate() {
                *o = jfa_element(geo, mask, prev, i == 0, seed_nz, [x as u32, y, z], k as i64);
            }
        });
        cur = next;
    }
    cur
}

fn danielsson_codes(geo: &Geo, mask: &[u8], seed_nz: bool) -> Vec<u32> {
    let [w, h, d] = geo.n.map(|v| v as usize);
    let mut feat: Vec<u32> = (0..geo.len())
        .map(|q| {
            if is_seed(mask[q], seed_nz) {
                geo.code(geo.xyz(q))
            } else {
                NONE
            }
        })
        .collect();
    let mut val: Vec<u32> = feat
        .iter()
        .map(|&f| if f == NONE { VNONE } else { 0 })
        .collect();
    let idx = |x: usize, y: usize, z: usize| (z * h + y) * w + x;
    // Takes the neighbour's seed where it is nearer (ties to the smaller code, as in the exact
    // transform).
    let relax = |feat: &mut [u32], val: &mut [u32], q: usize, nq: usize| {
        let f = feat[nq];
        if f == NONE || f == feat[q] {
            return;
        }
        let v = geo.dist2_code(geo.xyz(q), f);
        if feat[q] == NONE || v < val[q] || (v == val[q] && f < feat[q]) {
            feat[q] = f;
            val[q] = v;
        }
    };
    // Positions of one sweep along an axis: twice round where it wraps, so seeds cross the seam.
    let sweep = |n: usize, wrap: bool, forward: bool| -> Vec<(usize, Option<usize>)> {
        let steps = if wrap && n > 1 { 2 * n } else { n };
        (0..steps)
            .map(|i| {
                let p = if forward { i % n } else { n - 1 - i % n };
                let from = if forward {
                    if p > 0 {
                        Some(p - 1)
                    } else if wrap && n > 1 {
                        Some(n - 1)
                    } else {
                        None
                    }
                } else if p + 1 < n {
                    Some(p + 1)
                } else if wrap && n > 1 {
                    Some(0)
                } else {
                    None
                };
                (p, from)
            })
            .collect()
    };
    let xs = [sweep(w, geo.wrap[0], true), sweep(w, geo.wrap[0], false)];
    let ys = [sweep(h, geo.wrap[1], true), sweep(h, geo.wrap[1], false)];
    // A 2D grid gets Danielsson's two passes; a volume a forward and a backward sweep along z.
    let zs = if d > 1 {
        vec![sweep(d, geo.wrap[2], true), sweep(d, geo.wrap[2], false)]
    } else {
        vec![sweep(d, geo.wrap[2], true)]
    };
    for zsweep in &zs {
        for &(z, from) in zsweep {
            if let Some(fz) = from {
                for y in 0..h {
                    for x in 0..w {
                        relax(&mut feat, &mut val, idx(x, y, z), idx(x, y, fz));
                    }
                }
            }
            for ysweep in &ys {
                for &(y, from) in ysweep {
                    if let Some(fy) = from {
                        for x in 0..w {
                            relax(&mut feat, &mut val, idx(x, y, z), idx(x, fy, z));
                        }
                    }
                    for xsweep in &xs {
                        for &(x, from) in xsweep {
                            if let Some(fx) = from {
                                relax(&mut feat, &mut val, idx(x, y, z), idx(fx, y, z));
                            }
                        }
                    }
                }
            }
        }
    }
    feat
}

/// Refuses a grid the transforms cannot take, with the reason.
pub fn check(mask: &Mask, opts: &Options) -> Result<()> {
    Geo::new(mask.grid(), opts).map(|_| ())
}
