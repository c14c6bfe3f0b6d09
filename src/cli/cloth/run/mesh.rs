//! `gpgpu cloth` on a mesh cloth scene (`[cloth] mesh = "..."` or `builtin = {...}`, or a
//! built-in mesh scene): mesh frames in the file's own topology, `stats.csv`, `last.png`,
//! `scene.toml` and a summary.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use cloth::mesh::{
    MeshCloth, MeshCpuSolver, MeshFrameMetrics, MeshGpuSolver, MeshScene, MeshSolver, frame_mesh,
};
use cloth::{MeshFormat, SolverMethod};
use glam::DVec3;
use gpgpu_core::fsutil::{self, Overwrite};

use super::super::backend::Backend;
use super::super::pictures::{Painter, Still};
use super::{FormatArg, IMAGE, RunArgs, Stop, mesh_name, on_ctrl_c, remove_old_frames};
use crate::cli::error::CliResult;
use crate::cli::files::prepare_out_dir;
use crate::cli::progress;

/// The scene a run names, where it is a mesh cloth's.
pub(super) fn mesh_scene(a: &RunArgs) -> CliResult<Option<MeshScene>> {
    if let Some(p) = &a.scene_file {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        if MeshScene::is_mesh_scene(&text) {
            return Ok(Some(MeshScene::from_file(p)?));
        }
    } else if let Some(n) = &a.scene {
        if let Some(s) = MeshScene::builtin(n) {
            return Ok(Some(s?));
        }
    }
    Ok(None)
}

/// The local bounds of the cloth, padded, for the camera.
fn bounds(cloth: &MeshCloth) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in &cloth.pos {
        let v = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let pad = (hi - lo).max_element().max(1e-3) * 0.1;
    (lo - DVec3::splat(pad), hi + DVec3::splat(pad))
}

/// Runs a mesh cloth scene.
pub(super) fn run(a: RunArgs, mut scene: MeshScene) -> CliResult {
    let started = Instant::now();
    let out = a.out.clone().ok_or("--out DIR is required")?;
    if a.size.is_some() {
        return Err(
            "--size is for grid cloths: a mesh cloth's resolution is its mesh's \
                    (cloth.builtin.resolution for a built-in mesh)"
                .into(),
        );
    }
    if a.video.is_some() {
        return Err(
            "--video is for grid cloths; a mesh cloth run writes its frames and last.png".into(),
        );
    }
    if let Some(s) = a.substeps {
        scene.solver.substeps = s;
    }
    if let Some(i) = a.iterations {
        scene.solver.iterations = i;
    }
    if let Some(m) = a.solver {
        scene.solver.method = m.into();
    }
    scene.validate()?;
    prepare_out_dir(&out, a.force)?;
    let format = match a.format.as_slice() {
        [FormatArg::Obj] => MeshFormat::Obj,
        [FormatArg::Ply] => MeshFormat::Ply,
        _ => {
            return Err(
                "a mesh cloth writes one mesh format, obj or ply (--format usd and \
                        lists of formats are for grid cloths for now)"
                    .into(),
            );
        }
    };
    if a.force {
        remove_old_frames(&out)?;
    }
    let cloth0 = MeshCloth::build(&scene)?;
    let backend = Backend::new(a.cpu)?;
    let painter = Painter::new(&backend, a.cpu);
    let mut solver: Box<dyn MeshSolver> = match backend.gpu() {
        Some(gpu) => Box::new(MeshGpuSolver::from_cloth(gpu, cloth0.clone())?),
        None => Box::new(MeshCpuSolver::from_cloth(cloth0.clone())),
    };
    let device = solver.device();
    let overwrite = Overwrite::forced(a.force);
    // The scene as run, its mesh file named by an absolute path so the copy still finds it.
    let mut written = scene.clone();
    if let (Some(m), Some(d)) = (&scene.cloth.mesh, &scene.base_dir) {
        if m.is_relative() {
            let p = d.join(m);
            written.cloth.mesh = Some(p.canonicalize().unwrap_or(p));
        }
    }
    fsutil::write_atomic(
        &out.join("scene.toml"),
        written.to_toml()?.as_bytes(),
        overwrite,
    )?;
    let interrupted = on_ctrl_c();

    let frames = a.frames;
    let mut stats = format!("{}\n", MeshFrameMetrics::CSV_HEADER);
    let mut peak = (0.0f32, 0u64);
    let mut last: Option<MeshFrameMetrics> = None;
    let (mut meshes, mut last_mesh) = (0u64, None);
    let mut stepping = Duration::ZERO;
    let mut gpu_times = Vec::new();
    let mut stop = None;
    let pb = progress::bar(frames, "frames");
    while solver.frame() < frames {
        if interrupted.load(Ordering::SeqCst) {
            stop = Some(Stop::Interrupted);
            break;
        }
        let t = Instant::now();
        let r = solver.step_frame();
        stepping += t.elapsed();
        gpu_times.extend(solver.gpu_time());
        let m = match r {
            Ok(m) => m,
            Err(e) => {
                stop = Some(Stop::Failed(e));
                break;
            }
        };
        stats.push_str(&m.csv_row());
        stats.push('\n');
        if m.max_strain > peak.0 || last.is_none() {
            peak = (m.max_strain, m.frame);
        }
        let f = m.frame;
        last = Some(m);
        pb.set_position(f);
        if f % a.every == 0 || f == frames {
            frame_mesh(solver.sync()?).write(out.join(mesh_name(f, format)), format, overwrite)?;
            meshes += 1;
            last_mesh = Some(f);
        }
    }
    pb.finish_and_clear();
    fsutil::write_atomic(&out.join("stats.csv"), stats.as_bytes(), overwrite)?;

    let f = solver.frame();
    let time = solver.time();
    let cloth = solver.sync()?;
    let mesh = frame_mesh(cloth);
    if last_mesh != Some(f) {
        mesh.write(out.join(mesh_name(f, format)), format, overwrite)?;
        meshes += 1;
    }
    let (lo, hi) = bounds(cloth);
    let still = Still {
        colliders: cloth.colliders_at(time, cloth.substep_len()),
        // A mesh cloth has no mesh colliders (its scene refuses them).
        volumes: Vec::new(),
        mesh,
        origin: cloth.origin,
        label: String::new(),
    };
    let img = painter.draw(&still, lo, hi, IMAGE.0, IMAGE.1)?;
    gpgpu::cloth_raster::write_png(&out.join("last.png"), &img, overwrite)?;

    let s = &scene.solver;
    let c = &cloth0.constraints;
    let r = &cloth0.repair;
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
            "{name}, mesh cloth of {} particles and {} triangles, {} substeps x {} iteration{}, {}",
            cloth0.len(),
            cloth0.triangles.len(),
            s.substeps,
            s.iterations,
            if s.iterations == 1 { "" } else { "s" },
            match s.method {
                SolverMethod::Jacobi => "jacobi",
                SolverMethod::Colored => "colored",
            }
        ),
    );
    line(
        "mesh",
        format!(
            "{} file vertices and {} triangles ({} polygons split); welded {}, dropped {} \
             degenerate and {} duplicate triangles and {} unused vertices; {} boundary edges",
            r.file_vertices,
            r.file_triangles,
            r.polygons_split,
            r.welded,
            r.degenerate,
            r.duplicate,
            r.isolated,
            r.boundary_edges
        ),
    );
    line(
        "constraints",
        format!(
            "{} stretch in {} colours, {} bending in {} colours ({} colours in all)",
            c.edges.len(),
            c.edge_colours.len(),
            c.bends.len(),
            c.bend_colours.len(),
            c.colours()
        ),
    );
    line(
        "device",
        match &backend.fallback {
            Some(why) => format!("{device} ({why})"),
            None => device,
        },
    );
    line(
        "build",
        format!(
            "mesh loaded (or made) and welded in {:.3} s; masses, constraints, colours and pins in {:.3} s",
            cloth0.times.load_weld.as_secs_f64(),
            cloth0.times.constraints.as_secs_f64()
        ),
    );
    if !gpu_times.is_empty() {
        gpu_times.sort();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        line(
            "gpu",
            format!(
                "median {:.3} ms/frame of GPU time (timestamps; min {:.3}, max {:.3}, {} frames)",
                ms(gpu_times[gpu_times.len() / 2]),
                ms(gpu_times[0]),
                ms(gpu_times[gpu_times.len() - 1]),
                gpu_times.len()
            ),
        );
    }
    line("pictures", painter.describe());
    line("frames", format!("{f} of {frames} ({time:.2} s simulated)"));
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
    if let Some(m) = &last {
        line(
            "strain",
            format!(
                "max {:.4} (frame {}); at the end {:.4} (mean {:.2e}); bending {:.3} rad from rest at most",
                peak.0, peak.1, m.max_strain, m.mean_strain, m.max_bend
            ),
        );
        line(
            "energy",
            format!("{:.4e} J kinetic at the end", m.kinetic_energy),
        );
        line(
            "penetration",
            format!("{:.3} mm at the end", m.max_penetration * 1e3),
        );
    }
    line(
        "wrote",
        format!(
            "{meshes} {} frames (the input's vertices, faces and UVs), stats.csv, last.png, \
             scene.toml, summary.txt in {}",
            format.extension().to_uppercase(),
            out.display()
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
            out.join(mesh_name(f, format)).display()
        )
        .into()),
    }
}
