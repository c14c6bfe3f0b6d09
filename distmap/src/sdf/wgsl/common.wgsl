// What every pass of the mesh SDF bake shares: the box, the triangles, the closest point of a
// triangle (the same f32 arithmetic as sdf/geom.rs) and the voxels a triangle's grown box
// covers. A file that reads triangles declares `corners` (9 floats a triangle) and `corner`
// (storage pointers cannot be passed to functions).

struct SdfParams {
    lo_x: f32,
    lo_y: f32,
    lo_z: f32,
    tris: u32,
    vox_x: f32,
    vox_y: f32,
    vox_z: f32,
    // Band radius, mesh units.
    band: f32,
    nx: u32,
    ny: u32,
    nz: u32,
    voxels: u32,
}

// Distances and triangle ids are stored inverted (!bits, !id) so that a buffer cleared to zero
// holds "none", and an atomic maximum keeps the smallest distance and the lowest id.
const SDF_NONE: u32 = 0u;

fn sdf_lo(p: SdfParams) -> vec3<f32> {
    return vec3<f32>(p.lo_x, p.lo_y, p.lo_z);
}

fn sdf_vox(p: SdfParams) -> vec3<f32> {
    return vec3<f32>(p.vox_x, p.vox_y, p.vox_z);
}

fn sdf_dims(p: SdfParams) -> vec3<u32> {
    return vec3<u32>(p.nx, p.ny, p.nz);
}

fn sdf_centre(p: SdfParams, c: vec3<u32>) -> vec3<f32> {
    return sdf_lo(p) + (vec3<f32>(c) + 0.5) * sdf_vox(p);
}

fn sdf_coord(p: SdfParams, v: u32) -> vec3<u32> {
    return vec3<u32>(v % p.nx, (v / p.nx) % p.ny, v / (p.nx * p.ny));
}

// The closest point of triangle abc to q (xyz) and its feature (w: 0 the face, 1..3 the
// corners a, b, c, 4..6 the edges ab, bc, ca).
fn sdf_closest(q: vec3<f32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> vec4<f32> {
    let ab = b - a;
    let ac = c - a;
    let ap = q - a;
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return vec4<f32>(a, 1.0);
    }
    let bp = q - b;
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return vec4<f32>(b, 2.0);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return vec4<f32>(a + v * ab, 4.0);
    }
    let cp = q - c;
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return vec4<f32>(c, 3.0);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return vec4<f32>(a + w * ac, 6.0);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return vec4<f32>(b + w * (c - b), 5.0);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    return vec4<f32>(a + ab * v + ac * w, 0.0);
}

// The voxels whose centres lie in triangle abc's bounding box grown by the band: first and
// last index per axis (first > last: none).
struct SdfRange {
    first: vec3<i32>,
    last: vec3<i32>,
}

fn sdf_range(p: SdfParams, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> SdfRange {
    let lo = (min(min(a, b), c) - p.band - sdf_lo(p)) / sdf_vox(p) - 0.5;
    let hi = (max(max(a, b), c) + p.band - sdf_lo(p)) / sdf_vox(p) - 0.5;
    let n = vec3<i32>(sdf_dims(p)) - 1;
    // Clamped in f32 first, so boxes far outside the domain do not overflow i32.
    let first = vec3<i32>(ceil(clamp(lo, vec3<f32>(-1.0), vec3<f32>(n + 1))));
    let last = vec3<i32>(floor(clamp(hi, vec3<f32>(-1.0), vec3<f32>(n + 1))));
    return SdfRange(max(first, vec3<i32>(0)), min(last, n));
}

// Rows of voxels (along x) in a range.
fn sdf_rows(r: SdfRange) -> u32 {
    if any(r.first > r.last) {
        return 0u;
    }
    let span = r.last - r.first + 1;
    return u32(span.y) * u32(span.z);
}
