//! Property tests: every kernel against its CPU twin on random shapes and values, NaN,
//! infinities, denormals, -0.0 and extreme magnitudes included. What each kernel promises for
//! those values is in its module docs; each promise is checked here.
//!
//! GPU properties run a modest number of cases (lavapipe is slow); a failure prints the
//! shrunken input.

use std::sync::OnceLock;

use gpgpu_core::testing::gpu;
use kernels::edt::{Edt, Grid, JfaVariant, Mask, Method, Options, cpu as edt_cpu};
use kernels::reduce::{self, ReduceOp, Reducer, Scalar, SumMode};
use kernels::scan::{self, ScanKind, Scanner};
use kernels::stencil::{self, Boundary, Stencil, Weights};
use proptest::prelude::*;

fn reducer() -> &'static Reducer {
    static R: OnceLock<Reducer> = OnceLock::new();
    R.get_or_init(|| Reducer::new(gpu()).unwrap())
}

fn scanner() -> &'static Scanner {
    static S: OnceLock<Scanner> = OnceLock::new();
    S.get_or_init(|| Scanner::new(gpu()).unwrap())
}

fn edt() -> &'static Edt {
    static E: OnceLock<Edt> = OnceLock::new();
    E.get_or_init(|| Edt::new(gpu()).unwrap())
}

fn seed() -> u64 {
    std::env::var("HARDENING_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x6a09_e667)
}

/// Case counts scale with `HARDENING_SCALE` (default 1), for long runs by hand.
fn config(cases: u32) -> ProptestConfig {
    let k = std::env::var("HARDENING_SCALE")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
        .unwrap_or(1)
        .max(1);
    ProptestConfig {
        cases: cases.saturating_mul(k),
        max_shrink_iters: 64,
        failure_persistence: None,
        // A fixed seed: CI runs the same cases every time (HARDENING_SEED picks others).
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed()),
        ..ProptestConfig::default()
    }
}

const F32_EPS: f64 = 5.960_464_477_539_063e-8; // 2^-24
const MIN_NORMAL: f64 = 1.175_494_350_822_287_5e-38; // 2^-126

/// Denormals of either sign.
fn denormal() -> impl Strategy<Value = f32> {
    (1u32..0x0080_0000, any::<bool>()).prop_map(|(m, neg)| f32::from_bits(m | ((neg as u32) << 31)))
}

/// Magnitudes within a factor 4 of f32::MAX, either sign.
fn huge() -> impl Strategy<Value = f32> {
    (0x7e80_0000u32..=0x7f7f_ffff, any::<bool>())
        .prop_map(|(b, neg)| f32::from_bits(b | ((neg as u32) << 31)))
}

/// Finite values of moderate size, the IEEE specials, denormals and signed zeros. Sums of up to
/// 10^4 of these cannot overflow, so which specials a prefix holds decides its class.
fn moderate_or_special() -> impl Strategy<Value = f32> {
    prop_oneof![
        10 => -1.0e6f32..1.0e6f32,
        2 => (-8i32..8).prop_map(|i| i as f32 * 0.5),
        1 => Just(f32::NAN),
        1 => Just(f32::from_bits(0xffc0_1234)), // a negative NaN with a payload
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(0.0f32),
        1 => Just(-0.0f32),
        2 => denormal(),
    ]
}

/// Finite values only, extremes of both ends mixed in.
fn extreme_finite() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => -1.0e3f32..1.0e3f32,
        2 => huge(),
        2 => denormal(),
        1 => Just(-0.0f32),
        1 => Just(f32::MAX),
        1 => Just(f32::MIN),
    ]
}

/// Lengths that cross the kernels' tile edges (vec4 tails, 256/1024/2048-wide tiles).
fn length() -> impl Strategy<Value = usize> {
    prop_oneof![
        3 => 1usize..40,
        2 => prop::sample::select(vec![255usize, 256, 257, 1023, 1024, 1025, 2047, 2048, 2049, 4097]),
        2 => 40usize..6000,
    ]
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Class {
    Nan,
    PosInf,
    NegInf,
    Finite,
}

fn class(v: f64) -> Class {
    if v.is_nan() {
        Class::Nan
    } else if v == f64::INFINITY {
        Class::PosInf
    } else if v == f64::NEG_INFINITY {
        Class::NegInf
    } else {
        Class::Finite
    }
}

/// The class IEEE arithmetic gives a sum of `xs` in any order, when its finite part cannot
/// overflow: NaN if there is a NaN or infinities of both signs, else the infinity, else finite.
fn sum_class(xs: impl IntoIterator<Item = f32>) -> Class {
    let (mut nan, mut pos, mut neg) = (false, false, false);
    for x in xs {
        nan |= x.is_nan();
        pos |= x == f32::INFINITY;
        neg |= x == f32::NEG_INFINITY;
    }
    match (nan || (pos && neg), pos, neg) {
        (true, _, _) => Class::Nan,
        (_, true, _) => Class::PosInf,
        (_, _, true) => Class::NegInf,
        _ => Class::Finite,
    }
}

fn exact_sum(xs: &[f32]) -> (f64, f64) {
    let finite = xs.iter().filter(|x| x.is_finite());
    (
        finite.clone().map(|&x| x as f64).sum(),
        finite.map(|&x| (x as f64).abs()).sum(),
    )
}

/// Checks every op of the reducer on `xs` against the twin and the promises in `reduce`'s docs.
fn check_reduce_f32(xs: &[f32], finite_part_may_overflow: bool) -> Result<(), TestCaseError> {
    let r = reducer();
    let n = xs.len() as f64;
    for op in ReduceOp::ALL {
        let modes: &[SumMode] = if op.is_sum() {
            &[SumMode::Fast, SumMode::Accurate]
        } else {
            &[SumMode::Fast]
        };
        for &mode in modes {
            let g = r
                .reduce_slice(xs, op, mode)
                .map_err(|e| TestCaseError::fail(format!("{op} {mode:?}: {e}")))?;
            let c = reduce::cpu::reduce(xs, op, mode).unwrap();
            prop_assert_eq!(
                (g.op, g.len, g.index),
                (c.op, c.len, c.index),
                "{} {:?}",
                op,
                mode
            );
            if !op.is_sum() {
                // min/max/argmin/argmax: exact, bit for bit (NaN payloads and -0.0 kept),
                // totalOrder, first index of the extreme.
                let (gb, cb) = match (g.value, c.value) {
                    (Scalar::F32(a), Scalar::F32(b)) => (a.to_bits(), b.to_bits()),
                    other => return Err(TestCaseError::fail(format!("{op}: {other:?}"))),
                };
                prop_assert_eq!(gb, cb, "{}: gpu {:#x} twin {:#x}", op, gb, cb);
                let max = matches!(op, ReduceOp::Max | ReduceOp::ArgMax);
                let mut best = 0usize;
                for (i, x) in xs.iter().enumerate() {
                    let ord = x.total_cmp(&xs[best]);
                    if (max && ord.is_gt()) || (!max && ord.is_lt()) {
                        best = i;
                    }
                }
                prop_assert_eq!(gb, xs[best].to_bits(), "{} against total_cmp", op);
                if op.has_index() {
                    prop_assert_eq!(g.index, Some(best as u64), "{} index", op);
                }
                continue;
            }
            // Sums, means, sums of squares.
            let square = op == ReduceOp::SumSq;
            let terms: Vec<f32> = if square {
                xs.iter().map(|x| x * x).collect()
            } else {
                xs.to_vec()
            };
            let div = if op == ReduceOp::Mean { n } else { 1.0 };
            let v = g.value.as_f64();
            let want_class = sum_class(terms.iter().copied());
            let (exact, mag) = if square {
                let f: Vec<f64> = xs
                    .iter()
                    .filter(|x| x.is_finite())
                    .map(|&x| (x as f64) * (x as f64))
                    .collect();
                (f.iter().sum::<f64>(), f.iter().sum::<f64>())
            } else {
                exact_sum(xs)
            };
            let cannot_overflow = mag < f32::MAX as f64 / 2.0;
            if want_class != Class::Finite {
                // NaN in, NaN out; infinities of both signs give NaN; one infinity stays.
                if !finite_part_may_overflow {
                    prop_assert_eq!(
                        class(v),
                        want_class,
                        "{} {:?}: {} over {:?}",
                        op,
                        mode,
                        v,
                        xs
                    );
                    prop_assert_eq!(
                        class(c.value.as_f64()),
                        want_class,
                        "twin {} {:?}",
                        op,
                        mode
                    );
                }
                continue;
            }
            if !cannot_overflow {
                // Partial sums may overflow, in an order-dependent way: a finite result must
                // still be accurate, and a non-finite one may only come from overflow.
                if v.is_finite() {
                    let tol = 64.0 * F32_EPS * mag / div;
                    prop_assert!((v - exact / div).abs() <= tol.max(f32::MAX as f64 * F32_EPS));
                }
                continue;
            }
            // Finite and no overflow possible: within the mode's bound of the exact sum, plus the
            // denormals an adapter may flush to zero (WGSL allows it).
            let ulp = if mode == SumMode::Fast {
                F32_EPS
            } else {
                (-47f64).exp2()
            };
            let tol = (64.0 * ulp * mag + n * 2.0 * MIN_NORMAL) / div;
            prop_assert!(v.is_finite(), "{} {:?}: {} should be finite", op, mode, v);
            prop_assert!(
                (v - exact / div).abs() <= tol,
                "{} {:?}: gpu {} exact {} tol {:e}",
                op,
                mode,
                v,
                exact / div,
                tol
            );
            // The twin adds in order (within chunks of 16384): its bound grows with n, not log n.
            let twin_tol = (n.max(64.0) * ulp * mag + n * 2.0 * MIN_NORMAL) / div;
            let cv = c.value.as_f64();
            prop_assert!(
                (cv - exact / div).abs() <= twin_tol,
                "{} {:?}: twin {} exact {}",
                op,
                mode,
                cv,
                exact / div
            );
        }
    }
    Ok(())
}

fn int_values<T: Copy + std::fmt::Debug + 'static>(
    edges: Vec<T>,
    any: impl Strategy<Value = T> + 'static,
) -> impl Strategy<Value = T> {
    prop_oneof![3 => any, 1 => prop::sample::select(edges)]
}

fn check_reduce_int<T: kernels::Element>(xs: &[T]) -> Result<(), TestCaseError> {
    for op in ReduceOp::ALL {
        let g = reducer()
            .reduce_slice(xs, op, SumMode::Fast)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let c = reduce::cpu::reduce(xs, op, SumMode::Fast).unwrap();
        // Integers are exact: sums in 96 bits (i128 here), extremes bit for bit.
        prop_assert_eq!(g, c, "{}", op);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn reduce_f32_specials_match_the_twin_and_the_ieee_rules(xs in prop::collection::vec(moderate_or_special(), 1..3000)) {
        check_reduce_f32(&xs, false)?;
    }

    #[test]
    fn reduce_f32_extreme_magnitudes(n in length(), seed in prop::collection::vec(extreme_finite(), 1..64)) {
        // Long inputs built from a short generated pattern keep shrinking fast.
        let xs: Vec<f32> = (0..n).map(|i| seed[i % seed.len()]).collect();
        check_reduce_f32(&xs, true)?;
    }

    #[test]
    fn reduce_i32_and_u32_are_exact(
        a in prop::collection::vec(int_values(vec![i32::MIN, i32::MAX, 0, -1, 1], any::<i32>()), 1..3000),
        b in prop::collection::vec(int_values(vec![u32::MAX, 0, 1, 0x8000_0000], any::<u32>()), 1..3000),
    ) {
        check_reduce_int(&a)?;
        check_reduce_int(&b)?;
    }
}

/// Checks a GPU f32 scan against the rules in `scan`'s docs: each prefix has the class IEEE gives
/// its elements, and finite prefixes are within the tree's rounding of the exact prefix sum.
fn check_scan_f32(xs: &[f32], kind: ScanKind) -> Result<(), TestCaseError> {
    let g = scanner()
        .scan_slice(xs, kind)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let c = scan::cpu::scan(xs, kind);
    prop_assert_eq!(g.len(), xs.len());
    let levels = (xs.len() as f64).log2().ceil() + 2.0;
    let (mut exact, mut mag) = (0.0f64, 0.0f64);
    for i in 0..xs.len() {
        let upto = match kind {
            ScanKind::Inclusive => i + 1,
            ScanKind::Exclusive => i,
        };
        if kind == ScanKind::Inclusive || i > 0 {
            let x = xs[upto - 1];
            if x.is_finite() {
                exact += x as f64;
                mag += (x as f64).abs();
            }
        }
        let want = sum_class(xs[..upto].iter().copied());
        for (who, v) in [("gpu", g[i]), ("twin", c[i])] {
            prop_assert_eq!(
                class(v as f64),
                want,
                "{} {:?} element {}: {} (prefix of {:?})",
                who,
                kind,
                i,
                v,
                &xs[..upto.min(16)]
            );
            if want == Class::Finite {
                // The twin adds in order, the GPU in a tree: their bounds differ.
                let depth = if who == "gpu" {
                    4.0 * levels
                } else {
                    (upto as f64).max(4.0 * levels)
                };
                let tol = depth * F32_EPS * mag + (upto as f64 + 1.0) * 2.0 * MIN_NORMAL;
                prop_assert!(
                    (v as f64 - exact).abs() <= tol,
                    "{} {:?} element {}: {} vs exact {}",
                    who,
                    kind,
                    i,
                    v,
                    exact
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn scan_f32_specials_follow_ieee_per_prefix(xs in prop::collection::vec(moderate_or_special(), 1..5000), inclusive in any::<bool>()) {
        let kind = if inclusive { ScanKind::Inclusive } else { ScanKind::Exclusive };
        check_scan_f32(&xs, kind)?;
    }

    #[test]
    fn scan_integers_wrap_exactly_like_the_twin(
        n in length(),
        pat in prop::collection::vec(int_values(vec![i32::MIN, i32::MAX, -1, 0], any::<i32>()), 1..32),
        inclusive in any::<bool>(),
    ) {
        let kind = if inclusive { ScanKind::Inclusive } else { ScanKind::Exclusive };
        let xs: Vec<i32> = (0..n).map(|i| pat[i % pat.len()]).collect();
        prop_assert_eq!(scanner().scan_slice(&xs, kind).unwrap(), scan::cpu::scan(&xs, kind));
        let us: Vec<u32> = xs.iter().map(|&x| x as u32).collect();
        prop_assert_eq!(scanner().scan_slice(&us, kind).unwrap(), scan::cpu::scan(&us, kind));
    }

    #[test]
    fn compaction_keeps_exactly_the_set_flags(flags in prop::collection::vec(prop_oneof![3 => Just(0u32), 1 => any::<u32>()], 0..5000)) {
        let buf = gpgpu_core::Buffer::from_slice(gpu(), &flags).unwrap();
        let c = scanner().compact(&buf, 64).unwrap();
        let want = scan::cpu::compact(&flags);
        prop_assert_eq!(c.read_count().unwrap() as usize, want.len());
        prop_assert_eq!(c.read_indices().unwrap(), want);
    }
}

fn boundary() -> impl Strategy<Value = Boundary> {
    prop_oneof![
        Just(Boundary::Clamp),
        Just(Boundary::Wrap),
        (-4.0f32..4.0).prop_map(Boundary::Fixed),
        Just(Boundary::Fixed(f32::INFINITY)),
        Just(Boundary::Fixed(f32::NAN)),
    ]
}

proptest! {
    #![proptest_config(config(64))]

    /// NaN and infinities spread to exactly the cells the twin says (same arithmetic, same order
    /// of additions; with Jacobi's zero centre weight, 0 * inf is NaN on both); finite cells agree
    /// within the twin's tolerance relative to the field's scale.
    #[test]
    fn stencil_specials_spread_like_the_twin(
        w in 1usize..40, h in 1usize..40, steps in 0u32..6,
        jacobi in any::<bool>(), alpha in 0.0f32..0.25, b in boundary(),
        seed in prop::collection::vec(moderate_or_special(), 1..64),
    ) {
        let weights = if jacobi { Weights::jacobi() } else { Weights::heat(alpha) };
        let init = ndarray::Array2::from_shape_fn((h, w), |(y, x)| seed[(y * w + x) % seed.len()]);
        let st = Stencil::new(gpu(), w, h, weights, b).unwrap();
        let g = st.run(init.view(), steps).unwrap();
        let c = stencil::cpu::run(init.view(), steps, weights, b);
        let scale = init.iter().chain(&[match b { Boundary::Fixed(v) => v, _ => 0.0 }])
            .filter(|v| v.is_finite()).fold(1.0f32, |m, v| m.max(v.abs())) as f64;
        for ((y, x), gv) in g.indexed_iter() {
            let cv = c[[y, x]];
            prop_assert_eq!(class(*gv as f64), class(cv as f64), "cell ({}, {}): gpu {} twin {}", x, y, gv, cv);
            if cv.is_finite() {
                prop_assert!(((*gv as f64) - cv as f64).abs() <= 1e-5 * scale, "cell ({}, {}): {} vs {}", x, y, gv, cv);
            }
        }
    }
}

fn spacing() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => Just(1.0f32),
        2 => prop::sample::select(vec![0.5f32, 2.5, 0.25, 3.0]),
        1 => 0.01f32..100.0,
        1 => prop::sample::select(vec![1e-6f32, 1e6]),
    ]
}

fn edt_case() -> impl Strategy<Value = (Grid, Vec<u8>, Options)> {
    let grid = prop_oneof![
        3 => (1usize..28, 1usize..28).prop_map(|(w, h)| Grid::new2(w, h)),
        1 => (1usize..10, 1usize..10, 1usize..7).prop_map(|(w, h, d)| Grid::new3(w, h, d)),
    ];
    (
        grid,
        0.0f64..1.0,
        [spacing(), spacing(), spacing()],
        [any::<bool>(); 3],
        any::<bool>(),
        prop::option::of(prop_oneof![0.0f32..20.0, Just(f32::INFINITY), Just(0.0)]),
        any::<u64>(),
    )
        .prop_map(
            |(grid, zero_share, sampling, wrap, signed, max_distance, seed)| {
                let mut s = seed | 1;
                let data = (0..grid.len())
                    .map(|_| {
                        s ^= s << 13;
                        s ^= s >> 7;
                        s ^= s << 17;
                        ((s % 1000) as f64 / 1000.0 >= zero_share) as u8
                    })
                    .collect();
                (
                    grid,
                    data,
                    Options {
                        sampling,
                        wrap,
                        signed,
                        max_distance,
                    },
                )
            },
        )
}

/// The squared distance, in f64, from element `q` to the element `f` (a feature).
fn sq_dist(grid: Grid, opts: &Options, q: usize, f: u32) -> f64 {
    let [w, h, _] = grid.dims();
    let xyz = |i: usize| [i % w, (i / w) % h, i / (w * h)];
    let (a, b) = (xyz(q), xyz(f as usize));
    (0..3)
        .map(|k| {
            let n = grid.dims()[k];
            let mut d = a[k].abs_diff(b[k]);
            if opts.wrap[k] {
                d = d.min(n - d);
            }
            let t = opts.sampling[k] as f64 * d as f64;
            t * t
        })
        .sum()
}

fn ulps(a: f32, b: f32) -> u32 {
    if a == b || (a.is_nan() && b.is_nan()) {
        return 0;
    }
    if a.is_sign_negative() != b.is_sign_negative() || !a.is_finite() || !b.is_finite() {
        return u32::MAX;
    }
    a.to_bits().abs_diff(b.to_bits())
}

proptest! {
    #![proptest_config(config(64))]

    /// EDT works on masks, so values do not apply; its promises are over shapes and options:
    /// the GPU exact transform gives the twin's features and distances within one ulp, the GPU
    /// jump flooding gives its twin's, never NaN, and empty or seedless masks give infinities.
    #[test]
    fn edt_gpu_matches_the_twin_on_random_masks_and_options((grid, data, opts) in edt_case(), jfa in any::<bool>()) {
        let mask = Mask::new(grid, data).unwrap();
        let method = if jfa { Method::Jfa(JfaVariant::JfaPlus1) } else { Method::Exact };
        let c = edt_cpu::run(&mask, method, &opts).unwrap();
        let g = edt().run(&mask, method, &opts).unwrap();
        prop_assert_eq!(g.grid, c.grid);
        for q in 0..c.dist.len() {
            prop_assert!(!g.dist[q].is_nan() && !c.dist[q].is_nan(), "NaN at {}", q);
            if g.features[q] != c.features[q] {
                // Unequal spacings: squared distances are f32 sums, and where the spacings are
                // far apart (terms more than 2^24 apart) GPU and twin may keep different seeds
                // among those whose squared distances are within a few ulps (see the edt module
                // docs). Equal spacings are integers: no latitude.
                let live: Vec<f32> = (0..3).filter(|&k| grid.dims()[k] > 1).map(|k| opts.sampling[k]).collect();
                let equal = live.windows(2).all(|w| w[0] == w[1]);
                prop_assert!(!equal, "{:?}: feature of {}: gpu {} twin {} ({:?} {:?})", method, q, g.features[q], c.features[q], grid, opts);
                let (dg, dc) = (sq_dist(grid, &opts, q, g.features[q]), sq_dist(grid, &opts, q, c.features[q]));
                prop_assert!((dg - dc).abs() <= 8.0 * F32_EPS * dg.max(dc), "{:?}: feature of {}: gpu {} (d2 {}) twin {} (d2 {}) ({:?} {:?})", method, q, g.features[q], dg, c.features[q], dc, grid, opts);
            }
            prop_assert!(ulps(g.dist[q], c.dist[q]) <= 1, "dist at {}: {} vs {}", q, g.dist[q], c.dist[q]);
            if let Some(m) = opts.max_distance {
                prop_assert!(g.dist[q].abs() <= m, "clamp {} at {}: {}", m, q, g.dist[q]);
            }
        }
        if mask.count_nonzero() == mask.data().len() && !opts.signed {
            prop_assert!(g.dist.iter().all(|d| *d == opts.max_distance.unwrap_or(f32::INFINITY)));
        }
    }

    /// Options outside the documented ranges are refused, never NaN or a panic.
    #[test]
    fn edt_refuses_bad_options(bad in prop::sample::select(vec![f32::NAN, f32::INFINITY, -1.0, 0.0, -0.0, f32::NEG_INFINITY, 1e-40, 1e-30, 1e25, f32::MAX]), axis in 0usize..3, md in any::<bool>()) {
        let mask = Mask::new(Grid::new3(4, 3, 2), vec![1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]).unwrap();
        let mut opts = Options::default();
        if md {
            if bad.is_nan() || bad < 0.0 {
                opts.max_distance = Some(bad);
            } else {
                return Ok(()); // 0 and +inf are valid clamps
            }
        } else {
            opts.sampling[axis] = bad;
        }
        prop_assert!(edt_cpu::check(&mask, &opts).is_err());
        prop_assert!(edt().run(&mask, Method::Exact, &opts).is_err());
        prop_assert!(edt_cpu::run(&mask, Method::Exact, &opts).is_err());
    }
}

/// Regression: an Accurate sum over a single infinity came back NaN (TwoSum's error term of an
/// infinite sum is inf - inf, and settling the pair added it back into hi). Every size and
/// position, every compensated op.
#[test]
fn accurate_sums_keep_a_lone_infinity() {
    for n in [1usize, 2, 5, 1023, 1025, 4096, 5003] {
        for at in [0, n / 2, n - 1] {
            for (v, want) in [
                (f32::INFINITY, Class::PosInf),
                (f32::NEG_INFINITY, Class::NegInf),
            ] {
                let mut xs = vec![0.25f32; n];
                xs[at] = v;
                for op in [ReduceOp::Sum, ReduceOp::Mean, ReduceOp::SumSq] {
                    for mode in [SumMode::Fast, SumMode::Accurate] {
                        let g = reducer().reduce_slice(&xs, op, mode).unwrap();
                        let want = if op == ReduceOp::SumSq {
                            Class::PosInf
                        } else {
                            want
                        };
                        assert_eq!(
                            class(g.value.as_f64()),
                            want,
                            "{op} {mode:?} n={n} at={at} {v}"
                        );
                    }
                }
                // Infinities of both signs meeting, and a NaN, give NaN.
                xs[(at + 1) % n] = -v;
                if n > 1 {
                    let g = reducer()
                        .reduce_slice(&xs, ReduceOp::Sum, SumMode::Accurate)
                        .unwrap();
                    assert!(g.value.as_f64().is_nan(), "n={n}: inf - inf should be NaN");
                }
                xs[at] = f32::NAN;
                let g = reducer()
                    .reduce_slice(&xs, ReduceOp::Sum, SumMode::Accurate)
                    .unwrap();
                assert!(g.value.as_f64().is_nan(), "n={n}: NaN in, NaN out");
            }
        }
    }
}
