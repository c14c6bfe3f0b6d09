//! Pictures of a cloth through the GPU rasteriser: drawn straight from the GPU solver's position
//! buffer they show what the same state read back and drawn as a mesh shows, and the draped
//! cloth shades the floor under the sphere.

use cloth::{GpuSolver, Mesh, Scene, Solver, picture};
use gpgpu_core::testing;
use raster::{Renderer, ShadowOptions, Technique, metrics};

#[test]
fn the_solvers_buffer_draws_as_its_mesh_does_and_the_cloth_shades_the_floor() {
    let gpu = testing::gpu();
    let mut scene = Scene::builtin("drape").unwrap();
    scene.resize(16, 16);
    let mut solver = GpuSolver::new(gpu, &scene).unwrap();
    let mut out = Vec::new();
    solver.step_frames(40, &mut out).unwrap();
    let t = solver.time();
    let cloth = solver.sync().unwrap().clone();
    let mesh = Mesh::from_cloth(&cloth);
    let bounds = picture::state_bounds(&cloth, t);
    let colliders = cloth.colliders_at(t, cloth.substep_len());
    let shadows = ShadowOptions {
        technique: Technique::Pcss,
        map_size: 512,
        ..ShadowOptions::default()
    };
    let view = picture::view(bounds.0, bounds.1, 96, 72, shadows, None);
    let r = Renderer::new(gpu).unwrap();

    let from_mesh = picture::cloth_from_mesh(gpu, &mesh, cloth.origin).unwrap();
    let a = picture::scene(
        gpu,
        from_mesh,
        &colliders,
        &cloth.collider_volumes(),
        bounds,
    )
    .unwrap();
    let from_gpu = picture::cloth_from_solver(&solver, &mesh.triangles, bounds).unwrap();
    let b = picture::scene(gpu, from_gpu, &colliders, &cloth.collider_volumes(), bounds).unwrap();
    let (va, bufs) = r.visibility_buffers(&a, &view).unwrap();
    let vb = r.visibility(&b, &view).unwrap();
    let e = metrics::compare(&va, &vb).unwrap();
    assert!(e.pixels > 3000, "{e:?}");
    // Positions round-trip through f64 world coordinates for the mesh: a few taps may differ.
    assert!(
        e.over_share < 0.01,
        "the buffer and the mesh draw differently: {e:?}"
    );

    // Some of the floor is in the shadow of the cloth and the sphere, most of it is lit.
    let floor_y = a.receiver_plane.expect("drape has a floor").0.y;
    let floor: Vec<f32> = (0..bufs.pos.len())
        .filter(|&i| bufs.pos[i][3] > 0.0 && (bufs.pos[i][1] - floor_y).abs() < 1e-3)
        .map(|i| va.vis[i])
        .collect();
    assert!(floor.len() > 500, "{} floor pixels", floor.len());
    let dark = floor.iter().filter(|&&v| v < 0.5).count();
    assert!(
        dark * 50 > floor.len(),
        "only {dark} of {} floor pixels are shadowed",
        floor.len()
    );
    assert!(
        dark * 2 < floor.len(),
        "{dark} of {} floor pixels are shadowed",
        floor.len()
    );

    let img = r.render(&b, &view).unwrap();
    let distinct: std::collections::HashSet<&[u8]> = img.rgba.chunks(4).collect();
    assert!(distinct.len() > 50, "only {} colours", distinct.len());
}
