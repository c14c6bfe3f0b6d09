//! `gpgpu render`: a written cloth frame or a mesh file drawn by the GPU rasteriser with
//! shadows ([`draw`]), or `gpgpu render sweep`: the shadow techniques' GPU time against their
//! error ([`sweep`]). What both read and how they set up a picture is in [`scene`].

use clap::{Args, Subcommand};

use crate::cli::error::CliResult;

pub mod draw;
pub mod scene;
pub mod sweep;

/// Arguments of `gpgpu render`: a picture, or the `sweep` subcommand.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct RenderArgs {
    #[command(subcommand)]
    sub: Option<RenderCmd>,
    #[command(flatten)]
    draw: draw::DrawArgs,
}

#[derive(Subcommand)]
enum RenderCmd {
    /// GPU time against visibility error over techniques, sample counts and map sizes.
    Sweep(sweep::SweepArgs),
}

/// Runs `gpgpu render` (or its sweep).
pub fn run(a: RenderArgs) -> CliResult {
    match a.sub {
        Some(RenderCmd::Sweep(s)) => sweep::run(s),
        None => draw::run(a.draw),
    }
}
