// Spatial hash grid lookups, for a kernel of one's own that visits each point's neighbours
// after kernels::hash built the grid in the same submit. Declare, with any binding numbers,
//
//   @group(0) @binding(0) var<uniform> grid: HashGrid;                        // GridPlan::params
//   @group(0) @binding(1) var<storage, read> hash_ranges: array<vec2<u32>>;   // GridPlan::ranges
//   @group(0) @binding(2) var<storage, read> sorted: array<vec4<f32>>;        // GridPlan::sorted
//
// (the name `hash_ranges` is the one this file reads), then loop over the 27 cells around p:
//
//   let c = hash_cell_coord(grid, p);
//   for (var k = 0u; k < 27u; k++) {
//       let r = hash_neighbor_range(grid, c, k);
//       for (var j = r.x; j < r.y; j++) {
//           let q = sorted[j].xyz;   // GridPlan::order[j] is its index in the input
//       }
//   }
//
// Every point whose cell coordinate differs from p's by at most one on each axis is visited
// exactly once: with cell size >= r, every point within r of p (module docs: rounding). A
// hashed grid also visits the points of cells that share a table entry with those 27, which a
// distance test drops; entries shared among the 27 themselves are visited once.

struct HashGrid {
    // Cell (0, 0, 0) starts here.
    origin: vec3<f32>,
    // 1 / cell size, rounded to f32.
    inv_cell: f32,
    // Dense: cells per axis.
    dims: vec3<u32>,
    // Hashed: table entries - 1 (a power of two less one); dense: 0.
    mask: u32,
    // Points.
    n: u32,
    // Table entries: dims.x * dims.y * dims.z, or the hashed table's size.
    cells: u32,
    // 1: hashed; 0: dense.
    hashed: u32,
    pad: u32,
}

// What hash_neighbor returns for a cell it skips.
const HASH_SKIP: u32 = 0xffffffffu;

// The cell coordinate of p: floor((p - origin) * inv_cell), clamped into a dense grid (points
// outside it belong to its border cells).
fn hash_cell_coord(g: HashGrid, p: vec3<f32>) -> vec3<i32> {
    let f = clamp(floor((p - g.origin) * g.inv_cell), vec3<f32>(-1073741824.0), vec3<f32>(1073741824.0));
    let c = vec3<i32>(f);
    if g.hashed == 0u {
        return clamp(c, vec3<i32>(0), vec3<i32>(g.dims) - vec3<i32>(1));
    }
    return c;
}

// The table entry of cell coordinate c (dense: in the grid; hashed: any).
fn hash_cell_index(g: HashGrid, c: vec3<i32>) -> u32 {
    if g.hashed == 0u {
        let u = vec3<u32>(c);
        return u.x + g.dims.x * (u.y + g.dims.y * u.z);
    }
    let u = bitcast<vec3<u32>>(c);
    return ((u.x * 73856093u) ^ (u.y * 19349663u) ^ (u.z * 83492791u)) & g.mask;
}

// The table entry of point p's cell.
fn hash_cell_of(g: HashGrid, p: vec3<f32>) -> u32 {
    return hash_cell_index(g, hash_cell_coord(g, p));
}

// The offset (-1, 0 or 1 per axis) of the k-th of the 27 cells around a cell.
fn hash_offset(k: u32) -> vec3<i32> {
    return vec3<i32>(i32(k % 3u), i32((k / 3u) % 3u), i32(k / 9u)) - vec3<i32>(1);
}

// The table entry of the k-th (0 to 26) cell around c, or HASH_SKIP where it lies outside a
// dense grid or (hashed) shares its entry with an earlier one of the 27.
fn hash_neighbor(g: HashGrid, c: vec3<i32>, k: u32) -> u32 {
    let d = c + hash_offset(k);
    if g.hashed == 0u {
        if any(d < vec3<i32>(0)) || any(d >= vec3<i32>(g.dims)) {
            return HASH_SKIP;
        }
        return hash_cell_index(g, d);
    }
    let e = hash_cell_index(g, d);
    for (var j = 0u; j < k; j++) {
        if hash_cell_index(g, c + hash_offset(j)) == e {
            return HASH_SKIP;
        }
    }
    return e;
}

// The range [x, y) of the sorted points in the k-th cell around c (empty where skipped).
fn hash_neighbor_range(g: HashGrid, c: vec3<i32>, k: u32) -> vec2<u32> {
    let e = hash_neighbor(g, c, k);
    if e == HASH_SKIP {
        return vec2<u32>(0u);
    }
    return hash_ranges[e];
}
