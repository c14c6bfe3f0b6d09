//! Mesh colliders: a signed distance field of a triangle mesh (baked when the cloth is built,
//! cached by content) or a field baked before (`gpgpu sdf`), placed in the world by a rigid
//! motion and sampled trilinearly by the solver.
//!
//! A field lives in its collider's *body* frame, in metres: voxel `(i, j, k)`'s centre is at
//! `lo + (i + 0.5, j + 0.5, k + 0.5) * voxel`, values `[z][y][x]`, negative inside. A world
//! point `x` is `b = R (x - c)` in the body (rows of `R`: the collider's world-to-body rotation,
//! `c`: its centre at that time). [`sample`] gives the field's trilinear interpolant at `b`
//! and the direction of its gradient (the interpolant's own, exact within a voxel); between the
//! outermost voxel centres and beyond, the value at the nearest point of the centres' box plus
//! the distance to it, so that the distance only grows away from the box. The box is padded
//! (see [`source`]) so that no point within the contact distance of the surface is outside it.
//!
//! Every field of a cloth is one `f32` array on the GPU (`volume_data` in `inputs.wgsl`); a
//! collider's [`GpuCollider`] holds its box, its voxel counts and where its values start. The
//! WGSL twin of [`sample`] is `volume_sample` in `types.wgsl`.

pub mod source;

use glam::Vec3;

use crate::model::GpuCollider;

pub use source::{BUILTIN_MESHES, BUILTIN_PREFIX, DEFAULT_RESOLUTION, prepare, resolve};

/// A field ready for the solver, in metres, in its collider's body frame.
#[derive(Debug, Clone)]
pub struct Volume {
    /// The box's lower corner.
    pub lo: [f32; 3],
    /// Voxel size per axis.
    pub voxel: [f32; 3],
    /// Voxels per axis, at least 2 each.
    pub dims: [u32; 3],
    /// Distances, `[z][y][x]`, negative inside.
    pub values: Vec<f32>,
    /// Within this distance of the surface the values are exact (to f32).
    pub band: f32,
    /// Beyond the band a value is at most this much above the exact distance.
    pub far_bound: f32,
    /// The mesh the field was baked from (body frame, metres), for pictures; `None` for a field
    /// read from a file.
    pub mesh: Option<mesh::Mesh>,
    /// What the field was made from, in words.
    pub label: String,
}

impl Volume {
    /// Voxels in all.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the field has no voxels (never, once built).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The collider header fields that locate this field: `axis` = lo, `grid` = 1 / voxel,
    /// `dims` = voxel counts and, in w, the first value's index in the cloth's volume data.
    pub(crate) fn header(&self, offset: u32) -> ([f32; 4], [f32; 4], [u32; 4]) {
        (
            [self.lo[0], self.lo[1], self.lo[2], 0.0],
            [
                1.0 / self.voxel[0],
                1.0 / self.voxel[1],
                1.0 / self.voxel[2],
                0.0,
            ],
            [self.dims[0], self.dims[1], self.dims[2], offset],
        )
    }
}

/// Linear interpolation as WGSL's `mix` computes it.
#[inline]
fn mix(a: f32, b: f32, t: f32) -> f32 {
    a * (1.0 - t) + b * t
}

/// The field of collider `c` (a mesh collider) at body point `b`: the distance and the unit
/// direction of its gradient, both in the body frame. `data` is the cloth's volume data.
pub fn sample(c: &GpuCollider, data: &[f32], b: Vec3) -> (f32, Vec3) {
    let n = [c.dims[0], c.dims[1], c.dims[2]];
    let inv = Vec3::new(c.grid[0], c.grid[1], c.grid[2]);
    let u = (b - Vec3::new(c.axis[0], c.axis[1], c.axis[2])) * inv - Vec3::splat(0.5);
    let top = Vec3::new((n[0] - 1) as f32, (n[1] - 1) as f32, (n[2] - 1) as f32);
    let uc = u.clamp(Vec3::ZERO, top);
    let i0 = [0, 1, 2].map(|k| (uc[k].floor() as u32).min(n[k].max(2) - 2));
    let f = uc - Vec3::new(i0[0] as f32, i0[1] as f32, i0[2] as f32);
    let (nx, nxy) = (n[0] as usize, (n[0] * n[1]) as usize);
    let base = c.dims[3] as usize + i0[2] as usize * nxy + i0[1] as usize * nx + i0[0] as usize;
    let at = |o: usize| data[base + o];
    let (v000, v100, v010, v110) = (at(0), at(1), at(nx), at(nx + 1));
    let (v001, v101, v011, v111) = (at(nxy), at(nxy + 1), at(nxy + nx), at(nxy + nx + 1));
    let x00 = mix(v000, v100, f.x);
    let x10 = mix(v010, v110, f.x);
    let x01 = mix(v001, v101, f.x);
    let x11 = mix(v011, v111, f.x);
    let y0 = mix(x00, x10, f.y);
    let y1 = mix(x01, x11, f.y);
    let d = mix(y0, y1, f.z);
    let gx = mix(
        mix(v100 - v000, v110 - v010, f.y),
        mix(v101 - v001, v111 - v011, f.y),
        f.z,
    );
    let gy = mix(x10 - x00, x11 - x01, f.z);
    let gz = y1 - y0;
    let out = (u - uc) / inv;
    let lo = out.length();
    if lo > 0.0 {
        return (d + lo, out / lo);
    }
    let g = Vec3::new(gx, gy, gz) * inv;
    let gl = g.length();
    if gl.is_nan() || gl <= crate::geometry::EPS_LEN {
        return (d, Vec3::Y);
    }
    (d, g / gl)
}

#[cfg(test)]
mod tests;
