//! `gpgpu cloth`: a run of one scene ([`run`]), `gpgpu cloth sweep` ([`sweep`]), or
//! `gpgpu cloth batch` ([`batch`]).

use clap::{Args, Subcommand};

use crate::cli::error::CliResult;

mod backend;
pub mod batch;
mod options;
mod pictures;
pub mod run;
pub mod sweep;
mod sweep_selfcol;

/// Arguments of `gpgpu cloth`: a run, or the `sweep` subcommand.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ClothArgs {
    #[command(subcommand)]
    sub: Option<ClothCmd>,
    #[command(flatten)]
    run: run::RunArgs,
}

#[derive(Subcommand)]
enum ClothCmd {
    /// Run time against error over substeps x iterations x solver, against a reference run.
    Sweep(sweep::SweepArgs),
    /// Run every job of a manifest (or one shard of it), each into its own folder, resumable.
    Batch(batch::BatchArgs),
}

/// Runs `gpgpu cloth` (or its sweep).
pub fn run(a: ClothArgs) -> CliResult {
    match a.sub {
        Some(ClothCmd::Sweep(s)) => sweep::run(s),
        Some(ClothCmd::Batch(b)) => batch::run(b),
        None => run::run(a.run),
    }
}
