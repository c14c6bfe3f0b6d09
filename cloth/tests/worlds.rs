//! Batched worlds (`GpuWorlds`) against each world run alone on the GPU, bit for bit: positions,
//! previous positions and every frame's metrics, on odd grid sizes, with per-world parameters,
//! colliders, pins, tethers, wind and compliance, and a world that goes non-finite.

use cloth::scene::{SolverMethod, WindSpec};
use cloth::{Cloth, FrameMetrics, GpuSolver, GpuWorlds, Scene, Solver};
use gpgpu_core::testing::gpu;

/// Runs every scene alone and all of them batched for `frames` frames (in two calls, so that a
/// batch is split over submits) and checks that each world is its lone run, bit for bit.
fn batched_equals_alone(scenes: &[Scene], frames: u32) {
    let worlds: Vec<Cloth> = scenes.iter().map(|s| Cloth::build(s).unwrap()).collect();
    let mut batch = GpuWorlds::new(gpu(), worlds).unwrap();
    let first = frames / 3;
    let mut got: Vec<Vec<FrameMetrics>> = vec![Vec::new(); scenes.len()];
    for n in [first, frames - first] {
        for (w, r) in batch.step_frames(n).unwrap().into_iter().enumerate() {
            assert!(r.error.is_none(), "world {w}: {:?}", r.error);
            got[w].extend(r.metrics);
        }
    }
    for (w, s) in scenes.iter().enumerate() {
        let mut alone = GpuSolver::new(gpu(), s).unwrap();
        let mut want = Vec::new();
        alone.step_frames(frames, &mut want).unwrap();
        assert_eq!(got[w], want, "world {w}: metrics");
        assert_eq!(batch.frame(w), frames as u64);
        let a = alone.sync().unwrap();
        let b = batch.sync(w).unwrap();
        assert!(bits(&a.pos) == bits(&b.pos), "world {w}: positions differ");
        assert!(
            bits(&a.prev) == bits(&b.prev),
            "world {w}: previous positions differ"
        );
        assert_eq!(a.alive, b.alive, "world {w}");
    }
}

fn bits(v: &[[f32; 4]]) -> Vec<[u32; 4]> {
    v.iter().map(|p| p.map(f32::to_bits)).collect()
}

/// The drape at an odd size, each world changed in what a manifest job may change.
fn drapes(method: SolverMethod, iterations: u32) -> Vec<Scene> {
    let mut base = Scene::builtin("drape").unwrap();
    base.resize(13, 11);
    base.solver.method = method;
    base.solver.iterations = iterations;
    base.cloth.origin = [0.0, 1.15, 0.0];
    let mut v = vec![base.clone(); 4];
    v[1].physics.gravity = [0.5, -9.0, 0.2];
    v[1].physics.damping = 0.6;
    v[2].constraints.bending.stiffness = 0.8;
    v[2].collision.thickness = 0.02;
    v[2].cloth.origin = [3.0, 1.3, -2.0];
    v[3].colliders[0].radius = Some(0.3);
    v[3].colliders[0].friction = 0.1;
    v[3].cloth.mass = 2.0;
    v
}

#[test]
fn batched_drapes_equal_each_drape_alone_bit_for_bit() {
    for (method, iterations) in [
        (SolverMethod::Jacobi, 1),
        (SolverMethod::Jacobi, 3),
        (SolverMethod::Colored, 1),
    ] {
        batched_equals_alone(&drapes(method, iterations), 24);
    }
}

#[test]
fn batched_drapes_on_mesh_colliders_equal_each_drape_alone() {
    // Worlds on mesh fields, three of them sharing one field (held once in the batch) and one
    // on another: each reads its own field at its own offset.
    let mut v = drapes(SolverMethod::Jacobi, 1);
    for (k, resolution) in [(0, 16), (1, 16), (2, 20), (3, 16)] {
        let c = &mut v[k].colliders[0];
        c.shape = cloth::scene::ShapeKind::Mesh;
        c.radius = None;
        c.mesh = Some("builtin:sphere".into());
        c.resolution = Some(resolution);
        c.sign = Some(cloth::scene::SdfSign::Pseudonormal);
    }
    // World 2's thickness differs: the padding and so the field differ from world 1's too.
    batched_equals_alone(&v, 24);
}

#[test]
fn batched_curtains_with_pins_tethers_wind_and_compliance_equal_each_alone() {
    let mut base = Scene::builtin("curtain").unwrap();
    base.resize(9, 7);
    base.constraints.bending.compliance = Some(1e-4);
    let mut v = vec![base.clone(); 3];
    v[1].wind.as_mut().unwrap().velocity = [-1.0, 0.5, 4.0];
    v[1].constraints.bending.compliance = Some(1e-2);
    v[2].physics.gravity = [0.0, -3.0, 0.0];
    v[2].constraints.tether_slack = 0.1;
    batched_equals_alone(&v, 10);
}

#[test]
fn a_world_that_goes_non_finite_stops_alone_and_the_others_go_on() {
    // The lone solver's test scene: explicit drag on a nearly massless sheet in a strong
    // updraft blows up; its batch mates have a gentle breeze.
    let mut bad = Scene::minimal(5, 3);
    bad.cloth.mass = 1e-3;
    bad.solver.dt = 0.1;
    bad.solver.substeps = 1;
    bad.wind = Some(WindSpec {
        velocity: [0.0, 100.0, 0.0],
        drag: 100.0,
        lift: 0.0,
        turbulence: None,
    });
    let mut calm = bad.clone();
    calm.cloth.mass = 1.0;
    calm.wind.as_mut().unwrap().velocity = [0.5, 0.0, 0.0];
    calm.wind.as_mut().unwrap().drag = 0.5;
    let scenes = [calm.clone(), bad.clone(), calm];
    let frames = 60;

    let mut alone = GpuSolver::new(gpu(), &bad).unwrap();
    let mut want = Vec::new();
    let err = alone.step_frames(frames, &mut want).unwrap_err();
    let cloth::Error::NonFinite {
        frame: failed_at, ..
    } = err
    else {
        panic!("{err:?}")
    };
    assert!(failed_at < frames as u64, "the bad world must fail early");

    let worlds = scenes.iter().map(|s| Cloth::build(s).unwrap()).collect();
    let mut batch = GpuWorlds::new(gpu(), worlds).unwrap();
    let r = batch.step_frames(frames).unwrap();
    match &r[1].error {
        Some(cloth::Error::NonFinite { frame, .. }) => assert_eq!(*frame, failed_at),
        other => panic!("world 1: {other:?}"),
    }
    assert_eq!(r[1].error.as_ref().unwrap().to_string(), err.to_string());
    assert_eq!(r[1].metrics, want);
    assert!(batch.failed(1) && batch.frame(1) == alone.frame());
    let a = alone.sync().unwrap();
    let b = batch.sync(1).unwrap();
    assert!(bits(&a.pos) == bits(&b.pos) && bits(&a.prev) == bits(&b.prev));
    assert!(b.pos.iter().all(|p| p.iter().all(|v| v.is_finite())));
    for w in [0, 2] {
        assert!(r[w].error.is_none() && r[w].metrics.len() == frames as usize);
        let mut alone = GpuSolver::new(gpu(), &scenes[w]).unwrap();
        let mut want = Vec::new();
        alone.step_frames(frames, &mut want).unwrap();
        assert_eq!(r[w].metrics, want, "world {w}");
        let a = alone.sync().unwrap().pos.clone();
        assert!(bits(&a) == bits(&batch.sync(w).unwrap().pos), "world {w}");
    }
}

#[test]
fn worlds_that_cannot_share_a_batch_are_refused_with_the_reason() {
    let a = Scene::minimal(5, 3);
    let mut b = a.clone();
    b.resize(6, 3);
    let err = GpuWorlds::new(
        gpu(),
        vec![Cloth::build(&a).unwrap(), Cloth::build(&b).unwrap()],
    )
    .err()
    .expect("different sizes");
    assert!(err.to_string().contains("world 1"), "{err}");
    let mut c = a.clone();
    c.solver.substeps += 1;
    let err = GpuWorlds::new(
        gpu(),
        vec![Cloth::build(&a).unwrap(), Cloth::build(&c).unwrap()],
    )
    .err()
    .expect("different substeps");
    assert!(err.to_string().contains("substeps"), "{err}");
    assert!(
        cloth::worlds::batch_key(&Cloth::build(&Scene::builtin("hang").unwrap()).unwrap()).is_err()
    );
}

/// The CPU twin has no batched layout: a batched world's specification is that world run alone,
/// on the CPU as on the GPU. Each world of a batch follows its own CPU twin run, within the
/// rounding tolerance the lone GPU solver is held to over 100 substeps (tests/gpu.rs).
#[test]
fn each_batched_world_follows_its_cpu_twin_run_alone() {
    let scenes = drapes(SolverMethod::Jacobi, 1);
    let frames = 100u32.div_ceil(scenes[0].solver.substeps);
    let worlds = scenes.iter().map(|s| Cloth::build(s).unwrap()).collect();
    let mut batch = GpuWorlds::new(gpu(), worlds).unwrap();
    batch.step_frames(frames).unwrap();
    for (w, s) in scenes.iter().enumerate() {
        let mut cpu = cloth::CpuSolver::new(s).unwrap();
        let mut m = Vec::new();
        cpu.step_frames(frames, &mut m).unwrap();
        let a = cpu.positions_world();
        let b = batch.sync(w).unwrap().positions_world();
        let diff = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        assert!(diff < 1e-4, "world {w}: {diff} m from its CPU twin");
    }
}
