//! Stanford PLY (ASCII, binary little- and big-endian) through `ply-rs-bw`: the `vertex`
//! element's `x y z` (and `u v`, `s t` or `texture_u texture_v` where present), the `face`
//! element's `vertex_indices` (or `vertex_index`) lists, polygons split into fans.

use std::path::Path;

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::{Loaded, fan};
use crate::{Error, Mesh, Result};

pub(super) fn read(bytes: &[u8], path: &Path, stem: &str) -> Result<Loaded> {
    let parser = Parser::<DefaultElement>::new();
    let header = parser
        .read_ply_header(&mut std::io::Cursor::new(bytes))
        .map_err(|e| Error::format(path, format!("not a readable PLY file: {e}")))?;
    // Every element takes at least one byte: a count beyond the file's size is a damaged
    // header, refused before anything is allocated for it.
    for (name, e) in &header.elements {
        if e.count > bytes.len() {
            return Err(Error::format(
                path,
                format!(
                    "the header promises {} {name} elements in a file of {} bytes",
                    e.count,
                    bytes.len()
                ),
            ));
        }
    }
    let ply = parser
        .read_ply(&mut std::io::Cursor::new(bytes))
        .map_err(|e| Error::format(path, format!("not a readable PLY file: {e}")))?;
    let Some(vertices) = ply.payload.get("vertex") else {
        return Err(Error::format(path, "the file has no vertex element"));
    };
    let mut positions = Vec::with_capacity(vertices.len());
    let mut uvs = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        let coord = |k: &str| {
            v.get(k).and_then(scalar).ok_or_else(|| {
                Error::format(path, format!("vertex {i} has no numeric property {k:?}"))
            })
        };
        positions.push([coord("x")? as f32, coord("y")? as f32, coord("z")? as f32]);
        let uv = [("u", "v"), ("s", "t"), ("texture_u", "texture_v")]
            .iter()
            .find_map(|(a, b)| {
                Some([
                    v.get(*a).and_then(scalar)? as f32,
                    v.get(*b).and_then(scalar)? as f32,
                ])
            });
        if let Some(uv) = uv {
            uvs.push(uv);
        }
    }
    let mut out = Loaded::default();
    let mut triangles = Vec::new();
    let (mut lines, mut points) = (0usize, 0usize);
    for (i, f) in ply.payload.get("face").into_iter().flatten().enumerate() {
        let Some(list) = f.get("vertex_indices").or_else(|| f.get("vertex_index")) else {
            return Err(Error::format(
                path,
                format!("face {i} has no vertex_indices list"),
            ));
        };
        let corners = indices(list).ok_or_else(|| {
            Error::format(
                path,
                format!("face {i}: vertex_indices is not a list of non-negative integers"),
            )
        })?;
        match corners.len() {
            0 | 1 => points += 1,
            2 => lines += 1,
            _ => out.polygons_split += fan(&corners, &mut triangles) as usize,
        }
    }
    if lines + points > 0 {
        out.skipped.push(format!(
            "{} faces of fewer than three corners",
            lines + points
        ));
    }
    let n = positions.len();
    out.meshes.push(Mesh {
        name: stem.to_string(),
        positions,
        triangles,
        uvs: (uvs.len() == n && n > 0).then_some(uvs),
    });
    Ok(out)
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

fn indices(p: &Property) -> Option<Vec<u32>> {
    fn conv<T: Copy + TryInto<u32>>(v: &[T]) -> Option<Vec<u32>> {
        v.iter().map(|&x| x.try_into().ok()).collect()
    }
    match p {
        Property::ListChar(v) => conv(v),
        Property::ListUChar(v) => conv(v),
        Property::ListShort(v) => conv(v),
        Property::ListUShort(v) => conv(v),
        Property::ListInt(v) => conv(v),
        Property::ListUInt(v) => Some(v.clone()),
        _ => None,
    }
}
