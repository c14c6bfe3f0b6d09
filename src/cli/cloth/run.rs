//! `gpgpu cloth` without a subcommand: run a cloth scene headless and write its mesh frames,
//! `stats.csv`, a rendered last frame, a contact sheet and a summary.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use cloth::{
    Cloth, FrameMetrics, Mesh, MeshFormat, Scene, SolverMethod, StatsWriter, UsdAnimation,
};
use glam::DVec3;
use gpgpu::cloth_raster as raster;
use gpgpu_core::fsutil::{self, Overwrite};

use super::backend::Backend;
use super::options::{MethodArg, Overrides, parse_size};
use super::pictures::{Painter, Still, grow, write_video};
use crate::cli::error::CliResult;
use crate::cli::files::prepare_out_dir;
use crate::cli::progress;

mod mesh;

/// Output format of the cloth's frames, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(super) enum FormatArg {
    /// Wavefront OBJ (text), a file per written frame.
    Obj,
    /// Binary little-endian PLY, a file per written frame.
    Ply,
    /// USD: one `cloth.usda` holding every written frame as a time sample.
    Usd,
}

/// What a run writes of the cloth: mesh files per frame, and or a USD file of them all.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(super) struct Outputs {
    pub meshes: Vec<MeshFormat>,
    pub usd: bool,
}

impl Outputs {
    pub fn new(formats: &[FormatArg]) -> Outputs {
        let mut o = Outputs::default();
        for f in formats {
            let m = match f {
                FormatArg::Obj => MeshFormat::Obj,
                FormatArg::Ply => MeshFormat::Ply,
                FormatArg::Usd => {
                    o.usd = true;
                    continue;
                }
            };
            if !o.meshes.contains(&m) {
                o.meshes.push(m);
            }
        }
        o
    }

    /// Refuses what cannot be written of `scene`: USD of a rope (lines, no triangles).
    pub fn check(&self, scene: &Scene) -> CliResult {
        if self.usd && (scene.cloth.width < 2 || scene.cloth.height < 2) {
            return Err(format!(
                "--format usd writes triangle meshes, and a {}x{} cloth is a rope (lines): use \
                 obj or ply",
                scene.cloth.width, scene.cloth.height
            )
            .into());
        }
        Ok(())
    }

    /// The USD animation of a run of `scene` from `cloth` (its first state, the first sample),
    /// if USD is written.
    pub fn usd(&self, scene: &Scene, cloth: &Cloth) -> CliResult<Option<UsdAnimation>> {
        if !self.usd {
            return Ok(None);
        }
        self.check(scene)?;
        let (lo, hi) = raster::state_bounds(cloth, 0.0);
        let size = (4.0 * (hi - lo).length()).clamp(1.0, 1e4);
        let mut a = UsdAnimation::for_scene(scene, &cloth.collider_volumes(), cloth.origin, size)?;
        a.push(0.0, &Mesh::from_cloth(cloth))?;
        Ok(Some(a))
    }

    /// Writes `mesh` as frame `frame`: its mesh files, and a sample of `usd`.
    pub fn frame(
        &self,
        dir: &Path,
        frame: u64,
        mesh: &Mesh,
        usd: Option<&mut UsdAnimation>,
        overwrite: Overwrite,
    ) -> CliResult {
        for &m in &self.meshes {
            mesh.write(dir.join(mesh_name(frame, m)), m, overwrite)?;
        }
        if let Some(u) = usd
            && u.last_time() != Some(frame as f64)
        {
            u.push(frame as f64, mesh)?;
        }
        Ok(())
    }

    /// Writes `usd` (if any) into `dir`.
    pub fn finish(usd: Option<&UsdAnimation>, dir: &Path, overwrite: Overwrite) -> CliResult {
        if let Some(u) = usd {
            u.write(dir.join(cloth::usd::FILE_NAME), overwrite)?;
        }
        Ok(())
    }

    /// The summary's words for what was written: "12 OBJ frames", "cloth.usda (13 frames)".
    fn describe(&self, frames: u64, usd: Option<&UsdAnimation>) -> String {
        let mut v: Vec<String> = (self.meshes.iter())
            .map(|m| format!("{frames} {} frames", m.extension().to_uppercase()))
            .collect();
        if let Some(u) = usd {
            v.push(format!("{} ({} frames)", cloth::usd::FILE_NAME, u.len()));
        }
        v.join(", ")
    }
}

/// Arguments of a run.
#[derive(Args)]
pub struct RunArgs {
    /// A scene file (TOML), of a grid cloth or of a mesh cloth (its `[cloth]` names a `mesh`
    /// file or a `builtin` mesh); the built-in `drape` when neither it nor --scene is given.
    #[arg(value_name = "SCENE.toml")]
    scene_file: Option<PathBuf>,
    /// A built-in scene: drape, hang, curtain, flag, tear, fold, layers or pile; or the mesh
    /// cloth scene tablecloth.
    #[arg(long, value_name = "NAME", conflicts_with = "scene_file")]
    scene: Option<String>,
    /// Frames to run (at the scene's dt, 1/60 s in the built-ins).
    #[arg(long, default_value_t = 240, value_parser = crate::cli::range::u64_at_least::<1>)]
    frames: u64,
    /// Grid size WIDTHxHEIGHT in particles, keeping the cloth's physical size and mass.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Substeps per frame (overrides the scene).
    #[arg(long, value_parser = crate::cli::range::u32_in::<1, 1000>)]
    substeps: Option<u32>,
    /// Constraint iterations per substep (overrides the scene).
    #[arg(long, value_parser = crate::cli::range::u32_in::<1, 1000>)]
    iterations: Option<u32>,
    /// Constraint solver (overrides the scene).
    #[arg(long, value_enum)]
    solver: Option<MethodArg>,
    /// Run the CPU twin instead of the GPU solver.
    #[arg(long)]
    cpu: bool,
    /// Write a mesh every K frames (and always the last).
    #[arg(long, value_name = "K", default_value_t = 20, value_parser = crate::cli::range::u64_at_least::<1>)]
    every: u64,
    /// Output format of the cloth, or several, comma-separated (`usd,obj`).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "obj")]
    format: Vec<FormatArg>,
    /// Write into a folder that is not empty (mesh frames of an earlier run there are removed).
    #[arg(long)]
    force: bool,
    /// Output folder.
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Also write the written mesh frames as an animated PNG (480 x 360, one camera, each
    /// frame shown for the simulated time between them).
    #[arg(long, value_name = "OUT.png")]
    video: Option<PathBuf>,
}

/// Frames 0..=frames at `count` even spacings (the contact sheet's), without repeats.
fn evenly_spaced(frames: u64, count: u64) -> Vec<u64> {
    let mut v: Vec<u64> = (0..count)
        .map(|i| (i * frames + (count - 1) / 2) / (count - 1).max(1))
        .collect();
    v.dedup();
    v
}

/// The file name of the mesh of `frame`.
pub(super) fn mesh_name(frame: u64, format: MeshFormat) -> String {
    format!("frame_{frame:05}.{}", format.extension())
}

fn is_mesh_frame(name: &str) -> bool {
    name == cloth::usd::FILE_NAME
        || name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".obj").or_else(|| r.strip_suffix(".ply")))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// The contact sheet's frames (or the video's), kept until the run ends so that one camera
/// frames them all.
struct Images {
    lo: DVec3,
    hi: DVec3,
    frames: Vec<Still>,
}

const IMAGE: (u32, u32) = (960, 720);
const TILE: (u32, u32) = (320, 240);

impl Images {
    fn new() -> Self {
        Images {
            lo: DVec3::splat(f64::INFINITY),
            hi: DVec3::splat(f64::NEG_INFINITY),
            frames: Vec::new(),
        }
    }

    fn tile(&mut self, cloth: &Cloth, mesh: &Mesh, frame: u64, time: f64) {
        grow(
            &mut self.lo,
            &mut self.hi,
            raster::state_bounds(cloth, time),
        );
        self.frames.push(Still {
            mesh: mesh.clone(),
            colliders: cloth.colliders_at(time, cloth.substep_len()),
            volumes: cloth.collider_volumes(),
            origin: cloth.origin,
            label: format!("f{frame} t={time:.2}s"),
        });
    }

    /// The frames drawn from one camera that frames every one of them.
    fn sheet(&self, painter: &Painter) -> CliResult<image::RgbImage> {
        let tiles = (self.frames.iter())
            .map(|f| {
                Ok((
                    painter.draw(f, self.lo, self.hi, TILE.0, TILE.1)?,
                    f.label.clone(),
                ))
            })
            .collect::<CliResult<Vec<_>>>()?;
        Ok(raster::contact_sheet(&tiles, 3))
    }
}

/// Running totals for the summary.
#[derive(Default)]
struct Totals {
    peak_strain: (f32, u64),
    peak_penetration: f32,
    /// The scene's stretch limit, and the frames that ended over it.
    stretch_limit: Option<f32>,
    frames_over: u64,
    last: Option<FrameMetrics>,
}

impl Totals {
    fn add(&mut self, m: &FrameMetrics) {
        if m.max_strain() > self.peak_strain.0 || self.last.is_none() {
            self.peak_strain = (m.max_strain(), m.frame);
        }
        self.peak_penetration = self.peak_penetration.max(m.max_penetration);
        if self.stretch_limit.is_some_and(|l| m.over_stretch_limit(l)) {
            self.frames_over += 1;
        }
        self.last = Some(m.clone());
    }

    /// What the summary says of the stretch limit: plainly when the run ends over it.
    fn limit_line(&self, frames: u64) -> Option<String> {
        let (limit, m) = (self.stretch_limit?, self.last.as_ref()?);
        let over = self.frames_over;
        Some(if m.over_stretch_limit(limit) {
            format!(
                "OVER: the cloth ends stretched by {:.4}, over its stretch limit {limit} (over it \
                 in {over} of {frames} frames); raise solver.substeps or solver.iterations, or \
                 set constraints.tethers",
                m.max_strain()
            )
        } else if over > 0 {
            format!(
                "within its stretch limit {limit} at the end; over it in {over} of {frames} frames"
            )
        } else {
            format!("within its stretch limit {limit} in every frame")
        })
    }
}

/// Why a run stopped early.
enum Stop {
    Interrupted,
    Failed(cloth::Error),
}

/// Frames per `step_frames` call at most, so Ctrl-C and the progress bar answer within about a
/// second of simulated time even when meshes are written rarely.
const MAX_BATCH: u64 = 60;

/// Runs `gpgpu cloth`.
pub fn run(a: RunArgs) -> CliResult {
    let started = Instant::now();
    if let Some(s) = mesh::mesh_scene(&a)? {
        return mesh::run(a, s);
    }
    let out = a.out.clone().ok_or("--out DIR is required")?;
    let mut scene = match (&a.scene_file, &a.scene) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(n)) => Scene::builtin(n)?,
        (None, None) => Scene::builtin("drape")?,
    };
    Overrides {
        size: a.size,
        substeps: a.substeps,
        iterations: a.iterations,
        method: a.solver.map(Into::into),
    }
    .apply(&mut scene)?;
    let outputs = Outputs::new(&a.format);
    outputs.check(&scene)?;
    prepare_out_dir(&out, a.force)?;
    if let Some(v) = &a.video {
        crate::cli::files::check_output(v, a.force)?;
    }
    if a.force {
        remove_old_frames(&out)?;
    }

    let backend = Backend::new(a.cpu)?;
    let mut solver = backend.solver(&scene)?;
    let painter = Painter::new(&backend, a.cpu);
    let mut video = a.video.as_ref().map(|_| Images::new());
    let device = solver.device();
    let overwrite = Overwrite::forced(a.force);
    fsutil::write_atomic(
        &out.join("scene.toml"),
        scene.to_toml()?.as_bytes(),
        overwrite,
    )?;
    let interrupted = on_ctrl_c();

    let frames = a.frames;
    let contact = evenly_spaced(frames, 6);
    let cloth0 = solver.sync()?;
    let mut usd = outputs.usd(&scene, cloth0)?;
    let mut images = Images::new();
    if contact.first() == Some(&0) {
        images.tile(cloth0, &Mesh::from_cloth(cloth0), 0, 0.0);
    }

    let mut stats = StatsWriter::create_for(
        out.join("stats.csv"),
        overwrite,
        scene.self_collision.is_some(),
    )?;
    let mut totals = Totals {
        stretch_limit: scene.constraints.stretch_limit,
        ..Totals::default()
    };
    let mut meshes = 0u64;
    let mut last_mesh = None;
    let mut stepping = Duration::ZERO;
    let mut batch = Vec::new();
    let mut stop = None;
    let pb = progress::bar(frames, "frames");
    while solver.frame() < frames {
        if interrupted.load(Ordering::SeqCst) {
            stop = Some(Stop::Interrupted);
            break;
        }
        let f = solver.frame();
        let next_contact = contact.iter().copied().find(|&c| c > f).unwrap_or(frames);
        let next = ((f / a.every + 1) * a.every)
            .min(next_contact)
            .min(f + MAX_BATCH)
            .min(frames);
        batch.clear();
        let t = Instant::now();
        let r = solver.step_frames((next - f) as u32, &mut batch);
        stepping += t.elapsed();
        for m in &batch {
            stats.push(m)?;
            totals.add(m);
        }
        pb.set_position(solver.frame());
        if let Some(m) = batch.last() {
            pb.set_message(format!("max strain {:.4}", m.max_strain()));
        }
        if let Err(e) = r {
            stop = Some(Stop::Failed(e));
            break;
        }
        let f = solver.frame();
        let want_mesh = f % a.every == 0 || f == frames;
        let want_tile = contact.contains(&f);
        if want_mesh || want_tile {
            let time = solver.time();
            let cloth = solver.sync()?;
            let mesh = Mesh::from_cloth(cloth);
            if want_mesh {
                outputs.frame(&out, f, &mesh, usd.as_mut(), overwrite)?;
                meshes += 1;
                last_mesh = Some(f);
                if let Some(v) = video.as_mut() {
                    v.tile(cloth, &mesh, f, time);
                }
            }
            if want_tile {
                images.tile(cloth, &mesh, f, time);
            }
        }
    }
    pb.finish_and_clear();

    // Whatever stopped the run, the last good state is written like a finished one.
    let f = solver.frame();
    let time = solver.time();
    let skipped = solver.skipped_frames();
    let cloth = match solver.sync() {
        Ok(c) => c,
        Err(e) => {
            // The device is gone (lost, or failing): keep what was written, and the stats of
            // the frames that were stepped, and say so.
            stats.finish()?;
            Outputs::finish(usd.as_ref(), &out, overwrite)?;
            let why = match stop {
                Some(Stop::Failed(first)) => format!(
                    "{first}
{e}"
                ),
                _ => e.to_string(),
            };
            return Err(format!(
                "{why}
stopped at frame {f} of {frames}; stats.csv and {meshes} frames written so far are in {}",
                out.display()
            )
            .into());
        }
    };
    let mesh = Mesh::from_cloth(cloth);
    if last_mesh != Some(f) {
        outputs.frame(&out, f, &mesh, usd.as_mut(), overwrite)?;
        meshes += 1;
        if let Some(v) = video.as_mut() {
            v.tile(cloth, &mesh, f, time);
        }
    }
    if !contact.contains(&f) {
        images.tile(cloth, &mesh, f, time);
    }
    // The contact sheet keeps one camera for all its frames; the last image frames its own state.
    let last = Still {
        colliders: cloth.colliders_at(time, cloth.substep_len()),
        volumes: cloth.collider_volumes(),
        mesh,
        origin: cloth.origin,
        label: String::new(),
    };
    let (lo, hi) = raster::state_bounds(cloth, time);
    let img = painter.draw(&last, lo, hi, IMAGE.0, IMAGE.1)?;
    raster::write_png(&out.join("last.png"), &img, overwrite)?;
    raster::write_png(
        &out.join("contact_sheet.png"),
        &images.sheet(&painter)?,
        overwrite,
    )?;
    if let (Some(path), Some(v)) = (&a.video, &video) {
        let seconds = a.every as f64 * scene.solver.dt;
        write_video(&painter, path, &v.frames, (v.lo, v.hi), seconds, a.force)?;
    }
    stats.finish()?;
    Outputs::finish(usd.as_ref(), &out, overwrite)?;

    let c = &scene.cloth;
    let s = &scene.solver;
    let method = match s.method {
        SolverMethod::Jacobi => "jacobi",
        SolverMethod::Colored => "colored",
    };
    let mut text = String::new();
    let mut line = |k: &str, v: String| text.push_str(&format!("{k:<12} {v}\n"));
    let name = if scene.name.is_empty() {
        "scene"
    } else {
        scene.name.as_str()
    };
    line(
        "scene",
        format!(
            "{name}, {}x{} particles, {} substeps x {} iteration{}, {method}",
            c.width,
            c.height,
            s.substeps,
            s.iterations,
            if s.iterations == 1 { "" } else { "s" }
        ),
    );
    line(
        "device",
        match &backend.fallback {
            Some(why) => format!("{device} ({why})"),
            None => device,
        },
    );
    line("pictures", painter.describe());
    for (k, v) in cloth.collider_volumes().iter().enumerate() {
        if let Some(v) = v {
            line(
                &format!("collider {k}"),
                format!(
                    "{}; field of {}x{}x{} voxels of {:.1} mm",
                    v.label,
                    v.dims[0],
                    v.dims[1],
                    v.dims[2],
                    v.voxel[0] * 1e3
                ),
            );
        }
    }
    line(
        "frames",
        format!("{f} of {frames} ({time:.2} s simulated), {skipped} skipped while sleeping"),
    );
    let per_frame = if f > 0 {
        format!(
            "{:.2} ms/frame stepping",
            stepping.as_secs_f64() * 1e3 / f as f64
        )
    } else {
        "no frame stepped".into()
    };
    line(
        "wall",
        format!(
            "{:.2} s in all; {per_frame}",
            started.elapsed().as_secs_f64()
        ),
    );
    if let Some(m) = &totals.last {
        line(
            "strain",
            format!(
                "max {:.4} (frame {}); at the end {:.4} (structural {:.4}, shear {:.4}, bending {:.4})",
                totals.peak_strain.0,
                totals.peak_strain.1,
                m.max_strain(),
                m.strain[0].max,
                m.strain[1].max,
                m.strain[2].max
            ),
        );
        if let Some(l) = totals.limit_line(f) {
            line("limit", l);
        }
        line(
            "energy",
            format!("{:.4e} J kinetic at the end", m.kinetic_energy),
        );
        line(
            "penetration",
            format!("max {:.3} mm", totals.peak_penetration * 1e3),
        );
        if scene.tearing.is_some() {
            line("torn", format!("{} constraints", m.broken));
        }
    }
    line(
        "wrote",
        format!(
            "{}, stats.csv, last.png, contact_sheet.png, scene.toml, summary.txt in {}{}",
            outputs.describe(meshes, usd.as_ref()),
            out.display(),
            a.video
                .as_ref()
                .map_or(String::new(), |v| format!("; the video {}", v.display()))
        ),
    );
    fsutil::write_atomic(&out.join("summary.txt"), text.as_bytes(), overwrite)?;
    print!("{text}");

    match stop {
        None => Ok(()),
        Some(Stop::Interrupted) => Err(format!(
            "interrupted at frame {f} of {frames}; the output so far is in {}",
            out.display()
        )
        .into()),
        Some(Stop::Failed(e)) => Err(format!(
            "{e}\nthe last good frame ({f}) is written to {}",
            match outputs.meshes.first() {
                Some(&m) => out.join(mesh_name(f, m)),
                None => out.join(cloth::usd::FILE_NAME),
            }
            .display()
        )
        .into()),
    }
}

/// Removes an earlier run's mesh frames, so the folder holds this run's only.
pub(super) fn remove_old_frames(dir: &Path) -> CliResult {
    for e in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let e = e.map_err(|e| format!("{}: {e}", dir.display()))?;
        if e.file_name().to_str().is_some_and(is_mesh_frame) && e.path().is_file() {
            std::fs::remove_file(e.path())
                .map_err(|err| format!("{}: {err}", e.path().display()))?;
        }
    }
    Ok(())
}

/// A flag Ctrl-C sets; the run checks it between batches. A second Ctrl-C quits at once.
fn on_ctrl_c() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let r = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: writing what there is (Ctrl-C again to quit at once)");
    });
    if let Err(e) = r {
        eprintln!("note: Ctrl-C will not save partial output: {e}");
    }
    flag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_frames_are_evenly_spaced_and_include_both_ends() {
        assert_eq!(evenly_spaced(240, 6), vec![0, 48, 96, 144, 192, 240]);
        assert_eq!(evenly_spaced(7, 6), vec![0, 1, 3, 4, 6, 7]);
        assert_eq!(evenly_spaced(2, 6), vec![0, 1, 2]);
    }

    #[test]
    fn only_mesh_frames_are_recognised() {
        assert!(is_mesh_frame("frame_00012.obj") && is_mesh_frame("frame_3.ply"));
        assert!(is_mesh_frame("cloth.usda"));
        for n in [
            "frame_.obj",
            "frame_1.obj.bak",
            "frame_x.ply",
            "stats.csv",
            "myframe_1.obj",
            "cloth.usda.bak",
        ] {
            assert!(!is_mesh_frame(n), "{n}");
        }
    }
}
