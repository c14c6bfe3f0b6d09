//! Self-collision and collision between sheets: no triangle passes through another, at every
//! frame of every self-collision scene, on the GPU (the CPU twin's runs of every scene are in
//! `scenes.rs`); the particles keep at least half the thickness apart; the checker catches
//! what happens without it.

use cloth::selfcol::{SelfParams, check_cloth};
use cloth::{CpuSolver, FrameMetrics, GpuSolver, Scene, Solver};

/// Frames of each run: the scenes' contact happens in their first second.
const FRAMES: u32 = 75;

/// The built-in scenes that turn self-collision on, at their default (small) sizes.
fn scenes() -> Vec<Scene> {
    let v: Vec<Scene> = Scene::builtin_names()
        .into_iter()
        .map(|n| Scene::builtin(n).unwrap())
        .filter(|s| s.self_collision.is_some())
        .collect();
    assert!(v.len() >= 3, "fold, layers, pile");
    v
}

fn assert_invariant(name: &str, on: &str, h: f32, ms: &[FrameMetrics]) {
    let mut closest = f64::INFINITY;
    for m in ms {
        let (Some(n), Some(d)) = (m.intersections, m.min_distance) else {
            panic!("{name} ({on}): frame {} has no checker columns", m.frame);
        };
        assert_eq!(
            n, 0,
            "{name} ({on}): {n} intersecting pairs at frame {}",
            m.frame
        );
        assert!(
            d >= 0.5 * h as f64,
            "{name} ({on}): non-neighbours {d} m apart at frame {}, under h/2 = {}",
            m.frame,
            0.5 * h
        );
        closest = closest.min(d);
    }
    eprintln!(
        "{name} ({on}): 0 intersections in {} frames, closest non-neighbours {closest:.4} m (h = {h:.4} m), peak strain {:.4}",
        ms.len(),
        ms.iter().map(|m| m.max_strain()).fold(0.0, f32::max)
    );
}

#[test]
fn without_self_collision_the_layers_pass_through_each_other() {
    let mut s = Scene::builtin("layers").unwrap();
    let sc = s.self_collision.take().unwrap();
    let mut cpu = CpuSolver::new(&s).unwrap();
    // The same checker, run by hand (the solver's metrics have no columns when off).
    let mut with = s.clone();
    with.self_collision = Some(sc);
    let mut c = cloth::Cloth::build(&with).unwrap();
    let mut worst = 0;
    for _ in 0..FRAMES {
        cpu.step_frame().unwrap();
        c.pos.clone_from(&cpu.cloth().pos);
        worst = check_cloth(&c).unwrap().intersections;
        if worst > 0 {
            break;
        }
    }
    assert!(
        worst > 0,
        "the checker found no intersection without self-collision"
    );
}

#[test]
fn sheets_share_no_constraint_and_no_triangle() {
    let s = Scene::builtin("layers").unwrap();
    let c = cloth::Cloth::build(&s).unwrap();
    let (w, rows) = (c.width as usize, c.sheet_rows as usize);
    assert_eq!(c.height as usize, rows * s.cloth.sheets as usize);
    let links = c.links();
    for i in 0..c.len() {
        for d in 0..12 {
            if links.mask[i] & (1 << d) == 0 {
                continue;
            }
            if let Some(j) = links.partner(i, d) {
                assert_eq!(i / (w * rows), j / (w * rows), "constraint {i}-{j}");
            }
        }
    }
    let mesh = cloth::Mesh::from_cloth(&c);
    assert_eq!(
        mesh.triangles.len(),
        2 * (w - 1) * (rows - 1) * s.cloth.sheets as usize
    );
    for t in &mesh.triangles {
        let k = t[0] as usize / (w * rows);
        assert!(t.iter().all(|&v| v as usize / (w * rows) == k));
    }
}

/// The GPU solver keeps the invariant through every scene's contact, at smaller sizes (a
/// software GPU steps slowly): the CPU twin runs each scene up to its contact and the GPU
/// takes it from there ([`GpuSolver::resume`]). Each GPU frame is the twin's: the twin,
/// resumed from the GPU's state before the frame, ends it within 1e-3 m of the GPU (lavapipe:
/// about 1e-5 m; on GL's rounding a contact can switch between static and kinetic friction
/// within the frame). Whole runs are not compared: such switches add up, and the runs part.
#[test]
fn gpu_matches_the_twin_and_never_intersects() {
    for mut s in scenes() {
        // (frames the twin runs, frames the GPU runs after them)
        let (lead, frames) = match s.name.as_str() {
            "fold" => (50, 25),
            "layers" => (10, 20),
            _ => (25, 35),
        };
        if s.name == "pile" {
            s.resize(8, 48);
        } else {
            s.resize(16, 16);
        }
        let mut cpu = CpuSolver::new(&s).unwrap();
        for _ in 0..lead {
            cpu.step_frame().unwrap();
        }
        let mut g =
            GpuSolver::resume(gpgpu_core::testing::gpu(), cpu.cloth().clone(), lead).unwrap();
        let h = SelfParams::of(g.sync().unwrap()).unwrap().thickness;
        let mut ms = Vec::new();
        let mut worst = 0.0f32;
        for f in lead..lead + frames {
            let mut cpu = CpuSolver::resume(g.sync().unwrap().clone(), f).unwrap();
            cpu.step_frame().unwrap();
            g.step_frames(1, &mut ms).unwrap();
            let (a, b) = (&cpu.cloth().pos, &g.sync().unwrap().pos);
            let err = a
                .iter()
                .zip(b)
                .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f32::max))
                .fold(0.0, f32::max);
            worst = worst.max(err);
        }
        eprintln!(
            "{}: a GPU frame against the twin's: {worst:e} m at most",
            s.name
        );
        assert!(
            worst < 1e-3,
            "{}: a GPU frame and the twin's differ by {worst} m",
            s.name
        );
        assert_eq!(ms.first().map(|m| m.frame), Some(lead + 1));
        assert_invariant(&s.name, "GPU", h, &ms);
        let closest = ms
            .iter()
            .filter_map(|m| m.min_distance)
            .fold(f64::INFINITY, f64::min);
        assert!(
            closest < h as f64,
            "{} (GPU): nothing came within h",
            s.name
        );
    }
}

#[test]
fn wind_is_refused_on_several_sheets() {
    let s = Scene::builtin("layers").unwrap();
    let e = CpuSolver::new(&s)
        .unwrap()
        .set_wind([1.0, 0.0, 0.0])
        .unwrap_err();
    assert!(e.to_string().contains("several sheets"), "{e}");
    let mut g = GpuSolver::new(gpgpu_core::testing::gpu(), &s).unwrap();
    let e = g.set_wind([1.0, 0.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("several sheets"), "{e}");
}

#[test]
fn an_edited_sheet_layout_that_does_not_fit_is_refused() {
    let mut c = cloth::Cloth::build(&Scene::builtin("layers").unwrap()).unwrap();
    c.sheet_rows = 7;
    let e = CpuSolver::from_cloth(c.clone()).unwrap_err().to_string();
    assert!(e.contains("sheet_rows 7"), "{e}");
    c.sheet_rows = 0;
    assert!(GpuSolver::from_cloth(gpgpu_core::testing::gpu(), c).is_err());
}
