//! Pictures of a cloth on the GPU rasteriser ([`raster`]): the cloth (from a mesh, or straight
//! from the GPU solver's position buffer, with no copy through the CPU), its colliders as meshes,
//! a plane collider as the floor that receives the shadows, a camera framing a box and an area
//! light above, in front and to the left, as the CPU rasteriser lights its pictures.
//!
//! Positions are the cloth's local frame (world minus [`Cloth::origin`]), as the solver's and the
//! colliders' from [`Cloth::colliders_at`] are.

use glam::{Mat4, Quat, Vec3};
use gpgpu_core::{Gpu, Result};
use mesh::shapes;
use raster::{Camera, Drawable, Light, Material, Scene, ShadowOptions, View};

use std::sync::Arc;

use crate::export::Mesh;
use crate::model::{Cloth, GpuCollider, collider_kind};
use crate::volume::Volume;

/// Linear albedo of the cloth's front faces (counter-clockwise seen from the grid's normal).
pub const CLOTH_FRONT: [f32; 3] = [0.70, 0.10, 0.05];
/// Linear albedo of its back faces.
pub const CLOTH_BACK: [f32; 3] = [0.90, 0.52, 0.11];
/// Linear albedo of colliders.
pub const COLLIDER: [f32; 3] = [0.27, 0.35, 0.53];
/// Linear albedo of the floor.
pub const FLOOR: [f32; 3] = [0.62, 0.62, 0.58];

fn v3(p: [f32; 4]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

fn cloth_material() -> Material {
    Material {
        front: CLOTH_FRONT,
        back: CLOTH_BACK,
        checker: 0.0,
    }
}

/// The cloth of a written mesh (world positions), moved into the local frame of `origin`.
pub fn cloth_from_mesh(gpu: &Gpu, mesh: &Mesh, origin: [f64; 3]) -> Result<Drawable> {
    let p: Vec<[f32; 3]> = mesh
        .positions
        .iter()
        .map(|q| [0, 1, 2].map(|i| (q[i] - origin[i]) as f32))
        .collect();
    Drawable::from_cpu(gpu, &p, &mesh.triangles, cloth_material())
}

/// The cloth as the GPU solver holds it now, drawn from its position buffer: `triangles` from
/// [`Mesh::from_cloth`] of the same cloth (its vertices are the solver's particles for a cloth
/// that does not split), `bounds` the local box its particles lie in (from the last sync, grown
/// by what they may have moved since).
pub fn cloth_from_solver(
    solver: &crate::GpuSolver,
    triangles: &[[u32; 3]],
    bounds: (Vec3, Vec3),
) -> Result<Drawable> {
    Drawable::from_gpu_positions(
        solver.gpu(),
        solver.positions(),
        triangles,
        cloth_material(),
        bounds,
    )
}

/// A capsule of `radius` around the segment `a`-`b`: a UV sphere split at its equator.
fn capsule(a: Vec3, b: Vec3, radius: f32) -> mesh::Mesh {
    let (rings, sides) = (16u32, 24u32);
    let axis = b - a;
    let len = axis.length();
    let rot = Quat::from_rotation_arc(Vec3::Y, axis.normalize_or(Vec3::Y));
    let mut positions = Vec::new();
    for i in 0..=rings {
        let phi = std::f32::consts::PI * i as f32 / rings as f32;
        let y = phi.cos();
        let shift = if i <= rings / 2 { len } else { 0.0 };
        for j in 0..sides {
            let th = std::f32::consts::TAU * j as f32 / sides as f32;
            let p =
                Vec3::new(phi.sin() * th.cos(), y, phi.sin() * th.sin()) * radius + Vec3::Y * shift;
            positions.push((a + rot * p).to_array());
        }
    }
    let mut triangles = Vec::new();
    for i in 0..rings {
        for j in 0..sides {
            let k = |i: u32, j: u32| i * sides + j % sides;
            let (p, q, r, s) = (k(i, j), k(i, j + 1), k(i + 1, j), k(i + 1, j + 1));
            triangles.push([p, q, r]);
            triangles.push([q, s, r]);
        }
    }
    mesh::Mesh {
        name: "capsule".into(),
        positions,
        triangles,
        uvs: None,
    }
}

/// A plane: a point on it and its normal.
pub type Plane = (Vec3, Vec3);

/// A turning body's body-to-world transform: `rot`'s rows take world to body axes, so the
/// matrix with them as its columns (the transpose) takes body to world.
fn body_to_world(c: &GpuCollider) -> Mat4 {
    let r = Mat4::from_cols(
        v3(c.rot[0]).extend(0.0),
        v3(c.rot[1]).extend(0.0),
        v3(c.rot[2]).extend(0.0),
        glam::Vec4::W,
    );
    Mat4::from_translation(v3(c.center)) * r
}

/// The colliders as meshes (a mesh collider's field by the mesh it was baked from, from
/// `volumes`, [`Cloth::collider_volumes`]; one read from a file is not drawn), and a plane (the
/// first one) as a floor `half` wide around the point of it nearest `center`, which the
/// scene's shadows are fitted to.
pub fn colliders(
    gpu: &Gpu,
    colliders: &[GpuCollider],
    volumes: &[Option<Arc<Volume>>],
    center: Vec3,
    half: f32,
) -> Result<(Vec<Drawable>, Option<Plane>)> {
    let mut draws = Vec::new();
    let mut plane = None;
    let solid = |m: &mesh::Mesh| Drawable::from_mesh(gpu, m, Material::plain(COLLIDER));
    for (k, c) in colliders.iter().enumerate() {
        let (center_c, axis) = (v3(c.center), v3(c.axis));
        match c.kind {
            collider_kind::PLANE if plane.is_none() => {
                let n = axis.normalize_or(Vec3::Y);
                let q = center - n * (center - center_c).dot(n);
                let u = n.any_orthonormal_vector();
                let v = n.cross(u);
                let corners = [-u - v, u - v, u + v, -u + v].map(|d| (q + d * half).to_array());
                let cell = nice(half / 8.0);
                let mut d = Drawable::from_cpu(
                    gpu,
                    &corners,
                    &[[0, 1, 2], [0, 2, 3]],
                    Material {
                        front: FLOOR,
                        back: FLOOR,
                        checker: cell,
                    },
                )?;
                d.casts = false;
                draws.push(d);
                plane = Some((q, n));
            }
            _ => {
                if let Some(m) = collider_mesh(c, volumes.get(k).and_then(|v| v.as_deref())) {
                    draws.push(solid(&m)?);
                }
            }
        }
    }
    Ok((draws, plane))
}

/// A collider's surface as a mesh in the local frame, as the pictures draw it: `None` for a
/// plane (the floor) and for a mesh collider whose field has no mesh (one read from a file).
pub fn collider_mesh(c: &GpuCollider, volume: Option<&Volume>) -> Option<mesh::Mesh> {
    let (center, axis) = (v3(c.center), v3(c.axis));
    Some(match c.kind {
        collider_kind::SPHERE => {
            shapes::icosphere(c.radius, 4).transformed(Mat4::from_translation(center))
        }
        collider_kind::CAPSULE => capsule(center, axis, c.radius),
        collider_kind::BOX => {
            shapes::cuboid(axis.to_array()).transformed(Mat4::from_translation(center))
        }
        collider_kind::ORIENTED_BOX => {
            shapes::cuboid(axis.to_array()).transformed(body_to_world(c))
        }
        collider_kind::MESH => volume?.mesh.as_ref()?.transformed(body_to_world(c)),
        _ => return None,
    })
}

/// Round to 1, 2 or 5 times a power of ten (the floor's checker size).
fn nice(x: f32) -> f32 {
    let p = 10f32.powf(x.log10().floor());
    let m = x / p;
    p * if m < 2.0 {
        1.0
    } else if m < 5.0 {
        2.0
    } else {
        5.0
    }
}

/// A scene of `cloth` and the colliders, the floor sized to the box `[lo, hi]`.
pub fn scene(
    gpu: &Gpu,
    cloth: Drawable,
    collider_list: &[GpuCollider],
    volumes: &[Option<Arc<Volume>>],
    (lo, hi): (Vec3, Vec3),
) -> Result<Scene> {
    let center = (lo + hi) * 0.5;
    let half = ((hi - lo).length() * 1.5).max(1e-3);
    let (mut draws, plane) = colliders(gpu, collider_list, volumes, center, half)?;
    draws.insert(0, cloth);
    Ok(Scene {
        draws,
        receiver_plane: plane,
    })
}

/// The light's direction from the scene (above, in front, to the left).
pub fn light_dir() -> Vec3 {
    Vec3::new(-0.3, 0.8, 0.9).normalize()
}

/// The default light size: a tenth of its distance, four radii of the box from its centre.
pub fn default_light(lo: Vec3, hi: Vec3, size: Option<f32>) -> Light {
    let center = (lo + hi) * 0.5;
    let dist = ((hi - lo).length() * 0.5).max(1e-3) * 4.0;
    Light::towards(center, light_dir(), dist, size.unwrap_or(dist * 0.1))
}

/// A view of the box `[lo, hi]` (the camera frames it from a 3/4 view) at `w` x `h`.
pub fn view(
    lo: Vec3,
    hi: Vec3,
    w: u32,
    h: u32,
    shadows: ShadowOptions,
    light_size: Option<f32>,
) -> View {
    View {
        camera: Camera::framing(lo, hi, w as f32 / h as f32),
        light: default_light(lo, hi, light_size),
        shadows,
        width: w,
        height: h,
    }
}

/// The local box of the cloth's particles in use and its colliders at time `t` (planes left out).
pub fn state_bounds(cloth: &Cloth, t: f64) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    let mut add = |p: Vec3| {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    for i in cloth.particles() {
        add(v3(cloth.pos[i]));
    }
    let volumes = cloth.collider_volumes();
    for (c, v) in cloth
        .colliders_at(t, cloth.substep_len())
        .iter()
        .zip(&volumes)
    {
        if let Some((a, b)) = collider_box(c, v.as_deref()) {
            add(a);
            add(b);
        }
    }
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (Vec3::splat(-1.0), Vec3::splat(1.0))
    }
}

/// The local box a collider takes up (`None` for a plane, and for a mesh collider whose field
/// `volume` is not given).
pub fn collider_box(c: &GpuCollider, volume: Option<&Volume>) -> Option<(Vec3, Vec3)> {
    let (center, axis, r) = (v3(c.center), v3(c.axis), Vec3::splat(c.radius));
    Some(match c.kind {
        collider_kind::SPHERE => (center - r, center + r),
        collider_kind::CAPSULE => (center.min(axis) - r, center.max(axis) + r),
        collider_kind::BOX => (center - axis, center + axis),
        collider_kind::ORIENTED_BOX => (
            center - Vec3::splat(axis.length()),
            center + Vec3::splat(axis.length()),
        ),
        collider_kind::MESH => {
            let v = volume?;
            let (a, b) = match v.mesh.as_ref().and_then(|m| m.bounds()) {
                Some((a, b)) => (Vec3::from(a), Vec3::from(b)),
                None => {
                    let lo = Vec3::from(v.lo);
                    let n = Vec3::new(v.dims[0] as f32, v.dims[1] as f32, v.dims[2] as f32);
                    (lo, lo + Vec3::from(v.voxel) * n)
                }
            };
            let m = body_to_world(c);
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            for k in 0..8 {
                let corner =
                    Vec3::select(glam::BVec3::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), b, a);
                let w = m.transform_point3(corner);
                lo = lo.min(w);
                hi = hi.max(w);
            }
            (lo - r, hi + r)
        }
        _ => return None,
    })
}
