//! How a distance map is baked, as `gpgpu distmap bake` and `gpgpu distmap render` (which bakes
//! one unless given `--map`) both take it.

use clap::Args;
use distmap::{BakeOptions, MapFormat};

/// How a distance map is baked: the flags `bake` and `render` (which bakes one unless given
/// `--map`) share.
#[derive(Args)]
pub struct MapArgs {
    /// Slices along z (the chapter used 16).
    #[arg(long, default_value_t = 16)]
    pub depth: usize,
    /// The ratio of one slice's height to a texel's width (1: cubic voxels).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub bump_depth: f32,
    /// Storage format: r8, r16, r16f or r32f (values are rounded down into it).
    #[arg(long, default_value = "r8")]
    pub format: MapFormat,
    /// Also subtract the trilinear interpolation bound, so filtered samples never overestimate:
    /// sphere tracing then never ends under the surface, but stops about a slice short of it
    /// (the chapter's plain map is the default).
    #[arg(long)]
    pub conservative: bool,
    /// Periodic in x and y (tiling textures).
    #[arg(long)]
    pub wrap: bool,
}

impl MapArgs {
    /// The bake these flags ask for, with the default method and floor.
    pub fn options(&self) -> BakeOptions {
        BakeOptions {
            depth: self.depth,
            bump_depth: self.bump_depth,
            wrap: self.wrap,
            format: self.format,
            conservative: self.conservative,
            ..Default::default()
        }
    }
}
