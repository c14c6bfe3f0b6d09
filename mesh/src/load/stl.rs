//! STL (ASCII and binary) through `stl_io`, which merges the corners that are bit-for-bit
//! equal; STL has no UVs.

use std::path::Path;

use super::Loaded;
use crate::{Error, Mesh, Result};

pub(super) fn read(bytes: &[u8], path: &Path, stem: &str) -> Result<Loaded> {
    // A binary STL is an 80-byte header, a triangle count and 50 bytes a triangle: a count the
    // file cannot hold is a damaged file, refused before anything is allocated for it.
    if !bytes.starts_with(b"solid") {
        let Some(count) = bytes.get(80..84) else {
            return Err(Error::format(
                path,
                "not a readable STL file: shorter than a binary STL's header",
            ));
        };
        let n = u32::from_le_bytes(count.try_into().expect("four bytes")) as u64;
        if 84 + 50 * n > bytes.len() as u64 {
            return Err(Error::format(
                path,
                format!(
                    "not a readable STL file: it says {n} triangles but holds {} bytes",
                    bytes.len()
                ),
            ));
        }
    }
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| Error::format(path, format!("not a readable STL file: {e}")))?;
    let positions: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.0).collect();
    let triangles = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    Ok(Loaded {
        meshes: vec![Mesh {
            name: stem.to_string(),
            positions,
            triangles,
            uvs: None,
        }],
        ..Loaded::default()
    })
}
