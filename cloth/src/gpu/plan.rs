//! A frame's dispatches, planned once from the solver configuration and the scene's features,
//! and the roles of the three position buffers in each.

use crate::model::flags;
use crate::scene::SolverMethod;

/// The per-particle (or per-cell) passes of a substep, each a `step.wgsl` entry point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PassKind {
    Wind,
    Integrate,
    IntegrateJacobi,
    Split,
    Jacobi,
    Colored,
    Stretch,
    Constrain,
    TearMark,
    TearApply,
    EndFrame,
    /// Self-collision (`selfcol.wgsl`, not in [`PassKind::ALL`]): the displacement clamp (in
    /// place), the binning and the grid's build, a push-out pass, the last one with friction.
    SelfClamp,
    SelfBin,
    SelfCollide,
    SelfFriction,
}

impl PassKind {
    pub(super) const ALL: [PassKind; 11] = [
        PassKind::Wind,
        PassKind::Integrate,
        PassKind::IntegrateJacobi,
        PassKind::Split,
        PassKind::Jacobi,
        PassKind::Colored,
        PassKind::Stretch,
        PassKind::Constrain,
        PassKind::TearMark,
        PassKind::TearApply,
        PassKind::EndFrame,
    ];

    /// The self-collision passes, in their kernels' build order.
    pub(super) const SELF: [PassKind; 4] = [
        PassKind::SelfClamp,
        PassKind::SelfBin,
        PassKind::SelfCollide,
        PassKind::SelfFriction,
    ];

    /// The step.wgsl entry point (self-collision passes: see `selfcol::entry`).
    pub(super) fn entry(self) -> &'static str {
        match self {
            PassKind::Wind => "wind_cells",
            PassKind::Integrate => "integrate",
            PassKind::IntegrateJacobi => "integrate_jacobi",
            PassKind::Split => "split_counts",
            PassKind::Jacobi => "jacobi",
            PassKind::Colored => "colored",
            PassKind::Stretch => "stretch_clamp",
            PassKind::Constrain => "constrain",
            PassKind::TearMark => "tear_mark",
            PassKind::TearApply => "tear_apply",
            PassKind::EndFrame => "end_frame",
            PassKind::SelfClamp
            | PassKind::SelfBin
            | PassKind::SelfCollide
            | PassKind::SelfFriction => "",
        }
    }
}

/// One dispatch of a frame: its pass, substep, batch (coloured Gauss-Seidel) and which of the
/// three position buffers hold the current and the previous positions (`pos_in` and `prev`;
/// `pos_out` is the third).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pass {
    pub(super) kind: PassKind,
    pub(super) sub: u32,
    pub(super) batch: usize,
    pub(super) cur: usize,
    pub(super) prev: usize,
}

/// Self-collision's passes per substep and substeps per rebuild of its grid (used where the
/// flags have [`flags::SELF_COLLISION`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SelfPlan {
    pub iterations: u32,
    pub rebuild: u32,
}

/// The frame's dispatches, in order, for a solver configuration and scene feature `flags`.
/// Ends with the state back in buffers 0 (current) and 1 (previous).
pub(super) fn plan(
    method: SolverMethod,
    substeps: u32,
    iterations: u32,
    f: u32,
    sc: SelfPlan,
) -> Vec<Pass> {
    let on = |bit: u32| f & bit != 0;
    let (mut cur, mut prev) = (0, 1);
    let mut passes = Vec::new();
    for sub in 0..substeps {
        let mut push = |kind, batch, cur, prev| {
            passes.push(Pass {
                kind,
                sub,
                batch,
                cur,
                prev,
            })
        };
        // A pass that writes pos_out makes it current; the old current buffer is then free.
        let free = |cur: usize, prev: usize| 3 - cur - prev;
        if on(flags::WIND) {
            push(PassKind::Wind, 0, cur, prev);
        }
        match method {
            SolverMethod::Jacobi => {
                if on(flags::TEARING) {
                    // Split counts depend on the topology only, which the last tear changed.
                    push(PassKind::Split, 0, cur, prev);
                }
                push(PassKind::IntegrateJacobi, 0, cur, prev);
                (cur, prev) = (free(cur, prev), cur);
                for _ in 1..iterations {
                    push(PassKind::Jacobi, 0, cur, prev);
                    cur = free(cur, prev);
                }
            }
            SolverMethod::Colored => {
                push(PassKind::Integrate, 0, cur, prev);
                for _ in 0..iterations {
                    for b in 0..crate::cpu::kernels::BATCHES.len() {
                        push(PassKind::Colored, b, cur, prev);
                        cur = free(cur, prev);
                    }
                }
            }
        }
        if on(flags::STRETCH_LIMIT) {
            push(PassKind::Stretch, 0, cur, prev);
            cur = free(cur, prev);
        }
        if on(flags::TETHERS | flags::COLLIDERS) && !fuses_constrain(method, iterations, f) {
            push(PassKind::Constrain, 0, cur, prev);
            cur = free(cur, prev);
        }
        if on(flags::SELF_COLLISION) {
            push(PassKind::SelfClamp, 0, cur, prev);
            if sub % sc.rebuild.max(1) == 0 {
                push(PassKind::SelfBin, 0, cur, prev);
            }
            for it in 0..sc.iterations {
                let last = it + 1 == sc.iterations;
                let kind = if last {
                    PassKind::SelfFriction
                } else {
                    PassKind::SelfCollide
                };
                push(kind, 0, cur, prev);
                cur = free(cur, prev);
            }
        }
        if on(flags::TEARING) {
            push(PassKind::TearMark, 0, cur, prev);
            push(PassKind::TearApply, 0, cur, prev);
        }
    }
    if (cur, prev) != (0, 1) {
        passes.push(Pass {
            kind: PassKind::EndFrame,
            sub: substeps.saturating_sub(1),
            batch: 0,
            cur,
            prev,
        });
    }
    passes
}

/// Whether integrate_jacobi also applies tethers and collisions: where no other pass comes
/// between the first iteration and them.
pub(super) fn fuses_constrain(method: SolverMethod, iterations: u32, f: u32) -> bool {
    method == SolverMethod::Jacobi
        && iterations == 1
        && f & flags::STRETCH_LIMIT == 0
        && f & (flags::TETHERS | flags::COLLIDERS) != 0
}

/// Whether a frame of `plan` needs `kind`'s kernel: the passes it dispatches, the split counts
/// of the Jacobi solver (made once up front where the topology cannot change), and `integrate`
/// where nothing else would give the step bind groups their layout.
pub(super) fn needs(plan: &[Pass], method: SolverMethod, kind: PassKind) -> bool {
    plan.iter().any(|p| p.kind == kind)
        || (kind == PassKind::Split && method == SolverMethod::Jacobi)
        || (kind == PassKind::Integrate && plan.is_empty() && method != SolverMethod::Jacobi)
}

/// Index of the step bind group whose `pos_in` is buffer `cur` and `prev` buffer `prev`.
pub(super) fn group_index(cur: usize, prev: usize) -> usize {
    cur * 2 + if prev > cur { prev - 1 } else { prev }
}

/// The binding (0 `pos_in`, 1 `pos_out`, 2 `prev`) that holds position buffer `buffer`.
pub(super) fn binding_of(buffer: usize, cur: usize, prev: usize) -> u32 {
    if buffer == cur {
        0
    } else if buffer == prev {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Replays a plan's buffer roles: every pass must find the state the one before left.
    fn end_state(passes: &[Pass]) -> (usize, usize) {
        let (mut cur, mut prev) = (0, 1);
        for p in passes {
            assert_eq!((p.cur, p.prev), (cur, prev), "{p:?}");
            match p.kind {
                PassKind::IntegrateJacobi => (cur, prev) = (3 - cur - prev, cur),
                PassKind::Jacobi
                | PassKind::Colored
                | PassKind::Stretch
                | PassKind::Constrain
                | PassKind::SelfCollide
                | PassKind::SelfFriction => cur = 3 - cur - prev,
                PassKind::EndFrame => (cur, prev) = (0, 1),
                _ => {}
            }
        }
        (cur, prev)
    }

    #[test]
    fn a_plain_substep_is_one_pass_and_every_plan_ends_in_place() {
        let drape = flags::COLLIDERS;
        let p = plan(SolverMethod::Jacobi, 30, 1, drape, SelfPlan::default());
        assert_eq!(p.len(), 30);
        assert!(p.iter().all(|p| p.kind == PassKind::IntegrateJacobi));
        assert!(fuses_constrain(SolverMethod::Jacobi, 1, drape));
        assert!(!fuses_constrain(SolverMethod::Jacobi, 2, drape));
        assert!(!fuses_constrain(
            SolverMethod::Jacobi,
            1,
            drape | flags::STRETCH_LIMIT
        ));

        // The layouts a frame can end in: Jacobi substeps rotate all three buffers or trade the
        // first two, coloured ones keep `prev` in place ((0, 2) cannot occur).
        let mut ends = std::collections::HashSet::new();
        for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
            for substeps in 1..=4 {
                for iterations in 1..=3 {
                    for f in [
                        0,
                        drape,
                        flags::STRETCH_LIMIT | flags::TEARING | flags::WIND,
                        drape | flags::STRETCH_LIMIT | flags::SELF_COLLISION,
                    ] {
                        let sc = SelfPlan {
                            iterations,
                            rebuild: 2,
                        };
                        let p = plan(method, substeps, iterations, f, sc);
                        if f & flags::SELF_COLLISION != 0 {
                            let bins = p.iter().filter(|p| p.kind == PassKind::SelfBin).count();
                            assert_eq!(bins as u32, substeps.div_ceil(2));
                        }
                        assert_eq!(end_state(&p), (0, 1));
                        let last = p.last().unwrap();
                        if last.kind == PassKind::EndFrame {
                            ends.insert((last.cur, last.prev));
                        }
                    }
                }
            }
        }
        let want = [(2, 0), (1, 2), (1, 0), (2, 1)];
        assert_eq!(ends, want.into_iter().collect(), "{ends:?}");
        for (cur, prev) in [(0, 1), (1, 0), (2, 1)] {
            assert_eq!(binding_of(cur, cur, prev), 0);
            assert_eq!(binding_of(prev, cur, prev), 2);
            assert_eq!(binding_of(3 - cur - prev, cur, prev), 1);
        }
        let idx: std::collections::HashSet<_> = (0..3)
            .flat_map(|c| {
                (0..3)
                    .filter(move |&p| p != c)
                    .map(move |p| group_index(c, p))
            })
            .collect();
        assert_eq!(idx, (0..6).collect());
    }
}
