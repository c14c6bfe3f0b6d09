//! A mesh cloth's state in the file's own topology: the file's vertex order, faces and UVs,
//! the welded seams split again, with normals, as the [`crate::Mesh`] that the grid cloth's
//! writers (OBJ, PLY) take.

use glam::DVec3;

use super::model::MeshCloth;
use crate::export::Mesh;
use crate::model::NONE;

/// The cloth as the input file had it: vertex `k` of the result is file vertex `k` (where it
/// was welded, at its particle's place; where no triangle used it, at its rest place), the
/// file's triangles, its UVs (none where it had none), and normals averaged over the welded
/// mesh, so a seam split for its UVs is smooth.
pub fn frame_mesh(cloth: &MeshCloth) -> Mesh {
    let t = &cloth.topology;
    let local: Vec<DVec3> = cloth
        .pos
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    let mut acc = vec![DVec3::ZERO; local.len()];
    for tri in &cloth.triangles {
        let [a, b, c] = tri.map(|i| i as usize);
        let n = (local[b] - local[a]).cross(local[c] - local[a]);
        if n.is_finite() {
            acc[a] += n;
            acc[b] += n;
            acc[c] += n;
        }
    }
    let unit = |n: DVec3| {
        let l = n.length();
        if l > 1e-30 && l.is_finite() {
            [(n.x / l) as f32, (n.y / l) as f32, (n.z / l) as f32]
        } else {
            [0.0, 1.0, 0.0]
        }
    };
    let mut positions = Vec::with_capacity(t.source.len());
    let mut normals = Vec::with_capacity(t.source.len());
    for (k, &s) in t.source.iter().enumerate() {
        if s == NONE {
            positions.push(t.rest_world[k]);
            normals.push([0.0, 1.0, 0.0]);
        } else {
            positions.push(cloth.world(s as usize));
            normals.push(unit(acc[s as usize]));
        }
    }
    Mesh {
        positions,
        normals,
        uvs: t.uvs.clone().unwrap_or_default(),
        triangles: t.triangles.clone(),
        lines: Vec::new(),
    }
}
