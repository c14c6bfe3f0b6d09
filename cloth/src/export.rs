//! Mesh frames (OBJ, binary PLY) and `stats.csv`.
//!
//! Every file is written through [`gpgpu_core::fsutil`], as every output of the workspace: under
//! a temporary name in the same folder, then published under the real name, so a crash or
//! Ctrl-C never leaves a half-written file there; an existing file is replaced only with
//! [`Overwrite::Replace`].

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use gpgpu_core::fsutil::AtomicFile;
pub use gpgpu_core::fsutil::Overwrite;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::metrics::FrameMetrics;
use crate::model::Cloth;

/// A triangle mesh of the cloth in world space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// World positions (local + origin, f64) of the particles in use: the nodes, then the
    /// particles split off them where the cloth tore.
    pub positions: Vec<[f64; 3]>,
    /// Unit per-vertex normals: area-weighted sums of the triangles' normals.
    pub normals: Vec<[f32; 3]>,
    /// `(x / (W - 1), y / (H - 1))`; 0 along a side of one particle. Empty for a mesh cloth
    /// whose file has none (the OBJ then names no texture coordinates).
    pub uvs: Vec<[f32; 2]>,
    /// Counter-clockwise seen from the normal; two per grid cell, torn or not.
    pub triangles: Vec<[u32; 3]>,
    /// Polyline segments for ropes (W or H = 1), which have no triangles.
    pub lines: Vec<[u32; 2]>,
}

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Ply,
}

impl MeshFormat {
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
        }
    }
}

impl Mesh {
    /// Triangulate the grid: cell (x, y) gives (00, 10, 11) and (00, 11, 01), the same split the
    /// wind pass uses, every cell of every sheet always (none between two sheets; UVs run over
    /// each sheet). Each corner is the particle that holds it, so where a
    /// torn cloth split a node the cells on each side of the crack reference their own copy
    /// and the mesh opens along the crack. Vertices are the particles in use, in slot order
    /// (the grid's nodes first, `y * W + x`).
    pub fn from_cloth(cloth: &Cloth) -> Mesh {
        let (w, h) = (cloth.width as usize, cloth.height as usize);
        let links = cloth.links();
        let used = cloth.particles();
        // vertex[slot]: the slot's vertex, for the slots in use.
        let mut vertex = vec![u32::MAX; cloth.len()];
        for (k, &i) in used.iter().enumerate() {
            vertex[i] = k as u32;
        }
        let positions = cloth.positions_world();
        let rows = (cloth.sheet_rows as usize).clamp(1, h.max(1));
        let uv = |n: usize| {
            let (x, y) = (n % w, (n / w) % rows);
            let h = rows;
            [
                if w > 1 {
                    x as f32 / (w - 1) as f32
                } else {
                    0.0
                },
                if h > 1 {
                    y as f32 / (h - 1) as f32
                } else {
                    0.0
                },
            ]
        };
        let uvs = used.iter().map(|&i| uv(links.node(i))).collect();
        let alive = &cloth.alive;
        let mut triangles = Vec::new();
        let mut lines = Vec::new();
        if w >= 2 && h >= 2 {
            use crate::topology::{NE, NW, SE, SW};
            let rows = (cloth.sheet_rows as usize).max(1);
            for y in (0..h - 1).filter(|y| (y + 1) % rows != 0) {
                for x in 0..w - 1 {
                    let n = y * w + x;
                    let c = |n: usize, q: u32| vertex[links.corner(n, q)];
                    let (i00, i10) = (c(n, SE), c(n + 1, SW));
                    let (i01, i11) = (c(n + w, NE), c(n + w + 1, NW));
                    triangles.push([i00, i10, i11]);
                    triangles.push([i00, i11, i01]);
                }
            }
        } else {
            let (bit, step) = if w >= 2 { (0, 1) } else { (2, w) };
            for (i, m) in alive.iter().enumerate().take(w * h - 1) {
                if m & (1 << bit) != 0 {
                    lines.push([i as u32, (i + step) as u32]);
                }
            }
        }
        // Normals from local positions (f32 precision is plenty for a direction, and local
        // coordinates keep it at 1e4 m too).
        let local: Vec<DVec3> = used
            .iter()
            .map(|&i| {
                let p = cloth.pos[i];
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            })
            .collect();
        let mut acc = vec![DVec3::ZERO; used.len()];
        for t in &triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let n = (local[b] - local[a]).cross(local[c] - local[a]);
            if n.is_finite() {
                acc[a] += n;
                acc[b] += n;
                acc[c] += n;
            }
        }
        let fallback = match cloth.scene().cloth.plane {
            crate::scene::Plane::Horizontal => [0.0, -1.0, 0.0],
            crate::scene::Plane::Vertical => [0.0, 0.0, 1.0],
        };
        let normals = acc
            .iter()
            .map(|n| {
                let l = n.length();
                if l > 1e-30 && l.is_finite() {
                    [(n.x / l) as f32, (n.y / l) as f32, (n.z / l) as f32]
                } else {
                    fallback
                }
            })
            .collect();
        Mesh {
            positions,
            normals,
            uvs,
            triangles,
            lines,
        }
    }

    /// Write as Wavefront OBJ (text; positions with 17 significant digits).
    pub fn write_obj(&self, path: impl AsRef<Path>, overwrite: Overwrite) -> Result<()> {
        atomic_write(path.as_ref(), overwrite, |f| {
            writeln!(f, "# gpgpu cloth frame")?;
            for p in &self.positions {
                writeln!(f, "v {:.17e} {:.17e} {:.17e}", p[0], p[1], p[2])?;
            }
            for t in &self.uvs {
                writeln!(f, "vt {} {}", t[0], t[1])?;
            }
            for n in &self.normals {
                writeln!(f, "vn {} {} {}", n[0], n[1], n[2])?;
            }
            // A mesh without texture coordinates (a user's file with none) names no `vt`.
            let uv = !self.uvs.is_empty();
            for t in &self.triangles {
                let [a, b, c] = t.map(|i| i + 1);
                if uv {
                    writeln!(f, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
                } else {
                    writeln!(f, "f {a}//{a} {b}//{b} {c}//{c}")?;
                }
            }
            for l in &self.lines {
                writeln!(f, "l {} {}", l[0] + 1, l[1] + 1)?;
            }
            Ok(())
        })
    }

    /// Write as binary little-endian PLY: double x y z, float nx ny nz s t (s t only where
    /// the mesh has UVs), int faces (and edges for ropes).
    pub fn write_ply(&self, path: impl AsRef<Path>, overwrite: Overwrite) -> Result<()> {
        atomic_write(path.as_ref(), overwrite, |f| {
            writeln!(f, "ply")?;
            writeln!(f, "format binary_little_endian 1.0")?;
            writeln!(f, "comment gpgpu cloth frame")?;
            writeln!(f, "element vertex {}", self.positions.len())?;
            for p in ["x", "y", "z"] {
                writeln!(f, "property double {p}")?;
            }
            // Texture coordinates only where the mesh has them.
            let uv = !self.uvs.is_empty();
            let props: &[&str] = if uv {
                &["nx", "ny", "nz", "s", "t"]
            } else {
                &["nx", "ny", "nz"]
            };
            for p in props {
                writeln!(f, "property float {p}")?;
            }
            writeln!(f, "element face {}", self.triangles.len())?;
            writeln!(f, "property list uchar int vertex_indices")?;
            if !self.lines.is_empty() {
                writeln!(f, "element edge {}", self.lines.len())?;
                writeln!(f, "property int vertex1")?;
                writeln!(f, "property int vertex2")?;
            }
            writeln!(f, "end_header")?;
            for i in 0..self.positions.len() {
                for v in self.positions[i] {
                    f.write_all(&v.to_le_bytes())?;
                }
                let n = self.normals.get(i).copied().unwrap_or([0.0; 3]);
                for v in n {
                    f.write_all(&v.to_le_bytes())?;
                }
                if uv {
                    let t = self.uvs.get(i).copied().unwrap_or([0.0; 2]);
                    for v in t {
                        f.write_all(&v.to_le_bytes())?;
                    }
                }
            }
            for t in &self.triangles {
                f.write_all(&[3u8])?;
                for i in t {
                    f.write_all(&(*i as i32).to_le_bytes())?;
                }
            }
            for l in &self.lines {
                for i in l {
                    f.write_all(&(*i as i32).to_le_bytes())?;
                }
            }
            Ok(())
        })
    }

    pub fn write(
        &self,
        path: impl AsRef<Path>,
        format: MeshFormat,
        overwrite: Overwrite,
    ) -> Result<()> {
        match format {
            MeshFormat::Obj => self.write_obj(path, overwrite),
            MeshFormat::Ply => self.write_ply(path, overwrite),
        }
    }
}

/// Writes `stats.csv` (or any name): a header, then one row per [`FrameMetrics`]. Rows go to a
/// temporary file; [`StatsWriter::finish`] publishes it under the real name. Dropped without
/// `finish`, the temporary file is removed and the real name is left as it was.
pub struct StatsWriter {
    file: AtomicFile,
    check: bool,
}

impl StatsWriter {
    pub fn create(path: impl AsRef<Path>, overwrite: Overwrite) -> Result<StatsWriter> {
        Self::create_for(path, overwrite, false)
    }

    /// With `self_collision`, the table has the checker's columns too
    /// ([`FrameMetrics::CSV_CHECK_HEADER`]).
    pub fn create_for(
        path: impl AsRef<Path>,
        overwrite: Overwrite,
        self_collision: bool,
    ) -> Result<StatsWriter> {
        let path = path.as_ref();
        let mut file = AtomicFile::create(path, overwrite).map_err(|e| io_err(path, e))?;
        let header = if self_collision {
            format!(
                "{},{}",
                FrameMetrics::CSV_HEADER,
                FrameMetrics::CSV_CHECK_HEADER
            )
        } else {
            FrameMetrics::CSV_HEADER.to_string()
        };
        writeln!(file.writer(), "{header}").map_err(|e| io_err(path, e))?;
        Ok(StatsWriter {
            file,
            check: self_collision,
        })
    }

    pub fn push(&mut self, m: &FrameMetrics) -> Result<()> {
        let row = if self.check {
            m.csv_row_with_check()
        } else {
            m.csv_row()
        };
        writeln!(self.file.writer(), "{row}").map_err(|e| io_err(self.file.path(), e))
    }

    /// Flush and publish under the real name.
    pub fn finish(self) -> Result<()> {
        let path = self.file.path().to_path_buf();
        self.file.commit().map_err(|e| io_err(&path, e))
    }
}

/// Write a whole stats table at once (atomically).
pub fn write_stats_csv(
    path: impl AsRef<Path>,
    rows: &[FrameMetrics],
    overwrite: Overwrite,
) -> Result<()> {
    atomic_write(path.as_ref(), overwrite, |f| {
        writeln!(f, "{}", FrameMetrics::CSV_HEADER)?;
        for m in rows {
            writeln!(f, "{}", m.csv_row())?;
        }
        Ok(())
    })
}

fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes through `body` atomically ([`gpgpu_core::fsutil::write_atomic_with`]).
fn atomic_write(
    path: &Path,
    overwrite: Overwrite,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    gpgpu_core::fsutil::write_atomic_with(path, overwrite, body).map_err(|e| io_err(path, e))
}
