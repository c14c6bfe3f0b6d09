// Cloth types and helpers shared by the solver's modules; mirrors cloth::model and
// cloth::cpu::kernels (see those for the why of each formula).

struct SimParams {
    width: u32, height: u32, flags: u32, collider_count: u32,
    h: f32, damping: f32, omega: f32, thickness: f32,
    gravity: vec4<f32>,
    stiffness: vec4<f32>,
    alpha: vec4<f32>,
    spacing: vec4<f32>,
    wind: vec4<f32>,
    aero: vec4<f32>,
    turb_phase: vec4<f32>,
    turb_kx: vec4<f32>,
    turb_ky: vec4<f32>,
    limits: vec4<f32>,
    world_count: u32, world_rows: u32, collider_first: u32, pad_world: u32,
}

struct Collider {
    kind: u32, friction: f32, radius: f32, pad: u32,
    center: vec4<f32>,
    axis: vec4<f32>,
    // Oriented box and mesh: rows of the world-to-body rotation.
    rot: array<vec4<f32>, 3>,
    delta: vec4<f32>,
    // Oriented box and mesh: rot at the substep's start; w: the centre then.
    prev_rot: array<vec4<f32>, 3>,
    // Mesh: 1 / voxel size; voxels per axis and (w) the first value's index in volume_data.
    grid: vec4<f32>,
    dims: vec4<u32>,
}

const NONE: u32 = 0xffffffffu;
const EPS_LEN: f32 = 1e-12;
const DIRS: u32 = 12u;

// Grid offset of direction d: 0-3 structural (+-1,0),(0,+-1); 4-7 shear (+1,+1),(-1,-1),
// (+1,-1),(-1,+1); 8-11 bending, twice the structural ones.
fn dir_offset(d: u32) -> vec2<i32> {
    let k = d & 3u;
    let t = d >> 2u;
    let s = select(1, -1, (k & 1u) == 1u);
    if t == 1u {
        if k < 2u { return vec2<i32>(s, s); }
        return vec2<i32>(s, -s);
    }
    let m = select(1, 2, t == 2u) * s;
    if k < 2u { return vec2<i32>(m, 0); }
    return vec2<i32>(0, m);
}

// Rest length of the constraint in direction d on a grid of spacings s = (dx, dy, diagonal, -):
// dx or dy structural, the diagonal shear, twice dx or dy bending.
fn rest_len(s: vec4<f32>, d: u32) -> f32 {
    let t = d >> 2u;
    if t == 1u { return s.z; }
    let a = select(s.x, s.y, (d & 2u) != 0u);
    return select(a, 2.0 * a, t == 2u);
}

// Neighbour index in direction d, or NONE outside the grid.
fn neighbour(x: u32, y: u32, d: u32, w: u32, h: u32) -> u32 {
    let o = dir_offset(d);
    let nx = i32(x) + o.x;
    let ny = i32(y) + o.y;
    if nx < 0 || ny < 0 || nx >= i32(w) || ny >= i32(h) { return NONE; }
    return u32(ny) * w + u32(nx);
}

fn round_sdf(d: vec3<f32>, r: f32) -> vec4<f32> {
    let l = length(d);
    if !(l > EPS_LEN) { return vec4<f32>(0.0, 1.0, 0.0, -r); }
    return vec4<f32>(d / l, l - r);
}

// Box at the origin with half extents e: exact outside, nearest face inside. xyz normal, w distance.
fn box_sdf(q: vec3<f32>, e: vec3<f32>) -> vec4<f32> {
    let a = abs(q) - e;
    let sg = select(vec3<f32>(1.0), vec3<f32>(-1.0), q < vec3<f32>(0.0));
    if a.x > 0.0 || a.y > 0.0 || a.z > 0.0 {
        let m = max(a, vec3<f32>(0.0));
        let l = length(m);
        if !(l > EPS_LEN) { return vec4<f32>(0.0, 1.0, 0.0, 0.0); }
        return vec4<f32>(sg * m / l, l);
    }
    if a.x >= a.y && a.x >= a.z { return vec4<f32>(sg.x, 0.0, 0.0, a.x); }
    if a.y >= a.z { return vec4<f32>(0.0, sg.y, 0.0, a.y); }
    return vec4<f32>(0.0, 0.0, sg.z, a.z);
}

