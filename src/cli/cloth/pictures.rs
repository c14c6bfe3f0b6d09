//! What draws `gpgpu cloth`'s pictures (`last.png`, the contact sheet, `--video`): the GPU
//! rasteriser with soft shadows (PCSS) on the run's adapter, or the CPU rasteriser where there
//! is none to draw with (`--cpu` runs, no adapter, an adapter that cannot render), which says so.

use std::path::Path;

use cloth::model::GpuCollider;
use cloth::{Mesh, picture};
use glam::DVec3;
use gpgpu::cloth_raster::{self as cpu_raster, Camera as CpuCamera, Shot};
use image::RgbImage;
use raster::{Renderer, ShadowOptions, Technique};

use super::backend::Backend;
use crate::cli::error::CliResult;

/// Supersampling of the CPU rasteriser's pictures.
const SUPERSAMPLE: u32 = 2;

/// One state to draw: the cloth as written, its colliders, its local origin.
pub struct Still {
    pub mesh: Mesh,
    pub colliders: Vec<GpuCollider>,
    /// The mesh colliders' fields, whose meshes are drawn ([`cloth::Cloth::collider_volumes`]).
    pub volumes: Vec<Option<std::sync::Arc<cloth::volume::Volume>>>,
    pub origin: [f64; 3],
    pub label: String,
}

/// The pictures' renderer.
pub enum Painter {
    /// The GPU rasteriser, PCSS.
    Gpu(Renderer),
    /// The CPU rasteriser, and why.
    Cpu(String),
}

impl Painter {
    /// The GPU rasteriser on the backend's adapter, or the CPU one with the reason.
    pub fn new(backend: &Backend, cpu: bool) -> Painter {
        if cpu {
            return Painter::Cpu("--cpu".into());
        }
        let Some(gpu) = backend.gpu() else {
            return Painter::Cpu("no GPU".into());
        };
        match Renderer::new(gpu) {
            Ok(r) => {
                for n in r.notes() {
                    eprintln!("note: {n}");
                }
                Painter::Gpu(r)
            }
            Err(e) => {
                eprintln!("note: the GPU cannot draw the pictures ({e}); the CPU rasteriser does");
                Painter::Cpu("the adapter cannot render".into())
            }
        }
    }

    /// For the summary.
    pub fn describe(&self) -> String {
        match self {
            Painter::Gpu(r) => format!("GPU rasteriser, pcss shadows, {}x MSAA", r.msaa()),
            Painter::Cpu(why) => format!("CPU rasteriser, no shadows ({why})"),
        }
    }

    /// `still` from a camera framing the local box `[lo, hi]`, `w` x `h`.
    pub fn draw(&self, still: &Still, lo: DVec3, hi: DVec3, w: u32, h: u32) -> CliResult<RgbImage> {
        match self {
            Painter::Gpu(r) => {
                let (lo, hi) = (lo.as_vec3(), hi.as_vec3());
                let gpu = r.gpu();
                let cloth = picture::cloth_from_mesh(gpu, &still.mesh, still.origin)?;
                let scene = picture::scene(gpu, cloth, &still.colliders, &still.volumes, (lo, hi))?;
                let shadows = ShadowOptions {
                    technique: Technique::Pcss,
                    ..ShadowOptions::default()
                };
                let view = picture::view(lo, hi, w, h, shadows, None);
                let img = r.render(&scene, &view)?;
                let rgb: Vec<u8> = img
                    .rgba
                    .chunks_exact(4)
                    .flat_map(|p| [p[0], p[1], p[2]])
                    .collect();
                Ok(RgbImage::from_raw(w, h, rgb).ok_or("the picture's size is off")?)
            }
            Painter::Cpu(_) => {
                let shot = Shot {
                    mesh: &still.mesh,
                    origin: still.origin,
                    colliders: &still.colliders,
                };
                let cam = CpuCamera::framing(lo, hi, w as f64 / h as f64);
                Ok(cpu_raster::render(&shot, &cam, w, h, SUPERSAMPLE))
            }
        }
    }
}

/// The box `[lo, hi]` grown by `[a, b]`.
pub fn grow(lo: &mut DVec3, hi: &mut DVec3, (a, b): (DVec3, DVec3)) {
    *lo = lo.min(a);
    *hi = hi.max(b);
}

/// Frame delay of an animated PNG, milliseconds, for `seconds` of simulation a frame.
fn delay_ms(seconds: f64) -> u16 {
    (seconds * 1e3).round().clamp(1.0, u16::MAX as f64) as u16
}

/// Writes `stills`, drawn from one camera framing `[lo, hi]`, as an animated PNG, each frame
/// shown for `seconds` (the simulated time between them).
pub fn write_video(
    painter: &Painter,
    path: &Path,
    stills: &[Still],
    (lo, hi): (DVec3, DVec3),
    seconds: f64,
    force: bool,
) -> CliResult {
    const SIZE: (u32, u32) = (480, 360);
    if stills.is_empty() {
        return Err("--video: no frame was written to animate".into());
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, SIZE.0, SIZE.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        enc.set_animated(stills.len() as u32, 0)?;
        enc.set_frame_delay(delay_ms(seconds), 1000)?;
        let mut w = enc.write_header()?;
        for s in stills {
            let img = painter.draw(s, lo, hi, SIZE.0, SIZE.1)?;
            w.write_image_data(img.as_raw())?;
        }
        w.finish()?;
    }
    crate::cli::files::write_bytes(path, &bytes, force)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_delays_are_the_simulated_time_between_frames() {
        assert_eq!(delay_ms(20.0 / 60.0), 333);
        assert_eq!(delay_ms(1e-6), 1);
        assert_eq!(delay_ms(1e9), u16::MAX);
    }
}
