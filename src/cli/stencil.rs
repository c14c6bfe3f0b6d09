//! `gpgpu stencil`: N steps of 2D heat diffusion (or Jacobi relaxation) on the GPU, recorded in
//! submits of up to [`STEPS_PER_SUBMIT`] steps (one submit for the usual counts; a bounded
//! command buffer for absurd ones).

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gpgpu::sizes::Shape;
use gpgpu_core::Gpu;
use kernels::stencil::{Boundary, HEAT_STABLE_ALPHA, Stencil, Weights};
use ndarray::{Array2, Ix2};

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy;

/// Where neighbours past the edge come from.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum BoundaryArg {
    /// The nearest edge cell (no flux).
    Clamp,
    /// The opposite edge (periodic).
    Wrap,
    /// The value of --value (Dirichlet).
    Fixed,
}

/// Arguments of `gpgpu stencil`.
#[derive(Args)]
pub struct StencilArgs {
    /// Grid size: WIDTHxHEIGHT (1024x768), or the output's NumPy shape HEIGHT,WIDTH (768,1024:
    /// rows first), or named: x=1024,y=768.
    #[arg(long, value_parser = parse_size)]
    size: (usize, usize),
    /// Steps to run (in one submit up to 1024 steps).
    #[arg(long)]
    steps: u32,
    /// Boundary condition.
    #[arg(long, value_enum, default_value = "clamp")]
    boundary: BoundaryArg,
    /// The fixed boundary's value.
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite)]
    value: f32,
    /// Diffusion number alpha = D dt / dx^2 of the explicit heat step, stable for
    /// 0 <= alpha <= 0.25 (2D 5-point); others are refused without --allow-unstable.
    #[arg(long, default_value_t = 0.2, conflicts_with = "jacobi", value_parser = parse_finite,
          allow_negative_numbers = true)]
    alpha: f32,
    /// Run an --alpha outside the stable range anyway, to study the blow-up (the field grows
    /// without bound).
    #[arg(long, conflicts_with = "jacobi")]
    allow_unstable: bool,
    /// Jacobi relaxation (each cell becomes its neighbours' mean) instead of a heat step.
    #[arg(long)]
    jacobi: bool,
    /// Initial field: a float32 NPY array of shape (HEIGHT, WIDTH); a hot disc in the middle
    /// (1 inside, 0 outside) by default.
    #[arg(long)]
    init: Option<PathBuf>,
    /// Where to write the final field (float32, shape (HEIGHT, WIDTH)).
    #[arg(long)]
    out: PathBuf,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let [w, h] = Shape::new(["WIDTH", "HEIGHT"], "1024x768")
        .axes()
        .parse(s)?;
    Ok((w, h))
}

/// Refuses an alpha outside the explicit heat step's stable range unless `allow`.
fn check_alpha(alpha: f32, allow: bool) -> Result<(), String> {
    if (0.0..=HEAT_STABLE_ALPHA).contains(&alpha) || allow {
        return Ok(());
    }
    let why = if alpha < 0.0 {
        "below 0 every mode grows".to_string()
    } else {
        format!(
            "past {HEAT_STABLE_ALPHA} the checkerboard mode grows by |1 - 8 alpha| = {:.3} a step",
            (1.0 - 8.0 * alpha as f64).abs()
        )
    };
    Err(format!(
        "--alpha {alpha} is outside the explicit heat step's stable range \
         0 <= alpha <= {HEAT_STABLE_ALPHA} (2D 5-point stencil: {why}); pass --allow-unstable \
         to run it anyway"
    ))
}

/// Steps recorded into one command buffer at most.
pub const STEPS_PER_SUBMIT: u32 = 1024;

/// A finite float (NaN and infinities would only fill the field with NaN).
fn parse_finite(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s:?}: must be a finite number"))
    }
}

/// A disc of 1.0 of radius min(w, h) / 4 in the middle of a field of 0.0.
fn hot_disc(w: usize, h: usize) -> Array2<f32> {
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let r = w.min(h) as f64 / 4.0;
    Array2::from_shape_fn((h, w), |(y, x)| {
        let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
        if dx * dx + dy * dy <= r * r { 1.0 } else { 0.0 }
    })
}

/// Runs `gpgpu stencil`.
pub fn run(a: StencilArgs) -> CliResult {
    if !a.jacobi {
        check_alpha(a.alpha, a.allow_unstable)?;
    }
    files::check_output(&a.out, a.force)?;
    let (w, h) = a.size;
    let boundary = match a.boundary {
        BoundaryArg::Clamp => Boundary::Clamp,
        BoundaryArg::Wrap => Boundary::Wrap,
        BoundaryArg::Fixed => Boundary::Fixed(a.value),
    };
    let weights = if a.jacobi {
        Weights::jacobi()
    } else {
        Weights::heat(a.alpha)
    };
    // An --init file is bounded by its size; the default disc is made once the grid has passed
    // the adapter's limits.
    let init = match &a.init {
        Some(p) => Some({
            let arr = npy::read_f32(p)?;
            let shape = arr.shape().to_vec();
            arr.into_dimensionality::<Ix2>()
                .ok()
                .filter(|x| x.dim() == (h, w))
                .ok_or_else(|| {
                    format!(
                        "{}: shape {shape:?}, but --size {w}x{h} needs ({h}, {w})",
                        p.display()
                    )
                })?
        }),
        None => None,
    };
    // The stencil checks the grid against the adapter's limits before any field is allocated.
    let gpu = Gpu::new()?;
    let st =
        Stencil::new(&gpu, w, h, weights, boundary).map_err(|e| format!("--size {w}x{h}: {e}"))?;
    let init = match init {
        Some(i) => i,
        None => hot_disc(w, h),
    };
    let mut field = st.field(init.view())?;
    drop(init);
    let mut secs = 0.0f64;
    let mut left = a.steps;
    let source = loop {
        let n = left.min(STEPS_PER_SUBMIT);
        let mut rec = gpu.recorder();
        rec.scope("steps", |r| st.record(r, &mut field, n))?;
        let t = rec.run()?;
        secs += t.get("steps").unwrap_or_default().as_secs_f64();
        left -= n;
        if left == 0 {
            break t.source;
        }
    };
    let out = field.read()?;
    npy::write_atomic(&a.out, out.view(), a.force)?;
    let rate = if secs > 0.0 {
        format!(", {:.0} steps/s", a.steps as f64 / secs)
    } else {
        String::new()
    };
    println!(
        "{w}x{h}, {} steps of {} (boundary: {boundary}) in {:.3} ms ({}{rate}) -> {}",
        a.steps,
        if a.jacobi {
            "Jacobi".to_string()
        } else if check_alpha(a.alpha, false).is_err() {
            format!(
                "heat, alpha {} (unstable: outside 0..={HEAT_STABLE_ALPHA})",
                a.alpha
            )
        } else {
            format!("heat, alpha {}", a.alpha)
        },
        secs * 1e3,
        source,
        a.out.display()
    );
    Ok(())
}
