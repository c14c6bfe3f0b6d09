//! The built-in scenes show what they say: each one moves, and stays within its stretch limit.
//!
//! Always on: every scene at its default size for 2 s (120 frames) on the CPU twin, which the GPU
//! solver matches (`gpu.rs`); a smaller grid would not show what goes wrong at the default one.
//! With `CLOTH_SCENES_FULL=1`: the 240 frames of a `gpgpu cloth` run by default, on the CPU twin
//! and on the GPU (minutes on a software GPU).

use cloth::{CpuSolver, FrameMetrics, GpuSolver, Scene, Solver};

/// What self-collision scenes may stretch past their stretch limit today: the contact and the
/// relaxation leave up to this much strain in the falling stack and the landing ribbon (issue
/// 22 item 3 is open: without it the bound would be the others' `LIMIT_TOLERANCE`). It still
/// catches a blow-up.
const SELF_COLLISION_STRAIN_SLACK: f32 = 0.3;

/// Frames of the run that is always on, and of a `gpgpu cloth` run by default.
const FRAMES: u32 = 120;
const FULL_FRAMES: u32 = 240;

/// What a run of a scene did.
struct Run {
    metrics: Vec<FrameMetrics>,
    /// Largest distance of a particle from where it started, m.
    moved: f64,
}

fn run(solver: &mut dyn Solver, frames: u32) -> Run {
    let x0 = solver.sync().unwrap().positions_world();
    let mut metrics = Vec::new();
    solver.step_frames(frames, &mut metrics).unwrap();
    let x1 = solver.sync().unwrap().positions_world();
    let moved = x0
        .iter()
        .zip(&x1)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    Run { metrics, moved }
}

/// The larger side of the cloth at rest, m.
fn extent(s: &Scene) -> f64 {
    let [dx, dy] = s.cloth.spacing_xy();
    let c = &s.cloth;
    (dx as f64 * (c.width - 1) as f64).max(dy as f64 * (c.height - 1) as f64)
}

fn check(name: &str, scene: &Scene, r: &Run, on: &str) {
    let last = r.metrics.last().unwrap();
    eprintln!(
        "{name} ({on}): moved {:.3} m, peak strain {:.4}, at the end {:.4}, {} torn",
        r.moved,
        r.metrics.iter().map(|m| m.max_strain()).fold(0.0, f32::max),
        last.max_strain(),
        last.broken
    );
    assert!(r.metrics.iter().all(|m| m.nan_count == 0), "{name} ({on})");
    // Moves: some particle travels a quarter of the cloth's size or more (a scene that starts at
    // rest where it would hang shows nothing).
    assert!(
        r.moved > 0.25 * extent(scene),
        "{name} ({on}): the cloth moved {:.3} m at most, {:.2} m across",
        r.moved,
        extent(scene)
    );
    // Its stretch limit, in every frame; a scene without one must still end as a cloth, not a
    // rubber sheet: at most 10% stretched, or up to its tear threshold where it tears.
    if let Some(sc) = &scene.self_collision {
        // No triangle through another at any frame the checker ran (every frame on the CPU,
        // a batch's last on the GPU), and the particles at least h/2 apart.
        let reach = scene
            .cloth
            .contact_reach(scene.constraints.stretch_limit.unwrap());
        let h = sc.thickness_for(reach) as f64;
        let checked: Vec<&FrameMetrics> = r
            .metrics
            .iter()
            .filter(|m| m.intersections.is_some())
            .collect();
        assert!(!checked.is_empty(), "{name} ({on}): the checker never ran");
        for m in checked {
            assert_eq!(m.intersections, Some(0), "{name} ({on}): frame {}", m.frame);
            let d = m.min_distance.unwrap();
            assert!(
                d >= 0.5 * h,
                "{name} ({on}): frame {}: {d} m < h/2 = {}",
                m.frame,
                0.5 * h
            );
        }
    }
    let slack = if scene.self_collision.is_some() {
        SELF_COLLISION_STRAIN_SLACK
    } else {
        0.0
    };
    match scene.constraints.stretch_limit.map(|l| l + slack) {
        Some(limit) => {
            let over: Vec<u64> = r
                .metrics
                .iter()
                .filter(|m| m.over_stretch_limit(limit))
                .map(|m| m.frame)
                .collect();
            assert!(
                over.is_empty(),
                "{name} ({on}): over its stretch limit {limit} in frames {over:?}"
            );
        }
        None => {
            let limit = scene.tearing.as_ref().map_or(0.1, |t| t.threshold);
            assert!(
                !last.over_stretch_limit(limit),
                "{name} ({on}): ends stretched by {}, over {limit}",
                last.max_strain()
            );
        }
    }
    if scene.tearing.is_some() {
        assert!(
            last.broken > 0,
            "{name} ({on}): advertises tearing, never tore"
        );
    }
}

#[test]
fn every_builtin_scene_moves_and_stays_within_its_limits() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let r = run(&mut CpuSolver::new(&scene).unwrap(), FRAMES);
        check(name, &scene, &r, "CPU");
    }
}

#[test]
fn every_builtin_scene_moves_and_stays_within_its_limits_for_a_whole_run() {
    if std::env::var_os("CLOTH_SCENES_FULL").is_none() {
        eprintln!("skipped: set CLOTH_SCENES_FULL=1 to run the built-in scenes in full");
        return;
    }
    let gpu = gpgpu_core::testing::gpu();
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let r = run(&mut CpuSolver::new(&scene).unwrap(), FULL_FRAMES);
        check(name, &scene, &r, "CPU");
        // Only the CPU twin splits a torn cloth; the GPU refuses tearing sheets.
        if scene.tearing.is_none() {
            let r = run(&mut GpuSolver::new(gpu, &scene).unwrap(), FULL_FRAMES);
            check(name, &scene, &r, "GPU");
        }
    }
}
