// Shadow lookups against a linear-depth shadow map (`shadow_map`: R32Uint holding the f32 bits
// of the distance along the light's axis of the nearest surface per texel; integer targets are
// the ones every backend renders to, GL included), for the uniform `F` the includer declares.
//
// Coordinates: a point's light-view position `v` has forward depth `z = -v.z` and tangent
// coordinates `t = v.xy / z`; the map covers `|t| <= tan` (lmap.x). Every tap compares the map's
// depth at a texel with the receiver's depth on the same ray (through the texel's centre), taken
// from the receiver's plane (its face normal): the receiver-plane depth bias, exact for flat
// receivers, so the constant bias left is a small share of the depth (lopt.z).
#include "raster/types.wgsl"

const NO_BLOCKER: f32 = 1e30;
const GOLDEN_ANGLE: f32 = 2.39996323;

// A receiver in one map's view: tangent coordinates, depth and its plane `dot(n, x) = np`.
struct Receiver {
    t: vec2<f32>,
    z: f32,
    n: vec3<f32>,
    np: f32,
}

// `p` and its face normal `n` (world) in the view of a map whose eye sits `off` from the light's
// centre, across the light's axis.
fn receiver(p: vec3<f32>, n: vec3<f32>, off: vec2<f32>) -> Receiver {
    let m = light_matrix(F);
    let v = (m * vec4<f32>(p, 1.0)).xyz - vec3<f32>(off, 0.0);
    let nl = (m * vec4<f32>(n, 0.0)).xyz;
    let z = max(-v.z, 1e-6);
    var r: Receiver;
    r.t = v.xy / z;
    r.z = z;
    r.n = nl;
    r.np = dot(nl, v);
    return r;
}

// The receiver's depth on the ray of tangent coordinates `t`: its plane there, or its own depth
// where the plane is seen edge-on (or the plane's answer is far off).
fn receiver_depth(r: Receiver, t: vec2<f32>) -> f32 {
    let den = dot(r.n, vec3<f32>(t, -1.0));
    if abs(den) > 1e-6 {
        let z = r.np / den;
        if z > 0.5 * r.z && z < 2.0 * r.z {
            return z;
        }
    }
    return r.z;
}

fn map_side() -> i32 {
    return i32(F.lmap.w);
}

// The texel holding tangent coordinates `t` (may be outside the map).
fn map_texel(t: vec2<f32>) -> vec2<i32> {
    let uv = vec2<f32>(0.5 + 0.5 * t.x / F.lmap.x, 0.5 - 0.5 * t.y / F.lmap.x);
    return vec2<i32>(floor(uv * F.lmap.w));
}

fn texel_center(tx: vec2<i32>) -> vec2<f32> {
    let uv = (vec2<f32>(tx) + 0.5) / F.lmap.w;
    return vec2<f32>((uv.x * 2.0 - 1.0) * F.lmap.x, (1.0 - uv.y * 2.0) * F.lmap.x);
}

// The map's depth at a texel; outside the map nothing blocks.
fn map_depth(tx: vec2<i32>) -> f32 {
    let s = map_side();
    if any(tx < vec2<i32>(0)) || any(tx >= vec2<i32>(s)) {
        return NO_BLOCKER;
    }
    return bitcast<f32>(textureLoad(shadow_map, tx, 0).x);
}

// The depth of the blocker at texel `tx`, or NO_BLOCKER where it does not block `r`.
fn blocker_at(r: Receiver, tx: vec2<i32>) -> f32 {
    let d = map_depth(tx);
    let zr = receiver_depth(r, texel_center(tx));
    return select(NO_BLOCKER, d, d < zr * (1.0 - F.lopt.z));
}

fn vis_hard(r: Receiver) -> f32 {
    return select(1.0, 0.0, blocker_at(r, map_texel(r.t)) < NO_BLOCKER);
}

// Sample `i` of `n` over the light's shape, in [-1, 1]^2 (square) or the unit disc, turned by
// the pixel's `rot` in [0, 1): a toroidal shift of an R2 sequence for the square (it stays a
// square), a rotation of a Vogel spiral for the disc.
fn pattern(i: u32, n: u32, rot: f32) -> vec2<f32> {
    if F.lopt.y < 0.5 {
        let a = fract(vec2<f32>(0.5, 0.5) + f32(i) * vec2<f32>(0.75487766, 0.56984029) + rot);
        return a * 2.0 - 1.0;
    }
    let radius = sqrt((f32(i) + 0.5) / f32(n));
    let theta = f32(i) * GOLDEN_ANGLE + rot * 6.28318531;
    return radius * vec2<f32>(cos(theta), sin(theta));
}

// The lit share of `n` taps over a pattern of half-width `radius` (tangent units).
fn vis_filter(r: Receiver, radius: f32, n: u32, rot: f32) -> f32 {
    var lit = 0u;
    for (var i = 0u; i < n; i++) {
        let tx = map_texel(r.t + pattern(i, n, rot) * radius);
        lit += select(1u, 0u, blocker_at(r, tx) < NO_BLOCKER);
    }
    return f32(lit) / f32(max(n, 1u));
}

fn texel_tan() -> f32 {
    return 2.0 * F.lmap.x / F.lmap.w;
}

fn vis_pcf(r: Receiver, rot: f32) -> f32 {
    return vis_filter(r, F.lopt.w * texel_tan(), F.counts.z, rot);
}

// Percentage-closer soft shadows: the blockers within the region the light's extent can see
// from the receiver, their mean depth, the penumbra it gives, and a filter that wide.
fn vis_pcss(r: Receiver, rot: f32) -> f32 {
    let half = 0.5 * F.lopt.x;
    // A blocker at depth d is seen across half * (1/d - 1/z_r); the nearest one can be is `near`.
    let search = max(half * (1.0 / F.lmap.y - 1.0 / r.z), 0.5 * texel_tan());
    var sum = 0.0;
    var count = 0u;
    let nb = F.counts.y;
    for (var i = 0u; i < nb; i++) {
        let d = blocker_at(r, map_texel(r.t + pattern(i, nb, rot) * search));
        if d < NO_BLOCKER {
            sum += d;
            count++;
        }
    }
    if count == 0u {
        return 1.0;
    }
    let db = sum / f32(count);
    // Penumbra w = (z_r - d_b) * w_light / d_b at the receiver, z_r times this in tangent units.
    let radius = max(half * (r.z - db) / (db * r.z), 0.5 * texel_tan());
    return vis_filter(r, radius, F.counts.z, fract(rot + 0.5));
}

// Interleaved gradient noise: a per-pixel rotation in [0, 1).
fn pixel_rotation(px: vec2<f32>) -> f32 {
    return fract(52.9829189 * fract(dot(floor(px), vec2<f32>(0.06711056, 0.00583715))));
}

// The visibility of the light's centre map's technique (none, hard, pcf, pcss) at `p`.
fn visibility(p: vec3<f32>, n: vec3<f32>, px: vec2<f32>) -> f32 {
    let tech = F.counts.x;
    if tech == 0u {
        return 1.0;
    }
    let r = receiver(p, n, vec2<f32>(0.0));
    if tech == 1u {
        return vis_hard(r);
    }
    let rot = pixel_rotation(px);
    if tech == 2u {
        return vis_pcf(r, rot);
    }
    return vis_pcss(r, rot);
}
