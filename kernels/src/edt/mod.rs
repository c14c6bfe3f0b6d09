//! Euclidean distance transforms, 2D and 3D: an exact EDT with feature transform, jump flooding
//! (`jfa`, `jfa+1`, `jfa+2`, `1+jfa`) on the GPU, and CPU twins of both plus the Danielsson-style
//! vector-propagation sweep of the displacement-mapping demo.
//!
//! # Convention (SciPy's `distance_transform_edt`)
//!
//! For every **nonzero** element of the mask, the distance to the nearest **zero** element; zero
//! elements get 0. The zero elements are the *seeds*. The feature transform gives, for every
//! element, the linear index (`(z * height + y) * width + x`) of that nearest zero element.
//!
//! - **Ties** between equally near seeds go to the seed with the smallest x, then the smallest y,
//!   then the smallest z. With this rule the feature transform is unique, so the GPU and the CPU
//!   twin agree on every feature, not only on every distance. Jump flooding, an approximation
//!   with a result of its own, keeps at each pass the first of its nearest candidates in tap
//!   order (z, then y, then x offsets, each from `-step` to `+step`), which costs a GPU one
//!   compare a candidate instead of three; its CPU twin does the same.
//! - **Sampling**: a spacing per axis, `d^2 = sum_a (s_a * delta_a)^2`. When all spacings are
//!   equal, squared distances are integers (times `s^2`) and everything is exact. Otherwise they
//!   are `f32` (see [Exactness](#exactness)).
//! - **Values**: the transform is over masks (zero or not), so NaN, infinities and -0.0 do not
//!   arise in its input. Spacings must be finite, positive and normal (NaN, infinite, zero,
//!   negative or denormal spacings are refused, as is a NaN or negative `max_distance`); with
//!   unequal spacings, spacings whose squared distances would overflow or underflow `f32` are
//!   refused too. Equal spacings past about 1e34 give infinite distances where the true ones
//!   pass `f32::MAX`.
//! - **Wrap**: a periodic axis measures `delta = min(|a - b|, n - |a - b|)`.
//! - **Signed**: nonzero elements get `+` the distance to the nearest zero element, zero elements
//!   `-` the distance to the nearest nonzero element (so no element is 0 and the boundary lies
//!   between the +1 and -1 layers); features point at the nearest element of the other class.
//! - **No seeds**: a mask with no zero element gives `+inf` everywhere and features [`NONE`]
//!   (`-inf` for zero elements in signed mode when there is no nonzero element). An all-zero mask
//!   gives distance 0 and each element its own feature. Never NaN, never an error.
//! - **`max_distance`** clamps every distance to `[-max, max]` (infinities included). Jump
//!   flooding then skips the passes whose step is larger than that reach needs, so a map clamped
//!   at D costs about `log2(D)` passes instead of `log2(N)`; its features are meaningful only
//!   where the distance is below the clamp.
//!
//! # Exactness
//!
//! - Equal spacings: squared distances are `u32` integers, so the GPU exact transform returns the
//!   same features as [`cpu::exact`] (and as the brute-force [`cpu::brute_force`]), hence the same
//!   squared distances; the `f32` distance is `sqrt(d2) * s`, where GPU and CPU square roots may
//!   differ by one ulp.
//! - Unequal spacings: a squared distance is a sum of per-axis `f32` terms `(s_a delta)^2` from a
//!   table (rounded once), added in a fixed order, so CPU and GPU compute every value bit for bit
//!   (no multiply is left for a GPU compiler to fuse into an add) and the GPU returns the CPU
//!   twin's features. Each pass adds its axis's term to the previous passes' sum, while the brute
//!   force and the reported distances add x, y, z in that order; where two seeds are within an
//!   ulp of each other the two orders may prefer different ones, whose distances then differ by a
//!   relative `2e-6` at most. Past about 4000 voxels (times `s`) rounding can also make two of a
//!   line's candidates cross twice, where the separable passes may keep the farther by a few ulps.
//!   When the spacings are far apart (one axis's squared term more than `2^24` times another's,
//!   e.g. spacings 1e6 and 76), many seeds' squared distances round to the same `f32`, and the GPU
//!   and the CPU twin may then keep different seeds among those within a few ulps of each other;
//!   the distances still agree to an ulp. (Found by `tests/special_values.rs`; equal spacings
//!   are unaffected.)
//!
//! # Layout
//!
//! Arrays are row-major with x fastest: 2D masks are `[height][width]`, 3D masks
//! `[depth][height][width]`. Grids are limited to 16384 elements per axis and 2^31 elements in
//! all (features pack x, y and z into 31 bits on the GPU).

pub mod cpu;
mod geo;
mod gpu;
mod report;
mod timing;
mod tuning;

#[cfg(test)]
mod tests;

pub use gpu::{Edt, EdtPlan, for_each_spec};
pub use report::ErrorReport;
pub use timing::time_passes;
pub use tuning::Tuning;

use gpgpu_core::{Error, Result};
use ndarray::{ArrayBase, ArrayD, Data, Dimension, IxDyn};

/// The feature of an element that has no seed to point at.
pub const NONE: u32 = u32::MAX;

/// The largest extent of one axis.
pub const MAX_AXIS: usize = 16384;

/// A grid of `width x height x depth` elements (`depth == 1` for 2D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Grid {
    /// Elements along x (the fastest axis).
    pub width: usize,
    /// Elements along y.
    pub height: usize,
    /// Elements along z (1 for a 2D grid).
    pub depth: usize,
}

impl Grid {
    /// A 2D grid.
    pub fn new2(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            depth: 1,
        }
    }
    /// A 3D grid.
    pub fn new3(width: usize, height: usize, depth: usize) -> Self {
        Self {
            width,
            height,
            depth,
        }
    }
    /// Element count.
    pub fn len(&self) -> usize {
        self.width * self.height * self.depth
    }
    /// Whether the grid has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Extents in x, y, z order.
    pub fn dims(&self) -> [usize; 3] {
        [self.width, self.height, self.depth]
    }
    /// The array shape: `[height, width]` when `depth == 1`, else `[depth, height, width]`.
    pub fn shape(&self) -> Vec<usize> {
        if self.depth == 1 {
            vec![self.height, self.width]
        } else {
            vec![self.depth, self.height, self.width]
        }
    }
    /// The grid of an array shape of 1, 2 or 3 axes (`[w]`, `[h, w]`, `[d, h, w]`).
    pub fn from_shape(shape: &[usize]) -> Result<Self> {
        let g = match *shape {
            [w] => Grid::new3(w, 1, 1),
            [h, w] => Grid::new3(w, h, 1),
            [d, h, w] => Grid::new3(w, h, d),
            _ => {
                return Err(Error::invalid(format!(
                    "a distance transform takes a 1D, 2D or 3D array, not {} axes (shape {shape:?})",
                    shape.len()
                )));
            }
        };
        if g.is_empty() {
            return Err(Error::invalid(format!(
                "the mask is empty (shape {shape:?})"
            )));
        }
        Ok(g)
    }
}

/// A binary mask: nonzero bytes are foreground, zero bytes are the seeds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    grid: Grid,
    shape: Vec<usize>,
    data: Vec<u8>,
}

impl Mask {
    /// A mask over `grid` from bytes in `[z][y][x]` order.
    pub fn new(grid: Grid, data: Vec<u8>) -> Result<Self> {
        if grid.is_empty() {
            return Err(Error::invalid(format!("the mask grid {grid:?} is empty")));
        }
        if data.len() != grid.len() {
            return Err(Error::invalid(format!(
                "mask of {} bytes for a grid of {} elements",
                data.len(),
                grid.len()
            )));
        }
        Ok(Self {
            grid,
            shape: grid.shape(),
            data,
        })
    }

    /// A mask from a 1D, 2D or 3D `u8` array (nonzero = foreground), in logical order.
    pub fn from_array<S: Data<Elem = u8>, D: Dimension>(a: &ArrayBase<S, D>) -> Result<Self> {
        let grid = Grid::from_shape(a.shape())?;
        Ok(Self {
            grid,
            shape: a.shape().to_vec(),
            data: a.iter().copied().collect(),
        })
    }

    /// A mask from a 1D, 2D or 3D `bool` array (true = foreground).
    pub fn from_bools<S: Data<Elem = bool>, D: Dimension>(a: &ArrayBase<S, D>) -> Result<Self> {
        let grid = Grid::from_shape(a.shape())?;
        Ok(Self {
            grid,
            shape: a.shape().to_vec(),
            data: a.iter().map(|&b| b as u8).collect(),
        })
    }

    /// A mask whose element `(x, y, z)` is foreground where `f(x, y, z)` holds.
    pub fn from_fn(grid: Grid, mut f: impl FnMut(usize, usize, usize) -> bool) -> Result<Self> {
        let mut data = Vec::with_capacity(grid.len());
        for z in 0..grid.depth {
            for y in 0..grid.height {
                for x in 0..grid.width {
                    data.push(f(x, y, z) as u8);
                }
            }
        }
        Self::new(grid, data)
    }

    /// A reproducible mask whose elements are zero (seeds) with probability `zero_share`, for
    /// benchmarks and tests (a splitmix64 stream from `seed`).
    pub fn random(grid: Grid, zero_share: f64, seed: u64) -> Result<Self> {
        let mut state = seed;
        let threshold = (zero_share.clamp(0.0, 1.0) * (1u64 << 53) as f64) as u64;
        let data = (0..grid.len())
            .map(|_| {
                state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                z ^= z >> 31;
                ((z >> 11) >= threshold) as u8
            })
            .collect();
        Self::new(grid, data)
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }
    /// The array shape the mask came with.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }
    /// The bytes, `[z][y][x]`.
    pub fn data(&self) -> &[u8] {
        &self.data
    }
    /// Element `(x, y, z)`, or None outside the grid.
    pub fn get(&self, x: usize, y: usize, z: usize) -> Option<u8> {
        let g = self.grid;
        if x >= g.width || y >= g.height || z >= g.depth {
            return None;
        }
        self.data.get((z * g.height + y) * g.width + x).copied()
    }
    /// Number of nonzero (foreground) elements.
    pub fn count_nonzero(&self) -> usize {
        self.data.iter().filter(|&&b| b != 0).count()
    }
    /// The mask as little-endian `u32` words, four elements a word (the GPU layout).
    pub fn packed_words(&self) -> Vec<u32> {
        self.data
            .chunks(4)
            .map(|c| {
                let mut w = [0u8; 4];
                w[..c.len()].copy_from_slice(c);
                u32::from_le_bytes(w)
            })
            .collect()
    }
}

/// Options shared by every method.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Spacing of the samples along x, y and z, in that order: the reverse of SciPy's
    /// `sampling`, which follows the array's axes (rows first: `[dz, dy, dx]`, where this is
    /// `[dx, dy, dz]`). `gpgpu edt --sampling` takes SciPy's order, or the axes by name.
    pub sampling: [f32; 3],
    /// Periodic boundary along x, y and z.
    pub wrap: [bool; 3],
    /// Signed distance: see the module docs.
    pub signed: bool,
    /// Clamp distances at this value (and let jump flooding skip the passes it does not need).
    pub max_distance: Option<f32>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            sampling: [1.0; 3],
            wrap: [false; 3],
            signed: false,
            max_distance: None,
        }
    }
}

/// The jump-flooding schedules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JfaVariant {
    /// Steps N/2, N/4, ..., 1.
    Jfa,
    /// JFA, then one more pass of step 1.
    JfaPlus1,
    /// JFA, then passes of step 2 and 1.
    JfaPlus2,
    /// One pass of step 1, then JFA.
    OnePlusJfa,
}

/// A distance-transform method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// The exact EDT (separable lower envelopes).
    Exact,
    /// Jump flooding.
    Jfa(JfaVariant),
    /// The demo's Danielsson-style vector propagation (CPU only).
    Danielsson,
}

impl Method {
    /// Every method, in the order reports list them.
    pub const ALL: [Method; 6] = [
        Method::Exact,
        Method::Jfa(JfaVariant::Jfa),
        Method::Jfa(JfaVariant::JfaPlus1),
        Method::Jfa(JfaVariant::JfaPlus2),
        Method::Jfa(JfaVariant::OnePlusJfa),
        Method::Danielsson,
    ];

    /// The name the CLI uses.
    pub fn name(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Jfa(JfaVariant::Jfa) => "jfa",
            Method::Jfa(JfaVariant::JfaPlus1) => "jfa+1",
            Method::Jfa(JfaVariant::JfaPlus2) => "jfa+2",
            Method::Jfa(JfaVariant::OnePlusJfa) => "1+jfa",
            Method::Danielsson => "danielsson",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| {
                format!(
                    "unknown method {s:?} (methods: {})",
                    Method::ALL.map(|m| m.name()).join(", ")
                )
            })
    }
}

/// A distance transform's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    /// The mask's array shape.
    pub shape: Vec<usize>,
    /// The grid.
    pub grid: Grid,
    /// Distance per element, `[z][y][x]` (see the module docs for signs and infinities).
    pub dist: Vec<f32>,
    /// Linear index of each element's nearest seed, or [`NONE`].
    pub features: Vec<u32>,
}

impl Transform {
    /// The distances as an array of the mask's shape.
    pub fn dist_array(&self) -> Result<ArrayD<f32>> {
        ArrayD::from_shape_vec(IxDyn(&self.shape), self.dist.clone())
            .map_err(|e| Error::invalid(e.to_string()))
    }

    /// The features as SciPy's `return_indices` gives them: an `i32` array of shape
    /// `[ndim, ...shape]` holding each element's nearest seed coordinates (axis order of the
    /// shape), `-1` where there is none.
    pub fn feature_coords(&self) -> Result<ArrayD<i32>> {
        let nd = self.shape.len();
        if !(1..=3).contains(&nd) {
            return Err(Error::invalid(format!(
                "feature coordinates need a shape of 1 to 3 axes, not {:?}",
                self.shape
            )));
        }
        let n = self.features.len();
        let mut out = vec![-1i32; nd * n];
        let (w, h) = (self.grid.width as u32, self.grid.height as u32);
        for (i, &f) in self.features.iter().enumerate() {
            if f == NONE {
                continue;
            }
            let (x, y, z) = (f % w, (f / w) % h, f / (w * h));
            // The shape's axes are the trailing ones of [z, y, x].
            let xyz = [z, y, x];
            for a in 0..nd {
                out[a * n + i] = xyz[3 - nd + a] as i32;
            }
        }
        let mut shape = vec![nd];
        shape.extend_from_slice(&self.shape);
        ArrayD::from_shape_vec(IxDyn(&shape), out).map_err(|e| Error::invalid(e.to_string()))
    }
}

/// The jump-flooding steps of `variant` on `grid`, largest first.
///
/// The first step is half the next power of two of the largest axis, or, with `max_distance`,
/// the smallest power of two `k` with `2k - 1` at least the clamp's reach in voxels.
pub fn jfa_steps(grid: Grid, opts: &Options, variant: JfaVariant) -> Vec<u32> {
    let dims = grid.dims();
    let live: Vec<usize> = (0..3).filter(|&a| dims[a] > 1).collect();
    let max_dim = live.iter().map(|&a| dims[a]).max().unwrap_or(1);
    let mut k0 = (max_dim.next_power_of_two() / 2).max(1);
    if let Some(m) = opts.max_distance.filter(|m| m.is_finite()) {
        let reach = live
            .iter()
            .map(|&a| (m as f64 / opts.sampling[a] as f64).ceil())
            .fold(1.0f64, f64::max);
        let mut k = 1usize;
        while ((2 * k - 1) as f64) < reach && k < k0 {
            k *= 2;
        }
        k0 = k0.min(k);
    }
    let mut base = Vec::new();
    let mut k = k0;
    while k >= 1 {
        base.push(k as u32);
        k /= 2;
    }
    match variant {
        JfaVariant::Jfa => base,
        JfaVariant::JfaPlus1 => {
            base.push(1);
            base
        }
        JfaVariant::JfaPlus2 => {
            base.extend([2, 1]);
            base
        }
        JfaVariant::OnePlusJfa => {
            let mut v = vec![1];
            v.extend(base);
            v
        }
    }
}
