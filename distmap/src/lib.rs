//! Height maps to the thin 3D distance maps of per-pixel displacement mapping with distance
//! functions (Donnelly, GPU Gems 2, ch. 8), baked on the GPU with the exact EDT (or jump
//! flooding) or on the CPU twin, stored conservatively, exported as KTX2, NPY and PNG.
//!
//! # Conventions
//!
//! - **Slab**: a `W x H` height map gives a `W x H x D` map. Lengths are in texel widths; a
//!   slice is `bump_depth` texel widths thick, so the slab is `D * bump_depth` deep.
//! - **Voxels**: voxel `(x, y, z)` is solid where `z < h(x, y) * D` (slice index against the
//!   height in slices: the voxel whose lower face is under the surface is solid), or where
//!   `z < floor`. Its sample is at its centre `(x + 0.5, y + 0.5, (z + 0.5) * bump_depth)`.
//! - **Values**: the distance from a voxel's centre to the nearest solid voxel's centre, 0 in
//!   solid voxels, clamped at the slab depth and divided by it (so 1 = the slab depth, the
//!   demo's texture space), row-major `[z][y][x]`. No solid voxel at all gives 1 everywhere.
//! - **Rounding**: every format rounds down, with a margin of `2^-20` for the last-ulp
//!   differences of GPU arithmetic, so a stored value never exceeds the exact one.
//!   `conservative` also subtracts [`Geometry::trilinear_bound`], so a trilinear sample at any
//!   point is at most the exact distance field there.

mod bake;
mod error;
pub mod export;
mod height;
mod map;
pub mod npy;
pub mod render;
mod report;
pub mod sdf;
mod shaders;
pub mod voxel;

pub use bake::{BakeOptions, BakePlan, Baked, Baker, Device, bake_cpu, for_each_spec};
pub use error::{Error, Result};
pub use height::{HeightMap, MAX_SIDE, Pattern};
pub use map::{DistanceMap, Geometry, MapFormat};
pub use report::BakeError;
pub use shaders::SHADERS;
