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
    /// Reduce an NPY array: sum, min, max, argmin, argmax, mean or sum of squares.
    Reduce(cli::reduce::ReduceArgs),
    /// Prefix sums of an NPY array, written to another NPY file.
    Scan(cli::scan::ScanArgs),
    /// Run N steps of a 2D 5-point stencil (heat diffusion or Jacobi) and write the field.
    Stencil(cli::stencil::StencilArgs),
    /// Run a cloth scene headless: mesh frames, stats.csv, rendered PNGs; `cloth sweep`: time against error.
    Cloth(cli::cloth::ClothArgs),
    /// Distance transform of a mask (PNG or NPY; SciPy's convention): exact, jump flooding or Danielsson.
    Edt(cli::edt::EdtArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Info(a) => cli::info::run(a),
        Cmd::Reduce(a) => cli::reduce::run(a),
        Cmd::Scan(a) => cli::scan::run(a),
        Cmd::Stencil(a) => cli::stencil::run(a),
        Cmd::Bench(a) => cli::bench::run(a),
        Cmd::Cloth(a) => cli::cloth::run(a),
        Cmd::Edt(a) => cli::edt::run(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
