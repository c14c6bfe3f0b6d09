// The sign by the generalised winding number (sdf/winding.rs): every voxel whose winding number
// is above 1/2 is negated. The hierarchy is traversed with a stack: a node whose ball is far
// (|c - q| > BETA r) counts by its expansion to second order (with d = c - q:
// N . d / |d|^3 + tr(M) / |d|^3 - 3 d^T M d / |d|^5), a near leaf sums its triangles' solid
// angles, a near inner node is opened. A workgroup is a block of BLOCK^3 voxels that opens the
// same nodes, those near any of its voxels (|c - centre| <= BETA r + radius of the block), so
// that its invocations walk the tree in step.
#include "gpgpu/index.wgsl"
#include "distmap/sdf/common.wgsl"

@group(0) @binding(0) var<uniform> p: SdfParams;
// Five a node: (c, r), (N, M00), (M01, M02, M10, M11), (M12, M20, M21, M22), (start, count)
// as bits.
@group(0) @binding(1) var<storage, read> nodes: array<vec4<f32>>;
// The triangles in leaf order, nine floats each.
@group(0) @binding(2) var<storage, read> tris: array<f32>;
@group(0) @binding(3) var<storage, read_write> out: array<f32>;

override BETA: f32;
const BLOCK: u32 = 4u;
// The depth of the deepest tree the stack holds.
const STACK: u32 = 64u;

fn tri_corner(t: u32, k: u32) -> vec3<f32> {
    let i = 9u * t + 3u * k;
    return vec3<f32>(tris[i], tris[i + 1u], tris[i + 2u]);
}

fn solid_angle(q: vec3<f32>, a0: vec3<f32>, b0: vec3<f32>, c0: vec3<f32>) -> f32 {
    let a = a0 - q;
    let b = b0 - q;
    let c = c0 - q;
    let la = length(a);
    let lb = length(b);
    let lc = length(c);
    let num = dot(a, cross(b, c));
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    return 2.0 * atan2(num, den);
}

fn winding(q: vec3<f32>, centre: vec3<f32>, radius: f32) -> f32 {
    var stack: array<u32, STACK>;
    var top = 1u;
    stack[0] = 0u;
    var sum = 0.0;
    while top > 0u {
        top -= 1u;
        let i = stack[top];
        let cr = nodes[5u * i];
        if length(cr.xyz - centre) > BETA * cr.w + radius {
            let d = cr.xyz - q;
            let l2 = dot(d, d);
            let l = sqrt(l2);
            let n = nodes[5u * i + 1u];
            let m1 = nodes[5u * i + 2u];
            let m2 = nodes[5u * i + 3u];
            let r0 = vec3<f32>(n.w, m1.x, m1.y);
            let r1 = vec3<f32>(m1.z, m1.w, m2.x);
            let r2 = vec3<f32>(m2.y, m2.z, m2.w);
            let md = vec3<f32>(dot(r0, d), dot(r1, d), dot(r2, d));
            let l3 = l2 * l;
            sum += (dot(n.xyz, d) + r0.x + r1.y + r2.z) / l3 - 3.0 * dot(d, md) / (l3 * l2);
            continue;
        }
        let sc = bitcast<vec2<u32>>(nodes[5u * i + 4u].xy);
        if sc.y > 0u {
            for (var t = sc.x; t < sc.x + sc.y; t++) {
                sum += solid_angle(q, tri_corner(t, 0u), tri_corner(t, 1u), tri_corner(t, 2u));
            }
        } else if top + 2u <= STACK {
            stack[top] = sc.x + 1u;
            stack[top + 1u] = sc.x;
            top += 2u;
        }
    }
    return sum / (4.0 * 3.14159265358979);
}

@compute @workgroup_size(4, 4, 4)
fn winding_sign(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
) {
    let c = wid * BLOCK + lid;
    let half = 0.5 * f32(BLOCK - 1u);
    let v = sdf_vox(p);
    let centre = sdf_lo(p) + (vec3<f32>(wid * BLOCK) + (half + 0.5)) * v;
    let w = winding(sdf_centre(p, c), centre, length(half * v));
    // Voxels of an edge block past the box walk the tree with the others, and write nothing.
    if all(c < sdf_dims(p)) && w > 0.5 {
        let i = c.x + p.nx * (c.y + p.ny * c.z);
        out[i] = -abs(out[i]);
    }
}
