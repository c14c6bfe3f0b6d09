//! A spatial hash grid: N points binned into cells of one size, sorted by cell, with each cell's
//! range of sorted points, so that a kernel visits a point's neighbours in a few lines.
//!
//! - **Cells**: point `p`'s cell coordinate is `floor((p - origin) * inv_cell)` per axis, in f32
//!   (`inv_cell = 1 / cell` rounded to f32; a subtraction and a product, correctly rounded on the
//!   GPU as on the CPU, so the twin agrees cell for cell). A **dense** grid ([`GridSpec::dense`])
//!   has `dims` cells per axis, indexed `x + dims.x (y + dims.y z)`; points outside it belong to
//!   its border cells (clamped), so it stays correct, only slower, for points past its bounds.
//!   A **hashed** grid ([`GridSpec::hashed`]: unbounded domains) maps cell coordinates into a
//!   table of a power of two entries, at least 2N by default, by Teschner et al.'s hash.
//! - **Build** ([`GridBuilder::plan`]): one kernel writes each point's table entry, the sort
//!   ([`crate::sort`]) sorts (entry, index) pairs over just the bits the entries have (a grid of
//!   2^20 cells sorts in 3 passes), one kernel writes each entry's `[start, end)` of sorted
//!   points into cleared ranges (empty entries stay `[0, 0)`), one gathers the points in sorted
//!   order. Points with equal entries keep their input order.
//! - **Neighbours**: `kernels/hash/neighbors.wgsl` gives a kernel of one's own `hash_cell_coord`,
//!   `hash_cell_of`, and `hash_neighbor_range(grid, c, k)` for the 27 cells around a cell (the
//!   include's header shows the loop). Each point whose cell coordinate differs by at most one
//!   per axis from the query's is visited exactly once: cells outside a dense grid are skipped,
//!   and in a hashed grid a table entry shared by two of the 27 cells is visited once (entries
//!   shared with farther cells bring points a distance test drops).
//!
//! With `cell >= r`, every point within `r` of a query is in those 27 cells, up to rounding:
//! the cell coordinates are computed in f32, so a pair at a distance of nearly `cell` can land
//! two cells apart when `(p - origin) / cell` is large. Keep the origin near the points (the
//! bounding box's corner, as [`GridSpec::dense_bounds`] does), or a cell size that is a power of
//! two (then the coordinates are exact), or `r` a little below the cell size; the tests check the
//! pairs within `r = cell` against a brute-force search on random, clustered, border and
//! far-from-origin points.

pub mod cpu;
mod gpu;
#[cfg(test)]
mod tests;

pub use gpu::{GridBuilder, GridPlan, for_each_spec};

/// Invocations per workgroup.
pub(crate) const WG: u32 = 256;

gpgpu_core::host_struct! {
    /// The grid as kernels read it (`HashGrid` in `kernels/hash/neighbors.wgsl`), a uniform
    /// ([`GridPlan::params`]).
    #[derive(Debug, PartialEq)]
    pub struct HashGridParams {
        /// Cell (0, 0, 0) starts here.
        pub origin: [f32; 3],
        /// `1 / cell`, rounded to f32.
        pub inv_cell: f32,
        /// Dense: cells per axis.
        pub dims: [u32; 3],
        /// Hashed: table entries - 1; dense: 0.
        pub mask: u32,
        /// Points.
        pub n: u32,
        /// Table entries.
        pub cells: u32,
        /// 1: hashed; 0: dense.
        pub hashed: u32,
        /// Padding.
        pub pad: u32,
    }
}

/// How points map to cells and cells to table entries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Cell (0, 0, 0) starts here.
    pub origin: [f32; 3],
    /// The cells' edge length.
    pub cell: f32,
    /// A dense grid's cells per axis, or a hashed grid's table size (a power of two).
    pub layout: Layout,
}

/// Dense or hashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `dims` cells per axis.
    Dense {
        /// Cells per axis.
        dims: [u32; 3],
    },
    /// A table of `entries` (a power of two).
    Hashed {
        /// Table entries.
        entries: u32,
    },
}

impl GridSpec {
    /// A dense grid of `dims` cells of edge `cell` from `origin`.
    pub fn dense(origin: [f32; 3], cell: f32, dims: [u32; 3]) -> Self {
        Self {
            origin,
            cell,
            layout: Layout::Dense { dims },
        }
    }

    /// The dense grid of cells of edge `cell` that covers the box `lo..=hi`.
    pub fn dense_bounds(lo: [f32; 3], hi: [f32; 3], cell: f32) -> Self {
        let inv = 1.0 / cell;
        let dims = std::array::from_fn(|a| (((hi[a] - lo[a]) * inv).floor().max(0.0) as u32) + 1);
        Self::dense(lo, cell, dims)
    }

    /// A hashed grid for `points` points: a table of at least `2 * points` entries (and 2).
    pub fn hashed(origin: [f32; 3], cell: f32, points: usize) -> Self {
        let entries = (2 * points.max(1)).next_power_of_two().min(1 << 31) as u32;
        Self::hashed_table(origin, cell, entries)
    }

    /// A hashed grid whose table has `entries` entries (rounded up to a power of two).
    pub fn hashed_table(origin: [f32; 3], cell: f32, entries: u32) -> Self {
        Self {
            origin,
            cell,
            layout: Layout::Hashed {
                entries: entries.max(1).next_power_of_two(),
            },
        }
    }

    /// The bounding box of `points` (xyz), for [`GridSpec::dense_bounds`]; `None` if empty.
    pub fn bounds(points: &[[f32; 4]]) -> Option<([f32; 3], [f32; 3])> {
        let first = points.first()?;
        let mut lo = [first[0], first[1], first[2]];
        let mut hi = lo;
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        Some((lo, hi))
    }

    /// Table entries (cells of a dense grid).
    pub fn entries(&self) -> u64 {
        match self.layout {
            Layout::Dense { dims } => dims.iter().map(|&d| d as u64).product(),
            Layout::Hashed { entries } => entries as u64,
        }
    }

    /// The uniform kernels read, for `n` points.
    pub fn params(&self, n: usize) -> HashGridParams {
        let (dims, mask, hashed) = match self.layout {
            Layout::Dense { dims } => (dims, 0, 0),
            Layout::Hashed { entries } => ([0; 3], entries - 1, 1),
        };
        HashGridParams {
            origin: self.origin,
            inv_cell: 1.0 / self.cell,
            dims,
            mask,
            n: n as u32,
            cells: self.entries() as u32,
            hashed,
            pad: 0,
        }
    }

    pub(crate) fn check(&self) -> gpgpu_core::Result<()> {
        let bad = |what: String| Err(gpgpu_core::Error::invalid(format!("hash grid: {what}")));
        if !(self.cell.is_finite() && self.cell > 0.0 && (1.0 / self.cell).is_finite()) {
            return bad(format!(
                "cell size {} must be positive and finite",
                self.cell
            ));
        }
        if self.origin.iter().any(|o| !o.is_finite()) {
            return bad(format!("origin {:?} must be finite", self.origin));
        }
        if let Layout::Dense { dims } = self.layout
            && (dims.contains(&0) || self.entries() > u32::MAX as u64)
        {
            return bad(format!(
                "{dims:?} cells: at least one per axis, fewer than 2^32 in all"
            ));
        }
        Ok(())
    }
}
