//! `gpgpu bench`: CPU twins against GPU kernels, run time against error, one report.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use gpgpu::bench::{self, Context, FAMILIES, Mode, Report, Row, Settings};
use gpgpu_core::fsutil::Overwrite;
use gpgpu_core::{Gpu, GpuOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::error::CliResult;
use crate::cli::files::check_overwrite;

/// Arguments of `gpgpu bench`.
#[derive(Args)]
#[command(after_help = sizes_help())]
pub struct BenchArgs {
    /// Small sizes and few repetitions (all families in under two minutes on a software GPU).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// Large sizes and more repetitions (for a real GPU).
    #[arg(long)]
    full: bool,
    /// Comma-separated families to run (default: all): core, reduce, scan, sort, stencil, edt, jfa,
    /// bake, render, cloth.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Comma-separated sizes replacing each family's defaults (integers or 2^K; what a size
    /// means per family is listed below).
    #[arg(long, value_delimiter = ',', value_parser = gpgpu::sizes::parse_size)]
    sizes: Vec<usize>,
    /// Directory for bench.md, bench.csv, bench.json and the SVG plots.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite existing reports and plots in --out.
    #[arg(long)]
    force: bool,
}

fn sizes_help() -> String {
    let mut s = String::from("What one value of --sizes means per family:\n");
    for f in FAMILIES {
        s.push_str(&format!("  {:<8} {}\n", f.name, f.size_unit));
    }
    s
}

/// The families asked for, in run order, each once.
fn families(only: &[String]) -> CliResult<Vec<&'static str>> {
    for name in only {
        bench::family(name.trim())?;
    }
    Ok(FAMILIES
        .iter()
        .map(|f| f.name)
        .filter(|f| only.is_empty() || only.iter().any(|o| o.trim() == *f))
        .collect())
}

/// The plot files family `fam` may write into `dir` that exist already.
fn existing_plots(dir: &Path, fam: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name == format!("{fam}_time.svg")
                || (name.starts_with(&format!("{fam}_error_")) && name.ends_with(".svg"))
        })
        .collect()
}

/// Refuses an --out that is not a directory, or whose reports exist without --force.
fn check_out(dir: &Path, fams: &[&str], force: bool) -> CliResult {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("--out {} is a file, not a directory", dir.display()).into());
    }
    for f in ["bench.md", "bench.csv", "bench.json"] {
        check_overwrite(&dir.join(f), force)?;
    }
    for fam in fams {
        if let Some(p) = existing_plots(dir, fam).first() {
            check_overwrite(p, force)?;
        }
    }
    // Made now, so a folder that cannot be made fails before the run, not after it.
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("--out {}: cannot create the folder: {e}", dir.display()))?;
    Ok(())
}

/// A bar on stderr while it is a terminal; hidden otherwise, so pipes and logs stay clean.
fn progress(len: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed} (eta {eta}) {msg}")
    {
        pb.set_style(style);
    }
    pb
}

/// Runs `gpgpu bench`.
pub fn run(a: BenchArgs) -> CliResult {
    let mode = if a.quick {
        Mode::Quick
    } else if a.full {
        Mode::Full
    } else {
        Mode::Normal
    };
    let fams = families(&a.only)?;
    if let Some(dir) = &a.out {
        check_out(dir, &fams, a.force)?;
    }
    let settings = Settings::new(mode, (!a.sizes.is_empty()).then(|| a.sizes.clone()));
    let gpu = Gpu::with_options(&GpuOptions::from_env()?)?;
    for f in &fams {
        bench::check_sizes(f, &gpu, &settings)?;
    }
    let mut report = Report {
        context: Context::of(&gpu, &settings),
        rows: Vec::new(),
    };
    if std::io::stderr().is_terminal() {
        // Beside the bar, so a long run says early what it runs on.
        eprintln!("{}", report.context.line());
    }
    let pb = progress(fams.iter().map(|f| bench::units(f, &settings)).sum());
    for f in &fams {
        let rows = bench::run(f, &gpu, &settings, &pb).map_err(|e| format!("bench {f}: {e}"));
        match rows {
            Ok(r) => report.rows.extend(r),
            Err(e) => {
                pb.abandon();
                return Err(e.into());
            }
        }
    }
    pb.finish_and_clear();
    let fronts = mark_pareto(&mut report.rows);
    println!("{}", report.context.line());
    print!("{}", report.table());
    for r in &report.rows {
        if !r.note.is_empty() {
            println!("  {} / {}: {}", r.family, r.case, r.note);
        }
    }
    if let Some(dir) = &a.out {
        let failed = |e: Box<dyn std::error::Error>| format!("writing into {}: {e}", dir.display());
        let overwrite = Overwrite::forced(a.force);
        report.write(dir, overwrite).map_err(|e| failed(e.into()))?;
        write_plots(&report, dir, &fronts, overwrite).map_err(failed)?;
        println!("wrote {}", dir.display());
    }
    Ok(())
}

/// The error-against-time groups: (family, size) with at least two rows in the plot.
type Groups = Vec<((String, u64), Vec<usize>)>;

/// Groups the plotted rows by family and size (methods are compared at one size), notes the
/// rows on each group's Pareto front, and returns the groups.
fn mark_pareto(rows: &mut [Row]) -> Groups {
    let mut groups: Groups = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        if !(r.error_plot && r.error.is_some() && r.gpu.is_some()) {
            continue;
        }
        let key = (r.family.clone(), r.size);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(i),
            None => groups.push((key, vec![i])),
        }
    }
    groups.retain(|g| g.1.len() >= 2);
    for (_, idx) in &groups {
        let pts: Vec<(f64, f64)> = idx
            .iter()
            .map(|&i| {
                let r = &rows[i];
                (
                    r.gpu.map_or(f64::NAN, |g| g.median),
                    r.error.unwrap_or(f64::NAN),
                )
            })
            .collect();
        for k in gpgpu::plot::pareto_front(&pts) {
            let r = &mut rows[idx[k]];
            if !r.note.is_empty() {
                r.note.push_str("; ");
            }
            r.note.push_str("on the Pareto front (GPU time, error)");
        }
    }
    groups
}

/// Per family: time against size (CPU twin and GPU, one line per series); per family and size
/// with approximate methods: error against GPU time with the Pareto front.
fn write_plots(report: &Report, dir: &Path, groups: &Groups, overwrite: Overwrite) -> CliResult {
    let who = format!("{} ({})", report.context.adapter, report.context.backend);
    let mut families: Vec<&str> = report.rows.iter().map(|r| r.family.as_str()).collect();
    families.dedup();
    for fam in families {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        let mut push = |name: String, x: f64, t: f64| match series.iter_mut().find(|s| s.0 == name)
        {
            Some(s) => s.1.push((x, t)),
            None => series.push((name, vec![(x, t)])),
        };
        for r in report.rows.iter().filter(|r| r.family == fam) {
            if let Some(g) = r.gpu {
                push(format!("{} GPU", r.series), r.size as f64, g.median);
            }
            if let Some(c) = r.cpu {
                push(format!("{} CPU", r.series), r.size as f64, c.median);
            }
        }
        if !series.is_empty() {
            gpgpu::plot::time_vs_size(
                &dir.join(format!("{fam}_time.svg")),
                &format!("{fam}: time against size, {who}"),
                &series,
                overwrite,
            )?;
        }
    }
    for ((fam, size), idx) in groups {
        let rows: Vec<&Row> = idx.iter().map(|&i| &report.rows[i]).collect();
        let points: Vec<gpgpu::plot::Point> = rows
            .iter()
            .filter_map(|r| {
                Some(gpgpu::plot::Point {
                    series: r.series.clone(),
                    label: String::new(),
                    time: r.gpu?.median,
                    error: r.error?,
                })
            })
            .collect();
        gpgpu::plot::error_vs_time(
            &dir.join(format!("{fam}_error_{size}.svg")),
            &format!("{fam}, {size} elements: error against GPU time, {who}"),
            &rows[0].error_kind,
            &points,
            overwrite,
        )?;
    }
    Ok(())
}
