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
    /// Stable radix sort of an NPY array (keys, keys with values, or an argsort).
    Sort(cli::sort::SortArgs),
    /// Counts of an NPY array's values in N bins (bincount, or equal bins over a range).
    Histogram(cli::histogram::HistogramArgs),
    /// Run N steps of a 2D 5-point stencil (heat diffusion or Jacobi) and write the field.
    Stencil(cli::stencil::StencilArgs),
    /// Run a cloth scene headless: mesh frames, stats.csv, rendered PNGs; `cloth sweep`: time against error.
    Cloth(cli::cloth::ClothArgs),
    /// Distance transform of a mask (PNG or NPY; SciPy's convention): exact, jump flooding or Danielsson.
    Edt(cli::edt::EdtArgs),
    /// A triangle mesh to a signed distance field (NPY), exact near the surface.
    Sdf(cli::sdf::SdfArgs),
    /// A cloth frame or a mesh drawn by the GPU rasteriser with soft shadows; `render sweep`: time against error.
    Render(cli::render::RenderArgs),
    /// Height maps to 3D distance maps (`bake`), the displacement renderer (`render`, `sweep`).
    Distmap(cli::distmap::DistmapArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Info(a) => cli::info::run(a),
        Cmd::Reduce(a) => cli::reduce::run(a),
        Cmd::Scan(a) => cli::scan::run(a),
        Cmd::Sort(a) => cli::sort::run(a),
        Cmd::Histogram(a) => cli::histogram::run(a),
        Cmd::Stencil(a) => cli::stencil::run(a),
        Cmd::Bench(a) => cli::bench::run(a),
        Cmd::Cloth(a) => cli::cloth::run(a),
        Cmd::Edt(a) => cli::edt::run(a),
        Cmd::Distmap(a) => cli::distmap::run(a),
        Cmd::Sdf(a) => cli::sdf::run(a),
        Cmd::Render(a) => cli::render::run(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod argv_tests {
    //! Command-line parsing fuzzed: the clap definition passes clap's own consistency checks, and
    //! random argument lists drawn from every subcommand's flags and a table of bad values parse
    //! or fail with a message, never a panic (value parsers included).

    use clap::{CommandFactory, Parser};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    use super::Cli;

    #[test]
    fn the_command_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    const SUBCOMMANDS: &[&[&str]] = &[
        &["info"],
        &["reduce"],
        &["scan"],
        &["sort"],
        &["histogram"],
        &["stencil"],
        &["edt"],
        &["cloth"],
        &["cloth", "sweep"],
        &["cloth", "batch"],
        &["cloth", "batch", "collect"],
        &["bench"],
        &["distmap"],
        &["sdf"],
        &["render"],
        &["render", "sweep"],
    ];

    const FLAGS: &[&str] = &[
        "--op",
        "--mode",
        "--json",
        "--out",
        "--inclusive",
        "--values",
        "--values-out",
        "--descending",
        "--argsort",
        "--bins",
        "--range",
        "--resolution",
        "--voxel",
        "--padding",
        "--bounds",
        "--band",
        "--sign",
        "--weld",
        "--repeat",
        "--force",
        "--size",
        "--steps",
        "--boundary",
        "--value",
        "--alpha",
        "--jacobi",
        "--init",
        "--method",
        "--sampling",
        "--wrap",
        "--signed",
        "--max-distance",
        "--cpu",
        "--features",
        "--report",
        "--scene",
        "--frames",
        "--substeps",
        "--iterations",
        "--solver",
        "--every",
        "--format",
        "--reference",
        "--shard",
        "--devices",
        "--retry-failed",
        "--quiet",
        "--quick",
        "--full",
        "--only",
        "--help",
        "--version",
        "-h",
        "--",
        "-",
        "--nope",
    ];

    const VALUES: &[&str] = &[
        "",
        "0",
        "-1",
        "1",
        "nan",
        "NaN",
        "inf",
        "-inf",
        "1e39",
        "0x0",
        "100000x100000",
        "64x64",
        "1x1",
        "x",
        "4294967296x2",
        "18446744073709551616",
        "-0",
        "sum",
        "argmax",
        "exact",
        "jfa+2",
        "1+jfa",
        "1,1,0.25",
        "x=2,y=0.5",
        "z=1,x=,y=2",
        "9,16",
        "1,,1",
        ",",
        "x,y,z",
        "q",
        "clamp",
        "fixed",
        "obj",
        "8x4",
        "8xx4",
        "é",
        "a b",
        "\u{0}",
        "jacobi,colored",
        "1,2,4",
        "drape",
        "core,reduce",
        "--out",
        "-5",
        "3.5",
        "1e-45",
        "999999999999",
        "2/3",
        "0/3",
        "all",
    ];

    #[test]
    fn random_argument_lists_parse_or_fail_without_panicking() {
        let mut r = StdRng::seed_from_u64(11);
        let (mut tried, mut parsed) = (0usize, 0usize);
        for _ in 0..crate::cli::fuzz::scale(6000) {
            let mut argv: Vec<String> = vec!["gpgpu".into()];
            argv.extend(
                SUBCOMMANDS[r.random_range(0..SUBCOMMANDS.len())]
                    .iter()
                    .map(|s| s.to_string()),
            );
            for _ in 0..r.random_range(0..7) {
                match r.random_range(0..3) {
                    0 => argv.push(FLAGS[r.random_range(0..FLAGS.len())].into()),
                    1 => argv.push(VALUES[r.random_range(0..VALUES.len())].into()),
                    _ => argv.push(format!(
                        "{}={}",
                        FLAGS[r.random_range(0..FLAGS.len())],
                        VALUES[r.random_range(0..VALUES.len())]
                    )),
                }
            }
            tried += 1;
            match Cli::try_parse_from(&argv) {
                Ok(_) => parsed += 1,
                Err(e) => {
                    let msg = e.to_string();
                    assert!(!msg.trim().is_empty(), "{argv:?}: empty message");
                }
            }
        }
        eprintln!("argv fuzz: {tried} argument lists, {parsed} parsed");
        assert!(parsed > 0 && parsed < tried);
    }
}
