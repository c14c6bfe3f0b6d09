//! The `gpgpu` command-line tool.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// GPGPU on wgpu compute: primitives, cloth, and CPU-vs-GPU benchmarks.
#[derive(Parser)]
#[command(name = "gpgpu", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Every adapter seen, which one is chosen and why, its limits and features.
    Info(cli::info::InfoArgs),
    /// CPU twins against GPU kernels: times, speedups, errors; tables and plots.
    Bench(cli::bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Info(a) => cli::info::run(a),
        Cmd::Bench(a) => cli::bench::run(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
