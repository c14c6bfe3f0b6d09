//! `gpgpu edt`: distance transform of a mask (PNG or NPY) into an NPY of distances, and
//! optionally of features, following SciPy's `distance_transform_edt`: each nonzero element gets
//! its distance to the nearest zero element.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use gpgpu::fsutil;
use gpgpu_core::Gpu;
use kernels::edt::{Edt, ErrorReport, Mask, Method, Options, Transform, cpu};
use ndarray::{ArrayD, IxDyn};
use ndarray_npy::{ReadNpyError, ReadNpyExt, WriteNpyExt};

use super::CliResult;

/// Arguments of `gpgpu edt`.
#[derive(Args)]
pub struct EdtArgs {
    /// The mask: a 2D PNG (a pixel is nonzero when any colour channel is; alpha is ignored) or a
    /// 1D, 2D or 3D NPY of bool or uint8. Zero elements are the seeds.
    mask: PathBuf,
    /// exact, jfa, jfa+1, jfa+2, 1+jfa or danielsson (the demo's CPU sweep).
    #[arg(long, default_value = "exact", value_parser = parse_method)]
    method: Method,
    /// Spacing along x, y (and z for 3D masks), e.g. `1,1,0.25`.
    #[arg(long, value_delimiter = ',')]
    sampling: Vec<f32>,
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
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
}

fn read_error(path: &Path, e: std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::NotFound {
        format!("{}: no such file", path.display())
    } else {
        format!("{}: cannot read: {e}", path.display())
    }
}

fn read_png(path: &Path) -> CliResult<Mask> {
    let bytes = std::fs::read(path).map_err(|e| read_error(path, e))?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| format!("{}: not a readable PNG: {e}", path.display()))?;
    let rgb = img.to_rgb16();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let data: Vec<u8> = rgb
        .pixels()
        .map(|p| p.0.iter().any(|&c| c != 0) as u8)
        .collect();
    let a = ArrayD::from_shape_vec(IxDyn(&[h, w]), data)?;
    Ok(Mask::from_array(&a)?)
}

fn read_npy(path: &Path) -> CliResult<Mask> {
    let open = || -> CliResult<std::io::BufReader<std::fs::File>> {
        let f = std::fs::File::open(path).map_err(|e| read_error(path, e))?;
        Ok(std::io::BufReader::new(f))
    };
    let explain = |e: ReadNpyError| -> String {
        let p = path.display();
        match e {
            ReadNpyError::WrongDescriptor(d) => {
                format!("{p}: the mask must be bool or uint8, not {d}")
            }
            ReadNpyError::ParseHeader(h) => format!("{p}: not an NPY file ({h})"),
            ReadNpyError::MissingData => format!("{p}: truncated NPY file"),
            other => format!("{p}: cannot read as NPY: {other}"),
        }
    };
    let bools = ArrayD::<bool>::read_npy(open()?);
    let a = match bools {
        Ok(a) => return Ok(Mask::from_bools(&a).map_err(|e| format!("{}: {e}", path.display()))?),
        Err(ReadNpyError::WrongDescriptor(_)) => {
            ArrayD::<u8>::read_npy(open()?).map_err(explain)?
        }
        Err(e) => return Err(explain(e).into()),
    };
    Ok(Mask::from_array(&a).map_err(|e| format!("{}: {e}", path.display()))?)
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

/// Options from the flags, for a mask of `ndim` axes (x first on the command line).
fn options(a: &EdtArgs, ndim: usize) -> CliResult<Options> {
    let mut opts = Options {
        signed: a.signed,
        max_distance: a.max_distance,
        ..Options::default()
    };
    if !a.sampling.is_empty() {
        if a.sampling.len() != ndim {
            return Err(format!(
                "--sampling has {} values; a {ndim}D mask takes {ndim} (x first)",
                a.sampling.len()
            )
            .into());
        }
        opts.sampling[..ndim].copy_from_slice(&a.sampling);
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

fn write(path: &Path, bytes: &[u8]) -> CliResult {
    fsutil::write_atomic(path, bytes)
        .map_err(|e| format!("{}: cannot write: {e}", path.display()).into())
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

/// Runs `gpgpu edt`.
pub fn run(a: EdtArgs) -> CliResult {
    fsutil::check_overwrite(&a.out, a.force)?;
    if let Some(f) = &a.features {
        if f == &a.out {
            return Err("--out and --features name the same file".into());
        }
        fsutil::check_overwrite(f, a.force)?;
    }
    let mask = read_mask(&a.mask)?;
    let opts = options(&a, mask.shape().len())?;
    cpu::check(&mask, &opts)?;

    let on_cpu = a.cpu || a.method == Method::Danielsson;
    if a.method == Method::Danielsson && !a.cpu {
        eprintln!("note: the Danielsson sweep runs on the CPU");
    }
    let t0 = Instant::now();
    let (t, device) = if on_cpu {
        (cpu::run(&mask, a.method, &opts)?, "CPU".to_string())
    } else {
        let gpu = Gpu::new()?;
        let edt = Edt::new(&gpu)?;
        (edt.run(&mask, a.method, &opts)?, gpu.info().name.clone())
    };
    let elapsed = t0.elapsed();

    write(&a.out, &npy_bytes(&t.dist_array()?)?)?;
    if let Some(f) = &a.features {
        write(f, &npy_bytes(&t.feature_coords()?)?)?;
    }
    println!(
        "{} {:?} on {device}: {:.3} ms; {}",
        a.method,
        mask.shape(),
        elapsed.as_secs_f64() * 1e3,
        summary(&t)
    );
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
