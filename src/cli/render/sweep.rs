//! `gpgpu render sweep`: the shadow techniques over sample counts and shadow-map sizes, each
//! picture's GPU time against its visibility error to the reference, as a Markdown table, a CSV
//! and an SVG plot with the Pareto front marked.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use gpgpu::plot::{self, Point};
use gpgpu_core::fsutil::{self, Overwrite};
use raster::{ShadowOptions, Technique, metrics};

use super::draw::{ms, open, ssim};
use super::scene::{SourceArgs, TechniqueArg, load, view};
use crate::cli::error::CliResult;
use crate::cli::files::prepare_out_dir;
use crate::cli::progress;

/// Arguments of `gpgpu render sweep`.
#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// Techniques, comma-separated (the reference is what they are measured against).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "hard,pcf,pcss"
    )]
    techniques: Vec<TechniqueArg>,
    /// Filter taps of pcf and pcss, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "8,16,32,64")]
    filter_samples: Vec<u32>,
    /// Blocker-search taps of pcss, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "8,16,32")]
    blocker_samples: Vec<u32>,
    /// Shadow-map sides, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "512,1024,2048")]
    map_sizes: Vec<u32>,
    /// The reference's grid x grid maps, at the largest map size.
    #[arg(long, default_value_t = 16)]
    reference_grid: u32,
    /// Pictures timed per case (median).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Folder for sweep.md, sweep.csv and sweep.svg.
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Write into a folder that is not empty.
    #[arg(long)]
    force: bool,
}

/// One case's result.
struct Row {
    technique: Technique,
    map: u32,
    blockers: u32,
    filter: u32,
    time: Duration,
    error: metrics::VisError,
    ssim: f64,
}

impl Row {
    fn label(&self) -> String {
        match self.technique {
            Technique::Pcss => format!("{}/{} taps, map {}", self.blockers, self.filter, self.map),
            Technique::Pcf => format!("{} taps, map {}", self.filter, self.map),
            _ => format!("map {}", self.map),
        }
    }
}

fn cases(a: &SweepArgs) -> Vec<ShadowOptions> {
    let mut v = Vec::new();
    for &t in &a.techniques {
        let t: Technique = t.into();
        for &map in &a.map_sizes {
            let base = ShadowOptions {
                technique: t,
                map_size: map,
                ..ShadowOptions::default()
            };
            match t {
                Technique::Pcss => {
                    for &b in &a.blocker_samples {
                        for &f in &a.filter_samples {
                            v.push(ShadowOptions {
                                blocker_samples: b,
                                filter_samples: f,
                                ..base
                            });
                        }
                    }
                }
                Technique::Pcf => {
                    for &f in &a.filter_samples {
                        v.push(ShadowOptions {
                            filter_samples: f,
                            ..base
                        });
                    }
                }
                _ => v.push(base),
            }
        }
    }
    v
}

/// Runs `gpgpu render sweep`.
pub fn run(a: SweepArgs) -> CliResult {
    let out = a.out.clone().ok_or("--out DIR is required")?;
    if a.techniques.contains(&TechniqueArg::Reference) {
        return Err(
            "the reference is what the sweep measures against; leave it out of --techniques".into(),
        );
    }
    for (what, list) in [
        ("--techniques", a.techniques.len()),
        ("--map-sizes", a.map_sizes.len()),
        ("--filter-samples", a.filter_samples.len()),
        ("--blocker-samples", a.blocker_samples.len()),
    ] {
        if list == 0 {
            return Err(format!("{what} needs at least one value").into());
        }
    }
    if !(1..=1000).contains(&a.reps) {
        return Err(format!("--reps {} is out of range: 1 to 1000", a.reps).into());
    }
    if a.source
        .input
        .as_deref()
        .is_some_and(|i| i.starts_with(&out))
    {
        return Err(format!("{} holds the input; pick another folder", out.display()).into());
    }
    let r = open()?;
    let max = r.gpu().limits().max_texture_dimension_2d;
    let cases = cases(&a);
    for c in &cases {
        c.check(max)?;
    }
    prepare_out_dir(&out, a.force)?;
    let loaded = load(r.gpu(), &a.source)?;
    let big = *a.map_sizes.iter().max().unwrap_or(&2048);
    let ref_opts = ShadowOptions {
        technique: Technique::Reference,
        map_size: big,
        reference_grid: a.reference_grid,
        ..ShadowOptions::default()
    };
    ref_opts.check(max)?;
    let rv = view(&loaded, &a.source, ref_opts)?;
    let reference = r.visibility(&loaded.scene, &rv)?;
    let ref_img = r.render(&loaded.scene, &rv)?;
    let ref_time = ref_img.timings.total();
    println!(
        "{}; {} ({}), {}x{}, reference of {g}x{g} maps of {big} in {:.3} ms",
        loaded.what,
        r.gpu().info().name,
        r.gpu().info().backend,
        rv.width,
        rv.height,
        ms(ref_time),
        g = a.reference_grid
    );
    let pb = progress::bar(cases.len() as u64, "cases");
    let mut rows = Vec::new();
    let mut source = ref_img.timings.source;
    for c in cases {
        let v = view(&loaded, &a.source, c)?;
        let mut times = Vec::new();
        let mut img = None;
        for _ in 0..a.reps {
            let i = r.render(&loaded.scene, &v)?;
            times.push(i.timings.total());
            source = i.timings.source;
            img = Some(i);
        }
        let img = img.ok_or("no picture was drawn")?;
        let error = metrics::compare(&r.visibility(&loaded.scene, &v)?, &reference)?;
        let row = Row {
            technique: c.technique,
            map: c.map_size,
            blockers: c.blocker_samples,
            filter: c.filter_samples,
            time: gpgpu_core::stats::median(&times),
            error,
            ssim: ssim(&img, &ref_img)?,
        };
        pb.inc(1);
        pb.suspend(|| {
            println!(
                "{:>5} {:<22} {:>9.3} ms  MAE {:.4}  RMSE {:.4}  >0.1 {:>6.2}%  SSIM {:.4}",
                row.technique.name(),
                row.label(),
                ms(row.time),
                row.error.mae,
                row.error.rmse,
                row.error.over_share * 100.0,
                row.ssim
            )
        });
        rows.push(row);
    }
    pb.finish_and_clear();
    let points: Vec<Point> = rows
        .iter()
        .map(|r| Point {
            series: r.technique.name().into(),
            label: r.label(),
            time: r.time.as_secs_f64(),
            error: r.error.mae,
        })
        .collect();
    let front = plot::pareto_front(&points.iter().map(|p| (p.time, p.error)).collect::<Vec<_>>());
    let mut md = format!(
        "# Shadows: GPU time against error\n\n{}, {}x{} pixels, {}x MSAA, on {} ({}); time: the \
         picture's passes (shadow map and shading), median of {} ({source}); errors: per-pixel \
         visibility against the reference of {g}x{g} point-light maps of {big} ({:.3} ms); \
         SSIM of the picture against the reference's. * marks the Pareto front of time against \
         mean absolute error.\n\n\
         | | technique | case | GPU ms | MAE | RMSE | > 0.1 | SSIM |\n|---|---|---|---|---|---|---|---|\n",
        loaded.what,
        rv.width,
        rv.height,
        r.msaa(),
        r.gpu().info().name,
        r.gpu().info().backend,
        a.reps,
        ms(ref_time),
        g = a.reference_grid
    );
    let mut csv = String::from(
        "technique,map_size,blocker_samples,filter_samples,gpu_ms,mae,rmse,over_0_1,ssim,pareto,timing\n",
    );
    for (i, row) in rows.iter().enumerate() {
        let p = front.contains(&i);
        md.push_str(&format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.2}% | {:.4} |\n",
            if p { "*" } else { "" },
            row.technique.name(),
            row.label(),
            ms(row.time),
            row.error.mae,
            row.error.rmse,
            row.error.over_share * 100.0,
            row.ssim
        ));
        csv.push_str(&format!(
            "{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{},{source}\n",
            row.technique.name(),
            row.map,
            row.blockers,
            row.filter,
            ms(row.time),
            row.error.mae,
            row.error.rmse,
            row.error.over_share,
            row.ssim,
            p
        ));
    }
    let overwrite = Overwrite::forced(a.force);
    for (name, bytes) in [("sweep.md", md.as_bytes()), ("sweep.csv", csv.as_bytes())] {
        let p = out.join(name);
        fsutil::write_atomic(&p, bytes, overwrite)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    let p = out.join("sweep.svg");
    plot::error_vs_time(
        &p,
        "Shadows: visibility error against GPU time",
        "visibility MAE against the reference",
        &points,
        overwrite,
    )
    .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    println!(
        "wrote sweep.md, sweep.csv and sweep.svg into {}",
        out.display()
    );
    Ok(())
}
