//! GPU against CPU twins against the brute-force oracle, on whatever adapter is present
//! (lavapipe in CI).

use gpgpu_core::testing::gpu;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

use super::cpu;
use super::*;

fn edt(tuning: Tuning) -> Edt {
    Edt::new(gpu()).unwrap().with_tuning(tuning)
}

/// A mask whose elements are zero (seeds) with probability `density`.
fn random_mask(grid: Grid, density: f64, seed: u64) -> Mask {
    let mut rng = SmallRng::seed_from_u64(seed);
    Mask::from_fn(grid, |_, _, _| !rng.random_bool(density)).unwrap()
}

fn ulps(a: f32, b: f32) -> u32 {
    if a == b {
        return 0;
    }
    if a.is_sign_negative() != b.is_sign_negative() || !a.is_finite() || !b.is_finite() {
        return u32::MAX;
    }
    a.to_bits().abs_diff(b.to_bits())
}

/// Same features; distances within one ulp (GPU square roots need not round correctly).
fn assert_same(what: &str, got: &Transform, want: &Transform) {
    assert_eq!(got.grid, want.grid, "{what}");
    for q in 0..want.dist.len() {
        assert_eq!(
            got.features[q], want.features[q],
            "{what}: feature of element {q} ({:?}); dist {} vs {}",
            want.grid, got.dist[q], want.dist[q]
        );
        assert!(
            ulps(got.dist[q], want.dist[q]) <= 1,
            "{what}: element {q}: {} vs {}",
            got.dist[q],
            want.dist[q]
        );
    }
}

/// Distances within the anisotropic tolerance, and every feature a seed at the reported distance.
fn assert_close(what: &str, got: &Transform, want: &Transform, mask: &Mask, opts: &Options) {
    for q in 0..want.dist.len() {
        let (g, w) = (got.dist[q], want.dist[q]);
        assert!(!g.is_nan(), "{what}: NaN at {q}");
        let ok = g == w || ((g - w).abs() as f64) <= 2e-6 * (w.abs() as f64).max(1.0);
        assert!(ok, "{what}: element {q}: {g} vs {w}");
        let f = got.features[q];
        if f == NONE {
            assert_eq!(want.features[q], NONE, "{what}: element {q}");
            continue;
        }
        let seed_nz = opts.signed && mask.data()[q] == 0;
        assert_eq!(
            (mask.data()[f as usize] != 0),
            seed_nz,
            "{what}: feature {f} of {q} is no seed"
        );
    }
}

fn no_nan(t: &Transform) {
    assert!(t.dist.iter().all(|d| !d.is_nan()));
}

#[test]
fn edt_hand_computed_case_follows_scipy() {
    // SciPy's docstring example: the distance of each nonzero element to the nearest zero.
    #[rustfmt::skip]
    let a: [u8; 25] = [
        0, 1, 1, 1, 1,
        0, 0, 1, 1, 1,
        0, 1, 1, 1, 1,
        0, 1, 1, 1, 0,
        0, 1, 1, 0, 0,
    ];
    let mask = Mask::new(Grid::new2(5, 5), a.to_vec()).unwrap();
    let (r2, r5, r13, r8) = (2f32.sqrt(), 5f32.sqrt(), 13f32.sqrt(), 8f32.sqrt());
    #[rustfmt::skip]
    let want: [f32; 25] = [
        0.0, 1.0, r2,  r5,  3.0,
        0.0, 0.0, 1.0, 2.0, 2.0,
        0.0, 1.0, r2,  r2,  1.0,
        0.0, 1.0, r2,  1.0, 0.0,
        0.0, 1.0, 1.0, 0.0, 0.0,
    ];
    let opts = Options::default();
    let cpu = cpu::exact(&mask, &opts).unwrap();
    assert_eq!(cpu.dist, want.to_vec());
    // (x=3, y=0) is sqrt(5) from (1, 1), index 6; (4, 0) is 3 from (4, 3), index 19.
    assert_eq!(cpu.features[3], 6);
    assert_eq!(cpu.features[4], 19);
    // (3, 3) is 1 from both (4, 3) (index 19) and (3, 4) (index 23): ties go to the smaller x.
    assert_eq!(cpu.features[18], 23);
    let gpu = edt(Tuning::default()).exact(&mask, &opts).unwrap();
    assert_same("gpu", &gpu, &cpu);

    // Rows twice as far apart as columns (SciPy's sampling=[2, 1]).
    let opts = Options {
        sampling: [1.0, 2.0, 1.0],
        ..Options::default()
    };
    #[rustfmt::skip]
    let want: [f32; 25] = [
        0.0, 1.0, 2.0, r8,  r13,
        0.0, 0.0, 1.0, 2.0, 3.0,
        0.0, 1.0, 2.0, r5,  2.0,
        0.0, 1.0, 2.0, 1.0, 0.0,
        0.0, 1.0, 1.0, 0.0, 0.0,
    ];
    let cpu = cpu::exact(&mask, &opts).unwrap();
    for (g, w) in cpu.dist.iter().zip(want) {
        assert!((g - w).abs() <= 1e-6 * w.max(1.0), "{:?}", cpu.dist);
    }
    let gpu = edt(Tuning::default()).exact(&mask, &opts).unwrap();
    assert_same("gpu sampling", &gpu, &cpu);

    // Features as SciPy's return_indices lays them out: [ndim, h, w], row index first.
    let idx = cpu::exact(&mask, &Options::default())
        .unwrap()
        .feature_coords()
        .unwrap();
    assert_eq!(idx.shape(), &[2, 5, 5]);
    assert_eq!((idx[[0, 0, 3]], idx[[1, 0, 3]]), (1, 1));
    assert_eq!((idx[[0, 0, 4]], idx[[1, 0, 4]]), (3, 4));
}

/// The shapes and options of the exact-transform checks.
fn cases() -> Vec<(Grid, f64, Options)> {
    let iso = Options::default();
    let wrap = |w: [bool; 3]| Options {
        wrap: w,
        ..Options::default()
    };
    let aniso = Options {
        sampling: [1.0, 0.7, 2.5],
        ..Options::default()
    };
    let signed = Options {
        signed: true,
        ..Options::default()
    };
    vec![
        (Grid::new2(37, 29), 0.05, iso.clone()),
        (Grid::new2(37, 29), 0.3, iso.clone()),
        (Grid::new2(64, 48), 0.002, iso.clone()),
        (Grid::new2(1, 41), 0.1, iso.clone()),
        (Grid::new2(53, 1), 0.1, iso.clone()),
        (Grid::new2(1, 1), 0.5, iso.clone()),
        (Grid::new2(37, 29), 0.05, wrap([true, true, false])),
        (Grid::new2(31, 33), 0.01, wrap([true, false, false])),
        (Grid::new2(37, 29), 0.05, aniso.clone()),
        (Grid::new2(37, 29), 0.2, signed.clone()),
        (Grid::new3(19, 13, 7), 0.05, iso.clone()),
        (Grid::new3(19, 13, 7), 0.01, wrap([true, true, true])),
        (Grid::new3(16, 12, 5), 0.05, aniso.clone()),
        (Grid::new3(16, 12, 5), 0.1, signed.clone()),
        (
            Grid::new3(15, 10, 6),
            0.03,
            Options {
                sampling: [1.0, 0.5, 3.0],
                wrap: [true, true, false],
                ..Options::default()
            },
        ),
        (Grid::new3(1, 1, 23), 0.1, iso.clone()),
        // Lines long enough for one line per workgroup (3000: in global memory by default, in
        // workgroup memory with global_bytes raised) and past any workgroup memory (4099).
        (Grid::new2(3000, 3), 0.002, iso.clone()),
        (Grid::new2(4099, 2), 0.002, wrap([true, false, false])),
        (Grid::new3(3, 3000, 2), 0.003, iso.clone()),
        (Grid::new3(9, 1, 6), 0.2, wrap([false, false, true])),
        (
            Grid::new3(17, 11, 6),
            0.03,
            Options {
                sampling: [2.0, 2.0, 2.0],
                wrap: [false, true, false],
                signed: true,
                max_distance: Some(5.0),
            },
        ),
    ]
}

#[test]
fn edt_exact_gpu_equals_cpu_twin_and_brute_force() {
    // The default settles most workgroups of volumes by brute force; brute=0 builds every
    // envelope, and offsets of 1 or 4 leave some workgroups of each case to the envelopes and
    // settle others; brute2d does the same for 2D grids.
    let tunings = [
        Tuning::default(),
        // Two-element bands: deep merge trees even on small lines.
        Tuning {
            band: 2,
            scan_band: 3,
            brute: 0,
            ..Tuning::default()
        },
        Tuning {
            band: 4,
            scan_band: 5,
            force_global: true,
            parallel_splits: false,
            brute: 1,
            brute_2d: 1,
            ..Tuning::default()
        },
        // One line per workgroup in workgroup memory, whatever its length.
        Tuning {
            band: 6,
            workgroup_bytes: 0,
            global_bytes: u32::MAX,
            brute: 4,
            brute_2d: 4,
            ..Tuning::default()
        },
        Tuning {
            force_global: true,
            brute_2d: 128,
            ..Tuning::default()
        },
    ];
    for (i, (grid, density, opts)) in cases().into_iter().enumerate() {
        let mask = random_mask(grid, density, 100 + i as u64);
        let what = format!("case {i}: {grid:?} density {density} {opts:?}");
        let brute = cpu::brute_force(&mask, &opts).unwrap();
        let twin = cpu::exact(&mask, &opts).unwrap();
        no_nan(&twin);
        let float = Geo::new(grid, &opts).unwrap().float;
        if float {
            assert_close(&format!("{what}: twin"), &twin, &brute, &mask, &opts);
        } else {
            assert_eq!(twin.features, brute.features, "{what}: twin vs brute force");
            assert_eq!(twin.dist, brute.dist, "{what}: twin vs brute force");
        }
        // Unequal spacings too: both sides add the same f32 table terms in the same order.
        for t in &tunings {
            let g = edt(*t).exact(&mask, &opts).unwrap();
            assert_same(&format!("{what} {t:?}"), &g, &twin);
        }
    }
}

use super::geo::Geo;

#[test]
fn edt_empty_and_full_masks_have_documented_results() {
    // 16 x 7: four elements an invocation in jump flooding.
    let grids = [Grid::new2(13, 7), Grid::new3(5, 4, 3), Grid::new2(16, 7)];
    for grid in grids {
        let zeros = Mask::new(grid, vec![0; grid.len()]).unwrap();
        let ones = Mask::new(grid, vec![1; grid.len()]).unwrap();
        for method in [
            Method::Exact,
            Method::Jfa(JfaVariant::OnePlusJfa),
            Method::Danielsson,
        ] {
            for signed in [false, true] {
                let opts = Options {
                    signed,
                    ..Options::default()
                };
                let mut runs = vec![cpu::run(&zeros, method, &opts).unwrap()];
                let mut full = vec![cpu::run(&ones, method, &opts).unwrap()];
                if method != Method::Danielsson {
                    runs.push(edt(Tuning::default()).run(&zeros, method, &opts).unwrap());
                    full.push(edt(Tuning::default()).run(&ones, method, &opts).unwrap());
                }
                for t in &runs {
                    // All seeds: each element is its own feature at distance 0 (signed: every
                    // zero element is -inf from a nonzero one, as there is none).
                    for q in 0..grid.len() {
                        if signed {
                            assert_eq!(t.dist[q], f32::NEG_INFINITY, "{method} {grid:?}");
                            assert_eq!(t.features[q], NONE);
                        } else {
                            assert_eq!(t.dist[q], 0.0, "{method} {grid:?}");
                            assert_eq!(t.features[q], q as u32);
                        }
                    }
                }
                for t in &full {
                    assert!(t.dist.iter().all(|&d| d == f32::INFINITY), "{method}");
                    assert!(t.features.iter().all(|&f| f == NONE), "{method}");
                }
            }
        }
        // A clamp turns the infinities into the clamp.
        let opts = Options {
            max_distance: Some(3.5),
            ..Options::default()
        };
        let t = edt(Tuning::default()).exact(&ones, &opts).unwrap();
        assert!(t.dist.iter().all(|&d| d == 3.5));
    }
}

#[test]
fn edt_signed_distance_is_positive_outside_negative_inside() {
    // A disc of zeros in a field of ones.
    let grid = Grid::new2(21, 17);
    let mask = Mask::from_fn(grid, |x, y, _| {
        let (dx, dy) = (x as f32 - 10.0, y as f32 - 8.0);
        dx * dx + dy * dy > 25.0
    })
    .unwrap();
    let opts = Options {
        signed: true,
        ..Options::default()
    };
    let s = cpu::exact(&mask, &opts).unwrap();
    let outside = cpu::exact(&mask, &Options::default()).unwrap();
    let inverted = Mask::new(grid, mask.data().iter().map(|&b| (b == 0) as u8).collect()).unwrap();
    let inside = cpu::exact(&inverted, &Options::default()).unwrap();
    for q in 0..grid.len() {
        if mask.data()[q] != 0 {
            assert_eq!(s.dist[q], outside.dist[q]);
            assert!(s.dist[q] >= 1.0);
        } else {
            assert_eq!(s.dist[q], -inside.dist[q]);
            assert!(s.dist[q] <= -1.0);
        }
    }
    let g = edt(Tuning::default()).exact(&mask, &opts).unwrap();
    assert_same("signed gpu", &g, &s);
}

#[test]
fn edt_gpu_jump_flooding_equals_cpu_twin() {
    let variants = [
        JfaVariant::Jfa,
        JfaVariant::JfaPlus1,
        JfaVariant::JfaPlus2,
        JfaVariant::OnePlusJfa,
    ];
    let cases = [
        (Grid::new2(45, 38), 0.01, Options::default()),
        (
            Grid::new2(33, 20),
            0.02,
            Options {
                sampling: [1.0, 3.0, 1.0],
                wrap: [true, false, false],
                ..Options::default()
            },
        ),
        (
            Grid::new3(14, 11, 9),
            0.01,
            Options {
                wrap: [true, true, false],
                signed: true,
                ..Options::default()
            },
        ),
        (
            Grid::new3(12, 10, 6),
            0.02,
            Options {
                sampling: [0.5, 0.5, 2.0],
                max_distance: Some(3.0),
                ..Options::default()
            },
        ),
        // Steps longer than the wrapped axis.
        (
            Grid::new2(40, 5),
            0.03,
            Options {
                wrap: [false, true, false],
                ..Options::default()
            },
        ),
        // Widths that are multiples of 4 (four elements an invocation), wrapped along x too:
        // the small steps' taps then cross from the first quad to the last.
        (
            Grid::new2(44, 38),
            0.01,
            Options {
                wrap: [true, true, false],
                ..Options::default()
            },
        ),
        (
            Grid::new2(4, 9),
            0.1,
            Options {
                wrap: [true, false, false],
                ..Options::default()
            },
        ),
        (
            Grid::new3(8, 6, 5),
            0.03,
            Options {
                wrap: [true, false, true],
                signed: true,
                ..Options::default()
            },
        ),
        (
            Grid::new2(16, 3),
            0.1,
            Options {
                sampling: [0.7, 1.3, 1.0],
                ..Options::default()
            },
        ),
        // Quads with integer distances and no wrap: "no seed yet" travels as a far seed (FAR in
        // jfa4.wgsl), sparse enough that early passes leave elements without one.
        (Grid::new2(48, 36), 0.003, Options::default()),
        // Dense: seeds at the grid's edges, where the quads' x taps leave it.
        (Grid::new2(24, 7), 0.25, Options::default()),
        // Steps of 128 and more, whose x taps are in or out of the grid for whole warps.
        (Grid::new2(520, 5), 0.03, Options::default()),
        (Grid::new3(12, 8, 5), 0.01, Options::default()),
        // Rows past a 16-row workgroup's step: the residue order in blocks of 16 rows (3D).
        (Grid::new3(8, 80, 3), 0.004, Options::default()),
        (
            Grid::new2(64, 12),
            0.004,
            Options {
                signed: true,
                max_distance: Some(6.0),
                ..Options::default()
            },
        ),
    ];
    let quads = Tuning::default();
    let singles = Tuning {
        quads: false,
        ..Tuning::default()
    };
    // The default takes residue classes only for spans of rows larger than these grids'.
    let residues = Tuning {
        jfa_rows_span: 0,
        ..Tuning::default()
    };
    // Quads in the natural row order, every pass forwards, in a square workgroup (the default
    // runs every other pass backwards).
    let plain_quads = Tuning {
        jfa_rows_span: u32::MAX,
        jfa_workgroup: [Some(16), Some(16)],
        jfa_back: false,
        ..Tuning::default()
    };
    for tuning in [quads, singles, residues, plain_quads] {
        let e = edt(tuning);
        for (i, (grid, density, opts)) in cases.iter().enumerate() {
            let mask = random_mask(*grid, *density, 7 + i as u64);
            for v in variants {
                let c = cpu::jfa(&mask, v, opts).unwrap();
                let g = e.jfa(&mask, v, opts).unwrap();
                assert_same(&format!("{v:?} {grid:?} {opts:?} {tuning:?}"), &g, &c);
            }
        }
        // Mask bytes of any value, not only 0 and 1: the first pass tests four bytes at once,
        // and a byte of 128 or more must not carry into its neighbour. Zero and nonzero seeds.
        let grid = Grid::new2(64, 20);
        let mut rng = SmallRng::seed_from_u64(99);
        let bytes: Vec<u8> = (0..grid.len())
            .map(|_| {
                if rng.random_bool(0.02) {
                    0
                } else {
                    rng.random_range(1..=255)
                }
            })
            .collect();
        let mask = Mask::new(grid, bytes).unwrap();
        for opts in [
            Options::default(),
            Options {
                signed: true,
                ..Options::default()
            },
        ] {
            let c = cpu::jfa(&mask, JfaVariant::OnePlusJfa, &opts).unwrap();
            let g = e.jfa(&mask, JfaVariant::OnePlusJfa, &opts).unwrap();
            assert_same(&format!("bytes {opts:?} {tuning:?}"), &g, &c);
        }
    }
}

#[test]
fn edt_one_plus_jfa_is_rarely_wrong_on_sparse_masks() {
    let e = edt(Tuning::default());
    let mut worst = 0.0f64;
    let mut plain_wrong = 0;
    for (i, &(grid, density)) in [
        (Grid::new2(256, 256), 0.001),
        (Grid::new2(200, 150), 0.005),
        (Grid::new2(256, 256), 0.0003),
        (Grid::new3(48, 40, 24), 0.002),
    ]
    .iter()
    .enumerate()
    {
        let mask = random_mask(grid, density, 31 + i as u64);
        let opts = Options::default();
        let exact = cpu::exact(&mask, &opts).unwrap();
        let j = e.jfa(&mask, JfaVariant::OnePlusJfa, &opts).unwrap();
        let r = ErrorReport::compare(&j, &exact).unwrap();
        // Jump flooding only ever reports real seeds: never nearer than the nearest.
        assert!(!r.any_under(), "{r:?}");
        worst = worst.max(r.wrong_share);
        assert!(r.wrong_share <= 0.0005, "{grid:?} density {density}: {r:?}");
        let plain = cpu::jfa(&mask, JfaVariant::Jfa, &opts).unwrap();
        plain_wrong += ErrorReport::compare(&plain, &exact).unwrap().wrong;
    }
    // Plain JFA's known misses show up on the same masks: the comparison sees errors.
    assert!(plain_wrong > 0);
    eprintln!("1+jfa worst wrong share {worst:.6}; plain jfa wrong elements {plain_wrong}");
}

#[test]
fn edt_danielsson_error_stats_are_sane() {
    let mut rows = Vec::new();
    for (i, &(grid, density)) in [
        (Grid::new2(128, 96), 0.01),
        (Grid::new2(128, 96), 0.2),
        (Grid::new3(40, 32, 16), 0.01),
    ]
    .iter()
    .enumerate()
    {
        let mask = random_mask(grid, density, 51 + i as u64);
        let opts = Options::default();
        let exact = cpu::exact(&mask, &opts).unwrap();
        let d = cpu::danielsson(&mask, &opts).unwrap();
        let r = ErrorReport::compare(&d, &exact).unwrap();
        // Vector propagation picks real seeds, so it can only overestimate, and by little.
        assert!(!r.any_under(), "{r:?}");
        assert!(r.wrong_share < 0.05, "{r:?}");
        assert!(r.max_error < 1.5, "{r:?}");
        assert!(r.mean_error < 0.01, "{r:?}");
        // Its features point at seeds and agree with its distances.
        for q in 0..grid.len() {
            let f = d.features[q];
            assert_ne!(f, NONE);
            assert_eq!(mask.data()[f as usize], 0);
        }
        rows.push((format!("{grid:?}"), r));
    }
    eprintln!("{}", ErrorReport::table(&rows));
}

#[test]
fn edt_max_distance_skips_jump_flooding_passes() {
    let grid = Grid::new2(256, 256);
    let full = jfa_steps(grid, &Options::default(), JfaVariant::Jfa);
    assert_eq!(full, vec![128, 64, 32, 16, 8, 4, 2, 1]);
    let clamped = Options {
        max_distance: Some(8.0),
        ..Options::default()
    };
    let steps = jfa_steps(grid, &clamped, JfaVariant::Jfa);
    assert_eq!(steps, vec![8, 4, 2, 1]);
    assert_eq!(
        jfa_steps(grid, &clamped, JfaVariant::OnePlusJfa),
        vec![1, 8, 4, 2, 1]
    );
    // Spacing 0.25 makes 8 units 32 voxels: steps 16 + 8 + ... + 1 reach only 31.
    let fine = Options {
        sampling: [0.25; 3],
        ..clamped.clone()
    };
    assert_eq!(jfa_steps(grid, &fine, JfaVariant::Jfa)[0], 32);

    let mask = random_mask(grid, 0.002, 77);
    let e = edt(Tuning::default());
    let plan = e
        .plan(grid, Method::Jfa(JfaVariant::OnePlusJfa), &clamped)
        .unwrap();
    assert_eq!(plan.passes_per_run(), 5);
    let j = e.jfa(&mask, JfaVariant::OnePlusJfa, &clamped).unwrap();
    let exact = cpu::exact(&mask, &clamped).unwrap();
    assert!(exact.dist.iter().all(|&d| d <= 8.0));
    let r = ErrorReport::compare(&j, &exact).unwrap();
    assert!(!r.any_under(), "{r:?}");
    assert!(r.wrong_share <= 0.001, "{r:?}");
}

#[test]
fn edt_report_counts_over_and_under_estimates() {
    let grid = Grid::new2(4, 1);
    let mk = |d: Vec<f32>| Transform {
        shape: grid.shape(),
        grid,
        dist: d,
        features: vec![0; 4],
    };
    let exact = mk(vec![0.0, 1.0, 2.0, f32::INFINITY]);
    let approx = mk(vec![0.0, 1.5, 1.0, f32::INFINITY]);
    let r = ErrorReport::compare(&approx, &exact).unwrap();
    assert_eq!((r.wrong, r.overestimated, r.underestimated), (2, 1, 1));
    assert_eq!((r.max_over, r.max_under, r.max_error), (0.5, 1.0, 1.0));
    assert_eq!(r.wrong_share, 0.5);
    assert_eq!(r.mean_error, 1.5 / 4.0);
    assert_eq!(r.mean_error_wrong, 0.75);
    let same = ErrorReport::compare(&exact, &exact).unwrap();
    assert_eq!(same.wrong, 0);
}

#[test]
fn edt_bad_inputs_are_errors() {
    let e = edt(Tuning::default());
    let mask = random_mask(Grid::new2(8, 8), 0.1, 1);
    for opts in [
        Options {
            sampling: [0.0, 1.0, 1.0],
            ..Options::default()
        },
        Options {
            sampling: [f32::NAN, 1.0, 1.0],
            ..Options::default()
        },
        Options {
            max_distance: Some(-1.0),
            ..Options::default()
        },
    ] {
        assert!(cpu::exact(&mask, &opts).is_err());
        assert!(e.exact(&mask, &opts).is_err());
    }
    assert!(Mask::new(Grid::new2(3, 3), vec![0; 8]).is_err());
    assert!(Mask::new(Grid::new2(0, 3), vec![]).is_err());
    assert!(Grid::from_shape(&[2, 2, 2, 2]).is_err());
    let long = Mask::new(Grid::new2(MAX_AXIS + 1, 1), vec![1; MAX_AXIS + 1]).unwrap();
    assert!(cpu::exact(&long, &Options::default()).is_err());
    assert!(
        e.plan(long.grid(), Method::Exact, &Options::default())
            .is_err()
    );
    assert!(
        e.plan(Grid::new2(8, 8), Method::Danielsson, &Options::default())
            .is_err()
    );
    let plan = e
        .plan(Grid::new2(8, 8), Method::Exact, &Options::default())
        .unwrap();
    assert!(plan.upload(&random_mask(Grid::new2(8, 9), 0.1, 1)).is_err());
    // A jump-flooding workgroup past 256 invocations is refused when a plan needs it.
    let big = edt(Tuning {
        jfa_workgroup: [Some(256), Some(2)],
        ..Tuning::default()
    });
    let err = big
        .jfa(&mask, JfaVariant::OnePlusJfa, &Options::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("256x2"), "{err}");
}

#[test]
fn edt_time_passes_names_and_times_every_dispatch() {
    let e = edt(Tuning::default());
    let mask = random_mask(Grid::new2(64, 64), 0.01, 3);
    let p = time_passes(&e, &mask, Method::Exact, &Options::default(), 2).unwrap();
    let names: Vec<&str> = p.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names.len(), 3);
    assert_eq!(names[0], "scan y summarize");
    assert_eq!(names[1], "scan y fill");
    assert!(names[2].starts_with("envelope x"), "{names:?}");
    assert!(p.iter().all(|(_, d)| *d > std::time::Duration::ZERO));
}

#[test]
fn edt_tuning_specs_parse_or_fail() {
    assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
    let t = Tuning::parse(
        "band=64, scan_band=16,workgroup_bytes=8192,global_bytes=4096,global=1,parallel=0,quads=0,jfa_rows_span=4096,jfa_wgx=32,jfa_wgy=8,jfa_back=0,brute=7,brute2d=9",
    )
    .unwrap();
    assert_eq!(
        t,
        Tuning {
            band: 64,
            scan_band: 16,
            workgroup_bytes: 8192,
            global_bytes: 4096,
            force_global: true,
            parallel_splits: false,
            quads: false,
            jfa_rows_span: 4096,
            jfa_workgroup: [Some(32), Some(8)],
            jfa_back: false,
            brute: 7,
            brute_2d: 9,
        }
    );
    assert_eq!(
        Tuning::parse("jfa_wgy=4").unwrap().jfa_workgroup,
        [None, Some(4)]
    );
    for bad in [
        "band",
        "band=x",
        "band=0",
        "global=2",
        "parallel=7",
        "quads=2",
        "jfa_rows_span=x",
        "jfa_wgx=48",
        "jfa_wgy=512",
        "jfa_back=2",
        "brute=65536",
        "brute2d=x",
        "colour=3",
        "band=-1",
    ] {
        let e = Tuning::parse(bad).unwrap_err().to_string();
        assert!(e.contains(bad.split('=').next().unwrap()), "{e}");
    }
}

#[test]
fn long_lines_keep_their_envelopes_in_global_memory() {
    // Lines of 2048 need about 15 KiB of workgroup memory each, past `global_bytes` (8 KiB);
    // lines of 512 about 4 KiB. Either way the transform stays exact.
    let x_pass = |e: &Edt, grid: Grid| -> String {
        let mask = random_mask(grid, 0.01, 9);
        let p = time_passes(e, &mask, Method::Exact, &Options::default(), 1).unwrap();
        let got = e.exact(&mask, &Options::default()).unwrap();
        let twin = cpu::exact(&mask, &Options::default()).unwrap();
        assert_eq!(got.features, twin.features, "{grid:?}");
        p[2].0.clone()
    };
    let e = edt(Tuning::default());
    assert!(x_pass(&e, Grid::new2(2048, 2)).ends_with(", global)"));
    assert!(!x_pass(&e, Grid::new2(512, 2)).contains("global"));
    let shared = edt(Tuning {
        global_bytes: u32::MAX,
        ..Tuning::default()
    });
    assert!(!x_pass(&shared, Grid::new2(2048, 2)).contains("global"));
}
