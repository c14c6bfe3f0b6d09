//! `gpgpu distmap bake`: a height map (PNG, NPY, or the built-in one) into the thin 3D distance
//! map of per-pixel displacement mapping, written as KTX2 (and NPY, and a PNG of the slices).

use std::path::{Path, PathBuf};

use clap::Args;
use distmap::{BakeError, BakeOptions, Baked, Baker, Device, HeightMap, bake_cpu, export};
use gpgpu::sizes::Shape;
use gpgpu_core::Gpu;
use kernels::edt::Method;

use super::map_args::MapArgs;
use crate::cli::error::CliResult;
use crate::cli::files::check_overwrite;

/// Arguments of `gpgpu distmap bake`.
#[derive(Args)]
pub struct BakeArgs {
    /// The height map: PNG (8- or 16-bit, grey or RGB: the red channel) or a 2D float32 NPY in
    /// [0, 1]. Without one, the built-in 256x256 procedural map.
    height: Option<PathBuf>,
    /// The built-in map's size (only without HEIGHT): WIDTHxHEIGHT, the NumPy shape
    /// HEIGHT,WIDTH (rows first), or x=WIDTH,y=HEIGHT.
    #[arg(long, value_parser = parse_size)]
    size: Option<(usize, usize)>,
    #[command(flatten)]
    bake: MapArgs,
    /// exact, jfa, jfa+1, jfa+2, 1+jfa (GPU or CPU) or danielsson (the demo's CPU sweep).
    #[arg(long, default_value = "exact")]
    method: Method,
    /// Bottom slices that are solid whatever the height.
    #[arg(long, default_value_t = 0)]
    floor: usize,
    /// Bake on the CPU twin instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// The KTX2 3D texture to write.
    #[arg(long)]
    out: PathBuf,
    /// Also write the values as float32 NPY, indexed [z][y][x].
    #[arg(long)]
    npy: Option<PathBuf>,
    /// Also write a PNG contact sheet of the slices (bottom slice first).
    #[arg(long)]
    slices: Option<PathBuf>,
    /// Also write the normal map derived from the height map (tiling-aware with --wrap).
    #[arg(long)]
    normal_map: Option<PathBuf>,
    /// Print every method's error against the exact CPU bake, before and after quantisation.
    #[arg(long)]
    report: bool,
    /// Time the bake this many more times (the plan reused, as a renderer re-baking would)
    /// and print the median and minimum.
    #[arg(long, default_value_t = 0)]
    repeat: usize,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let shape = Shape::new(["WIDTH", "HEIGHT"], "256x256")
        .at_most(distmap::MAX_SIDE)
        .axes();
    let [w, h] = shape.parse(s)?;
    Ok((w, h))
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn check_outputs(a: &BakeArgs) -> CliResult {
    let mut seen: Vec<&Path> = Vec::new();
    let outs = [
        Some(&a.out),
        a.npy.as_ref(),
        a.slices.as_ref(),
        a.normal_map.as_ref(),
    ];
    for p in outs.into_iter().flatten() {
        if seen.contains(&p.as_path()) {
            return Err(format!("{} is named as two outputs", p.display()).into());
        }
        if a.height.as_deref() == Some(p.as_path()) {
            return Err(format!("{} is the input; refusing to write over it", p.display()).into());
        }
        if p.is_dir() {
            return Err(format!("{} is a directory, not an output file", p.display()).into());
        }
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                return Err(format!("{}: no such directory", dir.display()).into());
            }
        }
        check_overwrite(p, a.force)?;
        seen.push(p);
    }
    Ok(())
}

fn device_name(b: &Baked) -> String {
    match &b.device {
        Device::Cpu { threads } => format!("CPU ({threads} threads)"),
        Device::Gpu { adapter } => adapter.clone(),
    }
}

/// Times `a.repeat` more bakes: GPU time per bake with the plan reused, or CPU wall time.
fn repeat(
    a: &BakeArgs,
    height: &HeightMap,
    opts: &BakeOptions,
    baker: Option<&Baker>,
    on_cpu: bool,
) -> CliResult {
    let mut times = Vec::with_capacity(a.repeat);
    let clock;
    match (baker, on_cpu) {
        (Some(b), false) => {
            let plan = b.plan(height.width(), height.height(), opts)?;
            plan.upload(height)?;
            let mut source = None;
            for _ in 0..a.repeat {
                let mut rec = b.gpu().recorder();
                plan.record(&mut rec)?;
                let t = rec.run()?;
                source = Some(t.source);
                // The plan's passes are its scopes; their sum is the bake.
                times.push(t.total());
            }
            clock = format!("GPU time (from {})", source.expect("at least one repeat"));
            println!(
                "plan holds {:.1} MiB of GPU memory",
                plan.gpu_bytes() as f64 / (1 << 20) as f64
            );
        }
        _ => {
            for _ in 0..a.repeat {
                times.push(bake_cpu(height, opts)?.wall);
            }
            clock = format!("CPU wall time ({} threads)", rayon::current_num_threads());
        }
    }
    let (min, max) = (times.iter().min(), times.iter().max());
    println!(
        "{} repeats: median {:.4} ms, min {:.4} ms, max {:.4} ms of {clock}",
        times.len(),
        ms(gpgpu_core::stats::median(&times)),
        ms(min.copied().unwrap_or_default()),
        ms(max.copied().unwrap_or_default())
    );
    Ok(())
}

/// Runs `gpgpu distmap bake`.
pub fn run(a: BakeArgs) -> CliResult {
    if a.repeat > 10_000 {
        return Err(format!("--repeat {} is more than 10000", a.repeat).into());
    }
    check_outputs(&a)?;
    let height = match (&a.height, a.size) {
        (Some(_), Some(_)) => {
            return Err("--size sets the built-in map's size; a HEIGHT file has its own".into());
        }
        (Some(p), None) => HeightMap::load(p)?,
        (None, None) => HeightMap::builtin(),
        (None, Some((w, h))) => HeightMap::pattern(distmap::Pattern::Cobbles, w, h)?,
    };
    let opts = BakeOptions {
        floor: a.floor,
        method: a.method,
        ..a.bake.options()
    };
    let geometry = opts.geometry(&height)?;
    let on_cpu = a.cpu || a.method == Method::Danielsson;
    if a.method == Method::Danielsson && !a.cpu {
        eprintln!("note: the Danielsson sweep runs on the CPU");
    }
    let baker = if on_cpu && !a.report {
        None
    } else {
        Some(Baker::new(&Gpu::new()?)?)
    };
    let bake = |o: &BakeOptions, cpu: bool| -> CliResult<Baked> {
        match (&baker, cpu || o.method == Method::Danielsson) {
            (Some(b), false) => Ok(b.bake(&height, o)?),
            _ => Ok(bake_cpu(&height, o)?),
        }
    };
    let baked = bake(&opts, on_cpu)?;

    let overwrite = export::Overwrite::forced(a.force);
    export::write_ktx2(&baked.map, &a.out, overwrite)?;
    if let Some(p) = &a.npy {
        export::write_npy(&baked.map, p, overwrite)?;
    }
    if let Some(p) = &a.slices {
        export::write_contact_sheet(&baked.map, p, overwrite)?;
    }
    if let Some(p) = &a.normal_map {
        let depth = geometry.slab_depth();
        export::write_normal_map(&height, depth, a.bake.wrap, p, overwrite)?;
    }

    let g = geometry;
    println!(
        "{}: {}x{}x{} {}{} map, slab {} texel widths deep{}",
        a.method,
        g.width,
        g.height,
        g.depth,
        a.bake.format,
        if a.bake.conservative {
            " conservative"
        } else {
            ""
        },
        g.slab_depth(),
        if a.bake.wrap { ", tiling" } else { "" }
    );
    match (&baked.gpu_time, &baked.timings) {
        (Some(t), Some(tm)) => {
            let passes: Vec<String> = tm
                .scopes
                .iter()
                .map(|s| format!("{} {:.3}", s.name, ms(s.duration)))
                .collect();
            println!(
                "baked on {} in {:.3} ms of GPU time ({}: {} ms), {:.1} ms wall",
                device_name(&baked),
                ms(*t),
                tm.source,
                passes.join(", "),
                ms(baked.wall)
            );
        }
        _ => println!(
            "baked on {} in {:.1} ms",
            device_name(&baked),
            ms(baked.wall)
        ),
    }
    let solid = baked.raw.iter().filter(|&&v| v == 0.0).count();
    let over = baked.raw.iter().filter(|&&v| v >= 1.0).count();
    println!(
        "{solid} solid voxels, {over} at the clamp (the slab depth or farther); wrote {}",
        a.out.display()
    );

    if a.repeat > 0 {
        repeat(&a, &height, &opts, baker.as_ref(), on_cpu)?;
    }

    if a.report {
        let exact = bake_cpu(
            &height,
            &BakeOptions {
                method: Method::Exact,
                ..opts.clone()
            },
        )?;
        let mut rows = Vec::new();
        for m in Method::ALL {
            let o = BakeOptions {
                method: m,
                ..opts.clone()
            };
            let b = if m == a.method && a.cpu == on_cpu {
                baked.clone()
            } else {
                bake(&o, a.cpu)?
            };
            rows.extend(BakeError::both(&b, &exact)?);
        }
        println!(
            "\nagainst the exact CPU bake (errors in texel widths; {} on {}):\n{}",
            a.bake.format,
            if a.cpu {
                "the CPU"
            } else {
                "the GPU, Danielsson on the CPU"
            },
            BakeError::table(&rows)
        );
    }
    Ok(())
}
