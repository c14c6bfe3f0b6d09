//! `gpgpu edt`: distance transform of a mask (PNG or NPY) into an NPY of distances, and
//! optionally of features, following SciPy's `distance_transform_edt`: each nonzero element gets
//! its distance to the nearest zero element, with the spacings in the array's axis order as
//! SciPy's `sampling` (rows first) or named by axis.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Args;
use gpgpu_core::stats::median;
use gpgpu_core::{Gpu, warm_up};
use kernels::edt::{Edt, ErrorReport, MAX_AXIS, Mask, Method, Options, Transform, cpu};
use ndarray::{ArrayD, IxDyn};
use ndarray_npy::WriteNpyExt;

use gpgpu::sizes::PerAxis;

use crate::cli::error::CliResult;
use crate::cli::{files, npy};

/// Arguments of `gpgpu edt`.
#[derive(Args)]
pub struct EdtArgs {
    /// The mask: a 2D PNG (a pixel is nonzero when any colour channel is; alpha is ignored) or a
    /// 1D, 2D or 3D NPY of any numeric dtype or bool. Zero elements are the seeds.
    mask: PathBuf,
    /// exact, jfa, jfa+1, jfa+2, 1+jfa or danielsson (the demo's CPU sweep).
    #[arg(long, default_value = "exact")]
    method: Method,
    /// The spacing of the elements along each axis, in the array's axis order as SciPy's
    /// `sampling` (rows first: `DY,DX` for a 2D mask, `DZ,DY,DX` for a 3D one; `0.5,2` puts rows
    /// 0.5 apart and columns 2), or named, in any order: `x=2,y=0.5[,z=..]` (x along a row).
    #[arg(long, value_name = "DY,DX | x=DX,y=DY", value_parser = parse_sampling)]
    sampling: Option<PerAxis<f32>>,
    /// Periodic axes, e.g. `x,y`.
    #[arg(long, value_delimiter = ',')]
    wrap: Vec<String>,
    /// Signed distance: + outside (nonzero elements), - inside (zero elements).
    #[arg(long)]
    signed: bool,
    /// Clamp distances at this value (jump flooding then skips the passes it does not need).
    #[arg(long)]
    max_distance: Option<f32>,
    /// Run on the CPU twin instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Where to write the distances: float32 NPY of the mask's shape.
    #[arg(long)]
    out: PathBuf,
    /// Where to write the features as SciPy's `return_indices`: int32 NPY of shape
    /// `[ndim, ...shape]`, -1 where there is no seed.
    #[arg(long)]
    features: Option<PathBuf>,
    /// Print the error table of the result against the exact CPU transform.
    #[arg(long)]
    report: bool,
    /// Time the transform this many more times and print the median, per pass on the GPU (GPU
    /// timestamps where the adapter has them, after a 200 ms warm-up).
    #[arg(long, default_value_t = 0)]
    repeat: usize,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

fn read_png(path: &Path) -> CliResult<Mask> {
    let bytes = files::read_file(path)?;
    let bad = |e: image::ImageError| format!("{}: not a readable PNG: {e}", path.display());
    // Check the size in the header before decoding: a few hundred bytes can claim a huge image.
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes[..]), image::ImageFormat::Png);
    let (w, h) = reader.into_dimensions().map_err(bad)?;
    if w as usize > MAX_AXIS || h as usize > MAX_AXIS {
        return Err(format!(
            "{}: a {w}x{h} PNG is past the distance transform's {MAX_AXIS} elements per axis",
            path.display()
        )
        .into());
    }
    reader =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes[..]), image::ImageFormat::Png);
    let img = reader.decode().map_err(bad)?;
    // A pixel is nonzero when any colour channel is: look at the colour bytes, skip alpha.
    let color = img.color();
    let bpp = color.bytes_per_pixel() as usize;
    let channels = color.channel_count() as usize;
    let per_channel = bpp / channels.max(1);
    let color_bytes = per_channel * (channels - color.has_alpha() as usize);
    let data: Vec<u8> = img
        .as_bytes()
        .chunks_exact(bpp.max(1))
        .map(|p| p[..color_bytes].iter().any(|&c| c != 0) as u8)
        .collect();
    let a = ArrayD::from_shape_vec(IxDyn(&[h as usize, w as usize]), data)?;
    Ok(Mask::from_array(&a).map_err(|e| format!("{}: {e}", path.display()))?)
}

/// An NPY mask of any numeric dtype or bool: nonzero elements (NaN included, -0.0 not) are
/// the foreground that gets distances, zeros the seeds, as SciPy's `distance_transform_edt`.
fn read_npy(path: &Path) -> CliResult<Mask> {
    let a = npy::read_any(path)?;
    let bools = ArrayD::from_shape_vec(IxDyn(a.shape()), a.nonzero())?;
    Ok(Mask::from_bools(&bools).map_err(|e| format!("{}: {e}", path.display()))?)
}

/// `--sampling`: a spacing per axis ([`PerAxis`]), each a number (its range is the
/// transform's to check).
fn parse_sampling(s: &str) -> Result<PerAxis<f32>, String> {
    PerAxis::parse(s, |t| {
        t.parse::<f32>()
            .map_err(|_| format!("{t:?} is not a number"))
    })
}

fn read_mask(path: &Path) -> CliResult<Mask> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => read_png(path),
        "npy" => read_npy(path),
        _ => Err(format!("{}: the mask must be a .png or .npy file", path.display()).into()),
    }
}

/// Options from the flags, for a mask of `ndim` axes (the library takes spacings x first).
fn options(a: &EdtArgs, ndim: usize) -> CliResult<Options> {
    let mut opts = Options {
        signed: a.signed,
        max_distance: a.max_distance,
        ..Options::default()
    };
    if let Some(s) = &a.sampling {
        let xyz = s.xyz(ndim).map_err(|e| format!("--sampling: {e}"))?;
        opts.sampling[..ndim].copy_from_slice(&xyz);
    }
    for w in &a.wrap {
        let axis = match w.trim().to_ascii_lowercase().as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            other => {
                return Err(format!("--wrap takes the axes x, y and z, not {other:?}").into());
            }
        };
        if axis >= ndim {
            return Err(format!("--wrap {w}: a {ndim}D mask has no such axis").into());
        }
        opts.wrap[axis] = true;
    }
    Ok(opts)
}

fn npy_bytes<A: ndarray_npy::WritableElement>(a: &ArrayD<A>) -> CliResult<Vec<u8>> {
    let mut v = Vec::new();
    a.write_npy(&mut v)?;
    Ok(v)
}

fn summary(t: &Transform) -> String {
    let finite: Vec<f32> = t.dist.iter().copied().filter(|d| d.is_finite()).collect();
    let (lo, hi) = finite
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &d| {
            (l.min(d), h.max(d))
        });
    let inf = t.dist.len() - finite.len();
    if finite.is_empty() {
        format!("all {inf} distances infinite (no seed of the other class)")
    } else {
        format!("distances {lo} to {hi}, {inf} infinite")
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Runs the CPU transform `reps` times and prints the median wall time.
fn time_cpu(mask: &Mask, method: Method, opts: &Options, reps: usize) -> CliResult {
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        cpu::run(mask, method, opts)?;
        times.push(t0.elapsed());
    }
    println!(
        "CPU wall time, median of {reps} ({} threads): {:.3} ms",
        rayon::current_num_threads(),
        ms(median(&times))
    );
    Ok(())
}

/// Times the plan `reps` times, each pass in a scope of its own, and prints the median of every
/// pass and of the whole run (the sum of its passes).
fn time_gpu(edt: &Edt, mask: &Mask, method: Method, opts: &Options, reps: usize) -> CliResult {
    let gpu = edt.gpu();
    let plan = edt.plan(mask.grid(), method, opts)?;
    plan.upload(mask)?;
    // An idle GPU runs its first submits at a low clock: untimed runs until it has come up.
    warm_up(gpu, |k| -> gpgpu_core::Result<(usize, Duration)> {
        let mut rec = gpu.recorder();
        rec.begin_scope("warm-up")?;
        for _ in 0..k {
            plan.record(&mut rec)?;
        }
        rec.end_scope()?;
        Ok((k, rec.run()?.total()))
    })?;
    let mut per_pass: Vec<(String, Vec<Duration>)> = Vec::new();
    let mut totals = Vec::with_capacity(reps);
    let mut source = None;
    for _ in 0..reps {
        let mut rec = gpu.recorder();
        plan.record_passes(&mut rec)?;
        let t = rec.run()?;
        source = Some(t.source);
        totals.push(t.total());
        if per_pass.is_empty() {
            per_pass = t
                .scopes
                .iter()
                .map(|s| (s.name.clone(), Vec::new()))
                .collect();
        }
        for (p, s) in per_pass.iter_mut().zip(&t.scopes) {
            p.1.push(s.duration);
        }
    }
    let clock = match source {
        Some(gpgpu_core::TimingSource::GpuTimestamps) => "GPU timestamps",
        _ => "wall time, a submit per pass (the adapter has no timestamps)",
    };
    println!(
        "{} passes on {}, median of {reps} ({clock}): {:.3} ms",
        per_pass.len(),
        gpu.info().name,
        ms(median(&totals))
    );
    for (name, v) in per_pass {
        println!("  {:>9.3} ms  {name}", ms(median(&v)));
    }
    Ok(())
}

/// Runs `gpgpu edt`.
pub fn run(a: EdtArgs) -> CliResult {
    files::check_output(&a.out, a.force)?;
    if let Some(f) = &a.features {
        if f == &a.out {
            return Err("--out and --features name the same file".into());
        }
        files::check_output(f, a.force)?;
    }
    let mask = read_mask(&a.mask)?;
    let opts = options(&a, mask.shape().len())?;
    cpu::check(&mask, &opts)?;

    let on_cpu = a.cpu || a.method == Method::Danielsson;
    if a.method == Method::Danielsson && !a.cpu {
        eprintln!("note: the Danielsson sweep runs on the CPU");
    }
    let t0 = Instant::now();
    // The GPU path's context and kernels, kept for --repeat.
    let edt = if on_cpu {
        None
    } else {
        Some(Edt::new(&Gpu::new()?)?)
    };
    let (t, device) = match &edt {
        None => (cpu::run(&mask, a.method, &opts)?, "CPU".to_string()),
        Some(e) => (e.run(&mask, a.method, &opts)?, e.gpu().info().name.clone()),
    };
    let elapsed = t0.elapsed();

    files::write_bytes(&a.out, &npy_bytes(&t.dist_array()?)?, a.force)?;
    if let Some(f) = &a.features {
        files::write_bytes(f, &npy_bytes(&t.feature_coords()?)?, a.force)?;
    }
    println!(
        "{} {:?} on {device}: {:.3} ms; {}",
        a.method,
        mask.shape(),
        elapsed.as_secs_f64() * 1e3,
        summary(&t)
    );
    if a.repeat > 0 {
        match &edt {
            None => time_cpu(&mask, a.method, &opts, a.repeat)?,
            Some(e) => time_gpu(e, &mask, a.method, &opts, a.repeat)?,
        }
    }
    if a.report {
        let exact = cpu::exact(&mask, &opts)?;
        let r = ErrorReport::compare(&t, &exact)?;
        let name = if on_cpu {
            a.method.name().to_string()
        } else {
            format!("{} (GPU)", a.method)
        };
        print!(
            "against the exact CPU transform:\n{}",
            ErrorReport::table(&[(name, r)])
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! The mask readers fuzzed: PNGs of every colour type and depth, mutated (with CRCs fixed up
    //! so that the decoder gets past them) and crafted with absurd sizes; NPY masks mutated.
    //! Every result must be a mask or an error naming the file, never a panic or an abort.

    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn png(img: image::DynamicImage) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    fn seeds() -> Vec<Vec<u8>> {
        use image::{DynamicImage as D, ImageBuffer};
        let f = |x: u32, y: u32| ((x * 7 + y * 3) % 5) as u8;
        vec![
            png(D::ImageLuma8(ImageBuffer::from_fn(7, 5, |x, y| {
                image::Luma([f(x, y)])
            }))),
            png(D::ImageLumaA8(ImageBuffer::from_fn(3, 4, |x, y| {
                image::LumaA([f(x, y), 255])
            }))),
            png(D::ImageRgb8(ImageBuffer::from_fn(6, 2, |x, y| {
                image::Rgb([0, f(x, y), 0])
            }))),
            png(D::ImageRgba8(ImageBuffer::from_fn(1, 1, |_, _| {
                image::Rgba([0, 0, 0, 9])
            }))),
            png(D::ImageLuma16(ImageBuffer::from_fn(4, 4, |x, y| {
                image::Luma([f(x, y) as u16 * 300])
            }))),
            png(D::ImageRgb16(ImageBuffer::from_fn(5, 3, |x, _| {
                image::Rgb([0, 0, x as u16])
            }))),
        ]
    }

    /// Recomputes every chunk's CRC, so that mutations reach the decoder's logic.
    fn fix_crcs(b: &mut [u8]) {
        let mut i = 8;
        while i + 12 <= b.len() {
            let len = u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
            let Some(end) = (i + 8).checked_add(len).filter(|&e| e + 4 <= b.len()) else {
                return;
            };
            let c = crc32fast::hash(&b[i + 4..end]);
            b[end..end + 4].copy_from_slice(&c.to_be_bytes());
            i = end + 4;
        }
    }

    /// A PNG whose header claims `w` x `h` (with a tiny, valid-CRC IDAT).
    fn claiming(w: u32, h: u32) -> Vec<u8> {
        let mut b = seeds()[0].clone();
        b[16..20].copy_from_slice(&w.to_be_bytes());
        b[20..24].copy_from_slice(&h.to_be_bytes());
        fix_crcs(&mut b);
        b
    }

    #[test]
    fn mutated_pngs_are_read_or_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("gpgpu-png-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mask ü.png");
        let seeds = seeds();
        let mut r = StdRng::seed_from_u64(7);
        let (mut tried, mut ok) = (0usize, 0usize);
        for round in 0..crate::cli::fuzz::scale(1500) {
            let mut b = seeds[round % seeds.len()].clone();
            for _ in 0..r.random_range(1..4) {
                if b.len() <= 9 {
                    break;
                }
                let i = r.random_range(8..b.len());
                match r.random_range(0..4) {
                    0 => b[i] ^= 1 << r.random_range(0..8),
                    1 => b[i] = [0u8, 0xff, 0x80, 1][r.random_range(0..4)],
                    2 => b.truncate(i),
                    _ => {
                        // IHDR fields: size, depth, colour type, interlace.
                        let f = r.random_range(16..29);
                        if f < b.len() {
                            b[f] = r.random();
                        }
                    }
                }
            }
            if r.random_bool(0.8) {
                fix_crcs(&mut b);
            }
            std::fs::write(&path, &b).unwrap();
            tried += 1;
            match read_mask(&path) {
                Ok(m) => {
                    ok += 1;
                    assert!(m.shape().iter().all(|&d| d <= MAX_AXIS));
                }
                Err(e) => assert!(e.to_string().contains("mask ü.png"), "{e}"),
            }
        }
        for (w, h) in [
            (100_000, 100_000),
            (16385, 1),
            (1, 20000),
            (u32::MAX, u32::MAX),
            (16384, 16384),
            (0, 5),
        ] {
            std::fs::write(&path, claiming(w, h)).unwrap();
            tried += 1;
            let e = read_mask(&path).expect_err("a PNG with a tiny IDAT cannot decode");
            assert!(e.to_string().contains("mask ü.png"), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
        eprintln!("png fuzz: {tried} inputs, {ok} read");
        assert!(ok > 0 && ok < tried);
    }

    #[test]
    fn colour_channels_decide_and_alpha_is_ignored() {
        let dir = std::env::temp_dir().join(format!("gpgpu-png-ch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.png");
        use image::{DynamicImage as D, ImageBuffer};
        // 16-bit values below 256 must count as nonzero (an 8-bit conversion would lose them).
        let img = D::ImageRgba16(ImageBuffer::from_fn(3, 1, |x, _| match x {
            0 => image::Rgba([0, 0, 0, 65535]),
            1 => image::Rgba([0, 1, 0, 0]),
            _ => image::Rgba([0, 0, 200, 7]),
        }));
        std::fs::write(&path, png(img)).unwrap();
        assert_eq!(read_mask(&path).unwrap().data(), &[0, 1, 1]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn npy_masks_with_lying_headers_are_refused() {
        let dir = std::env::temp_dir().join(format!("gpgpu-npymask-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.npy");
        let mut b = Vec::new();
        ndarray::Array2::<u8>::ones((3, 4))
            .write_npy(&mut b)
            .unwrap();
        let at = b.windows(6).position(|w| w == b"(3, 4)").unwrap();
        b.splice(at..at + 6, b"(300000, 400000)".iter().copied());
        std::fs::write(&path, &b).unwrap();
        let e = read_mask(&path).unwrap_err().to_string();
        assert!(e.contains("m.npy") && e.contains("truncated"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
