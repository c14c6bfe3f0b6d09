//! Mesh distance fields: the GPU against the exact CPU twin (the band to rounding, the far
//! field within its bound, the sign on every voxel), both against analytic fields of a sphere
//! and a box, boxes of odd sizes, meshes no primitive stands for, and bad input.

use distmap::sdf::{Domain, Prepared, Sdf, SdfBaker, SdfOptions, Sign, sdf_cpu};
use gpgpu_core::testing::gpu;
use mesh::{Mesh, shapes};
use rand::{Rng, SeedableRng, rngs::StdRng};

fn bake(m: &Mesh, d: &Domain, opts: &SdfOptions) -> (Sdf, Sdf) {
    let prep = Prepared::new(m, opts.sign).unwrap();
    let baker = SdfBaker::new(gpu()).unwrap();
    let g = baker.bake(&prep, d, opts).unwrap();
    let c = sdf_cpu(&prep, d, opts.sign);
    (g, c)
}

/// The GPU field against the twin's: within the band equal to f32 rounding (a few ulps of the
/// box's size: the GPU may fuse multiply-adds), beyond it never below the exact distance and at
/// most the reported bound above; the same sign everywhere off the surface.
fn check_against_twin(name: &str, g: &Sdf, c: &Sdf) {
    let scale = (0..3)
        .map(|k| g.domain.hi[k] - g.domain.lo[k])
        .fold(0f32, f32::max);
    let eps = 4.0 * f32::EPSILON * scale;
    let (mut band, mut far) = (0usize, 0usize);
    let mut worst_far = 0f32;
    for (i, (&a, &b)) in g.values.iter().zip(&c.values).enumerate() {
        assert!(a.is_finite(), "{name}: voxel {i} is {a}");
        if b.abs() > eps {
            assert_eq!(
                a < 0.0,
                b < 0.0,
                "{name}: voxel {i}: GPU {a}, twin {b}: signs differ"
            );
        }
        if b.abs() <= g.band - eps {
            band += 1;
            assert!(
                (a.abs() - b.abs()).abs() <= eps,
                "{name}: band voxel {i}: GPU {a}, twin {b}"
            );
        } else if b.abs() > g.band + eps {
            far += 1;
            let over = a.abs() - b.abs();
            assert!(
                over >= -eps,
                "{name}: far voxel {i} under the exact distance: {a} < {b}"
            );
            assert!(
                over <= g.far_bound + eps,
                "{name}: far voxel {i}: {a} against {b}, bound {}",
                g.far_bound
            );
            worst_far = worst_far.max(over);
        }
    }
    assert!(
        band > 0 && far > 0,
        "{name}: {band} band and {far} far voxels"
    );
    assert!(worst_far <= g.far_bound);
}

#[test]
fn a_sphere_is_its_analytic_field_within_the_facet_bound() {
    let r = 1.0f32;
    let m = shapes::icosphere(r, 3);
    // The farthest the facets lie from the sphere: the radius less the nearest facet's plane.
    let prep = Prepared::new(&m, Sign::Pseudonormal).unwrap();
    let facet = prep
        .corners
        .iter()
        .map(|[a, b, c]| r - distmap::sdf::distance(glam::Vec3::ZERO, *a, *b, *c))
        .fold(0f32, f32::max);
    let d = Domain::fit(&m, 29, 3).unwrap();
    let (g, c) = bake(&m, &d, &SdfOptions::default());
    check_against_twin("icosphere", &g, &c);
    let [nx, ny, _] = d.dims;
    for (v, &x) in c.values.iter().enumerate() {
        let p = d.centre(v % nx, (v / nx) % ny, v / (nx * ny));
        let exact = p.length() - r;
        assert!(
            (x - exact).abs() <= facet + 1e-5,
            "voxel {v}: {x} against {exact}, facet bound {facet}"
        );
    }
}

#[test]
fn a_box_is_its_analytic_field_and_odd_shapes_bake() {
    let h = [0.7f32, 0.4, 0.25];
    let m = shapes::cuboid(h);
    let d = Domain::new([-1.0, -0.83, -0.6], [1.1, 0.77, 0.5], [23, 17, 13]).unwrap();
    let (g, c) = bake(&m, &d, &SdfOptions::default());
    check_against_twin("cuboid", &g, &c);
    let [nx, ny, _] = d.dims;
    for (v, &x) in c.values.iter().enumerate() {
        let p = d.centre(v % nx, (v / nx) % ny, v / (nx * ny));
        let q = p.abs() - glam::Vec3::from(h);
        let exact = q.max(glam::Vec3::ZERO).length() + q.max_element().min(0.0);
        assert!(
            (x - exact).abs() <= 1e-5,
            "voxel {v} at {p}: {x} against {exact}"
        );
    }
}

#[test]
fn meshes_no_primitive_stands_for() {
    let mut rng = StdRng::seed_from_u64(3);
    let knot = shapes::torus_knot(2, 3, 1.0, 0.18, 120, 10);
    let d = Domain::fit(&knot, 37, 3).unwrap();
    let (g, c) = bake(&knot, &d, &SdfOptions::default());
    check_against_twin("torus knot", &g, &c);
    for _ in 0..3 {
        let m = shapes::displaced_sphere(
            1.0,
            rng.random_range(0.05..0.3),
            rng.random_range(2.0..9.0),
            2,
        );
        let d = Domain::fit(&m, rng.random_range(17..33), 2).unwrap();
        let band = rng.random_range(2.0..4.0);
        let (g, c) = bake(
            &m,
            &d,
            &SdfOptions {
                band,
                sign: Sign::Pseudonormal,
            },
        );
        check_against_twin("displaced sphere", &g, &c);
    }
}

#[test]
fn open_meshes_and_single_triangles_unsigned() {
    // A height field over a grid: open, so unsigned.
    let mut rng = StdRng::seed_from_u64(5);
    let mut m = shapes::grid(9, 7, 1.0, 0.8);
    for p in &mut m.positions {
        p[2] = rng.random_range(-0.1..0.1);
    }
    let opts = SdfOptions {
        band: 2.5,
        sign: Sign::None,
    };
    let d = Domain::fit(&m, 31, 4).unwrap();
    let (g, c) = bake(&m, &d, &opts);
    check_against_twin("open grid", &g, &c);
    assert!(g.values.iter().all(|&v| v >= 0.0));
    let tri = Mesh::new(
        "one",
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let d = Domain::fit(&tri, 19, 3).unwrap();
    let (g, c) = bake(&tri, &d, &opts);
    check_against_twin("one triangle", &g, &c);
}

#[test]
fn an_inward_wound_mesh_is_turned() {
    let mut m = shapes::icosphere(1.0, 2);
    for t in &mut m.triangles {
        t.swap(1, 2);
    }
    let prep = Prepared::new(&m, Sign::Pseudonormal).unwrap();
    assert!(prep.turned);
    let d = Domain::fit(&m, 15, 3).unwrap();
    let g = SdfBaker::new(gpu())
        .unwrap()
        .bake(&prep, &d, &SdfOptions::default())
        .unwrap();
    let centre =
        g.values[d.dims[0] / 2 + d.dims[0] * (d.dims[1] / 2 + d.dims[1] * (d.dims[2] / 2))];
    assert!(centre < -0.8, "the centre is inside: {centre}");
}

#[test]
fn bad_input_is_refused_in_words() {
    let open = shapes::grid(3, 3, 1.0, 1.0);
    let e = Prepared::new(&open, Sign::Pseudonormal)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not closed") && e.contains("--sign none"), "{e}");
    let s = shapes::icosphere(1.0, 1);
    let prep = Prepared::new(&s, Sign::Pseudonormal).unwrap();
    let baker = SdfBaker::new(gpu()).unwrap();
    let d = Domain::fit(&s, 16, 2).unwrap();
    let e = baker
        .plan(
            &prep,
            &d,
            &SdfOptions {
                band: 1.0,
                sign: Sign::Pseudonormal,
            },
        )
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("voxel diagonal") && e.contains("1.73"), "{e}");
    let far = Domain::new([5.0; 3], [6.0; 3], [8, 8, 8]).unwrap();
    let e = baker
        .plan(&prep, &far, &SdfOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no vertex"), "{e}");
    let e = Domain::fit(&s, 4, 2).unwrap_err().to_string();
    assert!(e.contains("padding"), "{e}");
    let e = Domain::new([0.0; 3], [1.0, 0.0, 1.0], [4, 4, 4])
        .unwrap_err()
        .to_string();
    assert!(e.contains("y range"), "{e}");
    let e = Domain::new([0.0; 3], [1.0; 3], [1 << 11, 1 << 11, 1 << 11])
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most"), "{e}");
}

/// A sphere with the triangles of a cap (centroid height above `z`) taken out: open, with a hole.
fn holed_sphere(level: u32, z: f32) -> Mesh {
    let s = shapes::icosphere(1.0, level);
    let tris = (s.triangles.iter())
        .filter(|t| s.corners(t).iter().map(|c| c.z).sum::<f32>() / 3.0 < z)
        .copied()
        .collect();
    Mesh::new("holed sphere", s.positions.clone(), tris).unwrap()
}

#[test]
fn winding_numbers_by_the_hierarchy_are_within_five_hundredths_of_the_exact_sum() {
    use distmap::sdf::winding::{WindingTree, winding_exact};
    let mut rng = StdRng::seed_from_u64(9);
    let knot = shapes::torus_knot(2, 3, 1.0, 0.3, 96, 12);
    for m in [shapes::icosphere(1.0, 3), holed_sphere(3, 0.7), knot] {
        let corners: Vec<[glam::Vec3; 3]> = m.triangles.iter().map(|t| m.corners(t)).collect();
        let tree = WindingTree::new(&corners);
        let mut worst = 0f64;
        for _ in 0..400 {
            let p = glam::Vec3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            );
            worst = worst.max((tree.eval(p) - winding_exact(&corners, p)).abs());
        }
        // Far from a sign's flip at 1/2 for a closed mesh (0 or 1).
        assert!(worst < 0.05, "{}: the hierarchy is off by {worst}", m.name);
    }
    // Inside a closed mesh 1, outside 0.
    let s = shapes::icosphere(1.0, 2);
    let corners: Vec<[glam::Vec3; 3]> = s.triangles.iter().map(|t| s.corners(t)).collect();
    assert!((winding_exact(&corners, glam::Vec3::ZERO) - 1.0).abs() < 1e-9);
    assert!(winding_exact(&corners, glam::Vec3::splat(3.0)).abs() < 1e-9);
}

#[test]
fn the_winding_sign_is_the_pseudonormal_one_on_closed_meshes() {
    // Closed and not self-intersecting (where tubes of a knot overlap, the two signs differ,
    // and the winding number's is the right one).
    let bumpy = shapes::displaced_sphere(1.0, 0.15, 5.0, 3);
    for m in [
        shapes::icosphere(1.0, 2),
        bumpy,
        shapes::cuboid([1.0, 0.5, 0.25]),
    ] {
        let d = Domain::fit(&m, 24, 3).unwrap();
        let pn = sdf_cpu(
            &Prepared::new(&m, Sign::Pseudonormal).unwrap(),
            &d,
            Sign::Pseudonormal,
        );
        let opts = SdfOptions {
            sign: Sign::Winding,
            ..SdfOptions::default()
        };
        let (g, c) = bake(&m, &d, &opts);
        check_against_twin(&m.name, &g, &c);
        let eps = 1e-5;
        for (i, (&w, &p)) in c.values.iter().zip(&pn.values).enumerate() {
            if p.abs() > eps {
                assert_eq!(w < 0.0, p < 0.0, "{}: voxel {i}: {w} against {p}", m.name);
            }
        }
    }
}

#[test]
fn the_winding_sign_signs_a_mesh_with_a_hole() {
    use distmap::sdf::winding::WindingTree;
    let m = holed_sphere(2, 0.6);
    assert!(Prepared::new(&m, Sign::Pseudonormal).is_err());
    let opts = SdfOptions {
        sign: Sign::Winding,
        ..SdfOptions::default()
    };
    let d = Domain::fit(&m, 21, 3).unwrap();
    let prep = Prepared::new(&m, Sign::Winding).unwrap();
    let g = SdfBaker::new(gpu())
        .unwrap()
        .bake(&prep, &d, &opts)
        .unwrap();
    let c = sdf_cpu(&prep, &d, Sign::Winding);
    // The GPU's f32 sum and the twin's f64 one differ only where the winding is about 1/2.
    let tree = WindingTree::new(&prep.corners);
    let [nx, ny, _] = d.dims;
    for (v, (&a, &b)) in g.values.iter().zip(&c.values).enumerate() {
        assert!(
            (a.abs() - b.abs()).abs() <= g.far_bound + 1e-5,
            "voxel {v}: {a} against {b}"
        );
        if (a < 0.0) != (b < 0.0) && b.abs() > 1e-5 {
            let p = d.centre(v % nx, (v / nx) % ny, v / (nx * ny));
            let w = tree.eval(p);
            assert!(
                (w - 0.5).abs() < 1e-3,
                "voxel {v}: GPU {a}, twin {b}, winding {w}"
            );
        }
    }
    let at = |x: f32, y: f32, z: f32| {
        let v = d.voxel();
        let ijk = |k: usize, t: f32| (((t - d.lo[k]) / v[k]) as usize).min(d.dims[k] - 1);
        g.values[ijk(0, x) + nx * (ijk(1, y) + ny * ijk(2, z))]
    };
    assert!(at(0.0, 0.0, -0.3) < -0.5, "inside, below the hole");
    assert!(at(1.2, 1.2, 1.2) > 0.0, "outside");
}
