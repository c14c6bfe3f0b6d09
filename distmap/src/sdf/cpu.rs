//! The CPU twin: the exact distance from every voxel centre to the nearest triangle, found in a
//! bounding-volume hierarchy, and its sign from the pseudonormal of the nearest feature.

use glam::Vec3;
use rayon::prelude::*;

use super::geom::closest_point;
use super::winding::WindingTree;
use super::{Domain, Prepared, Sdf, Sign};

/// A bounding-volume hierarchy over triangles: nodes split at the median of their longest axis.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Node {
    lo: Vec3,
    hi: Vec3,
    // Leaves: the first of `count` triangles in `order`; inner nodes: the left child (the right
    // one follows it) with count 0.
    pub(crate) start: u32,
    pub(crate) count: u32,
}

impl Node {
    /// The node's box.
    pub(crate) fn bounds(&self) -> (Vec3, Vec3) {
        (self.lo, self.hi)
    }
}

const LEAF: usize = 4;

impl Bvh {
    /// The hierarchy of `corners`.
    pub fn new(corners: &[[Vec3; 3]]) -> Bvh {
        let boxes: Vec<(Vec3, Vec3, Vec3)> = corners
            .iter()
            .map(|[a, b, c]| {
                let lo = a.min(*b).min(*c);
                let hi = a.max(*b).max(*c);
                (lo, hi, 0.5 * (lo + hi))
            })
            .collect();
        let mut order: Vec<u32> = (0..corners.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            start: 0,
            count: 0,
        }];
        let mut stack = vec![(0usize, 0usize, corners.len())];
        while let Some((n, s, e)) = stack.pop() {
            let (lo, hi) = order[s..e].iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), &t| (lo.min(boxes[t as usize].0), hi.max(boxes[t as usize].1)),
            );
            nodes[n].lo = lo;
            nodes[n].hi = hi;
            if e - s <= LEAF {
                nodes[n].start = s as u32;
                nodes[n].count = (e - s) as u32;
                continue;
            }
            let axis = (hi - lo)
                .to_array()
                .iter()
                .enumerate()
                .fold(0, |m, (k, &v)| if v > (hi - lo)[m] { k } else { m });
            let mid = (s + e) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |&a, &b| {
                boxes[a as usize].2[axis].total_cmp(&boxes[b as usize].2[axis])
            });
            let left = nodes.len();
            nodes.push(nodes[n]);
            nodes.push(nodes[n]);
            nodes[n].start = left as u32;
            nodes[n].count = 0;
            stack.push((left, s, mid));
            stack.push((left + 1, mid, e));
        }
        Bvh { nodes, order }
    }

    /// The nodes (the root first, children after their parents) and the triangles in leaf
    /// order.
    pub(crate) fn parts(&self) -> (&[Node], &[u32]) {
        (&self.nodes, &self.order)
    }

    /// The nearest triangle to `p`: its index, the distance and the feature of its closest
    /// point. Among triangles at the same distance, the lowest index.
    pub fn nearest(&self, corners: &[[Vec3; 3]], p: Vec3) -> (u32, f32, u32) {
        let mut best = (u32::MAX, f32::INFINITY, 0u32);
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            let gap = (node.lo - p).max(p - node.hi).max(Vec3::ZERO).length();
            if gap > best.1 {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.start as usize..(node.start + node.count) as usize] {
                    let [a, b, c] = corners[t as usize];
                    let (q, f) = closest_point(p, a, b, c);
                    let d = (p - q).length();
                    if d < best.1 || (d == best.1 && t < best.0) {
                        best = (t, d, f);
                    }
                }
            } else {
                let (l, r) = (node.start as usize, node.start as usize + 1);
                let dl = box_gap(&self.nodes[l], p);
                let dr = box_gap(&self.nodes[r], p);
                // The nearer child is searched first (pushed last).
                if dl <= dr {
                    stack.extend([r, l]);
                } else {
                    stack.extend([l, r]);
                }
            }
        }
        best
    }
}

fn box_gap(n: &Node, p: Vec3) -> f32 {
    (n.lo - p).max(p - n.hi).max(Vec3::ZERO).length()
}

/// The exact field of `mesh` on `domain` (see the module docs for the sign), on every core.
pub fn sdf_cpu(mesh: &Prepared, domain: &Domain, sign: Sign) -> Sdf {
    let bvh = Bvh::new(&mesh.corners);
    let tree = (sign == Sign::Winding).then(|| WindingTree::from_bvh(&bvh, &mesh.corners));
    let values = (0..domain.len())
        .into_par_iter()
        .map(|v| value(&bvh, tree.as_ref(), mesh, domain, sign, v))
        .collect();
    Sdf {
        domain: *domain,
        values,
        band: f32::INFINITY,
        far_bound: 0.0,
    }
}

/// The exact values of the voxels `voxels` (linear indices, x fastest) alone, on every core: a
/// sample of a field too large to check whole.
pub fn sdf_cpu_voxels(mesh: &Prepared, domain: &Domain, sign: Sign, voxels: &[usize]) -> Vec<f32> {
    let bvh = Bvh::new(&mesh.corners);
    let tree = (sign == Sign::Winding).then(|| WindingTree::from_bvh(&bvh, &mesh.corners));
    (voxels.par_iter())
        .map(|&v| value(&bvh, tree.as_ref(), mesh, domain, sign, v))
        .collect()
}

/// The exact value of voxel `v` (with the winding number sign, the hierarchy's).
fn value(
    bvh: &Bvh,
    tree: Option<&WindingTree>,
    mesh: &Prepared,
    domain: &Domain,
    sign: Sign,
    v: usize,
) -> f32 {
    let [nx, ny, _] = domain.dims;
    let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
    let p = domain.centre(i, j, k);
    let (t, d, f) = bvh.nearest(&mesh.corners, p);
    match sign {
        Sign::None => d,
        Sign::Winding => {
            let (centre, radius) = super::winding::block_ball(domain, i, j, k);
            match tree {
                Some(w) if w.eval_in(p, centre, radius) > 0.5 => -d,
                _ => d,
            }
        }
        Sign::Pseudonormal => {
            let [a, b, c] = mesh.corners[t as usize];
            let (q, _) = closest_point(p, a, b, c);
            if (p - q).dot(mesh.normals[t as usize][f as usize]) < 0.0 {
                -d
            } else {
                d
            }
        }
    }
}
