//! The built mesh cloth: particles (the welded vertices), constraints (stretch on every edge,
//! bending across every interior edge), their colouring and adjacency, pins, colliders, and
//! the map back to the file's own vertices.

use std::path::PathBuf;

use glam::{DVec3, Vec3};

use super::bending::dihedral;
use super::scene::{BendingModel, BuiltinShape, MeshScene};
use crate::error::{Error, Result};
use crate::model::{GpuCollider, HostCollider, NONE, PinGroup, PinOffset};

gpgpu_core::host_struct! {
    /// A stretch constraint between particles `i` and `j` (mesh.wgsl's `Edge`).
    #[derive(Debug, Default, PartialEq)]
    pub struct Edge {
        pub i: u32,
        pub j: u32,
        /// Rest length, m.
        pub rest: f32,
        /// XPBD compliance, m/N.
        pub compliance: f32,
    }
}

gpgpu_core::host_struct! {
    /// A bending constraint across an interior edge (mesh.wgsl's `Bend`): the hinge
    /// `[e0, e1, a, b]` of [`super::bending::dihedral`].
    #[derive(Debug, Default, PartialEq)]
    pub struct Bend {
        pub v: [u32; 4],
        /// Rest dihedral angle, rad.
        pub rest: f32,
        /// XPBD compliance, 1/(N m).
        pub compliance: f32,
        pub pad0: f32,
        pub pad1: f32,
    }
}

gpgpu_core::host_struct! {
    /// Per-substep uniform of the mesh passes (mesh.wgsl's `MeshParams`).
    #[derive(Debug, Default, PartialEq)]
    pub struct MeshParams {
        /// Particles.
        pub n: u32,
        pub collider_count: u32,
        /// Substep length, s.
        pub h: f32,
        /// Verlet damping factor per substep, `1 - exp(-rate h)`.
        pub damping: f32,
        /// Jacobi over-relaxation (1 for Gauss-Seidel).
        pub omega: f32,
        /// Collision thickness, m.
        pub thickness: f32,
        /// `1 / h^2`, which turns a compliance into XPBD's `alpha~`.
        pub inv_h2: f32,
        pub pad0: u32,
        /// xyz: gravity, m/s^2.
        pub gravity: [f32; 4],
    }
}

/// The constraints, ordered by colour, and what the Jacobi solver gathers per particle.
///
/// Gauss-Seidel solves colour by colour: no two constraints of a colour share a particle, so
/// a colour is one parallel pass; stretch colours first, then bending colours. Jacobi solves
/// every particle at once from the previous iterate, gathering its constraints through the
/// adjacency lists, with mass splitting by `split` (the grid cloth's [`crate::cpu::kernels::jacobi`]).
#[derive(Clone, Debug, Default)]
pub struct Constraints {
    pub edges: Vec<Edge>,
    /// `(first, count)` of each stretch colour in `edges`.
    pub edge_colours: Vec<[u32; 2]>,
    pub bends: Vec<Bend>,
    /// `(first, count)` of each bending colour in `bends`.
    pub bend_colours: Vec<[u32; 2]>,
    /// Particle `i`'s edges are `edge_adj[edge_adj_start[i]..edge_adj_start[i + 1]]`, each
    /// `(other particle, edge index)`.
    pub edge_adj_start: Vec<u32>,
    pub edge_adj: Vec<[u32; 2]>,
    /// Particle `i`'s hinges, each `bend index * 4 + its role` (its place in [`Bend::v`]).
    pub bend_adj_start: Vec<u32>,
    pub bend_adj: Vec<u32>,
    /// The Jacobi mass-splitting count: constraints of the particle, at least 1.
    pub split: Vec<f32>,
}

impl Constraints {
    /// Colours and indexes `edges` and `bends` of `n` particles.
    pub fn new(n: usize, edges: Vec<Edge>, bends: Vec<Bend>) -> Constraints {
        let (edges, edge_colours) = colour(n, edges, |e| vec![e.i, e.j]);
        let (bends, bend_colours) = colour(n, bends, |b| b.v.to_vec());
        let (edge_adj_start, edge_adj) = csr(
            n,
            edges
                .iter()
                .enumerate()
                .flat_map(|(k, e)| [(e.i, [e.j, k as u32]), (e.j, [e.i, k as u32])]),
        );
        let (bend_adj_start, bend_adj) = csr(
            n,
            bends
                .iter()
                .enumerate()
                .flat_map(|(k, b)| (0..4).map(move |r| (b.v[r], k as u32 * 4 + r as u32))),
        );
        let split = (0..n)
            .map(|i| {
                let c = edge_adj_start[i + 1] - edge_adj_start[i] + bend_adj_start[i + 1]
                    - bend_adj_start[i];
                (c as f32).max(1.0)
            })
            .collect();
        Constraints {
            edges,
            edge_colours,
            bends,
            bend_colours,
            edge_adj_start,
            edge_adj,
            bend_adj_start,
            bend_adj,
            split,
        }
    }

    /// Colours in all (stretch and bending).
    pub fn colours(&self) -> usize {
        self.edge_colours.len() + self.bend_colours.len()
    }
}

/// Greedy colouring: each item takes the smallest colour none of its particles has yet; the
/// items come back sorted by colour with each colour's `(first, count)`.
fn colour<T: Copy>(
    n: usize,
    items: Vec<T>,
    verts: impl Fn(&T) -> Vec<u32>,
) -> (Vec<T>, Vec<[u32; 2]>) {
    let mut used: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut colour_of = Vec::with_capacity(items.len());
    let mut count: Vec<u32> = Vec::new();
    for it in &items {
        let vs = verts(it);
        let mut c = 0u32;
        while vs.iter().any(|&v| used[v as usize].contains(&c)) {
            c += 1;
        }
        for &v in &vs {
            used[v as usize].push(c);
        }
        if c as usize >= count.len() {
            count.resize(c as usize + 1, 0);
        }
        count[c as usize] += 1;
        colour_of.push(c);
    }
    let mut first = vec![0u32; count.len()];
    for c in 1..count.len() {
        first[c] = first[c - 1] + count[c - 1];
    }
    let ranges = first.iter().zip(&count).map(|(&f, &k)| [f, k]).collect();
    let mut at = first;
    let mut out: Vec<Option<T>> = vec![None; items.len()];
    for (it, c) in items.into_iter().zip(colour_of) {
        out[at[c as usize] as usize] = Some(it);
        at[c as usize] += 1;
    }
    (
        out.into_iter()
            .map(|x| x.expect("every slot filled"))
            .collect(),
        ranges,
    )
}

/// A compressed adjacency list of `n` rows from `(row, value)` pairs, each row in pair order.
fn csr<V: Copy + Default>(
    n: usize,
    pairs: impl Iterator<Item = (u32, V)> + Clone,
) -> (Vec<u32>, Vec<V>) {
    let mut start = vec![0u32; n + 1];
    for (r, _) in pairs.clone() {
        start[r as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut at = start.clone();
    let mut vals = vec![V::default(); start[n] as usize];
    for (r, v) in pairs {
        vals[at[r as usize] as usize] = v;
        at[r as usize] += 1;
    }
    (start, vals)
}

/// The file's own topology, to write results back in: its vertex order, faces and UVs.
#[derive(Clone, Debug)]
pub struct SourceTopology {
    /// For every file vertex, the particle it became (`NONE`: no triangle used it).
    pub source: Vec<u32>,
    /// Every file vertex at rest, world coordinates (where unused vertices stay).
    pub rest_world: Vec<[f64; 3]>,
    /// The file's triangles (quads split), in file vertex indices and the file's winding.
    pub triangles: Vec<[u32; 3]>,
    /// The file's texture coordinates, one per file vertex, where it has them.
    pub uvs: Option<Vec<[f32; 2]>>,
}

/// What welding and repair did to the input mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RepairCounts {
    pub file_vertices: usize,
    pub file_triangles: usize,
    pub welded: usize,
    pub degenerate: usize,
    pub duplicate: usize,
    pub isolated: usize,
    pub boundary_edges: usize,
    pub polygons_split: usize,
}

/// How long [`MeshCloth::build`] took, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BuildTimes {
    /// Reading (or making) the mesh, then welding and repairing it.
    pub load_weld: std::time::Duration,
    /// Masses, constraints, hinges, colouring, adjacency and pins.
    pub constraints: std::time::Duration,
}

/// A mesh cloth ready to step. Positions are f32 relative to `origin` (f64, world), as the
/// grid cloth's ([`crate::model::Cloth`]).
///
/// | buffer      | element      | meaning                                                   |
/// |-------------|--------------|-----------------------------------------------------------|
/// | `pos`       | `vec4<f32>`  | xyz local position; w inverse mass now (0 = held by a pin) |
/// | `prev`      | `vec4<f32>`  | xyz position at the start of the substep; w 0             |
/// | `rest`      | `vec4<f32>`  | xyz local rest position; w inverse mass when free, 1/kg   |
/// | `pin_group` | `u32`        | pin group or `NONE`                                       |
#[derive(Clone, Debug)]
pub struct MeshCloth {
    pub origin: [f64; 3],
    pub pos: Vec<[f32; 4]>,
    pub prev: Vec<[f32; 4]>,
    pub rest: Vec<[f32; 4]>,
    pub pin_group: Vec<u32>,
    /// The welded triangles, in particle indices.
    pub triangles: Vec<[u32; 3]>,
    /// Particle masses, kg.
    pub mass: Vec<f32>,
    pub constraints: Constraints,
    pub topology: SourceTopology,
    pub repair: RepairCounts,
    pub times: BuildTimes,
    pub scene: MeshScene,
    pub(crate) pins: Vec<PinGroup>,
    pub(crate) colliders: Vec<HostCollider>,
}

/// What a substep needs besides the state buffers.
#[derive(Clone, Debug)]
pub struct MeshInputs {
    pub params: MeshParams,
    pub colliders: Vec<GpuCollider>,
    pub pin_offsets: Vec<PinOffset>,
}

/// The input mesh of a scene: loaded from its file or made by code, before any repair.
pub fn source_mesh(scene: &MeshScene) -> Result<(mesh::Mesh, usize)> {
    let c = &scene.cloth;
    if let Some(b) = &c.builtin {
        let h = b.height.unwrap_or(b.size);
        let r = b.resolution;
        let m = match b.shape {
            BuiltinShape::Square => mesh::shapes::delaunay_square(b.size, r, b.grading, b.seed),
            BuiltinShape::Disc => mesh::shapes::delaunay_disc(b.size, r, b.seed),
            BuiltinShape::Cylinder => {
                let rows =
                    ((r as f32 * h / (std::f32::consts::TAU * b.size)).round() as u32 + 1).max(2);
                mesh::shapes::cylinder(b.size, h, r, rows)
            }
            BuiltinShape::Grid => {
                let ny = (((r - 1) as f32 * h / b.size).round() as u32 + 1).max(2);
                mesh::shapes::grid(r, ny, b.size, h)
            }
        };
        return Ok((m, 0));
    }
    let rel = c.mesh.clone().expect("validated: a mesh or a builtin");
    let path: PathBuf = match &scene.base_dir {
        Some(d) if rel.is_relative() => d.join(&rel),
        _ => rel,
    };
    let loaded = mesh::load(&path)?;
    let names: Vec<String> = loaded.meshes.iter().map(|m| m.name.clone()).collect();
    let pick = match &c.object {
        None if loaded.meshes.len() == 1 => 0,
        None => {
            return Err(Error::InvalidArgument(format!(
                "{}: the file holds {} objects ({}); name one with cloth.object",
                path.display(),
                names.len(),
                names.join(", ")
            )));
        }
        Some(o) => match names.iter().position(|n| n == o) {
            Some(k) => k,
            None => match o.parse::<usize>() {
                Ok(k) if k < names.len() => k,
                _ => {
                    return Err(Error::InvalidArgument(format!(
                        "{}: no object {o:?}; the file holds {}",
                        path.display(),
                        names.join(", ")
                    )));
                }
            },
        },
    };
    let split = loaded.polygons_split;
    Ok((
        loaded.meshes.into_iter().nth(pick).expect("index checked"),
        split,
    ))
}

impl MeshCloth {
    /// Loads (or makes), welds, repairs and builds the scene's cloth. A mesh with an edge of
    /// more than two triangles is refused: a cloth's hinge has two sides.
    pub fn build(scene: &MeshScene) -> Result<MeshCloth> {
        scene.validate()?;
        let started = std::time::Instant::now();
        let (input, polygons_split) = source_mesh(scene)?;
        let opts = mesh::RepairOptions {
            weld: match scene.cloth.weld {
                Some(t) => mesh::clean::Weld::Absolute(t),
                None => mesh::RepairOptions::default().weld,
            },
        };
        let rep = mesh::repair(&input, &opts)?;
        if rep.non_manifold_edges > 0 {
            let (a, b, k) = first_non_manifold(&rep.mesh.triangles);
            let file_vertex = |p: u32| rep.source.iter().position(|&s| s == p).unwrap_or(0);
            return Err(Error::InvalidArgument(format!(
                "mesh {:?} has {} non-manifold edges (the edge between file vertices {} and {} \
                 is shared by {k} triangles): a cloth needs every edge on at most two triangles; \
                 split the mesh there or remove the extra faces",
                input.name,
                rep.non_manifold_edges,
                file_vertex(a),
                file_vertex(b)
            )));
        }
        let load_weld = started.elapsed();
        let c = &scene.cloth;
        let [rx, ry, rz] = c.rotate.map(|d| (d as f64).to_radians());
        let rot = glam::DMat3::from_rotation_z(rz)
            * glam::DMat3::from_rotation_y(ry)
            * glam::DMat3::from_rotation_x(rx);
        let scale = c.scale as f64;
        let origin = c.translate;
        let o = DVec3::from(origin);
        let place = |p: [f32; 3]| rot * (DVec3::from(p.map(f64::from)) * scale);
        let local: Vec<Vec3> = rep
            .mesh
            .positions
            .iter()
            .map(|&p| place(p).as_vec3())
            .collect();
        let rest_world: Vec<[f64; 3]> = input
            .positions
            .iter()
            .map(|&p| (o + place(p)).to_array())
            .collect();
        let n = local.len();
        let tris = rep.mesh.triangles.clone();

        // Masses: a third of each triangle's area to each corner.
        let m = &scene.material;
        let area = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| local[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        };
        let mut mass = vec![0.0f32; n];
        for t in &tris {
            let a = area(t) * m.density / 3.0;
            for &v in t {
                mass[v as usize] += a;
            }
        }

        // Edges and hinges from the triangles sharing each edge.
        let mut half: Vec<(u64, u32, u32)> = Vec::with_capacity(3 * tris.len());
        for (k, t) in tris.iter().enumerate() {
            for s in 0..3 {
                let (a, b) = (t[s], t[(s + 1) % 3]);
                half.push((
                    ((a.min(b) as u64) << 32) | a.max(b) as u64,
                    k as u32,
                    s as u32,
                ));
            }
        }
        half.sort_unstable();
        let mut edges = Vec::new();
        let mut bends = Vec::new();
        for run in half.chunk_by(|x, y| x.0 == y.0) {
            let (i, j) = ((run[0].0 >> 32) as u32, run[0].0 as u32);
            let rest = (local[i as usize] - local[j as usize]).length();
            let a_e: f32 = run
                .iter()
                .map(|&(_, t, _)| area(&tris[t as usize]))
                .sum::<f32>()
                / 3.0;
            edges.push(Edge {
                i,
                j,
                rest,
                compliance: rest * rest / (m.stretch_stiffness * a_e.max(f32::MIN_POSITIVE)),
            });
            if run.len() == 2 && m.bending == BendingModel::Dihedral && m.bending_stiffness > 0.0 {
                let (ta, sa) = (tris[run[0].1 as usize], run[0].2 as usize);
                let tb = tris[run[1].1 as usize];
                let (e0, e1, wa) = (ta[sa], ta[(sa + 1) % 3], ta[(sa + 2) % 3]);
                let wb = tb
                    .iter()
                    .copied()
                    .find(|&v| v != e0 && v != e1)
                    .expect("a triangle");
                let v = [e0, e1, wa, wb];
                let Some((theta, _)) = dihedral(v.map(|k| local[k as usize])) else {
                    continue;
                };
                let areas = area(&ta) + area(&tb);
                bends.push(Bend {
                    v,
                    rest: theta,
                    compliance: areas / (3.0 * m.bending_stiffness * rest * rest),
                    pad0: 0.0,
                    pad1: 0.0,
                });
            }
        }
        let constraints = Constraints::new(n, edges, bends);

        // Pins: file vertices, then regions of the rest mesh; later entries win.
        let mut pin_group = vec![NONE; n];
        let mut pins = Vec::new();
        for (g, p) in scene.pins.iter().enumerate() {
            let mut hit = 0usize;
            for &v in &p.vertices {
                let s = *rep.source.get(v as usize).ok_or_else(|| {
                    Error::InvalidArgument(format!(
                        "pins[{g}].vertices: vertex {v} is past the mesh's {} vertices",
                        rep.source.len()
                    ))
                })?;
                if s == NONE {
                    return Err(Error::InvalidArgument(format!(
                        "pins[{g}].vertices: vertex {v} is on no triangle, so it is no particle"
                    )));
                }
                pin_group[s as usize] = g as u32;
                hit += 1;
            }
            for (i, x) in local.iter().enumerate() {
                let w = o + x.as_dvec3();
                let in_box = p
                    .in_box
                    .as_ref()
                    .is_some_and(|b| (0..3).all(|k| w[k] >= b.min[k] && w[k] <= b.max[k]));
                let in_sphere = p
                    .sphere
                    .as_ref()
                    .is_some_and(|s| (w - DVec3::from(s.center)).length() <= s.radius);
                if in_box || in_sphere {
                    pin_group[i] = g as u32;
                    hit += 1;
                }
            }
            if hit == 0 {
                return Err(Error::InvalidArgument(format!(
                    "pins[{g}] holds no vertex: its box or sphere contains none of the cloth at rest"
                )));
            }
            pins.push(PinGroup {
                path: p.path.clone(),
                release_time: p.release_time,
            });
        }

        let h = scene.solver.dt / scene.solver.substeps as f64;
        let g = Vec3::from(scene.physics.gravity) * (h * h) as f32 * 0.5;
        let rest: Vec<[f32; 4]> = (0..n)
            .map(|i| {
                let x = local[i];
                [x.x, x.y, x.z, 1.0 / mass[i]]
            })
            .collect();
        let pos: Vec<[f32; 4]> = rest.clone();
        // A second-order start: free fall is then exact (the grid cloth's, [`crate::model`]).
        let prev = (0..n)
            .map(|i| {
                let x = local[i];
                let p = if pin_group[i] == NONE { x + g } else { x };
                [p.x, p.y, p.z, 0.0]
            })
            .collect();
        let colliders = scene
            .colliders
            .iter()
            .map(crate::model::host_collider)
            .collect();
        Ok(MeshCloth {
            origin,
            pos,
            prev,
            rest,
            pin_group,
            triangles: tris,
            mass,
            constraints,
            topology: SourceTopology {
                source: rep.source.clone(),
                rest_world,
                triangles: input.triangles.clone(),
                uvs: input.uvs.clone(),
            },
            repair: RepairCounts {
                file_vertices: input.positions.len(),
                file_triangles: input.triangles.len(),
                welded: rep.welded,
                degenerate: rep.degenerate,
                duplicate: rep.duplicate,
                isolated: rep.isolated,
                boundary_edges: rep.boundary_edges,
                polygons_split,
            },
            times: BuildTimes {
                load_weld,
                constraints: started.elapsed() - load_weld,
            },
            scene: scene.clone(),
            pins,
            colliders,
        })
    }

    /// Particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles (never, for a built cloth).
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Substep length, s.
    pub fn substep_len(&self) -> f64 {
        self.scene.solver.dt / self.scene.solver.substeps as f64
    }

    /// World position of particle `i` (f64).
    pub fn world(&self, i: usize) -> [f64; 3] {
        let p = self.pos[i];
        [0, 1, 2].map(|k| self.origin[k] + p[k] as f64)
    }

    /// Colliders at time `t`, local, with their displacement since `t - h`.
    pub fn colliders_at(&self, t: f64, h: f64) -> Vec<GpuCollider> {
        crate::model::colliders_local(&self.colliders, self.origin, t, h)
    }

    /// Pin offsets at time `t`.
    pub fn pin_offsets_at(&self, t: f64) -> Vec<PinOffset> {
        crate::model::pin_offsets(&self.pins, t)
    }

    /// Everything substep `s` of the frame starting at `t_frame` needs: pins and colliders at
    /// the substep's end time.
    pub fn substep_inputs(&self, t_frame: f64, s: u32) -> MeshInputs {
        let h = self.substep_len();
        let t1 = t_frame + (s + 1) as f64 * h;
        let sc = &self.scene;
        let g = sc.physics.gravity;
        MeshInputs {
            params: MeshParams {
                n: self.len() as u32,
                collider_count: self.colliders.len() as u32,
                h: h as f32,
                damping: (1.0 - (-(sc.physics.damping as f64) * h).exp()) as f32,
                omega: match sc.solver.method {
                    crate::SolverMethod::Jacobi => sc.solver.omega,
                    crate::SolverMethod::Colored => 1.0,
                },
                thickness: sc.collision.thickness,
                inv_h2: (1.0 / (h * h)) as f32,
                pad0: 0,
                gravity: [g[0], g[1], g[2], 0.0],
            },
            colliders: self.colliders_at(t1, h),
            pin_offsets: self.pin_offsets_at(t1),
        }
    }
}

/// An edge of more than two triangles: its two particles and the count.
fn first_non_manifold(tris: &[[u32; 3]]) -> (u32, u32, usize) {
    let mut e: Vec<(u32, u32)> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    e.sort_unstable();
    e.chunk_by(|a, b| a == b)
        .find(|r| r.len() > 2)
        .map_or((0, 0, 0), |r| (r[0].0, r[0].1, r.len()))
}
