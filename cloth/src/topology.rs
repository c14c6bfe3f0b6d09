//! Which particle holds which corner of which cell: the map that lets a torn cloth split.
//!
//! A grid node `(x, y)` touches up to four cells, its *quadrants*: [`NW`] = cell `(x-1, y-1)`,
//! [`NE`] = cell `(x, y-1)`, [`SW`] = cell `(x-1, y)` and [`SE`] = cell `(x, y)` (cell `(cx, cy)`
//! has the corners `(cx, cy)` to `(cx+1, cy+1)`). Two neighbouring quadrants share a grid edge
//! of the node; while the two cells are *welded* along it they share the node's particle. The
//! quadrants so welded form the node's *groups*, and each group is one particle.
//!
//! Cells never tear; a crack runs between them, along grid lines. A torn structural link
//! `a -> b` (owner end `a`, direction 0 or 2) means the material separated across it, so the
//! crack crosses it: it runs along the grid line through `a` perpendicular to the link, cutting
//! the two grid edges of `a` on that line. A horizontal link cuts `a`'s edges up and down, a
//! vertical one its edges left and right. Where both edges of a line are cut the node has two
//! groups (one cut edge is a crack's tip), so two particles, and the sides move apart.
//!
//! Particles are slots: slot `n` (the node's index, `y * W + x`) holds the group of the node's
//! first quadrant that exists; a cloth that splits (tearing, with cells) has three spare slots
//! per node, `N + 3 n + q - 1`, for the groups whose lowest quadrant `q` is another one. Groups
//! only ever split and a group keeps its lowest quadrant when it does, so a particle never
//! changes slot. Without splitting every node is one particle, its own index.
//!
//! A constraint of the stencil leaves its node through a quadrant ([`end_quadrant`]): a shear
//! diagonal through the cell it crosses, a structural or bending link through a cell beside its
//! first step, the same cell at both ends of a structural link. The particle holding that
//! quadrant holds the constraint.

use crate::model::{DIRS, NONE, OFFSETS};

/// Quadrant: the cell up and to the left of the node.
pub const NW: u32 = 0;
/// Quadrant: the cell up and to the right.
pub const NE: u32 = 1;
/// Quadrant: the cell down and to the left.
pub const SW: u32 = 2;
/// Quadrant: the cell down and to the right.
pub const SE: u32 = 3;

/// The two quadrants beside the first step of each direction (the same one twice for a shear
/// diagonal, which crosses one cell); [`end_quadrant`] takes the first that exists.
const BESIDE: [(u32, u32); DIRS] = [
    (NE, SE),
    (NW, SW),
    (SW, SE),
    (NW, NE),
    (SE, SE),
    (NW, NW),
    (NE, NE),
    (SW, SW),
    (NE, SE),
    (NW, SW),
    (SW, SE),
    (NW, NE),
];

/// The quadrants (bit q) whose cells exist around node `(x, y)` of a `w x h` grid.
#[inline]
pub fn quadrants(x: usize, y: usize, w: usize, h: usize) -> u32 {
    let (l, r, u, d) = (x > 0, x + 1 < w, y > 0, y + 1 < h);
    u32::from(u && l) | u32::from(u && r) << 1 | u32::from(d && l) << 2 | u32::from(d && r) << 3
}

/// The quadrant through which constraint `d` leaves a node with quadrants `quads`.
#[inline]
pub fn end_quadrant(d: usize, quads: u32) -> u32 {
    let (a, b) = BESIDE[d];
    if quads & (1 << a) != 0 { a } else { b }
}

/// The group of quadrant `q` given the node's welds `[NW|NE, NE|SE, SE|SW, SW|NW]` (true:
/// welded): the quadrants joined to `q` round the node. Empty where `q` does not exist.
#[inline]
pub fn group(welds: [bool; 4], quads: u32, q: u32) -> u32 {
    const RING: [(u32, u32); 4] = [(NW, NE), (NE, SE), (SE, SW), (SW, NW)];
    let mut g = (1 << q) & quads;
    // Grow round the ring until nothing joins: a quadrant may be reached the long way round,
    // against the order of RING.
    loop {
        let before = g;
        for (k, (a, b)) in RING.into_iter().enumerate() {
            let pair = (1 << a) | (1 << b);
            if welds[k] && quads & pair == pair && g & pair != 0 {
                g |= pair;
            }
        }
        if g == before {
            return g;
        }
    }
}

/// Whether the structural link of node `(x, y)` in direction `d` (0: right, 2: down) exists in
/// the grid and is torn.
#[inline]
fn torn(alive: &[u32], w: usize, h: usize, x: usize, y: usize, d: usize) -> bool {
    let exists = match d {
        0 => x + 1 < w,
        _ => y + 1 < h,
    };
    exists && alive[y * w + x] & (1 << d) == 0
}

/// The welds `[NW|NE, NE|SE, SE|SW, SW|NW]` of node `(x, y)`: a grid edge of the node is cut
/// where a torn link's crack runs along it, i.e. where a horizontal link at either end of a
/// vertical edge, or a vertical link at either end of a horizontal edge, is torn.
pub fn welds(alive: &[u32], w: usize, h: usize, x: usize, y: usize) -> [bool; 4] {
    let t = |x: usize, y: usize, d: usize| torn(alive, w, h, x, y, d);
    let up = y > 0 && (t(x, y - 1, 0) || t(x, y, 0));
    let right = x + 1 < w && (t(x, y, 2) || t(x + 1, y, 2));
    let down = y + 1 < h && (t(x, y, 0) || t(x, y + 1, 0));
    let left = x > 0 && (t(x - 1, y, 2) || t(x, y, 2));
    [!up, !right, !down, !left]
}

/// Particle slots of a `w x h` cloth: one per node, four where nodes split.
#[inline]
pub fn slots(w: usize, h: usize, split: bool) -> usize {
    w * h * if split { 4 } else { 1 }
}

/// The particles of a cloth and the constraints each holds, made from the nodes' `alive` masks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Links {
    pub w: usize,
    pub h: usize,
    /// Whether nodes split (three spare slots per node).
    pub split: bool,
    /// Per slot: the alive bits of the constraints it holds; 0 for a spare slot no group uses.
    pub mask: Vec<u32>,
    /// Per slot: the quadrants it holds (`0xF` without splitting, 0 for an unused slot).
    pub held: Vec<u32>,
    /// Per slot and direction (`i * 12 + d`), where nodes split: the particle at the far end of
    /// the constraint, or `NONE`.
    partner: Vec<u32>,
}

impl Links {
    /// The particles of a `w x h` grid whose nodes have the masks `alive`.
    pub fn new(w: usize, h: usize, split: bool, alive: &[u32]) -> Links {
        let n = w * h;
        if !split {
            return Links {
                w,
                h,
                split,
                mask: alive.to_vec(),
                held: vec![0xF; n],
                partner: Vec::new(),
            };
        }
        let slots = slots(w, h, true);
        let mut mask = vec![0; slots];
        let mut held = vec![0; slots];
        let mut partner = vec![NONE; slots * DIRS];
        // corner[n * 4 + q]: the slot holding quadrant q of node n.
        let mut corner = vec![NONE; n * 4];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let quads = quadrants(x, y, w, h);
                if quads == 0 {
                    // A rope's node has no cells: one particle holding everything.
                    held[i] = 0xF;
                    corner[i * 4..i * 4 + 4].fill(i as u32);
                    continue;
                }
                let wl = welds(alive, w, h, x, y);
                for q in 0..4 {
                    if quads & (1 << q) == 0 {
                        continue;
                    }
                    let g = group(wl, quads, q);
                    let s = slot(w, h, i, g.trailing_zeros(), quads);
                    held[s] = g;
                    corner[i * 4 + q as usize] = s as u32;
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let quads = quadrants(x, y, w, h);
                for (d, o) in OFFSETS.iter().enumerate() {
                    if alive[i] & (1 << d) == 0 {
                        continue;
                    }
                    let (nx, ny) = (x as i64 + o[0] as i64, y as i64 + o[1] as i64);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    let qj = quadrants(nx as usize, ny as usize, w, h);
                    let end = |n: usize, q: u32| corner[n * 4 + q.min(3) as usize] as usize;
                    let first = (
                        end(i, end_quadrant(d, quads)),
                        end(j, end_quadrant(d ^ 1, qj)),
                    );
                    let mut ends = [Some(first), None];
                    // A structural link along a crack is an edge of a cell on each side: both
                    // sides keep it, each between its own particles. BESIDE lists the cells of
                    // the two ends in the same order.
                    let (a, b) = (BESIDE[d], BESIDE[d ^ 1]);
                    if d < 4 && quads & (1 << a.0) != 0 && quads & (1 << a.1) != 0 {
                        let second = (end(i, a.1), end(j, b.1));
                        if second.0 != first.0 && second.1 != first.1 {
                            ends[1] = Some(second);
                        }
                    }
                    for (here, there) in ends.into_iter().flatten() {
                        mask[here] |= 1 << d;
                        partner[here * DIRS + d] = there as u32;
                    }
                }
            }
        }
        Links {
            w,
            h,
            split,
            mask,
            held,
            partner,
        }
    }

    /// The particles of an untorn `w x h` cloth that splits: one per node, in its own slot.
    pub fn whole(w: usize, h: usize) -> Links {
        let alive: Vec<u32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                (0..DIRS)
                    .filter(|&d| {
                        let (nx, ny) = (x + OFFSETS[d][0] as i64, y + OFFSETS[d][1] as i64);
                        nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64
                    })
                    .fold(0, |m, d| m | 1 << d)
            })
            .collect();
        Links::new(w, h, true, &alive)
    }

    /// Number of particle slots.
    #[inline]
    pub fn len(&self) -> usize {
        self.mask.len()
    }

    /// Always false: a grid has at least two nodes.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.mask.is_empty()
    }

    /// Whether slot `i` holds a particle.
    #[inline]
    pub fn used(&self, i: usize) -> bool {
        self.held[i] != 0
    }

    /// The node of slot `i`.
    #[inline]
    pub fn node(&self, i: usize) -> usize {
        let n = self.w * self.h;
        if i < n { i } else { (i - n) / 3 }
    }

    /// The particle at the far end of slot `i`'s constraint `d` (which it must hold).
    #[inline]
    pub fn partner(&self, i: usize, d: usize) -> Option<usize> {
        if self.split {
            let j = self.partner[i * DIRS + d];
            (j != NONE).then_some(j as usize)
        } else {
            let o = OFFSETS[d];
            let (x, y) = (
                (i % self.w) as i64 + o[0] as i64,
                (i / self.w) as i64 + o[1] as i64,
            );
            (x >= 0 && y >= 0 && x < self.w as i64 && y < self.h as i64)
                .then(|| y as usize * self.w + x as usize)
        }
    }

    /// The particle holding quadrant `q` of node `n`.
    #[inline]
    pub fn corner(&self, n: usize, q: u32) -> usize {
        if !self.split {
            return n;
        }
        let base = self.w * self.h;
        for s in [n, base + 3 * n, base + 3 * n + 1, base + 3 * n + 2] {
            if self.held[s] & (1 << q) != 0 {
                return s;
            }
        }
        n
    }

    /// The particles at node `n` holding its constraint `d` (none where it is torn; two where
    /// it runs along a crack), each with its partner.
    pub fn ends(&self, n: usize, d: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let base = self.w * self.h;
        let slots = if self.split {
            [n, base + 3 * n, base + 3 * n + 1, base + 3 * n + 2]
        } else {
            [n; 4]
        };
        let count = if self.split { 4 } else { 1 };
        slots
            .into_iter()
            .take(count)
            .filter(move |&s| self.mask[s] & (1 << d) != 0)
            .filter_map(move |s| self.partner(s, d).map(|j| (s, j)))
    }
}

/// The slot of the group whose lowest quadrant is `r`, at node `n` with quadrants `quads`.
#[inline]
pub fn slot(w: usize, h: usize, n: usize, r: u32, quads: u32) -> usize {
    if r == quads.trailing_zeros() {
        n
    } else {
        w * h + 3 * n + r as usize - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Cloth;
    use crate::scene::Scene;

    #[test]
    fn an_intact_node_is_one_group_and_cuts_split_it() {
        let all = [true; 4];
        assert_eq!(group(all, 0xF, SE), 0xF);
        // A crack through the node, up and down: left and right apart.
        let cut = [false, true, false, true];
        assert_eq!(group(cut, 0xF, NE), 1 << NE | 1 << SE);
        assert_eq!(group(cut, 0xF, SW), 1 << NW | 1 << SW);
        // One cut edge is a crack's tip: still one group, from whichever quadrant.
        for q in [NW, NE, SW, SE] {
            for cut in 0..4 {
                let mut welds = [true; 4];
                welds[cut] = false;
                assert_eq!(group(welds, 0xF, q), 0xF, "quadrant {q}, edge {cut} cut");
            }
        }
        // A node on the top border (cells SW and SE): its one edge down joins them.
        let top = quadrants(3, 0, 8, 8);
        assert_eq!(top, 1 << SW | 1 << SE);
        assert_eq!(group([true, true, false, true], top, SW), 1 << SW);
    }

    #[test]
    fn a_torn_horizontal_link_splits_its_owner_end_left_from_right() {
        let s = Scene::minimal(5, 4);
        let c = Cloth::build(&s).unwrap();
        let (w, h) = (5, 4);
        let mut alive = c.alive.clone();
        // Tear (2, 1) -> (3, 1).
        let (a, b) = (w + 2, w + 3);
        alive[a] &= !1;
        alive[b] &= !2;
        let l = Links::new(w, h, true, &alive);
        // Node (2, 1) is two particles: NW and SW in its own slot, NE and SE in a spare one.
        assert_eq!(l.held[a], 1 << NW | 1 << SW);
        let right = w * h + 3 * a;
        assert_eq!(l.held[right], 1 << NE | 1 << SE);
        assert_eq!(l.corner(a, NE), right);
        // The cut edge up reaches the top border, so (2, 0) splits too; every other node is
        // one particle.
        assert_eq!(l.held[2], 1 << SW);
        let used = (0..l.len()).filter(|&i| l.used(i)).count();
        assert_eq!(used, w * h + 2);
        // The link down from (2, 1) runs along the crack's tip, so the left side holds it; the
        // shear to (3, 2) is the right side's, and both ends of each name each other.
        let ends = |n: usize, d: usize| l.ends(n, d).collect::<Vec<_>>();
        assert_eq!(ends(a, 2), [(a, 2 * w + 2)]);
        assert_eq!(ends(a, 4), [(right, 2 * w + 3)]);
        assert_eq!(l.partner(2 * w + 3, 5), Some(right));
        assert_eq!(ends(a, 0), [], "the torn link is gone");
        // Tear (2, 2) -> (3, 2) too: the link between (2, 1) and (2, 2) now runs along the
        // crack, and each side keeps its own copy of it.
        alive[2 * w + 2] &= !1;
        alive[2 * w + 3] &= !2;
        let l = Links::new(w, h, true, &alive);
        let below = w * h + 3 * (2 * w + 2);
        assert_eq!(
            l.ends(a, 2).collect::<Vec<_>>(),
            [(a, 2 * w + 2), (right, below)]
        );
        assert_eq!(l.partner(below, 3), Some(right));
    }

    #[test]
    fn random_cracks_give_each_cell_corner_one_particle_and_symmetric_links() {
        use rand::{Rng, SeedableRng, rngs::StdRng};
        let (w, h) = (7, 6);
        let c = Cloth::build(&Scene::minimal(w as u32, h as u32)).unwrap();
        let mut rng = StdRng::seed_from_u64(11);
        for round in 0..50 {
            let mut alive = c.alive.clone();
            for _ in 0..round {
                // Tear a random structural link at both ends.
                let (x, y, d) = (
                    rng.random_range(0..w),
                    rng.random_range(0..h),
                    rng.random_range(0..2) * 2,
                );
                let o = OFFSETS[d];
                let (nx, ny) = (x + o[0] as usize, y + o[1] as usize);
                if nx < w && ny < h {
                    alive[y * w + x] &= !(1 << d);
                    alive[ny * w + nx] &= !(1 << (d ^ 1));
                }
            }
            let l = Links::new(w, h, true, &alive);
            for n in 0..w * h {
                let quads = quadrants(n % w, n / w, w, h);
                let mine: Vec<usize> = (0..l.len())
                    .filter(|&s| l.used(s) && l.node(s) == n)
                    .collect();
                let mut all = 0;
                for &s in &mine {
                    assert_eq!(
                        all & l.held[s],
                        0,
                        "round {round}: node {n} holds a cell twice"
                    );
                    all |= l.held[s];
                }
                assert_eq!(all, quads, "round {round}: node {n}");
                for q in 0..4 {
                    if quads & (1 << q) != 0 {
                        assert!(l.held[l.corner(n, q)] & (1 << q) != 0);
                    }
                }
            }
            for i in (0..l.len()).filter(|&i| l.used(i)) {
                for d in 0..DIRS {
                    if l.mask[i] & (1 << d) != 0 {
                        let j = l.partner(i, d).unwrap();
                        assert!(l.mask[j] & (1 << (d ^ 1)) != 0, "round {round}: {i} {d}");
                        assert_eq!(l.partner(j, d ^ 1), Some(i), "round {round}: {i} {d}");
                    }
                }
            }
        }
    }
}
