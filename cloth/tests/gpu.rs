//! The GPU solver against its CPU twin, scene feature by scene feature, on whatever adapter is
//! present (lavapipe in CI, llvmpipe with WGPU_BACKEND=gl).

use cloth::{CpuSolver, FrameMetrics, GpuSolver, Scene, Solver};
use gpgpu_core::testing::gpu;

struct Compared {
    max_diff: f64,
    cpu: Vec<FrameMetrics>,
    gpu: Vec<FrameMetrics>,
}

fn compare(scene: &Scene, frames: u32) -> Compared {
    let mut c = CpuSolver::new(scene).unwrap();
    let mut g = GpuSolver::new(gpu(), scene).unwrap();
    let (mut cm, mut gm) = (Vec::new(), Vec::new());
    c.step_frames(frames, &mut cm).unwrap();
    g.step_frames(frames, &mut gm).unwrap();
    let a = c.positions_world();
    let b = g.sync().unwrap().positions_world();
    let max_diff = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    Compared {
        max_diff,
        cpu: cm,
        gpu: gm,
    }
}

fn small(name: &str, w: u32, h: u32) -> Scene {
    let mut s = Scene::builtin(name).unwrap();
    s.resize(w, h);
    s
}

/// Frames that hold at least `steps` substeps.
fn frames_for(s: &Scene, steps: u32) -> u32 {
    steps.div_ceil(s.solver.substeps)
}

// Tolerance over the first 100 substeps: f32 rounding differs (fused multiply-adds, sin, sqrt
// and the order of sums on the GPU), about 1e-7 m per step; contact and wind amplify it later,
// which is chaos, not a bug (`divergence_is_rounding_then_chaos` checks both).
const TOL_100_STEPS: f64 = 1e-4;

fn check(name: &str, s: &Scene) {
    let frames = frames_for(s, 100);
    let r = compare(s, frames);
    eprintln!(
        "{name}: {frames} frames, max |gpu - cpu| = {:.3e} m",
        r.max_diff
    );
    assert!(r.max_diff < TOL_100_STEPS, "{name}: {} m", r.max_diff);
    assert_eq!(r.cpu.len(), r.gpu.len());
    for (a, b) in r.cpu.iter().zip(&r.gpu) {
        assert_eq!(a.frame, b.frame);
        assert_eq!(a.sleeping, b.sleeping, "{name} frame {}", a.frame);
        assert_eq!(a.broken, b.broken, "{name} frame {}", a.frame);
        assert_eq!(a.nan_count, b.nan_count);
        for t in 0..3 {
            assert!(
                (a.strain[t].max - b.strain[t].max).abs() < 1e-3,
                "{name} frame {}: {a:?} {b:?}",
                a.frame
            );
            assert!(
                (a.strain[t].mean - b.strain[t].mean).abs() < 1e-4,
                "{name} frame {}: {a:?} {b:?}",
                a.frame
            );
        }
        // Velocities are position differences over one substep (about 1 ms): 1e-6 m of rounding
        // in a position is 1e-3 m/s, so speeds and energies agree to about 1%.
        let ke = a.kinetic_energy.abs().max(1e-9);
        assert!(
            (a.kinetic_energy - b.kinetic_energy).abs() / ke < 2e-2,
            "{name} frame {}: {a:?} {b:?}",
            a.frame
        );
        assert!(
            (a.max_speed - b.max_speed).abs() < 1e-2 * a.max_speed.max(0.1),
            "{name} frame {}: {a:?} {b:?}",
            a.frame
        );
        assert!((a.max_penetration - b.max_penetration).abs() < 1e-4);
    }
}

/// A built-in scene the GPU solver runs: `tear` without its tearing (the GPU does not split a
/// torn cloth; [`a_tearing_sheet_is_refused_and_a_tearing_rope_matches`]).
/// The built-ins without self-collision (whose scenes `selfcol.rs` compares frame by frame
/// through their contact, at sizes their thickness allows).
fn plain_builtins() -> Vec<&'static str> {
    Scene::builtin_names()
        .into_iter()
        .filter(|n| Scene::builtin(n).unwrap().self_collision.is_none())
        .collect()
}

fn on_gpu(name: &str, w: u32, h: u32) -> Scene {
    let mut s = small(name, w, h);
    s.tearing = None;
    s
}

#[test]
fn every_builtin_scene_matches_the_cpu_twin() {
    // drape: sphere and plane colliders with friction; hang: pins; curtain: wind; flag: turbulent
    // wind, coloured Gauss-Seidel, stretch limit; tear: moving pins (its tearing is the CPU's).
    for name in plain_builtins() {
        check(name, &on_gpu(name, 13, 11));
    }
}

#[test]
fn a_tearing_sheet_is_refused_and_a_tearing_rope_matches() {
    // Only the CPU twin splits the particles along a crack: the GPU says so rather than
    // give another answer.
    let e = GpuSolver::new(gpu(), &small("tear", 13, 11))
        .err()
        .expect("a tearing sheet is refused")
        .to_string();
    assert!(
        e.contains("tear") && e.contains("CPU twin splits the particles"),
        "{e}"
    );
    // A rope has no cells and never splits; its tearing runs on the GPU as on the CPU.
    let mut rope = small("hang", 1, 40);
    rope.pins.truncate(1);
    // Its pin jerks up, so the rope tears near the top.
    rope.pins[0].path = vec![
        cloth::scene::Keyframe {
            t: 0.0,
            offset: [0.0; 3],
            angle: None,
        },
        cloth::scene::Keyframe {
            t: 0.05,
            offset: [0.0, 0.5, 0.0],
            angle: None,
        },
    ];
    rope.tearing = Some(cloth::scene::TearingSpec { threshold: 0.05 });
    check("tearing rope 1x40", &rope);
    let mut c = CpuSolver::new(&rope).unwrap();
    c.step_frames(frames_for(&rope, 100), &mut Vec::new())
        .unwrap();
    assert!(c.last_metrics().broken > 0, "the rope must tear");
}

#[test]
fn solver_variants_match_the_cpu_twin() {
    for method in [cloth::SolverMethod::Jacobi, cloth::SolverMethod::Colored] {
        let mut s = small("hang", 9, 14);
        s.solver.method = method;
        s.constraints.structural.compliance = Some(1e-6);
        s.constraints.bending.compliance = Some(1e-3);
        check(&format!("hang XPBD {method:?}"), &s);
        let mut s = small("drape", 10, 7);
        s.solver.method = method;
        s.constraints.tethers = true;
        s.constraints.stretch_limit = Some(0.1);
        check(&format!("drape tethers + stretch limit {method:?}"), &s);
    }
}

#[test]
fn every_pass_plan_matches_the_cpu_twin() {
    // The GPU fuses integration, the first Jacobi iteration and the collisions into one pass
    // and rotates three position buffers; the substep and iteration counts decide how the
    // roles end a frame (each of the four layouts a frame can end in occurs below).
    for substeps in 1..=3 {
        for iterations in 1..=3 {
            for stretch in [None, Some(0.1)] {
                let mut s = small("drape", 9, 6);
                s.solver.substeps = substeps;
                s.solver.iterations = iterations;
                s.constraints.tethers = true;
                s.constraints.stretch_limit = stretch;
                check(
                    &format!("drape {substeps} substeps x {iterations}, stretch {stretch:?}"),
                    &s,
                );
            }
        }
    }
    let mut s = small("drape", 9, 6);
    s.solver.method = cloth::SolverMethod::Colored;
    s.solver.substeps = 3;
    s.constraints.stretch_limit = Some(0.1);
    // Square cells: on the resized grid's tall ones this case's contact with the sphere takes
    // the two solvers' rounding differences to about the tolerance within these frames (cells of
    // two shapes are checked in `every_builtin_scene_matches_the_cpu_twin`).
    s.cloth.spacing_y = None;
    check("drape coloured, 3 substeps, stretch limit", &s);
    let mut s = small("curtain", 8, 7);
    s.solver.substeps = 2;
    s.constraints.structural.compliance = Some(1e-6);
    check("curtain, 2 substeps, XPBD", &s);
}

#[test]
fn an_edited_inverse_mass_in_pos_w_changes_nothing() {
    // Both solvers take the inverse mass from `rest`; the GPU caches it in pos.w, which it must
    // not take from the user's buffer.
    // hang: its constraints work from the first step (a falling drape's do not).
    let s = small("hang", 7, 5);
    let mut cloth = cloth::Cloth::build(&s).unwrap();
    // Uneven, or the corrections' mass ratios would hide it.
    for p in cloth.pos.iter_mut().step_by(3) {
        p[3] *= 100.0;
    }
    let mut c = CpuSolver::from_cloth(cloth.clone()).unwrap();
    let mut g = GpuSolver::from_cloth(gpu(), cloth).unwrap();
    let (mut cm, mut gm) = (Vec::new(), Vec::new());
    c.step_frames(4, &mut cm).unwrap();
    g.step_frames(4, &mut gm).unwrap();
    let a = c.positions_world();
    let b = g.sync().unwrap().positions_world();
    for (p, q) in a.iter().zip(&b) {
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() < TOL_100_STEPS, "{p:?} {q:?}");
        }
    }
}

#[test]
fn a_rope_and_a_grid_past_one_workgroup_match() {
    let mut rope = small("hang", 1, 70);
    rope.pins.truncate(1);
    check("rope 1x70", &rope);
    check("hang 37x29", &small("hang", 37, 29));
}

#[test]
fn every_tile_of_the_fused_pass_gives_the_same_bits() {
    // A tile changes which workgroup predicts a particle, never the arithmetic: tiles smaller
    // than the ring (each invocation fills several span slots), odd ones, and one wider than
    // the cloth must all give the default tile's positions bit for bit.
    let tilings = [(4, 4), (5, 3), (1, 1), (32, 16), (64, 2)];
    for (name, w, h) in [("drape", 23, 17), ("curtain", 19, 9), ("tear", 21, 13)] {
        let s = on_gpu(name, w, h);
        let frames = frames_for(&s, 60);
        let run = |t: cloth::Tuning| {
            let mut g = GpuSolver::with_tuning(gpu(), cloth::Cloth::build(&s).unwrap(), t).unwrap();
            g.step_frames(frames, &mut Vec::new()).unwrap();
            g.sync().unwrap().pos.clone()
        };
        let want = run(cloth::Tuning::default());
        for (tw, th) in tilings {
            let t = cloth::Tuning::parse(&format!("tile_w={tw},tile_h={th}")).unwrap();
            assert!(run(t) == want, "{name} {w}x{h}: tile {tw}x{th} differs");
        }
    }
    for bad in ["tile_w=0", "tile_h=65", "tile=8"] {
        let e = cloth::Tuning::parse(bad).unwrap_err().to_string();
        assert!(e.contains(bad), "{e}");
    }
    let too_big = cloth::Tuning::parse("tile_w=64,tile_h=64").unwrap();
    let e = GpuSolver::with_tuning(
        gpu(),
        cloth::Cloth::build(&small("hang", 8, 8)).unwrap(),
        too_big,
    )
    .err()
    .expect("a 4096-invocation workgroup is refused")
    .to_string();
    assert!(e.contains("64 x 64 tile"), "{e}");
}

#[test]
fn sleeping_is_decided_on_the_gpu_like_the_cpu() {
    // hang comes to rest and sleeps; both solvers must skip exactly the same frames.
    let mut s = small("hang", 8, 8);
    s.physics.damping = 4.0;
    // Hung from the start rather than swinging down, so it comes to rest within the frames.
    s.cloth.plane = cloth::scene::Plane::Vertical;
    let frames = 240;
    let mut c = CpuSolver::new(&s).unwrap();
    let mut g = GpuSolver::new(gpu(), &s).unwrap();
    let (mut cm, mut gm) = (Vec::new(), Vec::new());
    c.step_frames(frames, &mut cm).unwrap();
    g.step_frames(frames, &mut gm).unwrap();
    let cs: Vec<u64> = cm.iter().filter(|m| m.sleeping).map(|m| m.frame).collect();
    let gs: Vec<u64> = gm.iter().filter(|m| m.sleeping).map(|m| m.frame).collect();
    assert!(
        !cs.is_empty(),
        "the scene must come to rest within {frames} frames"
    );
    assert_eq!(cs, gs);
    assert_eq!(Solver::skipped_frames(&c), g.skipped_frames());
    assert!(g.is_sleeping());
    // Changing the wind wakes it, on both.
    c.set_wind([0.0, 0.0, 3.0]).unwrap();
    g.set_wind([0.0, 0.0, 3.0]).unwrap();
    let (mut cm, mut gm) = (Vec::new(), Vec::new());
    c.step_frames(3, &mut cm).unwrap();
    g.step_frames(3, &mut gm).unwrap();
    assert!(cm.iter().all(|m| !m.sleeping) && gm.iter().all(|m| !m.sleeping));
}

#[test]
fn a_non_finite_frame_is_an_error_and_the_last_good_state_is_kept() {
    // As in the CPU test: explicit drag on a nearly massless sheet in a strong updraft blows up.
    let mut scene = Scene::minimal(4, 4);
    scene.cloth.mass = 1e-3;
    scene.solver.dt = 0.1;
    scene.solver.substeps = 1;
    scene.wind = Some(cloth::scene::WindSpec {
        velocity: [0.0, 100.0, 0.0],
        drag: 100.0,
        lift: 0.0,
        turbulence: None,
    });
    let mut g = GpuSolver::new(gpu(), &scene).unwrap();
    let mut c = CpuSolver::new(&scene).unwrap();
    let mut out = Vec::new();
    let ge = g.step_frames(1000, &mut out).unwrap_err();
    let mut cout = Vec::new();
    let ce = c.step_frames(1000, &mut cout).unwrap_err();
    match (&ge, &ce) {
        (cloth::Error::NonFinite { frame: gf, .. }, cloth::Error::NonFinite { frame: cf, .. }) => {
            assert!(
                gf.abs_diff(*cf) <= 2,
                "GPU failed at frame {gf}, CPU at {cf}"
            );
            assert_eq!(*gf, g.frame() + 1);
            assert_eq!(out.len() as u64, g.frame());
        }
        other => panic!("{other:?}"),
    }
    assert!(ge.to_string().contains("likely cause"), "{ge}");
    let st = g.sync().unwrap();
    assert!(
        st.pos
            .iter()
            .chain(&st.prev)
            .all(|p| p.iter().all(|v| v.is_finite())),
        "state was not rolled back"
    );
}

/// The twins part by rounding first, then by chaos: after one frame every built-in scene's
/// GPU and CPU positions agree within the rounding tolerance of the checks above; after 100
/// frames the draped sheet (folding on contact) and the flag (in gusts) have moved more than a
/// hundred times further apart, past that tolerance, which is why the checks compare the first
/// 100 substeps only. (A scene that comes to rest, like `hang`, pulls the difference back.)
/// Adapters whose results equal the twin's bit for bit have nothing to amplify.
#[test]
fn divergence_is_rounding_then_chaos() {
    for name in plain_builtins() {
        let s = on_gpu(name, 13, 11);
        let early = compare(&s, 1).max_diff;
        eprintln!("{name}: max |gpu - cpu| after 1 frame {early:.1e} m");
        assert!(
            early < TOL_100_STEPS,
            "{name}: {early} m apart after one frame, more than rounding"
        );
        if matches!(name, "drape" | "flag") {
            let late = compare(&s, 100).max_diff;
            eprintln!("{name}: after 100 frames {late:.1e} m");
            assert!(
                late == 0.0 || (late > 100.0 * early && late > TOL_100_STEPS),
                "{name}: {early:.1e} m after 1 frame, {late:.1e} m after 100: no chaos"
            );
        }
    }
}
