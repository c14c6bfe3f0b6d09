//! Tearing splits the cloth: the particles a crack runs through are duplicated, the two sides
//! move apart, and the mesh keeps every cell, each side referencing its own copy.

use cloth::{CpuSolver, Mesh, Scene};

/// The built-in `tear` scene at 16 x 12, run until well after it tore.
fn torn() -> CpuSolver {
    let mut scene = Scene::builtin("tear").unwrap();
    scene.resize(16, 12);
    let mut s = CpuSolver::new(&scene).unwrap();
    for _ in 0..180 {
        s.step_frame().unwrap();
    }
    s
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn a_torn_cloth_keeps_every_triangle_and_its_sides_move_apart() {
    let s = torn();
    let c = s.cloth();
    let (w, h) = (c.width as usize, c.height as usize);
    assert!(s.last_metrics().broken > 0, "the scene must tear");
    let mesh = Mesh::from_cloth(c);

    // Every cell is there, split along the crack rather than cut out.
    assert_eq!(mesh.triangles.len(), 2 * (w - 1) * (h - 1));
    let split_off = mesh.positions.len() - w * h;
    assert!(split_off >= 3, "only {split_off} particles split off");

    // No triangle spans the crack: an edge of a cell stays within a few rest spacings (its
    // diagonals and other edges hold it), where a triangle bridging the opened crack would
    // stretch across the gap.
    let spacing = c.spacing[0].max(c.spacing[1]) as f64;
    let longest = mesh
        .triangles
        .iter()
        .flat_map(|t| {
            let p = t.map(|i| mesh.positions[i as usize]);
            [dist(p[0], p[1]), dist(p[1], p[2]), dist(p[2], p[0])]
        })
        .fold(0.0, f64::max);
    assert!(
        longest < 3.0 * spacing,
        "a triangle edge is {:.2} rest spacings long",
        longest / spacing
    );

    // The crack opened wider than any cell edge: some node's particles (the vertices with its
    // texture coordinates) are far apart.
    let mut opening = 0.0f64;
    for (a, ua) in mesh.uvs.iter().enumerate() {
        for (b, ub) in mesh.uvs.iter().enumerate().skip(a + 1) {
            if ua == ub {
                opening = opening.max(dist(mesh.positions[a], mesh.positions[b]));
            }
        }
    }
    assert!(
        opening > 3.0 * spacing,
        "the crack opened only {:.2} rest spacings",
        opening / spacing
    );

    // Split particles share their node's mass: the total is the scene's. (Unused spare slots
    // have no mass.)
    let mass: f64 = c
        .rest
        .iter()
        .filter(|r| r[3] > 0.0)
        .map(|r| 1.0 / r[3] as f64)
        .sum();
    let want = c.scene().cloth.mass as f64;
    assert!(
        (mass - want).abs() < 1e-5 * want,
        "mass {mass} kg, the scene has {want} kg"
    );

    // Nothing went non-finite.
    assert!(
        mesh.positions.iter().flatten().all(|v| v.is_finite()),
        "a position is not finite"
    );
    assert_eq!(s.last_metrics().nan_count, 0);
}
