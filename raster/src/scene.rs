//! What a picture shows: meshes on the GPU (positions as `vec4<f32>`, from the CPU or already in
//! a buffer a kernel wrote), their surfaces, a camera and an area light.

use glam::{Mat4, Vec3};
use gpgpu_core::{Buffer, Error, Gpu, Result};

/// A pinhole camera; world `+y` is up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where it is.
    pub eye: Vec3,
    /// What it looks at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target` with a vertical field of view of `fov_y_deg` degrees.
    pub fn look_at(eye: Vec3, target: Vec3, fov_y_deg: f32) -> Camera {
        Camera {
            eye,
            target,
            fov_y: fov_y_deg.to_radians(),
        }
    }

    /// Frames the box `[lo, hi]` from a 3/4 view (in front, to the right and above), as close as
    /// keeps all eight corners inside an image of width / height `aspect`, with a margin.
    pub fn framing(lo: Vec3, hi: Vec3, aspect: f32) -> Camera {
        let fov_y = 40f32.to_radians();
        let center = (lo + hi) * 0.5;
        let (az, el) = (35f32.to_radians(), 25f32.to_radians());
        let back = Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let (fwd, right) = (-back, Vec3::new(az.cos(), 0.0, -az.sin()));
        let up = right.cross(fwd);
        let tan_y = (fov_y * 0.5).tan() * 0.92;
        let tan_x = tan_y * aspect.max(1e-3);
        // A corner at (x, y, z) in the camera's axes is inside the frustum from distance d when
        // |x| <= (d + z) tan_x and |y| <= (d + z) tan_y.
        let mut dist = 1e-3f32.max((hi - lo).length() * 0.05);
        for k in 0..8 {
            let p = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            ) - center;
            let (x, y, z) = (p.dot(right), p.dot(up), p.dot(fwd));
            dist = dist.max(x.abs() / tan_x - z).max(y.abs() / tan_y - z);
        }
        Camera {
            eye: center + back * dist,
            target: center,
            fov_y,
        }
    }

    /// World to clip space for an image of width / height `aspect`, with depth planes that hold
    /// the bounding sphere (`center`, `radius`) of everything drawn.
    pub(crate) fn view_proj(&self, aspect: f32, center: Vec3, radius: f32) -> Mat4 {
        let d = (center - self.eye).length();
        let far = (d + radius) * 1.01 + 1e-3;
        let near = (d - radius).max(far * 1e-4);
        Mat4::perspective_rh(self.fov_y, aspect, near, far)
            * Mat4::look_at_rh(self.eye, self.target, up_for(self.target - self.eye))
    }
}

/// `+y`, or `+z` for a view straight up or down.
pub(crate) fn up_for(dir: Vec3) -> Vec3 {
    if dir.normalize_or_zero().cross(Vec3::Y).length_squared() < 1e-8 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The shape of an area light, facing the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LightShape {
    /// A square of side `size`, its edges along the light view's axes.
    #[default]
    Square,
    /// A disc of diameter `size`.
    Disc,
}

/// An area light facing its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// The light's centre.
    pub position: Vec3,
    /// What it faces (the shadow maps look there).
    pub target: Vec3,
    /// Side (square) or diameter (disc), world units; 0 is a point light.
    pub size: f32,
    /// Square or disc.
    pub shape: LightShape,
}

impl Light {
    /// A light `distance` from `target` towards `dir`.
    pub fn towards(target: Vec3, dir: Vec3, distance: f32, size: f32) -> Light {
        Light {
            position: target + dir.normalize_or(Vec3::Y) * distance,
            target,
            size,
            shape: LightShape::Square,
        }
    }
}

/// The colours of one mesh's surface (linear RGB).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Albedo of front faces (counter-clockwise seen from the camera).
    pub front: [f32; 3],
    /// Albedo of back faces.
    pub back: [f32; 3],
    /// A checker of cells this wide across x and z (0: none), for floors.
    pub checker: f32,
}

impl Material {
    /// One colour on both faces.
    pub fn plain(rgb: [f32; 3]) -> Material {
        Material {
            front: rgb,
            back: rgb,
            checker: 0.0,
        }
    }
}

/// A triangle mesh on the GPU: positions as `vec4<f32>` (w ignored), optional normals, `u32`
/// indices. Buffers are shared, not copied: a mesh made from a kernel's position buffer draws
/// what the kernel last wrote there (the vertex shaders read positions and normals from
/// storage buffers by vertex index, so the layer's buffers need no vertex usage).
#[derive(Clone, Debug)]
pub struct Drawable {
    pub(crate) positions: wgpu::Buffer,
    pub(crate) normals: Option<wgpu::Buffer>,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    pub(crate) material: Material,
    /// World bounds, for framing and the shadow map's frustum.
    pub bounds: (Vec3, Vec3),
    /// Whether it casts shadows (everything receives them).
    pub casts: bool,
}

use gpgpu_core::wgpu;

fn bounds_of(points: impl Iterator<Item = Vec3>) -> Result<(Vec3, Vec3)> {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for p in points {
        if !p.is_finite() {
            return Err(Error::invalid(format!(
                "a mesh vertex is not finite: {}",
                crate::shadow::xyz(p)
            )));
        }
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if lo.x > hi.x {
        return Err(Error::invalid(
            "a mesh with no vertices has nothing to draw",
        ));
    }
    Ok((lo, hi))
}

fn check_indices(triangles: &[[u32; 3]], vertices: usize) -> Result<()> {
    if let Some((t, i)) = triangles.iter().enumerate().find_map(|(t, tri)| {
        tri.iter()
            .find(|&&i| i as usize >= vertices)
            .map(|&i| (t, i))
    }) {
        return Err(Error::invalid(format!(
            "triangle {t} names vertex {i}, and the mesh has {vertices}"
        )));
    }
    Ok(())
}

/// Area-weighted vertex normals of a triangle mesh (zero where a vertex has no area around it).
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| Vec3::from(positions[i as usize]));
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter()
        .map(|v| v.normalize_or_zero().to_array())
        .collect()
}

fn vec4s(v: &[[f32; 3]]) -> Vec<[f32; 4]> {
    v.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect()
}

impl Drawable {
    /// A mesh from CPU positions and triangles, with smooth (area-weighted) normals.
    pub fn from_cpu(
        gpu: &Gpu,
        positions: &[[f32; 3]],
        triangles: &[[u32; 3]],
        material: Material,
    ) -> Result<Drawable> {
        check_indices(triangles, positions.len())?;
        let bounds = bounds_of(positions.iter().map(|&p| Vec3::from(p)))?;
        let normals = vertex_normals(positions, triangles);
        let pos = Buffer::from_slice_labelled(gpu, "raster positions", &vec4s(positions))?;
        let nrm = Buffer::from_slice_labelled(gpu, "raster normals", &vec4s(&normals))?;
        Self::with_buffers(
            gpu,
            pos.raw().clone(),
            Some(nrm.raw().clone()),
            triangles,
            material,
            bounds,
        )
    }

    /// A mesh of a `mesh::Mesh` (as loaded from a file), smooth normals.
    pub fn from_mesh(gpu: &Gpu, m: &mesh::Mesh, material: Material) -> Result<Drawable> {
        Self::from_cpu(gpu, &m.positions, &m.triangles, material)
    }

    /// A mesh whose positions are already on the GPU (`vec4<f32>`, w ignored, as the cloth
    /// solver's `pos` buffer): nothing is copied; faces are shaded with their own normals.
    /// `bounds` must hold every vertex the triangles use (the shadow map's frustum is fitted to
    /// them).
    pub fn from_gpu_positions(
        gpu: &Gpu,
        positions: &Buffer<[f32; 4]>,
        triangles: &[[u32; 3]],
        material: Material,
        bounds: (Vec3, Vec3),
    ) -> Result<Drawable> {
        check_indices(triangles, positions.len())?;
        if !(bounds.0.is_finite() && bounds.1.is_finite()) || bounds.0.cmpgt(bounds.1).any() {
            return Err(Error::invalid(format!(
                "bounds {} to {} of a GPU mesh are not a box",
                crate::shadow::xyz(bounds.0),
                crate::shadow::xyz(bounds.1)
            )));
        }
        Self::with_buffers(
            gpu,
            positions.raw().clone(),
            None,
            triangles,
            material,
            bounds,
        )
    }

    fn with_buffers(
        gpu: &Gpu,
        positions: wgpu::Buffer,
        normals: Option<wgpu::Buffer>,
        triangles: &[[u32; 3]],
        material: Material,
        bounds: (Vec3, Vec3),
    ) -> Result<Drawable> {
        if triangles.is_empty() {
            return Err(Error::invalid(
                "a mesh with no triangles has nothing to draw",
            ));
        }
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let indices = gpu.scoped(|| {
            wgpu::util::DeviceExt::create_buffer_init(
                gpu.device(),
                &wgpu::util::BufferInitDescriptor {
                    label: Some("raster indices"),
                    contents: bytemuck::cast_slice(&flat),
                    usage: wgpu::BufferUsages::INDEX,
                },
            )
        })?;
        Ok(Drawable {
            positions,
            normals,
            indices,
            index_count: flat.len() as u32,
            material,
            bounds,
            casts: true,
        })
    }

    /// A square floor at height `y`, centred on `center` (x, z), `half` wide each way, with a
    /// checker of `cell`; it receives shadows and casts none.
    pub fn ground(
        gpu: &Gpu,
        y: f32,
        center: [f32; 2],
        half: f32,
        cell: f32,
        rgb: [f32; 3],
    ) -> Result<Drawable> {
        let (cx, cz) = (center[0], center[1]);
        let p = [
            [cx - half, y, cz - half],
            [cx + half, y, cz - half],
            [cx + half, y, cz + half],
            [cx - half, y, cz + half],
        ];
        // Counter-clockwise seen from above.
        let t = [[0, 2, 1], [0, 3, 2]];
        let mut d = Self::from_cpu(
            gpu,
            &p,
            &t,
            Material {
                front: rgb,
                back: rgb,
                checker: cell,
            },
        )?;
        d.casts = false;
        Ok(d)
    }
}

/// Everything one picture draws.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The meshes, drawn in order.
    pub draws: Vec<Drawable>,
    /// A floor (or any plane) that receives the shadows: the shadow map's frustum is grown to
    /// hold where the casters' shadows fall on it. `(point, normal)`.
    pub receiver_plane: Option<(Vec3, Vec3)>,
}

impl Scene {
    /// The bounds of every mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.fold(|_| true)
    }

    /// The bounds of the meshes that cast shadows.
    pub fn caster_bounds(&self) -> (Vec3, Vec3) {
        self.fold(|d| d.casts)
    }

    fn fold(&self, keep: impl Fn(&Drawable) -> bool) -> (Vec3, Vec3) {
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for d in self.draws.iter().filter(|d| keep(d)) {
            lo = lo.min(d.bounds.0);
            hi = hi.max(d.bounds.1);
        }
        if lo.x > hi.x {
            (Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            (lo, hi)
        }
    }

    /// The box the shadow map must see from `light`: the casters, and where their box's corners
    /// fall on the receiver plane along the rays from the light's centre.
    pub(crate) fn shadow_bounds(&self, light: &Light) -> (Vec3, Vec3) {
        let (lo, hi) = self.caster_bounds();
        let (mut blo, mut bhi) = (lo, hi);
        if let Some((q, n)) = self.receiver_plane {
            let n = n.normalize_or(Vec3::Y);
            for k in 0..8 {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let d = c - light.position;
                let den = d.dot(n);
                if den.abs() < 1e-9 {
                    continue;
                }
                let t = (q - light.position).dot(n) / den;
                // Only corners the plane lies beyond, within a reasonable reach of the casters.
                if t > 1.0 && t < 8.0 {
                    let p = light.position + d * t;
                    blo = blo.min(p);
                    bhi = bhi.max(p);
                }
            }
        }
        (blo, bhi)
    }
}
