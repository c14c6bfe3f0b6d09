//! Welding, checking and repair: what a loaded mesh needs before it is a cloth or a collider.
//!
//! [`repair`] welds vertices closer than a tolerance (the seams a file splits for its UVs, the
//! corners STL and triangle soups repeat), drops triangles with two corners on one vertex or no
//! area and triangles repeated with the same three vertices, drops vertices no triangle uses, and
//! counts edges shared by more than two triangles (non-manifold) and by one (the boundary). It
//! keeps, for every input vertex, the vertex it became, so a result can be written back in the
//! input's own topology.

use std::collections::HashMap;

use crate::{Mesh, Result};

/// How close two vertices must be to become one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Weld {
    /// No welding.
    Off,
    /// Within this distance, in the mesh's units.
    Absolute(f32),
    /// Within this fraction of the diagonal of the mesh's bounding box.
    Relative(f32),
}

/// What [`repair`] does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RepairOptions {
    /// Vertex welding; by default within a millionth of the bounding box's diagonal.
    pub weld: Weld,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions {
            weld: Weld::Relative(1e-6),
        }
    }
}

/// A repaired mesh and what was done to it.
#[derive(Clone, Debug)]
pub struct Repair {
    /// The welded mesh without degenerate or duplicate triangles or unused vertices. Its UVs
    /// are kept where no weld joined vertices with different UVs, and dropped otherwise (they
    /// stay with the input's vertices, which [`Repair::source`] maps).
    pub mesh: Mesh,
    /// For every input vertex, the vertex of [`Repair::mesh`] it became; `u32::MAX` for a
    /// vertex no triangle used.
    pub source: Vec<u32>,
    /// For every triangle of [`Repair::mesh`], the input triangle it is.
    pub source_triangles: Vec<u32>,
    /// The tolerance welding used, in mesh units (0 when off).
    pub weld_tolerance: f32,
    /// Input vertices merged into another.
    pub welded: usize,
    /// Triangles dropped for two corners on one vertex or no area.
    pub degenerate: usize,
    /// Triangles dropped for repeating an earlier one's three vertices (in either winding).
    pub duplicate: usize,
    /// Vertices dropped because no triangle used them.
    pub isolated: usize,
    /// Edges of more than two triangles (kept, counted).
    pub non_manifold_edges: usize,
    /// Edges of one triangle: the mesh's border (0 for a closed mesh).
    pub boundary_edges: usize,
}

impl Repair {
    /// What was done, in words (for a command's summary).
    pub fn summary(&self) -> String {
        format!(
            "{} vertices and {} triangles; welded {} vertices (within {:.3e}), dropped {} degenerate and {} duplicate triangles and {} unused vertices; {} boundary and {} non-manifold edges",
            self.mesh.positions.len(),
            self.mesh.triangles.len(),
            self.welded,
            self.weld_tolerance,
            self.degenerate,
            self.duplicate,
            self.isolated,
            self.boundary_edges,
            self.non_manifold_edges
        )
    }
}

/// Welds, checks and repairs a mesh (see the module's doc). Fails where the mesh is invalid
/// ([`Mesh::validate`]) or where nothing is left of it.
pub fn repair(mesh: &Mesh, opts: &RepairOptions) -> Result<Repair> {
    mesh.validate()?;
    let tol = match opts.weld {
        Weld::Off => 0.0,
        Weld::Absolute(t) => t.max(0.0),
        Weld::Relative(r) => {
            let (lo, hi) = mesh.bounds().expect("a valid mesh has vertices");
            let d = glam::Vec3::from(hi) - glam::Vec3::from(lo);
            r.max(0.0) * d.length()
        }
    };
    let rep = if matches!(opts.weld, Weld::Off) {
        (0..mesh.positions.len() as u32).collect()
    } else {
        weld(&mesh.positions, tol)
    };
    let welded = rep
        .iter()
        .enumerate()
        .filter(|&(i, &r)| r as usize != i)
        .count();

    // Triangles on the welded vertices, without degenerate ones.
    let mut degenerate = 0;
    let mut kept: Vec<(u32, [u32; 3])> = Vec::with_capacity(mesh.triangles.len());
    for (i, t) in mesh.triangles.iter().enumerate() {
        let t = t.map(|v| rep[v as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || no_area(mesh, &t) {
            degenerate += 1;
        } else {
            kept.push((i as u32, t));
        }
    }
    // Repeats of a triangle's vertex set: the first one stays.
    let mut keys: Vec<([u32; 3], u32)> = kept
        .iter()
        .enumerate()
        .map(|(k, (_, t))| {
            let mut s = *t;
            s.sort_unstable();
            (s, k as u32)
        })
        .collect();
    keys.sort_unstable();
    let mut drop = vec![false; kept.len()];
    for w in keys.windows(2) {
        if w[0].0 == w[1].0 {
            drop[w[1].1 as usize] = true;
        }
    }
    let duplicate = drop.iter().filter(|&&d| d).count();
    let mut k = 0;
    kept.retain(|_| {
        k += 1;
        !drop[k - 1]
    });

    // Vertices in first-use order of the representatives, unused ones dropped.
    let mut index = vec![u32::MAX; mesh.positions.len()];
    let mut positions = Vec::new();
    let mut first = Vec::new();
    for (_, t) in &kept {
        for &v in t {
            if index[v as usize] == u32::MAX {
                index[v as usize] = positions.len() as u32;
                positions.push(mesh.positions[v as usize]);
                first.push(v);
            }
        }
    }
    let representatives = rep
        .iter()
        .enumerate()
        .filter(|&(i, &r)| r as usize == i)
        .count();
    let isolated = representatives - positions.len();
    let triangles: Vec<[u32; 3]> = kept
        .iter()
        .map(|(_, t)| t.map(|v| index[v as usize]))
        .collect();
    let source: Vec<u32> = rep.iter().map(|&r| index[r as usize]).collect();
    let uvs = mesh.uvs.as_ref().and_then(|uv| {
        let mut out = vec![[f32::NAN; 2]; positions.len()];
        for (i, &s) in source.iter().enumerate() {
            if s == u32::MAX {
                continue;
            }
            let o = &mut out[s as usize];
            if o[0].is_nan() {
                *o = uv[i];
            } else if *o != uv[i] {
                return None;
            }
        }
        Some(out)
    });
    let (boundary_edges, non_manifold_edges) = edge_counts(&triangles);
    let out = Mesh {
        name: mesh.name.clone(),
        positions,
        triangles,
        uvs,
    };
    out.validate()?;
    Ok(Repair {
        mesh: out,
        source,
        source_triangles: kept.iter().map(|(i, _)| *i).collect(),
        weld_tolerance: tol,
        welded,
        degenerate,
        duplicate,
        isolated,
        non_manifold_edges,
        boundary_edges,
    })
}

/// Whether a triangle's corners are collinear to f32 precision: its area at most 1e-7 of the
/// square of its longest edge.
fn no_area(mesh: &Mesh, t: &[u32; 3]) -> bool {
    let [a, b, c] = t.map(|v| glam::DVec3::from(mesh.positions[v as usize].map(f64::from)));
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    (b - a).cross(c - a).length() <= 1e-7 * longest
}

/// Each vertex's representative: the first vertex (in index order) within `tol` of it that is
/// its own representative, or itself. Cells of side `2 tol` hash the representatives, so a ball
/// of radius `tol` meets at most 8 cells.
pub fn weld(positions: &[[f32; 3]], tol: f32) -> Vec<u32> {
    let mut rep = Vec::with_capacity(positions.len());
    if tol <= 0.0 || !tol.is_finite() {
        let mut seen: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
        for (i, p) in positions.iter().enumerate() {
            // -0.0 and +0.0 are one place.
            let key = p.map(|c| (c + 0.0).to_bits());
            rep.push(*seen.entry(key).or_insert(i as u32));
        }
        return rep;
    }
    let cell = 2.0 * tol as f64;
    let tol2 = (tol as f64) * (tol as f64);
    let mut heads: HashMap<[i64; 3], u32> = HashMap::with_capacity(positions.len());
    let mut next: Vec<u32> = vec![u32::MAX; positions.len()];
    for (i, p) in positions.iter().enumerate() {
        let q = p.map(|c| c as f64 / cell);
        let c = q.map(|v| v.floor() as i64);
        // Per axis the ball reaches the neighbour on the side of the cell the point is nearer.
        let side = [0, 1, 2].map(|k| if q[k] - c[k] as f64 >= 0.5 { 1 } else { -1 });
        let mut found = u32::MAX;
        for m in 0..8 {
            let key = [0, 1, 2].map(|k| c[k] + if m >> k & 1 == 1 { side[k] } else { 0 });
            let mut j = heads.get(&key).copied().unwrap_or(u32::MAX);
            while j != u32::MAX {
                let r = positions[j as usize];
                let d2: f64 = (0..3).map(|k| (r[k] as f64 - p[k] as f64).powi(2)).sum();
                if d2 <= tol2 {
                    found = found.min(j);
                }
                j = next[j as usize];
            }
        }
        if found == u32::MAX {
            let head = heads.entry(c).or_insert(u32::MAX);
            next[i] = *head;
            *head = i as u32;
            rep.push(i as u32);
        } else {
            rep.push(found);
        }
    }
    rep
}

/// Edges of one triangle and edges of more than two.
fn edge_counts(triangles: &[[u32; 3]]) -> (usize, usize) {
    let mut edges: Vec<u64> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| ((a.min(b) as u64) << 32) | a.max(b) as u64)
        .collect();
    edges.sort_unstable();
    let (mut boundary, mut non_manifold) = (0, 0);
    for run in edges.chunk_by(|a, b| a == b) {
        match run.len() {
            1 => boundary += 1,
            2 => {}
            _ => non_manifold += 1,
        }
    }
    (boundary, non_manifold)
}
