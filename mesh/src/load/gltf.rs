//! glTF 2.0 (`.gltf` with embedded or external buffers, `.glb`) through the `gltf` crate: each
//! primitive of each mesh node of the default scene (or of every scene's nodes where none is
//! named default) is an object, its positions in world space (the node's transform applied),
//! its first UV set kept. Strips and fans become triangle lists; lines and points are left out
//! and named.

use std::path::Path;

use base64::Engine as _;
use gltf::mesh::Mode;

use super::Loaded;
use crate::{Error, Mesh, Result};

pub(super) fn read(bytes: &[u8], path: &Path, stem: &str) -> Result<Loaded> {
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice(bytes)
        .map_err(|e| Error::format(path, format!("not a readable glTF file: {e}")))?;
    let buffers = buffers(&document, blob, path)?;
    let mut out = Loaded::default();
    let roots: Vec<gltf::Node> = match document.default_scene() {
        Some(s) => s.nodes().collect(),
        None => document.scenes().flat_map(|s| s.nodes()).collect(),
    };
    let mut stack: Vec<(gltf::Node, glam::Mat4)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, glam::Mat4::IDENTITY))
        .collect();
    // A node graph with a cycle is invalid glTF; the visit count bounds the walk anyway.
    let mut visits = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visits += 1;
        if visits > document.nodes().len() * 4 + 16 {
            return Err(Error::format(path, "the node hierarchy has a cycle"));
        }
        let world = parent * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world));
        }
        let Some(mesh) = node.mesh() else { continue };
        let base = node
            .name()
            .or(mesh.name())
            .map(String::from)
            .unwrap_or_else(|| format!("{stem}.{}", mesh.index()));
        let count = mesh.primitives().len();
        for prim in mesh.primitives() {
            let name = if count == 1 {
                base.clone()
            } else {
                format!("{base}.{}", prim.index())
            };
            let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
            let reader = prim.reader(get);
            let Some(pos) = reader.read_positions() else {
                out.skipped
                    .push(format!("a primitive without positions in {name:?}"));
                continue;
            };
            let positions: Vec<[f32; 3]> = pos.collect();
            if positions.len()
                != prim
                    .get(&gltf::Semantic::Positions)
                    .map_or(0, |a| a.count())
            {
                return Err(Error::format(
                    path,
                    format!("{name:?}: the positions run past the end of their buffer"),
                ));
            }
            let n = positions.len() as u32;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n).collect(),
            };
            if let Some(a) = prim.indices()
                && a.count() != indices.len()
            {
                return Err(Error::format(
                    path,
                    format!("{name:?}: the indices run past the end of their buffer"),
                ));
            }
            let triangles: Vec<[u32; 3]> = match prim.mode() {
                Mode::Triangles => indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect(),
                Mode::TriangleStrip => (2..indices.len())
                    .map(|k| {
                        let (a, b, c) = (indices[k - 2], indices[k - 1], indices[k]);
                        if k % 2 == 0 { [a, b, c] } else { [b, a, c] }
                    })
                    .collect(),
                Mode::TriangleFan => (2..indices.len())
                    .map(|k| [indices[0], indices[k - 1], indices[k]])
                    .collect(),
                Mode::Points => {
                    out.skipped.push(format!("points in {name:?}"));
                    continue;
                }
                Mode::Lines | Mode::LineLoop | Mode::LineStrip => {
                    out.skipped.push(format!("lines in {name:?}"));
                    continue;
                }
            };
            let uvs = reader
                .read_tex_coords(0)
                .map(|t| t.into_f32().collect::<Vec<_>>())
                .filter(|t| t.len() == positions.len());
            let local = Mesh {
                name,
                positions,
                triangles,
                uvs,
            };
            out.meshes.push(if world == glam::Mat4::IDENTITY {
                local
            } else {
                local.transformed(world)
            });
        }
    }
    Ok(out)
}

/// The file's buffers: a GLB's binary chunk, `data:` URIs, or files beside the `.gltf`.
fn buffers(doc: &gltf::Document, mut blob: Option<Vec<u8>>, path: &Path) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for b in doc.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                Error::format(
                    path,
                    "a buffer names the binary chunk, which the file lacks",
                )
            })?,
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let Some((_, data)) = rest.split_once(";base64,") else {
                        return Err(Error::format(path, "a data URI buffer that is not base64"));
                    };
                    base64::engine::general_purpose::STANDARD
                        .decode(data)
                        .map_err(|e| Error::format(path, format!("a data URI buffer: {e}")))?
                } else {
                    let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                    std::fs::read(&file).map_err(|source| Error::Io { path: file, source })?
                }
            }
        };
        if data.len() < b.length() {
            return Err(Error::format(
                path,
                format!(
                    "buffer {} holds {} bytes, but the file says {}",
                    b.index(),
                    data.len(),
                    b.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}
