//! The CPU twin of the spatial hash grid: the specification and the tests' oracle, and a
//! brute-force neighbour search.

use super::{GridSpec, Layout};

/// Point `p`'s cell coordinate (the same f32 operations as `hash_cell_coord`).
pub fn cell_coord(spec: &GridSpec, p: [f32; 3]) -> [i32; 3] {
    let inv = 1.0 / spec.cell;
    let c: [i32; 3] = std::array::from_fn(|a| {
        ((p[a] - spec.origin[a]) * inv)
            .floor()
            .clamp(-1_073_741_824.0, 1_073_741_824.0) as i32
    });
    match spec.layout {
        Layout::Dense { dims } => std::array::from_fn(|a| c[a].clamp(0, dims[a] as i32 - 1)),
        Layout::Hashed { .. } => c,
    }
}

/// The table entry of cell coordinate `c`.
pub fn cell_index(spec: &GridSpec, c: [i32; 3]) -> u32 {
    match spec.layout {
        Layout::Dense { dims } => c[0] as u32 + dims[0] * (c[1] as u32 + dims[1] * c[2] as u32),
        Layout::Hashed { entries } => {
            let h = (c[0] as u32).wrapping_mul(73_856_093)
                ^ (c[1] as u32).wrapping_mul(19_349_663)
                ^ (c[2] as u32).wrapping_mul(83_492_791);
            h & (entries - 1)
        }
    }
}

/// Point `p`'s table entry.
pub fn cell_of(spec: &GridSpec, p: [f32; 3]) -> u32 {
    cell_index(spec, cell_coord(spec, p))
}

/// A built grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The sorted points' table entries (ascending).
    pub cells: Vec<u32>,
    /// The sorted points' indices in the input.
    pub order: Vec<u32>,
    /// Per table entry, the `[start, end)` of its sorted points (`[0, 0]` when empty).
    pub ranges: Vec<[u32; 2]>,
    /// The points in sorted order.
    pub sorted: Vec<[f32; 4]>,
}

/// The grid of `points`: a stable sort of the points by table entry, and each entry's range.
pub fn build(points: &[[f32; 4]], spec: &GridSpec) -> Grid {
    let keys: Vec<u32> = points
        .iter()
        .map(|p| cell_of(spec, [p[0], p[1], p[2]]))
        .collect();
    let mut order: Vec<u32> = (0..points.len() as u32).collect();
    order.sort_by_key(|&i| keys[i as usize]);
    let cells: Vec<u32> = order.iter().map(|&i| keys[i as usize]).collect();
    let mut ranges = vec![[0u32; 2]; spec.entries() as usize];
    for (i, &c) in cells.iter().enumerate() {
        if i == 0 || cells[i - 1] != c {
            ranges[c as usize][0] = i as u32;
        }
        ranges[c as usize][1] = i as u32 + 1;
    }
    let sorted = order.iter().map(|&i| points[i as usize]).collect();
    Grid {
        cells,
        order,
        ranges,
        sorted,
    }
}

/// The table entries of the 27 cells around `c` that a query visits, in the include's order:
/// those inside a dense grid, each hashed entry once.
pub fn neighbor_entries(spec: &GridSpec, c: [i32; 3]) -> Vec<u32> {
    let mut v: Vec<u32> = Vec::with_capacity(27);
    for k in 0..27 {
        let d = [c[0] + k % 3 - 1, c[1] + (k / 3) % 3 - 1, c[2] + k / 9 - 1];
        match spec.layout {
            Layout::Dense { dims } => {
                if (0..3).all(|a| d[a] >= 0 && d[a] < dims[a] as i32) {
                    v.push(cell_index(spec, d));
                }
            }
            Layout::Hashed { .. } => {
                let e = cell_index(spec, d);
                if !v.contains(&e) {
                    v.push(e);
                }
            }
        }
    }
    v
}

/// The indices of the points within `r` of point `i` (itself excluded), found through the
/// grid, ascending.
pub fn neighbors(grid: &Grid, spec: &GridSpec, points: &[[f32; 4]], i: usize, r: f32) -> Vec<u32> {
    let p = points[i];
    let mut v = Vec::new();
    for e in neighbor_entries(spec, cell_coord(spec, [p[0], p[1], p[2]])) {
        let [s, t] = grid.ranges[e as usize];
        for j in s..t {
            let q = grid.order[j as usize];
            if q as usize != i && dist2(p, points[q as usize]) <= r * r {
                v.push(q);
            }
        }
    }
    v.sort_unstable();
    v
}

/// Squared distance in f32.
pub fn dist2(p: [f32; 4], q: [f32; 4]) -> f32 {
    let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Every point's neighbours within `r` (itself excluded) by comparing all pairs: O(N^2).
pub fn brute_force(points: &[[f32; 4]], r: f32) -> Vec<Vec<u32>> {
    (0..points.len())
        .map(|i| {
            (0..points.len() as u32)
                .filter(|&j| j as usize != i && dist2(points[i], points[j as usize]) <= r * r)
                .collect()
        })
        .collect()
}
