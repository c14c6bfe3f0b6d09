//! Physical checks of the CPU twin: each test compares numbers against physics (or against a
//! twin run), with the tolerance stated next to the assertion. Sized for a 2-core CI in debug.

use cloth::model::{Cloth, NONE};
use cloth::scene::{
    ColliderSpec, Keyframe, MassSpec, PinSelect, PinSpec, Plane, Scene, ShapeKind, SleepSpec,
    SolverMethod, TypeSpec,
};
use cloth::{CpuSolver, FrameMetrics};

const G: f64 = 9.81;

/// A scene with no damping, no pins, no colliders.
fn bare(w: u32, h: u32) -> Scene {
    let mut s = Scene::minimal(w, h);
    s.physics.damping = 0.0;
    s
}

fn pin(select: PinSelect) -> PinSpec {
    PinSpec {
        select,
        particles: vec![],
        span: None,
        release_time: None,
        path: vec![],
    }
}

fn collider(shape: ShapeKind) -> ColliderSpec {
    ColliderSpec {
        shape,
        center: None,
        radius: None,
        a: None,
        b: None,
        point: None,
        normal: None,
        half_extents: None,
        axis: None,
        angle: None,
        mesh: None,
        sdf: None,
        bounds: None,
        scale: None,
        margin: None,
        resolution: None,
        sign: None,
        friction: 0.5,
        path: vec![],
    }
}

fn run(s: &mut CpuSolver, frames: usize) -> Vec<FrameMetrics> {
    (0..frames)
        .map(|_| s.step_frame().expect("frame"))
        .collect()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Total energy (kinetic + gravitational) of the free particles, J.
fn energy(s: &CpuSolver) -> f64 {
    let c = s.cloth();
    let g = c.scene().physics.gravity;
    let world = s.positions_world();
    let pe: f64 = (0..c.len())
        .filter(|&i| c.pos[i][3] > 0.0)
        .map(|i| {
            let m = 1.0 / c.pos[i][3] as f64;
            -m * (g[0] as f64 * world[i][0] + g[1] as f64 * world[i][1] + g[2] as f64 * world[i][2])
        })
        .sum();
    pe + s.last_metrics().kinetic_energy
}

#[test]
fn free_fall_matches_half_g_t_squared_and_keeps_shape() {
    for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
        let mut scene = bare(8, 6);
        scene.solver.method = method;
        scene.cloth.origin = [0.3, 2.0, -0.7];
        let mut s = CpuSolver::new(&scene).unwrap();
        let x0 = s.positions_world();
        let frames = 60; // 1 s
        run(&mut s, frames);
        let t = s.time();
        let drop = 0.5 * G * t * t;
        let x1 = s.positions_world();
        // Tolerance: 1e-3 m on a 4.9 m drop (2e-4 relative). With the second-order start the
        // integrator is exact for constant gravity in real arithmetic; what is left is f32
        // rounding, which Verlet accumulates like n^1.5 ulp over its n = 480 substeps.
        for (a, b) in x0.iter().zip(&x1) {
            eprintln!("free fall error {}", b[1] - (a[1] - drop));
            assert!(
                (b[1] - (a[1] - drop)).abs() < 1e-3,
                "{method:?}: fell {} m, expected {drop} m",
                a[1] - b[1]
            );
            assert!((b[0] - a[0]).abs() < 1e-5 && (b[2] - a[2]).abs() < 1e-5);
        }
        // Shape: every pairwise distance kept within 1e-5 m.
        for i in 0..x0.len() {
            for j in (i + 1)..x0.len() {
                assert!((dist(x0[i], x0[j]) - dist(x1[i], x1[j])).abs() < 1e-5);
            }
        }
        assert!(s.last_metrics().max_strain() < 1e-5);
    }
}

#[test]
fn pinned_particles_never_move() {
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(12, 12);
    scene.sleep = None;
    scene.constraints.tethers = false;
    // Gravity partly out of the sheet's plane, so the free part swings out.
    scene.physics.gravity = [0.0, -9.81, -4.0];
    scene.pins.push(pin(PinSelect::LeftColumn));
    let mut s = CpuSolver::new(&scene).unwrap();
    let pinned: Vec<usize> = (0..s.cloth().len())
        .filter(|&i| s.cloth().pin_group[i] != NONE)
        .collect();
    assert_eq!(pinned.len(), 13); // left column (12) + top-right corner
    let before: Vec<[f32; 4]> = pinned.iter().map(|&i| s.cloth().pos[i]).collect();
    let free_before = s.cloth().pos.clone();
    for _ in 0..120 {
        s.step_frame().unwrap();
        for (k, &i) in pinned.iter().enumerate() {
            // Exactly equal, bit for bit.
            assert_eq!(s.cloth().pos[i], before[k], "pinned particle {i} moved");
        }
    }
    let moved = (0..s.cloth().len())
        .map(|i| (s.cloth().pos[i][2] - free_before[i][2]).abs())
        .fold(0.0, f32::max);
    assert!(moved > 0.01, "the free part should swing (moved {moved} m)");
}

#[test]
fn far_from_origin_behaves_like_at_origin() {
    // f32 resolution at 1e4 is ~1e-3 m, coarser than one substep's fall under gravity: a
    // world-space f32 integrator would not move at all. This is why positions are local.
    let h = (1.0f64 / 60.0 / 16.0) as f32;
    assert_eq!(1.0e4f32 - 9.81 * h * h, 1.0e4f32);

    let near = {
        let mut s = Scene::builtin("drape").unwrap();
        s.resize(16, 16);
        s
    };
    let shift = [1.0e4, 1.0e4, -1.0e4];
    let mut far = near.clone();
    far.cloth.origin = [
        near.cloth.origin[0] + shift[0],
        near.cloth.origin[1] + shift[1],
        near.cloth.origin[2] + shift[2],
    ];
    for (c, n) in far.colliders.iter_mut().zip(&near.colliders) {
        for (p, q) in [(&mut c.center, &n.center), (&mut c.point, &n.point)] {
            if let (Some(p), Some(q)) = (p.as_mut(), q) {
                *p = [q[0] + shift[0], q[1] + shift[1], q[2] + shift[2]];
            }
        }
    }
    let mut a = CpuSolver::new(&near).unwrap();
    let mut b = CpuSolver::new(&far).unwrap();
    run(&mut a, 60);
    run(&mut b, 60);
    let (pa, pb) = (a.positions_world(), b.positions_world());
    let mut worst = 0.0f64;
    for (x, y) in pa.iter().zip(&pb) {
        for k in 0..3 {
            worst = worst.max(((y[k] - shift[k]) - x[k]).abs());
        }
    }
    eprintln!("far origin: worst {worst} m");
    // Tolerance 1e-5 m after 1 s of draping over the sphere.
    assert!(worst < 1e-5, "far cloth differs by {worst} m");
    // And it really draped (not a trivially resting test): the centre is on the sphere.
    let c = a.cloth().index(8, 8);
    assert!((pa[c][1] - 1.1).abs() < 0.02, "centre at y = {}", pa[c][1]);
}

#[test]
fn zero_length_constraints_stay_finite() {
    for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
        let mut scene = Scene::minimal(6, 6);
        scene.cloth.spacing = 0.0;
        scene.solver.method = method;
        scene.constraints.stretch_limit = Some(0.1);
        scene.constraints.tethers = true;
        scene.pins.push(pin(PinSelect::TopCorners));
        scene.tearing = Some(cloth::scene::TearingSpec { threshold: 0.5 });
        let mut s = CpuSolver::new(&scene).unwrap();
        let m = run(&mut s, 60);
        let last = m.last().unwrap();
        assert_eq!(last.nan_count, 0);
        assert_eq!(last.max_strain(), 0.0, "zero rest length has no strain");
        assert_eq!(last.broken, 0, "zero rest length never tears");
        // Held at the pin by the constraints: within 2 cm, where free fall would be 4.9 m.
        let p = s.positions_world();
        let anchor = p[0];
        let far = p.iter().map(|q| dist(*q, anchor)).fold(0.0, f64::max);
        assert!(far < 0.02, "{method:?}: particles {far} m from the pin");
    }
}

#[test]
fn dt_from_1_over_240_to_1_over_15_stays_finite() {
    for fps in [240.0, 120.0, 60.0, 30.0, 15.0] {
        for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
            let mut scene = Scene::builtin("drape").unwrap();
            scene.resize(12, 12);
            scene.solver.dt = 1.0 / fps;
            scene.solver.substeps = 2;
            scene.solver.method = method;
            let mut s = CpuSolver::new(&scene).unwrap();
            let frames = (fps * 1.5) as usize;
            let m = run(&mut s, frames);
            let last = m.last().unwrap();
            assert_eq!(last.nan_count, 0);
            // Bounds: with only 2 substeps of 1 iteration, a coarse h = 1/30 s stretches the
            // cloth a lot as it hits the sphere (Jacobi peaks near 300%), but it must not blow
            // up: peak stretch under 500% and no particle more than 1 cm inside a collider. (At
            // such h a stretched part can stay stretched on the floor: friction, applied after
            // the relaxation, cancels the weak per-substep pull of one PBD iteration.)
            let worst = m.iter().map(|f| f.max_strain()).fold(0.0, f32::max);
            eprintln!(
                "dt fps {fps} {method:?}: strain {worst} final {}",
                last.max_strain()
            );
            assert!(worst < 5.0, "fps {fps} {method:?}: strain {worst}");
            if fps >= 60.0 {
                // Down to h = 1/120 s the cloth also ends nearly unstretched (under 30%).
                assert!(
                    last.max_strain() < 0.3,
                    "fps {fps} {method:?}: {}",
                    last.max_strain()
                );
            }
            let pen = m.iter().map(|f| f.max_penetration).fold(0.0, f32::max);
            assert!(pen < 0.01, "fps {fps} {method:?}: penetration {pen}");
            let y = s
                .positions_world()
                .iter()
                .map(|p| p[1])
                .fold(f64::MAX, f64::min);
            assert!(y > -0.01, "fps {fps}: fell through the floor to {y}");
        }
    }
}

#[test]
fn stiffness_zero_is_free_fall_and_one_holds() {
    // Stiffness 0: constraints do nothing, so free particles fall exactly as if alone.
    let mut scene = bare(6, 6);
    scene.cloth.plane = Plane::Vertical;
    scene.pins.push(pin(PinSelect::TopRow));
    for t in [
        &mut scene.constraints.structural,
        &mut scene.constraints.shear,
        &mut scene.constraints.bending,
    ] {
        *t = TypeSpec {
            stiffness: 0.0,
            compliance: None,
        };
    }
    let mut s = CpuSolver::new(&scene).unwrap();
    let x0 = s.positions_world();
    run(&mut s, 30);
    let t = s.time();
    let x1 = s.positions_world();
    for i in 0..x0.len() {
        let expect = if i < 6 { 0.0 } else { 0.5 * G * t * t };
        eprintln!("stiffness 0 error {}", x0[i][1] - x1[i][1] - expect);
        // Tolerance 5e-4 m on a 1.2 m fall (f32 rounding, as in the free-fall test).
        assert!((x0[i][1] - x1[i][1] - expect).abs() < 5e-4, "particle {i}");
    }

    // Stiffness 1, coloured: a hanging sheet stretches by under 2% (hung from the start, not
    // swinging down as the scene does).
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(12, 12);
    scene.sleep = None;
    scene.cloth.plane = Plane::Vertical;
    scene.solver.method = SolverMethod::Colored;
    let mut s = CpuSolver::new(&scene).unwrap();
    let m = run(&mut s, 120);
    let last = m.last().unwrap();
    assert!(last.strain[0].max < 0.02, "{:?}", last.strain);
}

#[test]
fn mass_ratio_1_to_1000_stays_finite_and_holds() {
    // A rope of 12 light particles with a 1000x heavier weight at its end.
    for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
        let mut scene = Scene::minimal(1, 12);
        scene.cloth.plane = Plane::Vertical;
        scene.cloth.spacing = 0.1;
        scene.solver.method = method;
        scene.solver.iterations = 4;
        scene.physics.damping = 1.0;
        scene.pins.push(pin(PinSelect::TopRow));
        scene.cloth.particle_mass.push(MassSpec {
            at: vec![[0, 11]],
            scale: 1000.0,
        });
        let mut s = CpuSolver::new(&scene).unwrap();
        let m = run(&mut s, 300);
        assert!(m.iter().all(|f| f.nan_count == 0));
        let p = s.positions_world();
        let len = dist(p[0], p[11]);
        eprintln!("mass ratio {method:?}: length {len}");
        // Rope length 1.1 m; PBD is weak against a heavy end (measured: 4.5% stretch with
        // Gauss-Seidel, 13% with Jacobi), so allow 20%, and the weight must hang straight below
        // the pin (within 1 mm sideways).
        assert!(len < 1.1 * 1.2, "{method:?}: stretched to {len} m");
        assert!(len > 1.1 * 0.99, "{method:?}: shorter than rest: {len} m");
        assert!((p[11][0] - p[0][0]).abs() < 1e-3);
    }
}

#[test]
fn ropes_one_particle_wide_hang_straight() {
    // W = 1 (vertical rope) and H = 1 (horizontal rope pinned at one end, swinging down).
    for (w, h) in [(1u32, 16u32), (16, 1)] {
        let mut scene = Scene::minimal(w, h);
        scene.cloth.plane = Plane::Vertical;
        scene.cloth.spacing = 0.05;
        scene.solver.method = SolverMethod::Colored;
        scene.solver.iterations = 4;
        scene.physics.damping = 3.0;
        scene.pins.push(pin(PinSelect::TopCorners)); // (0, 0); for W = 1 also (0, 0)
        scene.constraints.bending.stiffness = 0.0;
        if h == 1 {
            scene.pins[0] = PinSpec {
                select: PinSelect::List,
                particles: vec![[0, 0]],
                ..pin(PinSelect::List)
            };
        }
        let mut s = CpuSolver::new(&scene).unwrap();
        assert_eq!(s.cloth().alive_count()[1], 0, "a rope has no shear");
        run(&mut s, 600);
        let p = s.positions_world();
        let (top, end) = (p[0], p[p.len() - 1]);
        let rest = 0.05 * 15.0;
        // Hangs straight down from the pin: 1% of its length sideways, length within 1%.
        assert!(
            (end[0] - top[0]).abs() < 0.01 * rest,
            "{w}x{h}: {end:?} vs {top:?}"
        );
        assert!(
            (top[1] - end[1] - rest).abs() < 0.01 * rest,
            "{w}x{h}: {end:?}"
        );
    }
}

/// Catenary through (+-d/2, 0) with arc length `len`: returns (a, sag function).
fn catenary(d: f64, len: f64) -> f64 {
    // Solve 2 a sinh(d / (2 a)) = len for a by bisection on a in (0, big).
    let f = |a: f64| 2.0 * a * (d / (2.0 * a)).sinh() - len;
    let (mut lo, mut hi) = (1e-3, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn hanging_rope_matches_the_catenary() {
    let n = 41u32;
    let spacing = 0.025; // rope length 1 m
    let len = spacing as f64 * (n - 1) as f64;
    let span = 0.7 * len;
    let mut scene = Scene::minimal(n, 1);
    scene.cloth.plane = Plane::Vertical;
    scene.cloth.spacing = spacing;
    scene.solver.method = SolverMethod::Colored;
    scene.solver.substeps = 8;
    scene.solver.iterations = 8;
    scene.physics.damping = 2.0;
    scene.constraints.bending.stiffness = 0.0;
    // Ends start 1 m apart and move in to 0.7 m over the first half second.
    let inward = (len - span) / 2.0;
    for (x, dir) in [(0u32, 1.0), (n - 1, -1.0)] {
        scene.pins.push(PinSpec {
            select: PinSelect::List,
            particles: vec![[x, 0]],
            path: vec![
                Keyframe {
                    t: 0.0,
                    offset: [0.0; 3],
                    angle: None,
                },
                Keyframe {
                    t: 0.5,
                    offset: [dir * inward, 0.0, 0.0],
                    angle: None,
                },
            ],
            ..pin(PinSelect::List)
        });
    }
    let mut s = CpuSolver::new(&scene).unwrap();
    let m = run(&mut s, 420);
    let last = m.last().unwrap();
    assert!(last.max_speed < 1e-3, "not at rest: {} m/s", last.max_speed);
    let p = s.positions_world();
    let (l, r) = (p[0], p[n as usize - 1]);
    assert!((dist(l, r) - span).abs() < 1e-5);
    // Compare with the continuous catenary of the rope's actual (slightly stretched) length.
    let actual: f64 = p.windows(2).map(|w| dist(w[0], w[1])).sum();
    let a = catenary(span, actual);
    let cx = 0.5 * (l[0] + r[0]);
    let y_end = l[1];
    let mut worst = 0.0f64;
    for q in &p {
        let y = y_end - a * ((span / (2.0 * a)).cosh() - ((q[0] - cx) / a).cosh());
        worst = worst.max((q[1] - y).abs());
    }
    eprintln!(
        "catenary: worst {worst} m, a = {a}, stretch {}",
        actual / len - 1.0
    );
    // Tolerance: 0.1% of the span (0.7 mm; measured 0.15 mm). A chain of 40 point masses is a
    // discrete catenary; its difference from the continuous curve is of order spacing^2 / a.
    assert!(
        worst < 0.001 * span,
        "off the catenary by {worst} m (a = {a})"
    );
    let sag = y_end - p[n as usize / 2][1];
    assert!(sag > 0.3, "sag {sag} m: the rope did not hang");
}

#[test]
fn ten_thousand_steps_of_hang_keep_energy_bounded() {
    // Hung from the start: the settling time below is that of a sheet hanging at rest.
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(8, 8);
    scene.sleep = None;
    scene.solver.substeps = 8;
    scene.cloth.plane = Plane::Vertical;
    let mut s = CpuSolver::new(&scene).unwrap();
    let e0 = energy(&s);
    let mut e_max = e0;
    let mut ke_late = 0.0f64;
    let frames = 1250; // 10,000 substeps
    for f in 0..frames {
        let m = s.step_frame().unwrap();
        assert_eq!(m.nan_count, 0);
        e_max = e_max.max(energy(&s));
        if f > 1000 {
            ke_late = ke_late.max(m.kinetic_energy);
        }
    }
    let mass = scene.cloth.mass as f64;
    let height = 0.05 * 7.0;
    eprintln!(
        "energy: rise {} J, late KE {ke_late} J, m g L {}",
        e_max - e0,
        mass * G * height
    );
    // Energy never rises above the start by more than 0.1% of m g L (damping and PBD only
    // dissipate), and the sheet has settled: late kinetic energy under 1e-6 of m g L.
    assert!(
        e_max - e0 < 1e-3 * mass * G * height,
        "energy rose by {} J",
        e_max - e0
    );
    assert!(
        ke_late < 1e-6 * mass * G * height,
        "still moving: {ke_late} J"
    );
}

/// Drop an 11x11 cloth onto a collider; the centre particle must end in `[lo, hi]` (m).
fn drop_onto(c: ColliderSpec, label: &str, lo: f64, hi: f64) {
    let mut scene = bare(11, 11);
    scene.cloth.spacing = 0.04;
    scene.cloth.origin = [0.0, 0.6, 0.0];
    scene.physics.damping = 0.5;
    scene.colliders.push(c);
    let mut s = CpuSolver::new(&scene).unwrap();
    let m = run(&mut s, 90);
    let pen = m.iter().map(|f| f.max_penetration).fold(0.0, f32::max);
    eprintln!("collider {label}: penetration {pen}");
    // Tolerance 1e-4 m: particles are pushed to the surface plus thickness every substep.
    assert!(pen < 1e-4, "{label}: penetration {pen} m");
    let p = s.positions_world();
    let centre = p[s.cloth().index(5, 5)][1];
    assert!(
        (lo..=hi).contains(&centre),
        "{label}: centre at {centre} m, expected in [{lo}, {hi}] m"
    );
}

#[test]
fn cloth_rests_on_each_collider_without_penetrating() {
    let mut sphere = collider(ShapeKind::Sphere);
    sphere.center = Some([0.0, 0.2, 0.0]);
    sphere.radius = Some(0.1);
    // The top of each shape is at 0.3 m; the cloth rests at 0.3 m + thickness (5 mm), within
    // 5 mm either way (it sags between contacts).
    let (lo, hi) = (0.3, 0.31);
    drop_onto(sphere, "sphere", lo, hi);

    let mut capsule = collider(ShapeKind::Capsule);
    capsule.a = Some([-0.5, 0.25, 0.0]);
    capsule.b = Some([0.5, 0.25, 0.0]);
    capsule.radius = Some(0.05);
    drop_onto(capsule, "capsule", lo, hi);

    let mut plane = collider(ShapeKind::Plane);
    plane.point = Some([0.0, 0.3, 0.0]);
    plane.normal = Some([0.0, 1.0, 0.0]);
    drop_onto(plane, "plane", lo, hi);

    let mut aabb = collider(ShapeKind::Box);
    aabb.center = Some([0.0, 0.2, 0.0]);
    aabb.half_extents = Some([0.1, 0.1, 0.1]);
    drop_onto(aabb, "box", lo, hi);

    // Rotated 45 degrees about y: the top face is still at center.y + half height.
    let mut obox = collider(ShapeKind::OrientedBox);
    obox.center = Some([0.0, 0.2, 0.0]);
    obox.half_extents = Some([0.1, 0.1, 0.1]);
    obox.axis = Some([0.0, 1.0, 0.0]);
    obox.angle = Some(45.0);
    drop_onto(obox, "oriented box", lo, hi);

    // Tilted 30 degrees about z: the top face slopes, its highest corner is at
    // 0.2 + 0.1 (cos 30 + sin 30) = 0.337 m, the centre of the face at 0.2 + 0.1 / cos 30... the
    // cloth slides, but stays on or above the box (centre particle above 0.25 m).
    let mut tilted = collider(ShapeKind::OrientedBox);
    tilted.center = Some([0.0, 0.2, 0.0]);
    tilted.half_extents = Some([0.1, 0.1, 0.1]);
    tilted.axis = Some([0.0, 0.0, 1.0]);
    tilted.angle = Some(30.0);
    drop_onto(tilted, "tilted oriented box", 0.25, 0.35);
}

#[test]
fn friction_holds_and_frictionless_slides() {
    // A cloth dropped onto a 20-degree slope: with friction 1 it stays, with 0 it slides.
    let slide = |friction: f32| {
        let mut scene = bare(6, 6);
        scene.cloth.spacing = 0.04;
        scene.cloth.origin = [0.0, 0.05, 0.0];
        scene.physics.damping = 0.2;
        let mut plane = collider(ShapeKind::Plane);
        let a = 20f32.to_radians();
        plane.point = Some([0.0, 0.0, 0.0]);
        plane.normal = Some([a.sin(), a.cos(), 0.0]);
        plane.friction = friction;
        scene.colliders.push(plane);
        let mut s = CpuSolver::new(&scene).unwrap();
        let x0 = s.positions_world()[0][0];
        run(&mut s, 60);
        s.positions_world()[0][0] - x0
    };
    let held = slide(1.0);
    let free = slide(0.0);
    // tan 20 deg = 0.36 < 1: static. Frictionless: slides ~ g sin cos t^2 / 2 (> 1 m in 1 s).
    assert!(held.abs() < 0.01, "slid {held} m with friction");
    assert!(free > 0.5, "slid only {free} m without friction");
}

#[test]
fn moving_collider_pushes_the_cloth() {
    // A box rises through the floor under a resting cloth and lifts it 0.3 m.
    let mut scene = bare(8, 8);
    scene.cloth.spacing = 0.04;
    scene.cloth.origin = [0.0, 0.05, 0.0];
    scene.physics.damping = 1.0;
    let mut floor = collider(ShapeKind::Plane);
    floor.point = Some([0.0, 0.0, 0.0]);
    floor.normal = Some([0.0, 1.0, 0.0]);
    let mut lift = collider(ShapeKind::Box);
    lift.center = Some([0.0, -0.1, 0.0]);
    lift.half_extents = Some([0.05, 0.1, 0.05]);
    lift.path = vec![
        Keyframe {
            t: 0.5,
            offset: [0.0; 3],
            angle: None,
        },
        Keyframe {
            t: 1.5,
            offset: [0.0, 0.3, 0.0],
            angle: None,
        },
    ];
    scene.colliders = vec![floor, lift];
    let mut s = CpuSolver::new(&scene).unwrap();
    let m = run(&mut s, 120);
    let top = s.positions_world()[s.cloth().index(4, 4)][1];
    // The box top ends at 0.3 m; the cloth rests on it at 0.3 m + thickness, within 1 cm.
    assert!((top - 0.305).abs() < 0.01, "lifted to {top} m");
    let pen = m.iter().map(|f| f.max_penetration).fold(0.0, f32::max);
    assert!(pen < 1e-3, "penetration {pen} m");
}

#[test]
fn moving_pin_and_release() {
    let mut scene = bare(4, 4);
    scene.cloth.plane = Plane::Vertical;
    scene.pins.push(PinSpec {
        select: PinSelect::TopRow,
        release_time: Some(0.5),
        path: vec![
            Keyframe {
                t: 0.0,
                offset: [0.0; 3],
                angle: None,
            },
            Keyframe {
                t: 0.25,
                offset: [0.0, 0.0, 0.5],
                angle: None,
            },
        ],
        ..pin(PinSelect::TopRow)
    });
    let mut s = CpuSolver::new(&scene).unwrap();
    let z0 = s.cloth().pos[0][2];
    run(&mut s, 15); // t = 0.25
    assert!(
        (s.cloth().pos[0][2] - z0 - 0.5).abs() < 1e-6,
        "pin follows its path"
    );
    assert_eq!(s.cloth().pos[0][3], 0.0);
    run(&mut s, 16); // t > 0.5: released
    assert!(s.cloth().pos[0][3] > 0.0, "released pin got its mass back");
    let y_before = s.cloth().pos[0][1];
    run(&mut s, 30);
    assert!(s.cloth().pos[0][1] < y_before - 0.5, "released cloth falls");
}

#[test]
fn tearing_breaks_past_the_threshold_and_stays_symmetric() {
    let mut scene = Scene::builtin("tear").unwrap();
    scene.resize(16, 12);
    let mut s = CpuSolver::new(&scene).unwrap();
    let total: u64 = s.cloth().alive_count().iter().sum();
    let threshold = scene.tearing.as_ref().unwrap().threshold;
    let mut first_break = None;
    let mut max_before = 0.0f32;
    for _ in 0..180 {
        let m = s.step_frame().unwrap();
        assert!(s.cloth().topology_is_symmetric(), "frame {}", m.frame);
        if m.broken > 0 && first_break.is_none() {
            first_break = Some(m.frame);
        }
        if first_break.is_none() {
            // Structural links are the ones that tear.
            max_before = max_before.max(m.strain[0].max);
        }
    }
    let broken = total - s.cloth().alive_count().iter().sum::<u64>();
    assert!(broken > 20, "only {broken} constraints broke");
    assert!(first_break.is_some_and(|f| f > 1), "tore at once");
    // Nothing broke while every strain stayed under the threshold (measured per frame).
    assert!(
        max_before <= threshold + 1e-3,
        "{max_before} before the first break"
    );
    let mesh = cloth::Mesh::from_cloth(s.cloth());
    assert_eq!(
        mesh.triangles.len(),
        2 * 15 * 11,
        "a torn cloth keeps its cells"
    );
}

#[test]
fn tear_pass_breaks_exactly_the_overstretched_constraint() {
    // 3x3 grid; pull the centre right so only its constraint to (2, 1) exceeds 30% strain.
    let mut scene = bare(3, 3);
    scene.cloth.spacing = 1.0;
    scene.physics.gravity = [0.0; 3];
    scene.tearing = Some(cloth::scene::TearingSpec { threshold: 0.3 });
    scene.solver.substeps = 1;
    for t in [
        &mut scene.constraints.structural,
        &mut scene.constraints.shear,
        &mut scene.constraints.bending,
    ] {
        t.stiffness = 0.0;
    }
    let mut cloth = Cloth::build(&scene).unwrap();
    let c = cloth.index(1, 1);
    cloth.pos[c][0] -= 0.45; // towards (0, 1): (1,1)-(2,1) now 1.45 long, strain 0.45
    cloth.prev[c] = cloth.pos[c];
    let mut s = CpuSolver::from_cloth(cloth).unwrap();
    let before = s.cloth().alive.clone();
    s.step_frame().unwrap();
    let after = &s.cloth().alive;
    let right = s.cloth().index(2, 1);
    let left = s.cloth().index(0, 1);
    assert_eq!(
        before[c] & !after[c],
        1 << 0,
        "centre loses exactly its +x link"
    );
    assert_eq!(
        before[right] & !after[right],
        (1 << 1) | (1 << 9),
        "(2,1) loses its -x link and the bending link across it"
    );
    // The bending link (0,1)-(2,1) spans the broken one and goes too.
    assert_eq!(before[left] & !after[left], 1 << 8);
    assert!(s.cloth().topology_is_symmetric());
}

#[test]
fn sleeping_stops_stepping_and_a_moving_collider_wakes_it() {
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(8, 8);
    scene.sleep = Some(SleepSpec {
        speed: 0.01,
        frames: 10,
    });
    scene.physics.damping = 3.0;
    // Hung from the start, so that it comes to rest long before the collider moves.
    scene.cloth.plane = Plane::Vertical;
    // A sphere far away that starts moving at t = 8 s.
    let mut ball = collider(ShapeKind::Sphere);
    ball.center = Some([0.0, 10.0, 5.0]);
    ball.radius = Some(0.1);
    ball.path = vec![
        Keyframe {
            t: 8.0,
            offset: [0.0; 3],
            angle: None,
        },
        Keyframe {
            t: 9.0,
            offset: [0.0, 0.0, 1.0],
            angle: None,
        },
    ];
    scene.colliders.push(ball);
    let mut s = CpuSolver::new(&scene).unwrap();
    let mut slept_at = None;
    for _ in 0..400 {
        s.step_frame().unwrap();
        if s.is_sleeping() {
            slept_at = Some(s.frame());
            break;
        }
    }
    let slept_at = slept_at.expect("never fell asleep");
    assert!(s.last_metrics().max_speed < 0.01);
    let frozen = s.cloth().pos.clone();
    for _ in 0..20 {
        let m = s.step_frame().unwrap();
        assert!(m.sleeping);
    }
    assert_eq!(s.skipped_frames(), 20);
    assert_eq!(
        s.cloth().pos,
        frozen,
        "a sleeping solver must not move anything"
    );
    // Run on to t = 8 s: the collider starts moving and wakes the solver at once.
    let wake_frame = (8.0 * 60.0) as u64;
    while s.frame() < wake_frame - 1 {
        s.step_frame().unwrap();
    }
    assert!(s.is_sleeping());
    let skipped = s.skipped_frames();
    assert_eq!(skipped, wake_frame - 1 - slept_at);
    // Frame 480 covers (7.983, 8.0] s, where the path has not started: still skipped. Frame
    // 481 covers (8.0, 8.017] s, where it moves: the solver wakes and steps.
    s.step_frame().unwrap();
    assert!(s.is_sleeping());
    s.step_frame().unwrap();
    assert!(!s.is_sleeping(), "moving collider should wake the solver");
    assert_eq!(s.skipped_frames(), skipped + 1);

    // Wind change wakes it too.
    let mut scene = Scene::builtin("hang").unwrap();
    scene.resize(8, 8);
    scene.sleep = Some(SleepSpec {
        speed: 0.01,
        frames: 10,
    });
    scene.physics.damping = 3.0;
    scene.cloth.plane = Plane::Vertical;
    let mut s = CpuSolver::new(&scene).unwrap();
    while !s.is_sleeping() && s.frame() < 400 {
        s.step_frame().unwrap();
    }
    assert!(s.is_sleeping());
    s.set_wind([0.0, 0.0, 3.0]).unwrap();
    let frozen = s.cloth().pos.clone();
    let m = s.step_frame().unwrap();
    assert!(
        !m.sleeping && s.cloth().pos != frozen,
        "wind should wake and move it"
    );
    assert!(s.set_wind([f32::NAN, 0.0, 0.0]).is_err());
}

/// Strain (max, mean) after one substep of `iterations`, from a weightless cloth stretched
/// uniformly by 20% and at rest.
fn strain_after(method: SolverMethod, iterations: u32) -> (f32, f32) {
    let mut scene = bare(12, 12);
    scene.physics.gravity = [0.0; 3];
    scene.solver.substeps = 1;
    scene.solver.iterations = iterations;
    scene.solver.method = method;
    let mut cloth = Cloth::build(&scene).unwrap();
    for i in 0..cloth.len() {
        for k in 0..3 {
            cloth.pos[i][k] *= 1.2;
        }
        cloth.prev[i] = cloth.pos[i];
    }
    let s = CpuSolver::from_cloth(cloth).unwrap();
    assert!((s.last_metrics().strain[0].max - 0.2).abs() < 1e-5);
    let mut s = s;
    let m = s.step_frame().unwrap();
    (m.strain[0].max, m.strain[0].mean)
}

#[test]
fn both_solvers_converge_with_iterations() {
    let run = |method| -> Vec<(f32, f32)> {
        [1, 4, 16, 64]
            .iter()
            .map(|&i| strain_after(method, i))
            .collect()
    };
    let (jac, gs) = (run(SolverMethod::Jacobi), run(SolverMethod::Colored));
    eprintln!("convergence jacobi {jac:?} colored {gs:?}");
    for (name, s) in [("jacobi", &jac), ("colored", &gs)] {
        // From 0.2 everywhere: mean strain falls by at least 10% for each 4x more iterations,
        // and so does the max from 4 to 64.
        for w in s.windows(2) {
            assert!(
                w[1].1 < w[0].1 * 0.9,
                "{name}: mean strain {s:?} not falling"
            );
        }
        assert!(
            s[3].0 < s[1].0 * 0.9 && s[2].0 < s[1].0,
            "{name}: max strain {s:?}"
        );
    }
    // Where they end after 64 iterations: Jacobi under 6%, Gauss-Seidel under 1%; and
    // Gauss-Seidel (12 passes an iteration) is ahead at every count.
    assert!(jac[3].0 < 0.06 && gs[3].0 < 0.01, "{jac:?} {gs:?}");
    for k in 0..4 {
        assert!(gs[k].1 < jac[k].1, "{jac:?} {gs:?}");
    }
}

#[test]
fn xpbd_compliance_does_not_depend_on_substeps_or_iterations() {
    // A vertical rope of 10 particles with compliance alpha: at rest, link k carries the weight
    // below it, T_k = m_below g, and stretches by alpha T_k. Total stretch = alpha g sum m_below.
    // XPBD reaches it whatever the substeps and iterations once each substep either converges
    // or has alpha / h^2 >> 1 / m (the single step then is exact); PBD stiffness does not.
    let stretch = |method: SolverMethod, substeps: u32, iterations: u32, xpbd: bool| {
        let mut scene = Scene::minimal(1, 10);
        scene.cloth.plane = Plane::Vertical;
        scene.cloth.spacing = 0.1;
        scene.cloth.mass = 0.1;
        scene.physics.damping = 2.0;
        scene.solver.method = method;
        scene.solver.substeps = substeps;
        scene.solver.iterations = iterations;
        if xpbd {
            scene.constraints.structural.compliance = Some(0.02);
        } else {
            scene.constraints.structural.stiffness = 0.01;
        }
        scene.constraints.bending.stiffness = 0.0;
        scene.pins.push(pin(PinSelect::TopRow));
        let mut s = CpuSolver::new(&scene).unwrap();
        run(&mut s, 600);
        let p = s.positions_world();
        p[0][1] - p[9][1] - 0.9
    };
    let expect = 0.02 * G * 45.0 * 0.01;
    let configs = [(4, 8), (8, 4), (16, 1), (32, 1), (8, 16)];
    for method in [SolverMethod::Colored, SolverMethod::Jacobi] {
        let mut pbd = Vec::new();
        for (sub, it) in configs {
            let got = stretch(method, sub, it, true);
            eprintln!("xpbd {method:?} {sub}x{it}: {got} vs {expect}");
            // Tolerance 2% of the analytic stretch (8.8 mm).
            assert!(
                (got - expect).abs() < 0.02 * expect,
                "{method:?} {sub}x{it}: stretch {got} m, expected {expect} m"
            );
            pbd.push(stretch(method, sub, it, false));
        }
        // The same rope with PBD stiffness: its stretch changes several-fold over the configs.
        let (lo, hi) = pbd
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi > 3.0 * lo, "{method:?}: PBD stretches {pbd:?}");
    }
}

#[test]
fn non_finite_state_stops_with_an_error_and_keeps_the_last_good_state() {
    // Explicit drag on a nearly massless sheet in a 100 m/s updraft overshoots every substep
    // and grows without bound: a genuine blow-up, reached in a few frames.
    let mut scene = bare(4, 4);
    scene.cloth.mass = 1e-3;
    scene.solver.dt = 0.1;
    scene.solver.substeps = 1;
    scene.wind = Some(cloth::scene::WindSpec {
        velocity: [0.0, 100.0, 0.0],
        drag: 100.0,
        lift: 0.0,
        turbulence: None,
    });
    let mut s = CpuSolver::new(&scene).unwrap();
    let mut err = None;
    for _ in 0..1000 {
        let before = s.cloth().pos.clone();
        match s.step_frame() {
            Ok(_) => {}
            Err(e) => {
                assert_eq!(s.cloth().pos, before, "state was not rolled back");
                err = Some(e);
                break;
            }
        }
    }
    let e = err.expect("never went non-finite");
    let text = e.to_string();
    assert!(
        text.contains("frame") && text.contains("likely cause"),
        "{text}"
    );
    assert!(text.contains("dt") && text.contains("wind"), "{text}");
    match e {
        cloth::Error::NonFinite { frame, count, .. } => {
            assert_eq!(frame, s.frame() + 1);
            assert!(count > 0);
        }
        other => panic!("{other}"),
    }
    assert!(
        s.cloth()
            .pos
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite()))
    );
}

#[test]
fn wind_pushes_a_curtain_downwind_and_no_wind_skips_the_pass() {
    let mut scene = Scene::builtin("curtain").unwrap();
    scene.resize(12, 10);
    let mut s = CpuSolver::new(&scene).unwrap();
    run(&mut s, 90);
    let p = s.positions_world();
    let bottom = p[s.cloth().index(6, 9)];
    // Wind blows +z at 2.5 m/s: the hem is pushed downwind by several centimetres.
    assert!(bottom[2] > 0.05, "hem at z = {}", bottom[2]);
    // Same curtain without wind hangs in its plane.
    scene.wind = None;
    let mut s = CpuSolver::new(&scene).unwrap();
    assert_eq!(s.cloth().flags() & cloth::model::flags::WIND, 0);
    run(&mut s, 90);
    let p = s.positions_world();
    assert!(p.iter().all(|q| q[2].abs() < 1e-6));
}

#[test]
fn turbulence_is_deterministic() {
    let mut scene = Scene::builtin("flag").unwrap();
    scene.resize(12, 8);
    let mut a = CpuSolver::new(&scene).unwrap();
    let mut b = CpuSolver::new(&scene).unwrap();
    run(&mut a, 30);
    run(&mut b, 30);
    assert_eq!(a.cloth().pos, b.cloth().pos);
    // A different seed gives different gusts.
    if let Some(t) = scene.wind.as_mut().and_then(|w| w.turbulence.as_mut()) {
        t.seed += 1;
    }
    let mut c = CpuSolver::new(&scene).unwrap();
    run(&mut c, 30);
    assert_ne!(a.cloth().pos, c.cloth().pos);
}
