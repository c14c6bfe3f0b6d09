//! What `gpgpu distmap render` and `gpgpu distmap sweep` share: the scene they draw (a height
//! map, its colour and normal maps, and a distance map baked now or read), the image size and
//! iteration checks, and the words for their frame times.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use distmap::render::{MAX_ITERATIONS, Scene, load_image};
use distmap::{BakeOptions, Baker, HeightMap, bake_cpu};
use gpgpu::sizes::Shape;
use gpgpu_core::{Gpu, TimingSource};

use super::map_args::MapArgs;
use crate::cli::error::CliResult;

/// The scene's inputs, shared by `render` and `sweep`.
#[derive(Args)]
pub struct SceneArgs {
    /// The height map: PNG (8- or 16-bit, the red channel) or a 2D float32 NPY in [0, 1].
    /// Without one, the built-in 256x256 cobblestones (which tile: --wrap is implied).
    pub height: Option<PathBuf>,
    /// Colour map (PNG, any size). Without one the relief is tinted by height.
    #[arg(long, value_name = "C.png")]
    pub color: Option<PathBuf>,
    /// Tangent-space normal map (PNG, RGB = n * 0.5 + 0.5, y down the rows). Without one,
    /// normals come from the height map.
    #[arg(long, value_name = "N.png")]
    pub normal: Option<PathBuf>,
    /// A distance map baked from HEIGHT (`gpgpu distmap bake`), instead of baking one now.
    #[arg(long, value_name = "MAP.ktx2")]
    pub map: Option<PathBuf>,
    /// How the map is baked, without --map.
    #[command(flatten)]
    pub bake: MapArgs,
    /// Bake on the CPU twin instead of the GPU.
    #[arg(long)]
    pub cpu_bake: bool,
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let max = distmap::render::MAX_IMAGE_SIDE as usize;
    let shape = Shape::new(["WIDTH", "HEIGHT"], "1280x1024")
        .at_most(max)
        .axes();
    let [w, h] = shape.parse(s)?.map(|v| v as u32);
    Ok((w, h))
}

pub fn check_iterations(n: u32) -> CliResult {
    if !(1..=MAX_ITERATIONS).contains(&n) {
        return Err(format!("--iterations {n} is out of range: 1 to {MAX_ITERATIONS}").into());
    }
    Ok(())
}

pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

pub fn source_name(s: TimingSource) -> &'static str {
    match s {
        TimingSource::GpuTimestamps => "GPU timestamps",
        TimingSource::Wall => "wall time (the adapter has no timestamps)",
    }
}

/// The scene and a line describing it.
pub fn load_scene(a: &SceneArgs, gpu: &Gpu) -> CliResult<(Scene, String)> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("1280x1024"), Ok((1280, 1024)));
        // The image's NumPy shape, rows first, and the named form.
        assert_eq!(parse_size("1024,1280"), Ok((1280, 1024)));
        assert_eq!(parse_size("x=1280,y=1024"), Ok((1280, 1024)));
        for bad in ["0x5", "5x0", "x", "12", "99999x2", "-1x4"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}
