//! Cloth: GPU time per frame against the CPU twin, the fixed costs per substep and per frame,
//! and what sleeping saves.

use std::time::{Duration, Instant};

use cloth::{CpuSolver, GpuSolver, Scene, Solver, SolverMethod};
use gpgpu_core::{Gpu, warm_up};
use indicatif::ProgressBar;

use super::harness::{Mode, Settings};
use super::report::Row;
use super::stats::Stats;

type BoxResult<T> = Result<T, Box<dyn std::error::Error>>;

/// The benchmark scene: `drape` at `n` x `n`, `substeps` substeps of one Jacobi iteration.
pub fn drape(n: u32, substeps: u32) -> BoxResult<Scene> {
    let mut s = Scene::builtin("drape")?;
    s.resize(n, n);
    s.solver.substeps = substeps;
    s.solver.iterations = 1;
    s.solver.method = SolverMethod::Jacobi;
    s.validate()?;
    Ok(s)
}

/// `drape` with its sphere given as a mesh collider: the built-in sphere mesh (the same centre
/// and radius), baked at `resolution` voxels a side.
pub fn drape_mesh(n: u32, substeps: u32, resolution: u32) -> BoxResult<Scene> {
    let mut s = drape(n, substeps)?;
    let c = s
        .colliders
        .iter_mut()
        .find(|c| c.shape == cloth::scene::ShapeKind::Sphere)
        .ok_or("drape has no sphere collider")?;
    c.shape = cloth::scene::ShapeKind::Mesh;
    c.radius = None;
    c.mesh = Some("builtin:sphere".into());
    c.resolution = Some(resolution);
    c.sign = Some(cloth::scene::SdfSign::Pseudonormal);
    s.validate()?;
    Ok(s)
}

/// The most a particle lies inside the exact sphere of `drape` (centre, radius) past the
/// contact thickness, m: what the mesh collider's facets and voxels cost against it.
fn sphere_penetration(scene: &Scene, positions: &[[f64; 3]]) -> f64 {
    let Some(c) = scene
        .colliders
        .iter()
        .find(|c| c.shape == cloth::scene::ShapeKind::Sphere)
    else {
        return f64::NAN;
    };
    let (o, r) = (c.center.unwrap_or_default(), c.radius.unwrap_or(0.0) as f64);
    let t = scene.collision.thickness as f64;
    positions
        .iter()
        .map(|p| {
            let d = ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2) + (p[2] - o[2]).powi(2)).sqrt();
            (r + t - d).max(0.0)
        })
        .fold(0.0, f64::max)
}

/// The self-collision scene: `layers` (4 sheets) at `n` x `n` a sheet, 10 substeps, with
/// self-collision on or off.
pub fn layers(n: u32, self_collision: bool) -> BoxResult<Scene> {
    let mut s = Scene::builtin("layers")?;
    s.resize(n, n);
    s.solver.substeps = 10;
    if !self_collision {
        s.self_collision = None;
    }
    s.validate()?;
    Ok(s)
}

/// Largest side the self-collision rows run at (the checker runs on the host).
const LAYERS_MAX_SIDE: u32 = 256;

/// `layers` at `n` x `n` a sheet with self-collision on and off: GPU time per frame in the
/// stack's contact (after 120 frames: fallen onto the sphere), and the most intersecting
/// triangle pairs the checker finds at the end of each 10-frame batch of those 120 (0 when on).
fn layers_rows(gpu: &Gpu, n: u32, frames: u32, reps: usize, clock: &str) -> BoxResult<Vec<Row>> {
    let mut rows = Vec::new();
    for on in [true, false] {
        let scene = layers(n, on)?;
        let mut g = GpuSolver::new(gpu, &scene)?;
        let mut worst = 0u64;
        let mut m = Vec::new();
        // The checker, on or off: the same one, so the off row shows what it catches.
        let mut check = cloth::Cloth::build(&layers(n, true)?)?;
        for _ in 0..12 {
            m.clear();
            g.step_frames(10, &mut m)?;
            check.pos = g.sync()?.pos.clone();
            let r = cloth::selfcol::check_cloth(&check).ok_or("self-collision is on")?;
            worst = worst.max(r.intersections);
        }
        let (gt, gw) = gpu_frame_time(gpu, &mut g, frames, reps)?;
        let sheets = scene.cloth.sheets;
        let mut r = Row::new(
            "cloth",
            &format!(
                "layers {sheets}x{n}x{n} frame, 10x2 Jacobi, self-collision {}",
                if on { "on" } else { "off" }
            ),
            (sheets * n * n) as u64,
        );
        r.gpu = Some(gt);
        r.gpu_clock = clock.into();
        r.gpu_wall = Some(gw);
        r.error = Some(worst as f64);
        r.error_kind = "intersecting triangle pairs (most at a checked frame)".into();
        r.note = "frames 120 on: the stack at rest on the sphere".into();
        rows.push(r);
    }
    Ok(rows)
}

/// GPU time per frame (timestamps where the adapter has them): `frames` frames per submit,
/// each in its own scope, `reps` submits, after submits of untimed frames until the GPU's clock
/// has come up ([`warm_up`]: an idle GPU's clock is low).
pub fn gpu_frame_time(
    gpu: &Gpu,
    solver: &mut GpuSolver,
    frames: u32,
    reps: usize,
) -> BoxResult<(Stats, Stats)> {
    warm_up(gpu, |_| -> BoxResult<(usize, std::time::Duration)> {
        solver.prepare(frames)?;
        let mut rec = gpu.recorder();
        rec.begin_scope("warm-up")?;
        solver.record_frames(&mut rec, frames)?;
        rec.end_scope()?;
        Ok((frames as usize, rec.run()?.total()))
    })?;
    let mut gpu_t = Vec::new();
    let mut wall = Vec::new();
    for rep in 0..reps + 1 {
        solver.prepare(frames)?;
        let mut rec = gpu.recorder();
        for f in 0..frames {
            rec.begin_scope(&format!("frame {f}"))?;
            solver.record_frames(&mut rec, 1)?;
            rec.end_scope()?;
        }
        let t0 = Instant::now();
        let t = rec.run()?;
        let w = t0.elapsed();
        if rep > 0 {
            gpu_t.extend(t.scopes.iter().map(|s| s.duration));
            wall.push(w / frames);
        }
    }
    Ok((Stats::of(&gpu_t), Stats::of(&wall)))
}

fn cpu_frame_time(scene: &Scene, frames: u32) -> BoxResult<(Stats, f32)> {
    let mut cpu = CpuSolver::new(scene)?;
    let mut t = Vec::new();
    let mut strain = 0.0;
    for _ in 0..frames {
        let t0 = Instant::now();
        strain = cpu.step_frame()?.max_strain();
        t.push(t0.elapsed());
    }
    Ok((Stats::of(&t), strain))
}

/// Sizes (particles a side, from `--sizes` or the mode), frames per submit and CPU frames.
pub fn plan(s: &Settings) -> (Vec<u32>, u32, u32) {
    let (sizes, frames, cpu_frames) = s.pick(
        (vec![16, 32], 4, 2),
        (vec![32, 64, 128], 8, 3),
        (vec![64, 256, 1024], 16, 2),
    );
    let sizes = match &s.sizes {
        Some(v) => v.iter().map(|&n| n as u32).collect(),
        None => sizes,
    };
    (sizes, frames, cpu_frames)
}

/// Refuses a cloth side the scene cannot take (before anything else runs).
pub fn check_side(n: usize) -> BoxResult<()> {
    let side = u32::try_from(n)
        .ok()
        .filter(|&v| v <= 4096)
        .ok_or_else(|| format!("cloth: a side of {n} particles is past the 4096 a bench takes"))?;
    drape(side, 30).map_err(|e| format!("cloth: a {n}x{n} drape: {e}"))?;
    Ok(())
}

/// Units of work for the progress bar: one per size, the overhead row and the sleep row.
pub fn units(s: &Settings) -> u64 {
    plan(s).0.len() as u64 + 2
}

/// The cloth rows of `gpgpu bench`.
pub fn rows(gpu: &Gpu, s: &Settings, pb: &ProgressBar) -> BoxResult<Vec<Row>> {
    let (sizes, frames, cpu_frames) = plan(s);
    let quick = s.mode == Mode::Quick;
    let reps = if quick { 1 } else { 3 };
    let clock = if gpu.info().has_timestamps() {
        "timestamps"
    } else {
        "wall"
    };
    let mut rows = Vec::new();
    for &n in &sizes {
        pb.set_message(format!("cloth drape {n}x{n}"));
        let scene = drape(n, 30)?;
        let mut g = GpuSolver::new(gpu, &scene)?;
        // Let the cloth fall onto the sphere first, so the timed frames have contacts.
        let mut m = Vec::new();
        g.step_frames(frames, &mut m)?;
        let (gt, gw) = gpu_frame_time(gpu, &mut g, frames, reps)?;
        let (ct, strain) = cpu_frame_time(&scene, cpu_frames)?;
        let mut r = Row::new(
            "cloth",
            &format!("drape {n}x{n} frame, 30x1 Jacobi"),
            (n * n) as u64,
        );
        r.cpu = Some(ct);
        r.cpu_threads = rayon::current_num_threads();
        r.gpu = Some(gt);
        r.gpu_clock = clock.into();
        r.gpu_wall = Some(gw);
        r.error = Some(strain as f64);
        r.error_kind = "max strain (CPU)".into();
        rows.push(r);
        // The same step with the sphere as a mesh collider (a baked field, sampled
        // trilinearly): its cost against the analytic sphere's, and how deep its particles
        // lie inside the exact sphere.
        let mesh_scene = drape_mesh(n, 30, 64)?;
        let _field = cloth::volume::prepare(&mesh_scene, Some(gpu))?;
        let mut gm = GpuSolver::new(gpu, &mesh_scene)?;
        gm.step_frames(frames, &mut m)?;
        let (mt, mw) = gpu_frame_time(gpu, &mut gm, frames, reps)?;
        let mut r = Row::new(
            "cloth",
            &format!("drape {n}x{n} frame, 30x1 Jacobi, sphere as a 64^3 mesh field"),
            (n * n) as u64,
        );
        r.gpu = Some(mt);
        r.gpu_clock = clock.into();
        r.gpu_wall = Some(mw);
        r.error = Some(sphere_penetration(&scene, &gm.sync()?.positions_world()));
        r.error_kind = "deepest particle inside the exact sphere past the thickness, m".into();
        r.note = format!(
            "{:.2}x the analytic sphere's GPU time",
            mt.median / gt.median.max(1e-12)
        );
        rows.push(r);
        pb.inc(1);
    }
    // Batched worlds: a side of n as (n / 32)^2 worlds of 32x32, beside its one n x n cloth.
    for &n in sizes
        .iter()
        .filter(|&&n| n >= 2 * WORLD_SIDE && n % WORLD_SIDE == 0)
    {
        let b = (n / WORLD_SIDE).pow(2);
        pb.set_message(format!("cloth {b} worlds of {WORLD_SIDE}x{WORLD_SIDE}"));
        rows.push(worlds_row(gpu, b, frames, reps, clock)?);
    }
    // Self-collision's rows: with --full, at the sizes up to LAYERS_MAX_SIDE.
    if s.mode == Mode::Full {
        for &n in sizes.iter().filter(|&&n| n <= LAYERS_MAX_SIDE) {
            pb.set_message(format!("cloth layers {n}x{n}"));
            rows.extend(layers_rows(gpu, n, frames, reps, clock)?);
        }
    }
    pb.set_message("cloth overhead per substep");
    // Fixed costs: a cloth so small that its passes cost nothing but their dispatches. What a
    // substep adds is the difference between 90 and 30 substeps a frame; the rest of a frame
    // (gate, save, metrics) is its fixed cost.
    let tiny = |substeps| -> BoxResult<(Stats, Stats)> {
        let mut g = GpuSolver::new(gpu, &drape(4, substeps)?)?;
        gpu_frame_time(gpu, &mut g, frames, reps)
    };
    let (t30, w30) = tiny(30)?;
    let (t90, w90) = tiny(90)?;
    let per = |s: Stats, base: Stats| Stats {
        median: (s.median - base.median) / 60.0,
        min: (s.min - base.median) / 60.0,
        max: (s.max - base.median) / 60.0,
        n: s.n,
    };
    let sub = per(t90, t30);
    let mut r = Row::new("cloth", "substep cost (4x4 drape)", 16);
    r.note = "what a substep adds: frames of 90 against 30 substeps, the difference over 60".into();
    r.gpu = Some(sub);
    r.gpu_clock = clock.into();
    r.gpu_wall = Some(per(w90, w30));
    rows.push(r);
    let fixed = |s: Stats| Stats {
        median: s.median - 30.0 * sub.median,
        min: s.min - 30.0 * sub.median,
        max: s.max - 30.0 * sub.median,
        n: s.n,
    };
    let mut r = Row::new("cloth", "frame fixed cost (4x4 drape)", 16);
    r.note = "gate, save and metrics: a frame of 30 substeps less their cost".into();
    r.gpu = Some(fixed(t30));
    r.gpu_clock = clock.into();
    rows.push(r);
    pb.inc(1);
    pb.set_message("cloth sleep");
    rows.push(sleep_row(gpu, if quick { 24 } else { 64 })?);
    pb.inc(1);
    Ok(rows)
}

/// The side of a batched world in the bench.
const WORLD_SIDE: u32 = 32;

/// `b` drapes of 32x32 as the worlds of one batch, each with its own bending stiffness and
/// damping: GPU time per frame of the whole batch (compare the one cloth of as many particles).
fn worlds_row(gpu: &Gpu, b: u32, frames: u32, reps: usize, clock: &str) -> BoxResult<Row> {
    let mut worlds = Vec::with_capacity(b as usize);
    for k in 0..b {
        let mut s = drape(WORLD_SIDE, 30)?;
        let t = k as f32 / b as f32;
        s.constraints.bending.stiffness = 0.05 + 0.9 * t;
        s.physics.damping = 0.1 + t;
        worlds.push(cloth::Cloth::build(&s)?);
    }
    let mut w = cloth::GpuWorlds::new(gpu, worlds)?;
    // Let the drapes fall onto the sphere first, as the single cloth's row does.
    w.step_frames(frames)?;
    let (gt, gw) = gpu_frame_time(gpu, w.stepper(), frames, reps)?;
    let mut r = Row::new(
        "cloth",
        &format!("drape {b} worlds of {WORLD_SIDE}x{WORLD_SIDE} frame, 30x1 Jacobi, batched"),
        (b * WORLD_SIDE * WORLD_SIDE) as u64,
    );
    r.gpu = Some(gt);
    r.gpu_clock = clock.into();
    r.gpu_wall = Some(gw);
    r.note = "one batch, every world its own bending stiffness and damping".into();
    Ok(r)
}

/// What sleeping saves: `hang` at rest, frames while asleep against frames while awake.
fn sleep_row(gpu: &Gpu, n: u32) -> BoxResult<Row> {
    let mut s = Scene::builtin("hang")?;
    s.resize(n, n);
    s.physics.damping = 4.0;
    // Hung from the start rather than swinging down, so that it comes to rest.
    s.cloth.plane = cloth::scene::Plane::Vertical;
    let mut g = GpuSolver::new(gpu, &s)?;
    let mut m = Vec::new();
    let mut frames = 0;
    while !g.is_sleeping() && frames < 2000 {
        g.step_frames(16, &mut m)?;
        frames += 16;
    }
    let time = |g: &mut GpuSolver| -> BoxResult<Duration> {
        let t0 = Instant::now();
        let mut m = Vec::new();
        g.step_frames(16, &mut m)?;
        Ok(t0.elapsed() / 16)
    };
    let asleep = time(&mut g)?;
    let mut awake_scene = s.clone();
    awake_scene.sleep = None;
    let mut a = GpuSolver::new(gpu, &awake_scene)?;
    let awake = time(&mut a)?;
    let mut r = Row::new(
        "cloth",
        &format!("hang {n}x{n} at rest, a frame"),
        (n * n) as u64,
    );
    r.cpu = Some(Stats::of(&[awake]));
    r.gpu = Some(Stats::of(&[asleep]));
    r.gpu_clock = "wall".into();
    r.note = if g.is_sleeping() {
        format!(
            "wall time a frame, asleep (GPU column) against awake (CPU column); asleep after \
             {frames} frames; speedup = what sleeping saves"
        )
    } else {
        format!("did not fall asleep within {frames} frames")
    };
    Ok(r)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_batch_of_worlds_times_its_frames() {
        let gpu = gpgpu_core::testing::gpu();
        let r = super::worlds_row(gpu, 3, 2, 1, "wall").unwrap();
        assert_eq!(r.size, 3 * 32 * 32);
        assert!(r.gpu.unwrap().median > 0.0);
    }
}
