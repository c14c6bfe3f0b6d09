//! Wavefront OBJ through `tobj`: each `o` or `g` an object, one index per vertex (a corner whose
//! position and UV differ from another's is its own vertex), polygons split here so they can be
//! counted.

use std::path::Path;

use super::{Loaded, fan};
use crate::{Error, Mesh, Result};

pub(super) fn read(bytes: &[u8], path: &Path, stem: &str) -> Result<Loaded> {
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: false,
        ignore_points: false,
        ignore_lines: false,
    };
    let (models, _materials) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| Error::format(path, format!("not a readable OBJ file: {e}")))?;
    let mut out = Loaded::default();
    for (k, model) in models.iter().enumerate() {
        let m = &model.mesh;
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            if models.len() == 1 {
                stem.to_string()
            } else {
                format!("{stem}.{k}")
            }
        } else {
            model.name.clone()
        };
        if m.positions.len() % 3 != 0 {
            return Err(Error::format(
                path,
                format!("object {name:?}: a vertex with fewer than three coordinates"),
            ));
        }
        let positions: Vec<[f32; 3]> = m
            .positions
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let n = positions.len();
        let uvs = (m.texcoords.len() == 2 * n && n > 0)
            .then(|| m.texcoords.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
        let mut triangles = Vec::with_capacity(m.indices.len() / 3);
        let (mut lines, mut points) = (0usize, 0usize);
        if m.face_arities.is_empty() {
            if m.indices.len() % 3 != 0 {
                return Err(Error::format(
                    path,
                    format!("object {name:?}: faces are not triangles"),
                ));
            }
            triangles.extend(m.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        } else {
            let mut at = 0usize;
            for &a in &m.face_arities {
                let a = a as usize;
                let Some(corners) = m.indices.get(at..at + a) else {
                    return Err(Error::format(
                        path,
                        format!("object {name:?}: a face runs past the end of the indices"),
                    ));
                };
                at += a;
                match a {
                    1 => points += 1,
                    2 => lines += 1,
                    _ => out.polygons_split += fan(corners, &mut triangles) as usize,
                }
            }
        }
        if lines > 0 {
            out.skipped
                .push(format!("{lines} lines in object {name:?}"));
        }
        if points > 0 {
            out.skipped
                .push(format!("{points} points in object {name:?}"));
        }
        out.meshes.push(Mesh {
            name,
            positions,
            triangles,
            uvs,
        });
    }
    Ok(out)
}
