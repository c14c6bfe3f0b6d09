//! `gpgpu distmap render`: a displaced quad rendered headless into a PNG, by sphere tracing the
//! distance map or by a competitor, optionally measured against the CPU reference; and
//! `gpgpu distmap sweep`: every method, iteration count and view angle timed and measured, as a
//! Markdown table, a CSV and SVG plots of error against time with the Pareto front.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;
use distmap::render::sweep::{self, SweepOptions, SweepRow};
use distmap::render::{
    Camera, FrameTime, MAX_ITERATIONS, Method, Metrics, Renderer, Scene, Settings, compare,
    load_image,
};
use distmap::{BakeOptions, Baker, HeightMap, bake_cpu};
use gpgpu::fsutil;
use gpgpu::plot::{self, Point};
use gpgpu::sizes::Shape;
use gpgpu_core::{Gpu, TimingSource};

use super::CliResult;
use super::distmap::MapArgs;

/// The scene's inputs, shared by `render` and `sweep`.
#[derive(Args)]
pub struct SceneArgs {
    /// The height map: PNG (8- or 16-bit, the red channel) or a 2D float32 NPY in [0, 1].
    /// Without one, the built-in 256x256 cobblestones (which tile: --wrap is implied).
    height: Option<PathBuf>,
    /// Colour map (PNG, any size). Without one the relief is tinted by height.
    #[arg(long, value_name = "C.png")]
    color: Option<PathBuf>,
    /// Tangent-space normal map (PNG, RGB = n * 0.5 + 0.5, y down the rows). Without one,
    /// normals come from the height map.
    #[arg(long, value_name = "N.png")]
    normal: Option<PathBuf>,
    /// A distance map baked from HEIGHT (`gpgpu distmap bake`), instead of baking one now.
    #[arg(long, value_name = "MAP.ktx2")]
    map: Option<PathBuf>,
    /// How the map is baked, without --map.
    #[command(flatten)]
    bake: MapArgs,
    /// Bake on the CPU twin instead of the GPU.
    #[arg(long)]
    cpu_bake: bool,
}

/// Arguments of `gpgpu distmap render`.
#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// sphere, sphere-bisect (sphere tracing finished on the bilinear height field), relief,
    /// linear, parallax, pom, cone, relaxed-cone, bump or reference (the CPU ground truth).
    #[arg(long, default_value = "sphere")]
    method: Method,
    /// Iterations per pixel (texture samples; see the README), 1 to 1024. With
    /// --target-error, the most the search may use (default 256).
    #[arg(long)]
    iterations: Option<u32>,
    /// Image size, WxH.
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

/// Arguments of `gpgpu distmap sweep`.
#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Methods, comma-separated (default: all but the reference).
    #[arg(long, value_delimiter = ',')]
    methods: Vec<Method>,
    /// Iteration counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64")]
    iterations: Vec<u32>,
    /// View angles in degrees off the quad's normal (or head-on, grazing), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0,45,80")]
    views: Vec<String>,
    /// Image size, WxH.
    #[arg(long, default_value = "640x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Frames timed per case (median).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Self-shadowing.
    #[arg(long)]
    shadows: bool,
    /// Folder for sweep.md, sweep.csv, sweep.svg and one SVG per view.
    #[arg(long)]
    out: PathBuf,
    /// Write into a folder that is not empty.
    #[arg(long)]
    force: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let max = distmap::render::MAX_IMAGE_SIDE as usize;
    let shape = Shape::new(["WIDTH", "HEIGHT"], "1280x1024").at_most(max);
    let [w, h] = shape.parse(s)?.map(|v| v as u32);
    Ok((w, h))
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

fn check_iterations(n: u32) -> CliResult {
    if !(1..=MAX_ITERATIONS).contains(&n) {
        return Err(format!("--iterations {n} is out of range: 1 to {MAX_ITERATIONS}").into());
    }
    Ok(())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn source_name(s: TimingSource) -> &'static str {
    match s {
        TimingSource::GpuTimestamps => "GPU timestamps",
        TimingSource::Wall => "wall time (the adapter has no timestamps)",
    }
}

/// The scene and a line describing it.
fn load_scene(a: &SceneArgs, gpu: &Gpu) -> CliResult<(Scene, String)> {
    let (height, name) = match &a.height {
        Some(p) => (HeightMap::load(p)?, p.display().to_string()),
        None => (
            HeightMap::builtin(),
            "the built-in cobblestones".to_string(),
        ),
    };
    let (map, how) = match &a.map {
        Some(p) => {
            let map = distmap::export::read_ktx2(p)?;
            (map, format!("map {}", p.display()))
        }
        None => {
            let opts = BakeOptions {
                wrap: a.bake.wrap || a.height.is_none(),
                ..a.bake.options()
            };
            let baked = if a.cpu_bake {
                bake_cpu(&height, &opts)?
            } else {
                Baker::new(gpu)?.bake(&height, &opts)?
            };
            (baked.map, "baked now".to_string())
        }
    };
    let g = map.geometry;
    let desc = format!(
        "{name}: {}x{}x{} {} map ({how}{}{})",
        g.width,
        g.height,
        g.depth,
        map.format,
        if map.conservative {
            ", conservative"
        } else {
            ""
        },
        if g.wrap { ", tiling" } else { "" }
    );
    let mut scene = Scene::new(height, map).map_err(|e| match &a.map {
        Some(p) => format!("{}: {e}", p.display()),
        None => e.to_string(),
    })?;
    if let Some(c) = &a.color {
        scene = scene.with_color(load_image(c)?);
    }
    if let Some(n) = &a.normal {
        scene = scene.with_normal(load_image(n)?);
    }
    Ok((scene, desc))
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
    fsutil::check_overwrite(p, force)?;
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
pub fn run_render(a: RenderArgs) -> CliResult {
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
    let mut s = Settings::new(a.method, a.iterations.unwrap_or(16), w, h, camera);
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
    let overwrite = fsutil::Overwrite::forced(a.force);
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

fn view_file(v: f64) -> String {
    match v {
        0.0 => "sweep-head-on.svg".into(),
        80.0 => "sweep-grazing.svg".into(),
        v => format!("sweep-{v}deg.svg"),
    }
}

fn points(rows: &[&SweepRow]) -> Vec<Point> {
    rows.iter()
        .map(|r| Point {
            series: r.method.to_string(),
            label: if r.method.iterates() {
                format!("{} it", r.iterations)
            } else {
                String::new()
            },
            time: r.time.median.as_secs_f64(),
            error: r.metrics.mean_hit_error,
        })
        .collect()
}

/// Runs `gpgpu distmap sweep`.
pub fn run_sweep(a: SweepArgs) -> CliResult {
    for &n in &a.iterations {
        check_iterations(n)?;
    }
    if a.iterations.is_empty() {
        return Err("--iterations needs at least one count".into());
    }
    if !(1..=1000).contains(&a.reps) {
        return Err(format!("--reps {} is out of range: 1 to 1000", a.reps).into());
    }
    let views = a
        .views
        .iter()
        .map(|v| Camera::view_angle(v))
        .collect::<distmap::Result<Vec<f64>>>()?;
    for &v in &views {
        if !(0.0..=89.0).contains(&v) {
            return Err(format!("view {v} degrees is out of range: 0 to 89").into());
        }
    }
    let methods = if a.methods.is_empty() {
        Method::TRACED.to_vec()
    } else if a.methods.contains(&Method::Reference) {
        return Err(
            "the reference is what the sweep measures against; leave it out of --methods".into(),
        );
    } else {
        a.methods.clone()
    };
    let ins = [
        &a.scene.height,
        &a.scene.color,
        &a.scene.normal,
        &a.scene.map,
    ];
    if ins
        .iter()
        .any(|i| i.as_deref().is_some_and(|p| p.starts_with(&a.out)))
    {
        return Err(format!("{} holds an input; pick another folder", a.out.display()).into());
    }
    super::cloth::prepare_out_dir(&a.out, a.force)?;
    let gpu = Gpu::new()?;
    let (scene, desc) = load_scene(&a.scene, &gpu)?;
    let mut r = Renderer::new(&gpu, &scene)?;
    let opts = SweepOptions {
        width: a.size.0,
        height: a.size.1,
        methods,
        iterations: a.iterations.clone(),
        views,
        reps: a.reps,
        shadows: a.shadows,
    };
    println!("{desc}; {} ({})", gpu.info().name, gpu.info().backend);
    let rows = sweep::sweep(&mut r, &opts, |row| {
        println!(
            "{:>9} {:>3} it {:>4} deg: {:.4} ms, mean hit error {:.3} texels, {:.1}% off > 0.5, PSNR {:.1} dB",
            row.method.name(),
            row.iterations,
            row.view,
            ms(row.time.median),
            row.metrics.mean_hit_error,
            row.metrics.bad_share * 100.0,
            row.metrics.psnr
        )
    })?;
    let source = rows
        .first()
        .map(|r| source_name(r.time.source))
        .unwrap_or("none");
    let header = format!(
        "# Displacement mapping: run time against error\n\n{desc}, {}x{} pixels, {} on {} ({}), median of {} frames ({source}){}.\n\
         Errors are against the CPU reference (fine march and bisection on the bilinear height field); \
         the hit error is the distance between hit points in texel widths; * marks the Pareto front \
         of GPU time against mean hit error.",
        a.size.0,
        a.size.1,
        "GPU time per frame",
        gpu.info().name,
        gpu.info().backend,
        a.reps,
        if a.shadows {
            ", with self-shadowing"
        } else {
            ""
        }
    );
    let overwrite = fsutil::Overwrite::forced(a.force);
    let write = |name: &str, bytes: &[u8]| -> CliResult {
        let p = a.out.join(name);
        fsutil::write_atomic(&p, bytes, overwrite)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        Ok(())
    };
    write("sweep.csv", sweep::csv(&rows).as_bytes())?;
    write("sweep.md", sweep::markdown(&rows, &header).as_bytes())?;
    // Per view, then all views averaged per method and iteration count.
    let mut seen: Vec<f64> = Vec::new();
    for v in rows.iter().map(|r| r.view) {
        if seen.contains(&v) {
            continue;
        }
        seen.push(v);
        let vr: Vec<&SweepRow> = rows.iter().filter(|r| r.view == v).collect();
        let p = a.out.join(view_file(v));
        plot::error_vs_time(
            &p,
            &format!("Displacement mapping at {v} degrees: error against GPU time"),
            "mean hit error (texels)",
            &points(&vr),
            overwrite,
        )
        .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    let mut avg: Vec<Point> = Vec::new();
    for r0 in rows.iter().filter(|r| r.view == seen[0]) {
        let same: Vec<&SweepRow> = rows
            .iter()
            .filter(|r| r.method == r0.method && r.iterations == r0.iterations)
            .collect();
        let k = same.len() as f64;
        avg.push(Point {
            series: r0.method.to_string(),
            label: if r0.method.iterates() {
                format!("{} it", r0.iterations)
            } else {
                String::new()
            },
            time: same
                .iter()
                .map(|r| r.time.median.as_secs_f64())
                .sum::<f64>()
                / k,
            error: same.iter().map(|r| r.metrics.mean_hit_error).sum::<f64>() / k,
        });
    }
    let p = a.out.join("sweep.svg");
    plot::error_vs_time(
        &p,
        "Displacement mapping: error against GPU time (mean over the views)",
        "mean hit error (texels)",
        &avg,
        overwrite,
    )
    .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    println!(
        "wrote sweep.md, sweep.csv, sweep.svg and {} per-view plots into {}",
        seen.len(),
        a.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_vectors_parse() {
        assert_eq!(parse_size("1280x1024"), Ok((1280, 1024)));
        for bad in ["0x5", "5x0", "x", "12", "99999x2", "-1x4"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_vec3("-1, 0.5,2"), Ok([-1.0, 0.5, 2.0]));
        for bad in ["0,0,0", "1,2", "a,b,c", "1,2,inf"] {
            assert!(parse_vec3(bad).is_err(), "{bad}");
        }
    }
}
