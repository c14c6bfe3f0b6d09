//! Meshes from files: OBJ, glTF and GLB, PLY (ASCII and binary) and STL (ASCII and binary).
//!
//! Each object of a file is its own [`Mesh`] (an OBJ `o`/`g`, a glTF node's primitive with the
//! node's world transform applied, a PLY or STL file). Polygons are split into triangle fans and
//! counted. Vertices are kept as the file has them; welding is [`crate::clean`]'s. Every mesh is
//! checked by [`Mesh::validate`] before it is returned.

mod gltf;
mod obj;
mod ply;
mod stl;

use std::path::Path;

use crate::{Error, Mesh, Result};

/// The file formats [`load`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ.
    Obj,
    /// glTF 2.0, JSON (`.gltf`) or binary (`.glb`).
    Gltf,
    /// Stanford PLY.
    Ply,
    /// STL.
    Stl,
}

impl Format {
    /// The format a file name's extension names.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("gltf" | "glb") => Ok(Format::Gltf),
            Some("ply") => Ok(Format::Ply),
            Some("stl") => Ok(Format::Stl),
            _ => Err(Error::format(
                path,
                "not a mesh file this tool reads: the name must end in .obj, .gltf, .glb, .ply or .stl",
            )),
        }
    }
}

/// What a file held.
#[derive(Clone, Debug, Default)]
pub struct Loaded {
    /// The file's objects, each a mesh, in file order.
    pub meshes: Vec<Mesh>,
    /// Polygons of more than three corners split into triangles.
    pub polygons_split: usize,
    /// What was in the file but is not a triangle mesh and was left out (lines, points), in
    /// words.
    pub skipped: Vec<String>,
}

impl Loaded {
    /// Every object as one mesh named `name` (a surface made of several objects, as a distance
    /// field or a collider takes it). UVs are dropped.
    pub fn merged(&self, name: impl Into<String>) -> Mesh {
        let mut whole = Mesh {
            name: name.into(),
            ..Mesh::default()
        };
        for m in &self.meshes {
            let base = whole.positions.len() as u32;
            whole.positions.extend(&m.positions);
            whole
                .triangles
                .extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
        }
        whole
    }
}

/// Reads every object of a mesh file, its format from the extension.
pub fn load(path: &Path) -> Result<Loaded> {
    let format = Format::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_bytes(&bytes, format, path)
}

/// Reads the objects of a mesh file already in memory; `path` names it in errors, and its folder
/// is where a `.gltf` file's external buffers are looked for.
pub fn load_bytes(bytes: &[u8], format: Format, path: &Path) -> Result<Loaded> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::format(path, "the file is empty"));
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("mesh")
        .to_string();
    let mut loaded = match format {
        Format::Obj => obj::read(bytes, path, &stem)?,
        Format::Gltf => gltf::read(bytes, path, &stem)?,
        Format::Ply => ply::read(bytes, path, &stem)?,
        Format::Stl => stl::read(bytes, path, &stem)?,
    };
    loaded.meshes.retain(|m| !m.triangles.is_empty());
    if loaded.meshes.is_empty() {
        let what = if loaded.skipped.is_empty() {
            String::new()
        } else {
            format!(" (it has {})", loaded.skipped.join(", "))
        };
        return Err(Error::format(
            path,
            format!("the file has no triangles{what}"),
        ));
    }
    for m in &loaded.meshes {
        m.validate()
            .map_err(|e| Error::format(path, e.to_string()))?;
    }
    Ok(loaded)
}

/// Splits one polygon (its corners' vertex indices) into a triangle fan, appending to `out`;
/// returns whether it had more than three corners. Polygons of fewer than three are dropped by
/// the caller, which counts them.
pub(crate) fn fan(corners: &[u32], out: &mut Vec<[u32; 3]>) -> bool {
    for k in 1..corners.len().saturating_sub(1) {
        out.push([corners[0], corners[k], corners[k + 1]]);
    }
    corners.len() > 3
}
