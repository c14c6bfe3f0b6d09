use std::sync::Arc;

use glam::Vec3;

use super::*;
use crate::model::collider_kind;
use crate::scene::{ColliderSpec, ShapeKind};

/// A volume of the exact field of a sphere of radius `r` about the origin.
fn sphere_volume(r: f32, n: u32, half: f32) -> Volume {
    let voxel = 2.0 * half / n as f32;
    let mut values = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = Vec3::new(i as f32, j as f32, k as f32) * voxel
                    + Vec3::splat(voxel * 0.5 - half);
                values.push(p.length() - r);
            }
        }
    }
    Volume {
        lo: [-half; 3],
        voxel: [voxel; 3],
        dims: [n; 3],
        values,
        band: f32::INFINITY,
        far_bound: 0.0,
        mesh: None,
        label: "test sphere".into(),
    }
}

fn collider_of(v: &Volume, offset: u32) -> GpuCollider {
    let (axis, grid, dims) = v.header(offset);
    GpuCollider {
        kind: collider_kind::MESH,
        axis,
        grid,
        dims,
        ..GpuCollider::default()
    }
}

fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 40) as f32) / (1u64 << 24) as f32
}

#[test]
fn sampling_a_sphere_field_gives_its_distance_and_normal() {
    let v = sphere_volume(0.5, 33, 1.0);
    // A field stored after another's values: the offset must be honoured.
    let mut data = vec![7.0f32; 5];
    data.extend_from_slice(&v.values);
    let c = collider_of(&v, 5);
    let h = v.voxel[0];
    let mut seed = 1;
    for _ in 0..2000 {
        let p = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 1.8 - Vec3::splat(0.9);
        let (d, n) = sample(&c, &data, p);
        let exact = p.length() - 0.5;
        // Trilinear interpolation of |p| - r errs by at most h^2 / (8 |p|) per axis pair: a
        // bound of 3 h^2 / (8 |p|) with the curvature of |p| near the centre.
        let bound = 3.0 * h * h / (8.0 * p.length().max(h)) + 1e-5;
        assert!(
            (d - exact).abs() <= bound,
            "at {p}: {d} vs {exact} (bound {bound})"
        );
        // Away from the field's kink at the centre the interpolant's gradient is radial.
        if p.length() > 4.0 * h {
            assert!(n.dot(p.normalize()) > 0.98, "at {p}: normal {n}");
        }
        assert!((n.length() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn outside_the_box_the_distance_grows_with_the_gap() {
    let v = sphere_volume(0.5, 17, 1.0);
    let c = collider_of(&v, 0);
    let (inside, _) = sample(&c, &v.values, Vec3::new(0.9, 0.0, 0.0));
    let (d, n) = sample(&c, &v.values, Vec3::new(3.0, 0.0, 0.0));
    // The nearest voxel centre row is at 1 - h / 2.
    let edge = 1.0 - v.voxel[0] * 0.5;
    assert!(d > inside + (3.0 - edge) * 0.99, "{d} vs {inside}");
    assert!((n - Vec3::X).length() < 1e-6);
    // Never below the true distance's lower bound (the gap to the box).
    let (far, _) = sample(&c, &v.values, Vec3::new(-2.0, 5.0, 1.0));
    assert!(far > 4.0, "{far}");
}

fn mesh_spec(mesh: &str, resolution: u32) -> ColliderSpec {
    ColliderSpec {
        shape: ShapeKind::Mesh,
        center: None,
        radius: None,
        a: None,
        b: None,
        point: None,
        normal: None,
        half_extents: None,
        axis: None,
        angle: None,
        mesh: Some(mesh.into()),
        sdf: None,
        bounds: None,
        scale: None,
        margin: None,
        resolution: Some(resolution),
        sign: None,
        friction: 0.5,
        path: vec![],
    }
}

#[test]
fn a_baked_builtin_sphere_is_within_its_facet_and_voxel_bounds() {
    let spec = mesh_spec("builtin:sphere", 20);
    let v = resolve(&spec, 0, 0.01, None).unwrap();
    assert!(v.mesh.is_some() && v.dims.iter().all(|&n| n >= 20));
    let c = collider_of(&v, 0);
    let h = v.voxel[0];
    let mut seed = 7;
    for _ in 0..500 {
        let dir = (Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) - 0.5).normalize();
        let r = 0.3 + 0.4 * lcg(&mut seed);
        let (d, n) = sample(&c, &v.values, dir * r);
        // The icosphere's facets lie up to 0.5 (1 - cos(theta / 2)) inside the sphere (theta
        // its edge angle, about 0.16 rad at level 3), and interpolation adds up to h^2 / r.
        let bound = 0.5 * (1.0 - (0.08f32).cos()) + h * h / r + 1e-4;
        assert!(
            (d - (r - 0.5)).abs() < bound + h * 0.05,
            "r {r}: {d} (bound {bound})"
        );
        if (r - 0.5).abs() > h {
            assert!(n.dot(dir) > 0.9, "r {r}: normal {n} vs {dir}");
        }
    }
}

#[test]
fn a_field_is_baked_once_while_a_cloth_holds_it() {
    let spec = mesh_spec("builtin:sphere", 12);
    let a = resolve(&spec, 0, 0.02, None).unwrap();
    let b = resolve(&spec, 0, 0.02, None).unwrap();
    assert!(Arc::ptr_eq(&a, &b));
    // Another resolution is another field.
    let c = resolve(&mesh_spec("builtin:sphere", 13), 0, 0.02, None).unwrap();
    assert!(!Arc::ptr_eq(&a, &c));
}

#[test]
fn bad_sources_are_errors_that_name_them() {
    let e = resolve(&mesh_spec("builtin:teapot", 16), 3, 0.0, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("collider 3") && e.contains("teapot") && e.contains("torus_knot"),
        "{e}"
    );
    let e = resolve(&mesh_spec("/nonexistent/knot.obj", 16), 0, 0.0, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/knot.obj") && e.contains("cannot read"),
        "{e}"
    );
    let dir = std::env::temp_dir().join(format!("gpgpu-volume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let empty = dir.join("empty.obj");
    std::fs::write(&empty, "# nothing\n").unwrap();
    let e = resolve(&mesh_spec(empty.to_str().unwrap(), 16), 0, 0.0, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty.obj"), "{e}");
    let nan = dir.join("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n").unwrap();
    let e = resolve(&mesh_spec(nan.to_str().unwrap(), 16), 0, 0.0, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nan.obj"), "{e}");
    let mut sdf = mesh_spec("", 16);
    sdf.mesh = None;
    sdf.resolution = None;
    sdf.sdf = Some(dir.join("field.ktx2").display().to_string());
    std::fs::write(dir.join("field.ktx2"), b"not a texture").unwrap();
    let e = resolve(&sdf, 1, 0.0, None).unwrap_err().to_string();
    assert!(e.contains("field.ktx2") && e.contains("KTX2"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
