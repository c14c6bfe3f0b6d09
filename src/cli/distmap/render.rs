//! `gpgpu distmap render`: a displaced quad rendered headless into a PNG, by sphere tracing the
//! distance map or by a competitor, optionally measured against the CPU reference.

use std::path::{Path, PathBuf};

use clap::Args;
use distmap::render::{
    Camera, DEFAULT_ITERATIONS, FrameTime, Method, Metrics, Renderer, Settings, compare,
};
use gpgpu_core::Gpu;
use gpgpu_core::fsutil::{self, Overwrite};

use super::scene::{SceneArgs, check_iterations, load_scene, ms, parse_size, source_name};
use crate::cli::error::CliResult;
use crate::cli::files::check_overwrite;

/// Arguments of `gpgpu distmap render`.
#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// sphere-bisect (sphere tracing finished on the bilinear height field: the lowest error
    /// at the default iterations, and shadows without terracing), sphere (plain sphere
    /// tracing, as the chapter), relief, linear, parallax, pom, cone, relaxed-cone, bump or
    /// reference (the CPU ground truth).
    #[arg(long, default_value_t = Method::DEFAULT)]
    method: Method,
    /// Iterations per pixel (texture samples; see the README), 1 to 1024; 16 by default. With
    /// --target-error, the most the search may use (default 256).
    #[arg(long)]
    iterations: Option<u32>,
    /// Image size: WIDTHxHEIGHT, the image's NumPy shape HEIGHT,WIDTH (rows first), or
    /// x=WIDTH,y=HEIGHT.
    #[arg(long, default_value = "1280x1024", value_parser = parse_size)]
    size: (u32, u32),
    /// Camera: ex,ey,ez,tx,ty,tz[,fov] in world units (the quad is [0,1] x [0,H/W] at z = 0,
    /// z up) and degrees of vertical field of view (default 45). Overrides --view.
    #[arg(long, allow_hyphen_values = true)]
    camera: Option<String>,
    /// A named view: head-on, 45, grazing (80 degrees), or an angle in degrees off the normal.
    #[arg(long, default_value = "45")]
    view: String,
    /// Direction toward the light, world space: lx,ly,lz.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_vec3)]
    light: Option<[f64; 3]>,
    /// Self-shadowing: trace toward the light too.
    #[arg(long)]
    shadows: bool,
    /// Filter the colour and normal maps anisotropically (16x).
    #[arg(long)]
    anisotropic: bool,
    /// Sphere tracing's early exit: a pixel stops once its step falls under this (texels).
    #[arg(long, default_value_t = 0.02)]
    epsilon: f64,
    /// Adaptive iterations: the fewest per frame whose mean hit error against the reference
    /// is at most this many texels (traces the CPU reference).
    #[arg(long, value_name = "TEXELS")]
    target_error: Option<f64>,
    /// Measure the frame against the CPU reference: hit errors and PSNR.
    #[arg(long)]
    compare_reference: bool,
    /// Also write the reference render here (implies --compare-reference).
    #[arg(long, value_name = "REF.png")]
    reference_out: Option<PathBuf>,
    /// Frames timed for the GPU time per frame (median).
    #[arg(long, default_value_t = 10)]
    reps: usize,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is not three numbers x,y,z"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) && v.iter().any(|&c| c != 0.0) => {
            Ok([x, y, z])
        }
        _ => Err(format!(
            "{s:?} is not three finite numbers x,y,z, not all zero"
        )),
    }
}

fn check_output(p: &Path, force: bool, inputs: &SceneArgs) -> CliResult {
    let ins = [&inputs.height, &inputs.color, &inputs.normal, &inputs.map];
    if ins.iter().any(|i| i.as_deref() == Some(p)) {
        return Err(format!("{} is an input; refusing to write over it", p.display()).into());
    }
    if p.is_dir() {
        return Err(format!("{} is a directory, not an output file", p.display()).into());
    }
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(format!("{}: no such directory", dir.display()).into());
        }
    }
    check_overwrite(p, force)?;
    Ok(())
}

fn print_metrics(m: &Metrics) {
    println!(
        "against the reference ({} pixels): mean hit error {:.3} texels (p95 {:.3}, max {:.2}), \
         {:.1}% off by more than half a texel, deepest {:.2} texels beyond it along the ray; \
         PSNR {:.2} dB, mean absolute error {:.2} levels",
        m.pixels,
        m.mean_hit_error,
        m.p95_hit_error,
        m.max_hit_error,
        m.bad_share * 100.0,
        m.max_beyond,
        m.psnr,
        m.mae
    );
}

/// Runs `gpgpu distmap render`.
pub fn run(a: RenderArgs) -> CliResult {
    if let Some(n) = a.iterations {
        check_iterations(n)?;
    }
    if let Some(t) = a.target_error {
        if !(t.is_finite() && t > 0.0) {
            return Err(format!("--target-error {t} must be a positive number of texels").into());
        }
        if a.method == Method::Reference {
            return Err("--target-error needs a GPU method, not the reference".into());
        }
    }
    if !(1..=10_000).contains(&a.reps) {
        return Err(format!("--reps {} is out of range: 1 to 10000", a.reps).into());
    }
    check_output(&a.out, a.force, &a.scene)?;
    if let Some(r) = &a.reference_out {
        if r == &a.out {
            return Err(format!("{} is named as both outputs", r.display()).into());
        }
        check_output(r, a.force, &a.scene)?;
    }
    let (w, h) = a.size;
    let gpu = Gpu::new()?;
    let (scene, desc) = load_scene(&a.scene, &gpu)?;
    let g = scene.map.geometry;
    let camera = match &a.camera {
        Some(c) => Camera::parse(c)?,
        None => Camera::view(
            Camera::view_angle(&a.view)?,
            w as f64 / h as f64,
            g.height as f64 / g.width as f64,
        )?,
    };
    let mut s = Settings::new(
        a.method,
        a.iterations.unwrap_or(DEFAULT_ITERATIONS),
        w,
        h,
        camera,
    );
    if let Some(l) = a.light {
        s.light = l;
    }
    s.shadows = a.shadows;
    s.epsilon = a.epsilon;
    s.anisotropic = a.anisotropic;
    s.check()?;
    let mut r = Renderer::new(&gpu, &scene)?;
    println!("{desc}; {} ({})", gpu.info().name, gpu.info().backend);

    let want_ref = a.compare_reference || a.reference_out.is_some() || a.target_error.is_some();
    let truth = if want_ref || a.method == Method::Reference {
        let t0 = std::time::Instant::now();
        let hits = r.reference(&s)?;
        let frame = r.render_reference(&s, &hits)?;
        println!(
            "reference traced on the CPU in {:.2} s",
            t0.elapsed().as_secs_f64()
        );
        Some((hits, frame))
    } else {
        None
    };
    if let (Some(target), Some((hits, frame))) = (a.target_error, &truth) {
        let max = a.iterations.unwrap_or(256);
        match r.fewest_iterations(&s, hits, frame, target, max)? {
            Some((n, _)) => {
                println!("adaptive: {n} iterations reach a mean hit error of {target} texels");
                s.iterations = n;
            }
            None => {
                return Err(format!(
                    "{} does not reach a mean hit error of {target} texels within {max} iterations",
                    a.method
                )
                .into());
            }
        }
    }
    let frame = match (&truth, a.method) {
        (Some((_, f)), Method::Reference) => f.clone(),
        _ => r.render(&s)?,
    };
    let overwrite = Overwrite::forced(a.force);
    fsutil::write_atomic(&a.out, &frame.png()?, overwrite)
        .map_err(|e| format!("cannot write {}: {e}", a.out.display()))?;
    println!(
        "{} {}x{}, {}{}: wrote {}",
        a.method,
        w,
        h,
        if a.method.iterates() {
            format!("{} iterations", s.iterations)
        } else {
            "no iterations".into()
        },
        if s.shadows { ", shadows" } else { "" },
        a.out.display()
    );
    if a.method != Method::Reference {
        let t: FrameTime = r.time_frame(&s, a.reps)?;
        let px = w as f64 * h as f64;
        println!(
            "GPU time per frame: median {:.4} ms, min {:.4} ms over {} frames ({}): {:.1} fps, \
             {:.1} Mpixel/s; {:.2} samples per pixel on the quad",
            ms(t.median),
            ms(t.min),
            t.reps,
            source_name(t.source),
            1.0 / t.median.as_secs_f64(),
            px / t.median.as_secs_f64() / 1e6,
            frame.mean_samples()
        );
    }
    if let Some((hits, rf)) = &truth {
        if a.method != Method::Reference {
            print_metrics(&compare(&frame, hits, rf));
        }
        if let Some(p) = &a.reference_out {
            fsutil::write_atomic(p, &rf.png()?, overwrite)
                .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
            println!("wrote the reference render {}", p.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_parse() {
        assert_eq!(parse_vec3("-1, 0.5,2"), Ok([-1.0, 0.5, 2.0]));
        for bad in ["0,0,0", "1,2", "a,b,c", "1,2,inf"] {
            assert!(parse_vec3(bad).is_err(), "{bad}");
        }
    }
}
