//! Generalised winding numbers (Jacobson, Kavan and Sorkine-Hornung 2013), evaluated
//! hierarchically (after Barill et al. 2018): the sign of a mesh with holes, open boundaries or
//! self-intersections, where a point is inside if the mesh winds around it more than half.
//!
//! `w(p) = sum over triangles of their solid angle at p / 4 pi`: 1 inside a closed mesh wound
//! outward, 0 outside, in between near a hole. The hierarchy is the distance field's [`Bvh`]:
//! every node keeps its triangles' area-weighted normal `N` (their summed vector areas), their
//! area-weighted centroid `c`, the radius `r` of a ball about `c` holding them, and the second
//! moment `M = sum of A n (x - c)^T` over its triangles (area A, unit normal n, centroid x: exact
//! for flat triangles). A node whose ball is far from `p` (`|c - p| > BETA r`) counts by the
//! first two terms of the expansion of its solid angle about `c`: with `d = c - p`,
//! `N . d / |d|^3 + tr(M) / |d|^3 - 3 d^T M d / |d|^5`; the others are opened, and a leaf sums
//! its triangles' exact solid angles. [`winding_exact`]
//! sums every triangle, the specification the hierarchy is tested against. A field's voxels
//! are evaluated in blocks of [`BLOCK`]^3 that open the same nodes (those near any voxel of the
//! block), so that a GPU workgroup walks the tree in step: [`block_ball`]. The GPU evaluates the
//! same hierarchy, with the same acceptance test, in f32 (`wgsl/winding.wgsl`).

use glam::{DVec3, Vec3};

use super::cpu::Bvh;

/// A node counts as a dipole where its centroid is farther than this many of its radii away.
pub const BETA: f32 = 2.0;

/// Most nodes on the GPU's traversal stack (the tree is refused deeper than this).
pub const STACK: usize = 64;

/// Voxels evaluate in blocks of `BLOCK^3` (a GPU workgroup) that open the same nodes: a node
/// counts by its expansion for the whole block where it is far from all of it.
pub const BLOCK: usize = 4;

/// The winding number hierarchy of a mesh.
#[derive(Debug, Clone)]
pub struct WindingTree {
    nodes: Vec<WNode>,
    /// The triangles in leaf order.
    tris: Vec<[Vec3; 3]>,
}

#[derive(Debug, Clone, Copy)]
struct WNode {
    c: Vec3,
    r: f32,
    n: Vec3,
    // Row i is sum of A n_i (x - c).
    m: [Vec3; 3],
    // Leaves: the first of `count` triangles of `tris`; inner nodes: the left child (the right
    // one follows it), count 0.
    start: u32,
    count: u32,
}

/// The signed solid angle of triangle `abc` seen from `p` (Van Oosterom and Strackee), positive
/// where `p` lies behind it (its normal `(b - a) x (c - a)` pointing away from `p`).
pub fn solid_angle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (a, b, c) = (a - p, b - p, c - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

/// The winding number of the triangles at `p`, every triangle summed.
pub fn winding_exact(corners: &[[Vec3; 3]], p: Vec3) -> f64 {
    let p = p.as_dvec3();
    let sum: f64 = corners
        .iter()
        .map(|[a, b, c]| solid_angle(p, a.as_dvec3(), b.as_dvec3(), c.as_dvec3()))
        .sum();
    sum / (4.0 * std::f64::consts::PI)
}

/// The ball of the block of voxel `(i, j, k)`: the centre of its voxels' centres and the
/// distance from it to the farthest of them, as the GPU computes them.
pub fn block_ball(domain: &super::Domain, i: usize, j: usize, k: usize) -> (Vec3, f32) {
    let v = domain.voxel();
    let b = |t: usize| (t / BLOCK * BLOCK) as f32;
    let half = 0.5 * (BLOCK - 1) as f32;
    let centre = Vec3::from(domain.lo) + (Vec3::new(b(i), b(j), b(k)) + (half + 0.5)) * v;
    (centre, (half * v).length())
}

/// A far node's solid angle at the point `c - d`, to second order.
fn far_field(nd: &WNode, d: DVec3) -> f64 {
    let l2 = d.length_squared();
    let l = l2.sqrt();
    let l3 = l2 * l;
    let m = nd.m.map(|r| r.as_dvec3());
    let trace = m[0].x + m[1].y + m[2].z;
    let dmd = d.dot(DVec3::new(m[0].dot(d), m[1].dot(d), m[2].dot(d)));
    nd.n.as_dvec3().dot(d) / l3 + trace / l3 - 3.0 * dmd / (l3 * l2)
}

impl WindingTree {
    /// The hierarchy of `corners` over their bounding-volume hierarchy.
    pub fn new(corners: &[[Vec3; 3]]) -> WindingTree {
        Self::from_bvh(&Bvh::new(corners), corners)
    }

    /// The hierarchy over an existing `bvh` of `corners`.
    pub fn from_bvh(bvh: &Bvh, corners: &[[Vec3; 3]]) -> WindingTree {
        let (bnodes, order) = bvh.parts();
        let tris: Vec<[Vec3; 3]> = order.iter().map(|&t| corners[t as usize]).collect();
        let mut nodes: Vec<WNode> = bnodes
            .iter()
            .map(|b| WNode {
                c: Vec3::ZERO,
                r: 0.0,
                n: Vec3::ZERO,
                m: [Vec3::ZERO; 3],
                start: b.start,
                count: b.count,
            })
            .collect();
        // Area of each node, for the weighted centroids; children come after their parents.
        let mut area = vec![0f64; nodes.len()];
        for i in (0..nodes.len()).rev() {
            let nd = nodes[i];
            if nd.count > 0 {
                let ts = &tris[nd.start as usize..(nd.start + nd.count) as usize];
                let (mut n, mut c, mut a) = (DVec3::ZERO, DVec3::ZERO, 0f64);
                for [p, q, r] in ts {
                    let (p, q, r) = (p.as_dvec3(), q.as_dvec3(), r.as_dvec3());
                    let v = 0.5 * (q - p).cross(r - p);
                    n += v;
                    a += v.length();
                    c += v.length() * (p + q + r) / 3.0;
                }
                let c = if a > 0.0 {
                    c / a
                } else {
                    let (lo, hi) = bnodes[i].bounds();
                    (0.5 * (lo + hi)).as_dvec3()
                };
                let r = ts
                    .iter()
                    .flatten()
                    .map(|v| (v.as_dvec3() - c).length())
                    .fold(0f64, f64::max);
                let mut m = [DVec3::ZERO; 3];
                for [p, q, r] in ts {
                    let (p, q, r) = (p.as_dvec3(), q.as_dvec3(), r.as_dvec3());
                    let v = 0.5 * (q - p).cross(r - p);
                    let x = (p + q + r) / 3.0 - c;
                    for (k, row) in m.iter_mut().enumerate() {
                        *row += v[k] * x;
                    }
                }
                nodes[i].m = m.map(|r| r.as_vec3());
                nodes[i].n = n.as_vec3();
                nodes[i].c = c.as_vec3();
                // Rounded up a little, so that the f32 ball still holds every corner.
                nodes[i].r = (r * (1.0 + 1e-6)) as f32;
                area[i] = a;
            } else {
                let (l, rt) = (nd.start as usize, nd.start as usize + 1);
                let a = area[l] + area[rt];
                let c = if a > 0.0 {
                    (nodes[l].c.as_dvec3() * area[l] + nodes[rt].c.as_dvec3() * area[rt]) / a
                } else {
                    0.5 * (nodes[l].c.as_dvec3() + nodes[rt].c.as_dvec3())
                };
                let r = [l, rt]
                    .iter()
                    .map(|&k| (nodes[k].c.as_dvec3() - c).length() + nodes[k].r as f64)
                    .fold(0f64, f64::max);
                // The children's moments about their centroids, moved to this one's.
                let mut m = [DVec3::ZERO; 3];
                for k in [l, rt] {
                    let shift = nodes[k].c.as_dvec3() - c;
                    let nk = nodes[k].n.as_dvec3();
                    for (j, row) in m.iter_mut().enumerate() {
                        *row += nodes[k].m[j].as_dvec3() + nk[j] * shift;
                    }
                }
                nodes[i].m = m.map(|r| r.as_vec3());
                nodes[i].n = nodes[l].n + nodes[rt].n;
                nodes[i].c = c.as_vec3();
                nodes[i].r = (r * (1.0 + 1e-6)) as f32;
                area[i] = a;
            }
        }
        WindingTree { nodes, tris }
    }

    /// The deepest root-to-leaf path, in nodes.
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 1usize)];
        while let Some((n, d)) = stack.pop() {
            deepest = deepest.max(d);
            let nd = self.nodes[n];
            if nd.count == 0 {
                stack.push((nd.start as usize, d + 1));
                stack.push((nd.start as usize + 1, d + 1));
            }
        }
        deepest
    }

    /// The winding number at `p` by the hierarchy, in f64.
    pub fn eval(&self, p: Vec3) -> f64 {
        self.eval_in(p, p, 0.0)
    }

    /// The winding number at `p`, a point of the ball of `radius` about `centre`, opening the
    /// nodes that are near any point of that ball: `|c - centre| <= BETA r + radius`.
    pub fn eval_in(&self, p: Vec3, centre: Vec3, radius: f32) -> f64 {
        let pd = p.as_dvec3();
        let mut sum = 0f64;
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let nd = self.nodes[i];
            // The acceptance test in f32, as the GPU makes it, so that both open the same nodes.
            if (nd.c - centre).length() > BETA * nd.r + radius {
                let d = nd.c.as_dvec3() - pd;
                sum += far_field(&nd, d);
            } else if nd.count > 0 {
                for [a, b, c] in &self.tris[nd.start as usize..(nd.start + nd.count) as usize] {
                    sum += solid_angle(pd, a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
                }
            } else {
                stack.push(nd.start as usize + 1);
                stack.push(nd.start as usize);
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    }

    /// The nodes as the GPU reads them: five `vec4`s each, `(c, r)`, `(N, M00)`,
    /// `(M01, M02, M10, M11)`, `(M12, M20, M21, M22)` and `(start, count, 0, 0)` as bits.
    pub fn gpu_nodes(&self) -> Vec<[f32; 4]> {
        self.nodes
            .iter()
            .flat_map(|n| {
                let m = n.m;
                [
                    [n.c.x, n.c.y, n.c.z, n.r],
                    [n.n.x, n.n.y, n.n.z, m[0].x],
                    [m[0].y, m[0].z, m[1].x, m[1].y],
                    [m[1].z, m[2].x, m[2].y, m[2].z],
                    [f32::from_bits(n.start), f32::from_bits(n.count), 0.0, 0.0],
                ]
            })
            .collect()
    }

    /// The triangles in leaf order, nine floats each, as the GPU reads them.
    pub fn gpu_triangles(&self) -> Vec<f32> {
        self.tris
            .iter()
            .flat_map(|c| c.iter().flat_map(|p| p.to_array()))
            .collect()
    }
}
