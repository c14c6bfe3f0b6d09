//! `gpgpu render` without a subcommand: one picture of a cloth frame or a mesh file, with the
//! chosen shadows, into a PNG; `--repeat N` times each pass on the GPU, `--compare-reference`
//! measures the shadows against the reference.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use gpgpu_core::{Gpu, GpuOptions, TimingSource};
use raster::{Image, Renderer, Technique, metrics};

use super::scene::{ShadowArgs, SourceArgs, TechniqueArg, load, view};
use crate::cli::error::CliResult;
use crate::cli::files::{check_output, write_bytes};

/// Arguments of `gpgpu render`.
#[derive(Args)]
pub struct DrawArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// Shadow technique.
    #[arg(long, value_enum, default_value = "pcss")]
    shadows: TechniqueArg,
    #[command(flatten)]
    knobs: ShadowArgs,
    /// Draw the picture N more times and print each pass's median time.
    #[arg(long, value_name = "N", default_value_t = 0)]
    repeat: usize,
    /// Also compute the reference and print the technique's visibility error against it
    /// (mean absolute, RMSE, share off by more than 0.1) and the SSIM of the two pictures.
    #[arg(long)]
    compare_reference: bool,
    /// Output PNG.
    #[arg(long, value_name = "IMG.png", required = true)]
    out: Option<PathBuf>,
    /// Replace an existing output.
    #[arg(long)]
    force: bool,
}

/// The most `--repeat` takes.
const MAX_REPEAT: usize = 10_000;

/// Encodes an image as PNG (sRGB RGBA8).
pub fn encode_png(img: &Image) -> CliResult<Vec<u8>> {
    use image::ImageEncoder;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf).write_image(
        &img.rgba,
        img.width,
        img.height,
        image::ExtendedColorType::Rgba8,
    )?;
    Ok(buf)
}

/// The SSIM of two pictures' luma (image-compare's), 1 for equal pictures.
pub fn ssim(a: &Image, b: &Image) -> CliResult<f64> {
    let gray = |i: &Image| {
        let rgba = image::RgbaImage::from_raw(i.width, i.height, i.rgba.clone())
            .ok_or("an image's size and its pixels disagree")?;
        Ok::<_, Box<dyn std::error::Error>>(image::DynamicImage::ImageRgba8(rgba).to_luma8())
    };
    let s = image_compare::gray_similarity_structure(
        &image_compare::Algorithm::MSSIMSimple,
        &gray(a)?,
        &gray(b)?,
    )?;
    Ok(s.score)
}

/// Milliseconds.
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Opens the GPU the layer picks and the renderer on it, its notes on stderr.
pub fn open() -> CliResult<Renderer> {
    let gpu = Gpu::with_options(&GpuOptions::from_env()?)?;
    let r = Renderer::new(&gpu)?;
    for n in r.notes() {
        eprintln!("note: {n}");
    }
    Ok(r)
}

/// Runs `gpgpu render`.
pub fn run(a: DrawArgs) -> CliResult {
    let out = a.out.clone().ok_or("--out IMG.png is required")?;
    check_output(&out, a.force)?;
    if a.repeat > MAX_REPEAT {
        return Err(format!("--repeat {} is over {MAX_REPEAT}", a.repeat).into());
    }
    let r = open()?;
    let loaded = load(r.gpu(), &a.source)?;
    let technique: Technique = a.shadows.into();
    let v = view(&loaded, &a.source, a.knobs.options(technique))?;
    let img = r.render(&loaded.scene, &v)?;
    write_bytes(&out, &encode_png(&img)?, a.force)?;
    println!(
        "{}: {} shadows, {}x{}, {}x MSAA, map {}, light {:.3} -> {}",
        loaded.what,
        technique.name(),
        v.width,
        v.height,
        r.msaa(),
        v.shadows.map_size,
        v.light.size,
        out.display()
    );
    if a.repeat > 0 {
        let mut per: Vec<(String, Vec<Duration>)> = Vec::new();
        let mut source = TimingSource::Wall;
        for _ in 0..a.repeat {
            let t = r.render(&loaded.scene, &v)?.timings;
            source = t.source;
            for s in &t.scopes {
                match per.iter_mut().find(|(n, _)| *n == s.name) {
                    Some((_, d)) => d.push(s.duration),
                    None => per.push((s.name.clone(), vec![s.duration])),
                }
            }
        }
        let mut total = 0.0;
        let mut line = String::new();
        for (name, d) in &per {
            let m = ms(gpgpu_core::stats::median(d));
            total += m;
            line.push_str(&format!("{name} {m:.3} ms, "));
        }
        println!(
            "median of {} ({source}): {line}frame {total:.3} ms",
            a.repeat
        );
    }
    if a.compare_reference {
        let mut rv = v;
        rv.shadows.technique = Technique::Reference;
        let e = metrics::compare(
            &r.visibility(&loaded.scene, &v)?,
            &r.visibility(&loaded.scene, &rv)?,
        )?;
        let reference = r.render(&loaded.scene, &rv)?;
        println!(
            "against the reference ({g}x{g} maps): visibility MAE {:.4}, RMSE {:.4}, {:.2}% of \
             {} pixels off by more than {}; SSIM of the pictures {:.4}",
            e.mae,
            e.rmse,
            e.over_share * 100.0,
            e.pixels,
            metrics::BAD,
            ssim(&img, &reference)?,
            g = v.shadows.reference_grid
        );
    }
    Ok(())
}
