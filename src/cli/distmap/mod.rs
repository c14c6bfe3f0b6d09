//! `gpgpu distmap`: bake distance maps from height maps ([`bake`]), render with them
//! ([`render`]), and sweep the renderer's run time against error ([`sweep`]).

use clap::{Args, Subcommand};

use crate::cli::error::CliResult;

pub mod bake;
mod map_args;
pub mod render;
mod scene;
pub mod sweep;

/// Arguments of `gpgpu distmap`.
#[derive(Args)]
pub struct DistmapArgs {
    #[command(subcommand)]
    cmd: DistmapCmd,
}

#[derive(Subcommand)]
enum DistmapCmd {
    /// Bake a height map (PNG or NPY; none = the built-in map) into a 3D distance map.
    Bake(bake::BakeArgs),
    /// Render a displaced quad headless with sphere tracing or a competitor, into a PNG.
    Render(render::RenderArgs),
    /// Run time against error of every method, iteration count and view angle: table and plot.
    Sweep(sweep::SweepArgs),
}

/// Runs `gpgpu distmap`.
pub fn run(a: DistmapArgs) -> CliResult {
    match a.cmd {
        DistmapCmd::Bake(b) => bake::run(b),
        DistmapCmd::Render(r) => render::run(r),
        DistmapCmd::Sweep(s) => sweep::run(s),
    }
}
