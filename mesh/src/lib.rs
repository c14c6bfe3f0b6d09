//! Triangle meshes as cloth and distance fields take them: loaded from OBJ, glTF/GLB, PLY and
//! STL ([`load()`]), welded, checked and repaired ([`clean`]), or made by code ([`shapes`]).
//!
//! A [`Mesh`] is an indexed triangle list in the file's own units. Loading keeps the file's
//! vertices as they are (a vertex with two UVs on a seam is two vertices) and splits polygons
//! into triangles; [`clean::repair`] then welds coincident vertices, drops degenerate and
//! duplicate triangles and unused vertices, counts what it did, and keeps the map from the
//! file's vertices to the repaired ones, so a result can be written back in the file's
//! topology. Bad input (NaN coordinates, indices out of range, empty files, lines or points
//! only) is an [`Error`] that names the file, the object and the element; no input panics.
//! The crate knows no GPU.

pub mod clean;
mod error;
pub mod load;
pub mod shapes;

pub use clean::{Repair, RepairOptions, repair};
pub use error::{Error, Result};
pub use load::{Loaded, load, load_bytes};

/// The most vertices or triangles a mesh may have: indices are `u32` on the GPU.
pub const MAX_ELEMENTS: usize = u32::MAX as usize / 4;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// The object's name in the file (or the file's stem where it has none).
    pub name: String,
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Triangles, three vertex indices each, in the file's winding.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates, one per vertex, where the file has them.
    pub uvs: Option<Vec<[f32; 2]>>,
}

impl Mesh {
    /// A mesh from positions and triangles, checked by [`Mesh::validate`].
    pub fn new(
        name: impl Into<String>,
        positions: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Mesh> {
        let m = Mesh {
            name: name.into(),
            positions,
            triangles,
            uvs: None,
        };
        m.validate()?;
        Ok(m)
    }

    /// The axis-aligned bounds `(lo, hi)` of the vertices, `None` for a mesh with none.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }

    /// The total area of the triangles.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| triangle_area(self.corners(t)) as f64)
            .sum()
    }

    /// The three corner positions of a triangle.
    pub fn corners(&self, t: &[u32; 3]) -> [glam::Vec3; 3] {
        t.map(|i| glam::Vec3::from(self.positions[i as usize]))
    }

    /// Checks what every user of a mesh relies on: at least one triangle, finite coordinates,
    /// indices in range, UVs (if any) one per vertex, and at most [`MAX_ELEMENTS`] of each.
    pub fn validate(&self) -> Result<()> {
        let name = &self.name;
        if self.triangles.is_empty() {
            return Err(Error::Invalid(format!(
                "mesh {name:?} has no triangles (only points or lines, or nothing)"
            )));
        }
        if self.positions.len() > MAX_ELEMENTS || self.triangles.len() > MAX_ELEMENTS {
            return Err(Error::Invalid(format!(
                "mesh {name:?} has {} vertices and {} triangles: at most {MAX_ELEMENTS} of each",
                self.positions.len(),
                self.triangles.len()
            )));
        }
        if let Some((i, p)) = self
            .positions
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return Err(Error::Invalid(format!(
                "mesh {name:?}: vertex {i} is at ({}, {}, {}): coordinates must be finite",
                p[0], p[1], p[2]
            )));
        }
        let n = self.positions.len();
        if let Some((i, t)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
        {
            return Err(Error::Invalid(format!(
                "mesh {name:?}: triangle {i} names vertices {} {} {}, but there are {n} vertices",
                t[0], t[1], t[2]
            )));
        }
        if let Some(uv) = &self.uvs {
            if uv.len() != n {
                return Err(Error::Invalid(format!(
                    "mesh {name:?}: {} texture coordinates for {n} vertices",
                    uv.len()
                )));
            }
            if let Some(i) = uv.iter().position(|t| !t.iter().all(|c| c.is_finite())) {
                return Err(Error::Invalid(format!(
                    "mesh {name:?}: the texture coordinate of vertex {i} is not finite"
                )));
            }
        }
        Ok(())
    }

    /// The mesh with every vertex mapped through an affine transform (a column-major 4x4
    /// matrix); the winding is reversed where the transform mirrors, so that outward stays
    /// outward.
    pub fn transformed(&self, m: glam::Mat4) -> Mesh {
        let mut out = self.clone();
        for p in &mut out.positions {
            *p = m.transform_point3(glam::Vec3::from(*p)).to_array();
        }
        if m.determinant() < 0.0 {
            for t in &mut out.triangles {
                t.swap(1, 2);
            }
        }
        out
    }
}

/// The area of a triangle given by its corners.
pub fn triangle_area([a, b, c]: [glam::Vec3; 3]) -> f32 {
    0.5 * (b - a).cross(c - a).length()
}
