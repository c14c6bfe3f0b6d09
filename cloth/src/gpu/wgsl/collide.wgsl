// Collider distances, normals and surface motion, shared by the grid's and the mesh cloth's
// modules: the includer declares `volume_data` (the mesh colliders' fields) before it.
#include "cloth/types.wgsl"

// Some collider is a mesh: the field sampling is compiled in (it costs registers in every
// kernel that tests colliders, used or not).
override MESH_COLLIDERS: bool = false;
// Some collider turns on its path: friction takes each surface point's own motion.
override TURNING: bool = false;

// A mesh collider's field at body point b: the trilinear interpolant (w) and the direction of
// its gradient (xyz); beyond the voxel centres' box, the value at its nearest point plus the
// distance to it. The host keeps every index within the field (at least 2 voxels an axis).
fn volume_sample(c: Collider, b: vec3<f32>) -> vec4<f32> {
    let n = c.dims.xyz;
    let inv = c.grid.xyz;
    let u = (b - c.axis.xyz) * inv - vec3<f32>(0.5);
    let uc = clamp(u, vec3<f32>(0.0), vec3<f32>(n - 1u));
    let i0 = min(vec3<u32>(floor(uc)), max(n, vec3<u32>(2u)) - 2u);
    let f = uc - vec3<f32>(i0);
    let nx = n.x;
    let nxy = n.x * n.y;
    let base = c.dims.w + i0.z * nxy + i0.y * nx + i0.x;
    let v000 = volume_data[base];
    let v100 = volume_data[base + 1u];
    let v010 = volume_data[base + nx];
    let v110 = volume_data[base + nx + 1u];
    let v001 = volume_data[base + nxy];
    let v101 = volume_data[base + nxy + 1u];
    let v011 = volume_data[base + nxy + nx];
    let v111 = volume_data[base + nxy + nx + 1u];
    let x00 = mix(v000, v100, f.x);
    let x10 = mix(v010, v110, f.x);
    let x01 = mix(v001, v101, f.x);
    let x11 = mix(v011, v111, f.x);
    let y0 = mix(x00, x10, f.y);
    let y1 = mix(x01, x11, f.y);
    let d = mix(y0, y1, f.z);
    let gx = mix(mix(v100 - v000, v110 - v010, f.y), mix(v101 - v001, v111 - v011, f.y), f.z);
    let gy = mix(x10 - x00, x11 - x01, f.z);
    let gz = y1 - y0;
    let out = (u - uc) / inv;
    let lo = length(out);
    if lo > 0.0 { return vec4<f32>(out / lo, d + lo); }
    let g = vec3<f32>(gx, gy, gz) * inv;
    let gl = length(g);
    if !(gl > EPS_LEN) { return vec4<f32>(0.0, 1.0, 0.0, d); }
    return vec4<f32>(g / gl, d);
}

// How far the collider's surface at x moved over the substep: a turning body's differs from
// point to point (the body point at x now was at R0^T R1 (x - c1) + c0), the others' is delta.
fn collider_motion(c: Collider, x: vec3<f32>) -> vec3<f32> {
    if !TURNING || (c.kind != 4u && c.kind != 5u) { return c.delta.xyz; }
    let q = x - c.center.xyz;
    let b = vec3<f32>(dot(c.rot[0].xyz, q), dot(c.rot[1].xyz, q), dot(c.rot[2].xyz, q));
    let c0 = vec3<f32>(c.prev_rot[0].w, c.prev_rot[1].w, c.prev_rot[2].w);
    let was = c.prev_rot[0].xyz * b.x + c.prev_rot[1].xyz * b.y + c.prev_rot[2].xyz * b.z + c0;
    return x - was;
}

// Signed distance (w) and outward normal (xyz) of a collider at x.
fn collider_sdf(c: Collider, x: vec3<f32>) -> vec4<f32> {
    switch c.kind {
        case 0u: { return round_sdf(x - c.center.xyz, c.radius); }
        case 1u: {
            let a = c.center.xyz;
            let ab = c.axis.xyz - a;
            let l2 = dot(ab, ab);
            var t = 0.0;
            if l2 > 1e-20 { t = clamp(dot(x - a, ab) / l2, 0.0, 1.0); }
            return round_sdf(x - (a + ab * t), c.radius);
        }
        case 2u: {
            let n = c.axis.xyz;
            return vec4<f32>(n, dot(x - c.center.xyz, n));
        }
        case 3u: { return box_sdf(x - c.center.xyz, c.axis.xyz); }
        case 4u: {
            let q = x - c.center.xyz;
            let r0 = c.rot[0].xyz;
            let r1 = c.rot[1].xyz;
            let r2 = c.rot[2].xyz;
            let r = box_sdf(vec3<f32>(dot(r0, q), dot(r1, q), dot(r2, q)), c.axis.xyz);
            return vec4<f32>(r0 * r.x + r1 * r.y + r2 * r.z, r.w);
        }
        case 5u: {
            if !MESH_COLLIDERS { return vec4<f32>(0.0, 1.0, 0.0, 3.0e38); }
            let q = x - c.center.xyz;
            let r0 = c.rot[0].xyz;
            let r1 = c.rot[1].xyz;
            let r2 = c.rot[2].xyz;
            let r = volume_sample(c, vec3<f32>(dot(r0, q), dot(r1, q), dot(r2, q)));
            return vec4<f32>(r0 * r.x + r1 * r.y + r2 * r.z, r.w - c.radius);
        }
        default: { return vec4<f32>(0.0, 1.0, 0.0, 3.0e38); }
    }
}

