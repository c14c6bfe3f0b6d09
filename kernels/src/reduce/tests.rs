//! The reductions on the GPU against their CPU twin, at every size and special value.

use rand::Rng;

use super::*;
use gpgpu_core::{Buffer, KernelSpec};

use super::gpu::subgroups_usable;
use crate::bench;
use crate::element::{ElemKind, Element};
use crate::testutil::{gpu, rng};

const SIZES: &[usize] = &[
    1,
    2,
    3,
    4,
    5,
    7,
    8,
    255,
    256,
    257,
    1023,
    1025,
    4095,
    4096,
    4097,
    8191,
    65_537,
    (1 << 20) + 3,
];

fn reducers() -> Vec<Reducer> {
    let g = gpu();
    let mut v = vec![Reducer::without_subgroups(g).unwrap()];
    if subgroups_usable(g, WG) {
        v.push(Reducer::new(g).unwrap());
    }
    // Few workgroups striding over tiles of an odd number of loads, the last one cut short;
    // and one workgroup per tile, with no cap.
    for spec in ["items=3,groups=5", "groups=0"] {
        v.push(Reducer::with_tuning(g, Tuning::parse(spec).unwrap()).unwrap());
    }
    v
}

#[test]
fn tuning_parses_and_refuses_what_it_cannot_run() {
    assert_eq!(Tuning::parse("").unwrap(), Tuning::default());
    let t = Tuning::parse(" items=8 , groups=4096").unwrap();
    assert_eq!((t.items, t.max_groups), (8, 4096));
    for bad in ["items=0", "items=33", "groups=-1", "depth=2", "items"] {
        let e = Tuning::parse(bad).unwrap_err().to_string();
        assert!(e.contains("reduce tuning"), "{bad}: {e}");
    }
    let t = Tuning {
        items: 0,
        max_groups: 0,
    };
    assert!(Reducer::with_tuning(gpu(), t).is_err());
}

/// Sum of |x| (or x^2): the scale error bounds of f32 sums are relative to.
fn magnitude(xs: &[f32], square: bool) -> f64 {
    xs.iter()
        .map(|&x| {
            if square {
                (x as f64) * (x as f64)
            } else {
                (x as f64).abs()
            }
        })
        .sum()
}

/// Checks one GPU result against the twin: exact for everything but f32 sums, which must be
/// within `units * 2^-24` (Fast) or `units * 2^-47` (Accurate) of the exact sum, relative to
/// the sum of magnitudes.
fn check<T: Element>(
    r: &Reducer,
    chunks: &[&Buffer<T>],
    data: &[T],
    op: ReduceOp,
    mode: SumMode,
    what: &str,
) {
    let g = r
        .reduce_chunks(chunks, op, mode)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    let c = cpu::reduce(data, op, mode).unwrap();
    assert_eq!(
        (g.op, g.elem, g.len, g.index),
        (c.op, c.elem, c.len, c.index),
        "{what}"
    );
    if T::KIND == ElemKind::F32 && op.is_sum() {
        let xs: &[f32] = bytemuck::cast_slice(data);
        let square = op == ReduceOp::SumSq;
        let exact = if square {
            cpu::sumsq_exact_f32(xs)
        } else {
            cpu::sum_exact_f32(xs)
        };
        let div = if op == ReduceOp::Mean {
            xs.len() as f64
        } else {
            1.0
        };
        let units = 64.0;
        let ulp = if mode == SumMode::Fast {
            (-24f64).exp2()
        } else {
            (-47f64).exp2()
        };
        let tol = units * ulp * magnitude(xs, square) / div;
        for (who, v) in [("gpu", g.value.as_f64()), ("cpu twin", c.value.as_f64())] {
            let err = (v - exact / div).abs();
            assert!(
                err <= tol,
                "{what}: {who} {v} vs exact {}: error {err:e} > {tol:e}",
                exact / div
            );
        }
        match mode {
            SumMode::Fast if op != ReduceOp::Mean => {
                assert!(matches!(g.value, Scalar::F32(_)), "{what}")
            }
            _ => assert!(matches!(g.value, Scalar::F64(_)), "{what}"),
        }
    } else {
        // Bit-level equality: f32 min/max keep -0.0 and NaN payloads.
        let bits = |s: Scalar| match s {
            Scalar::F32(v) => format!("f32 {:#x}", v.to_bits()),
            other => format!("{other:?}"),
        };
        assert_eq!(bits(g.value), bits(c.value), "{what}");
    }
}

fn sweep<T: Element>(make: impl Fn(&mut rand::rngs::StdRng) -> T, seed: u64) {
    let mut rg = rng(seed);
    for r in reducers() {
        for &n in SIZES {
            let data: Vec<T> = (0..n).map(|_| make(&mut rg)).collect();
            let buf = Buffer::from_slice(gpu(), &data).unwrap();
            for op in ReduceOp::ALL {
                let modes: &[SumMode] = if T::KIND == ElemKind::F32 && op.is_sum() {
                    &[SumMode::Fast, SumMode::Accurate]
                } else {
                    &[SumMode::Fast]
                };
                for &mode in modes {
                    let what = format!(
                        "{:?} {op} {mode:?} n={n} subgroups={} {:?}",
                        T::KIND,
                        r.uses_subgroups(),
                        r.tuning()
                    );
                    check(&r, &[&buf], &data, op, mode, &what);
                }
            }
        }
    }
}

#[test]
fn f32_ops_match_the_twin_at_every_size() {
    // Mixed signs and scales, with repeated values so that arg ops see ties.
    sweep(
        |r| {
            if r.random_bool(0.1) {
                0.5
            } else {
                (r.random::<f32>() - 0.5) * 1000.0
            }
        },
        1,
    );
}

#[test]
fn i32_ops_match_the_twin_at_every_size() {
    sweep(
        |r| {
            if r.random_bool(0.1) {
                7
            } else {
                r.random::<i32>()
            }
        },
        2,
    );
}

#[test]
fn u32_ops_match_the_twin_at_every_size() {
    sweep(
        |r| {
            if r.random_bool(0.1) {
                7
            } else {
                r.random::<u32>()
            }
        },
        3,
    );
}

#[test]
fn chunks_of_odd_lengths_reduce_as_one_input() {
    let g = gpu();
    let mut rg = rng(4);
    let lens = [5usize, 1, 3, 4097, 0, 10_000, 2];
    let data: Vec<f32> = (0..lens.iter().sum::<usize>())
        .map(|_| rg.random::<f32>() * 2.0 - 1.0)
        .collect();
    let mut at = 0;
    let bufs: Vec<Buffer<f32>> = lens
        .iter()
        .map(|&l| {
            at += l;
            Buffer::from_slice(g, &data[at - l..at]).unwrap()
        })
        .collect();
    let refs: Vec<&Buffer<f32>> = bufs.iter().collect();
    let ints: Vec<i32> = data.iter().map(|&x| (x * 1e9) as i32).collect();
    let mut at = 0;
    let ibufs: Vec<Buffer<i32>> = lens
        .iter()
        .map(|&l| {
            at += l;
            Buffer::from_slice(g, &ints[at - l..at]).unwrap()
        })
        .collect();
    let irefs: Vec<&Buffer<i32>> = ibufs.iter().collect();
    for r in reducers() {
        for op in ReduceOp::ALL {
            for mode in [SumMode::Fast, SumMode::Accurate] {
                check(
                    &r,
                    &refs,
                    &data,
                    op,
                    mode,
                    &format!("f32 chunks {op} {mode:?}"),
                );
            }
            check(
                &r,
                &irefs,
                &ints,
                op,
                SumMode::Fast,
                &format!("i32 chunks {op}"),
            );
        }
    }
}

#[test]
fn input_past_one_binding_is_split_not_refused() {
    let g = gpu();
    let max = Buffer::<f32>::max_len(g);
    // Just past the binding where that is small (lavapipe: 2^25 f32); elsewhere the same size,
    // split by hand at 2^25 so the multi-chunk path still runs.
    let n = max.min(1 << 25) + 1001;
    let mut data = bench::synthetic_f32(n, 9);
    let split = n - 1001;
    data[split + 17] = 2.0;
    data[split + 500] = 2.0;
    data[3] = -1.0;
    let r = Reducer::new(g).unwrap();
    let results: Vec<ReduceResult> = if max < n {
        assert!(upload_chunks(g, &data).unwrap().len() >= 2);
        [
            (ReduceOp::Sum, SumMode::Accurate),
            (ReduceOp::ArgMax, SumMode::Fast),
            (ReduceOp::ArgMin, SumMode::Fast),
        ]
        .iter()
        .map(|&(op, mode)| r.reduce_slice(&data, op, mode).unwrap())
        .collect()
    } else {
        let a = Buffer::from_slice(g, &data[..split]).unwrap();
        let b = Buffer::from_slice(g, &data[split..]).unwrap();
        [
            (ReduceOp::Sum, SumMode::Accurate),
            (ReduceOp::ArgMax, SumMode::Fast),
            (ReduceOp::ArgMin, SumMode::Fast),
        ]
        .iter()
        .map(|&(op, mode)| r.reduce_chunks(&[&a, &b], op, mode).unwrap())
        .collect()
    };
    let exact = cpu::sum_exact_f32(&data);
    let sum = results[0].value.as_f64();
    assert!(((sum - exact) / exact).abs() <= 1e-12, "{sum} vs {exact}");
    assert_eq!(results[0].len, n as u64);
    assert_eq!(
        (results[1].value, results[1].index),
        (Scalar::F32(2.0), Some(split as u64 + 17))
    );
    assert_eq!(
        (results[2].value, results[2].index),
        (Scalar::F32(-1.0), Some(3))
    );
}

#[test]
fn fast_and_accurate_meet_their_bounds_on_2_pow_24_uniform_values() {
    let g = gpu();
    let mut rg = rng(5);
    let data: Vec<f32> = (0..1 << 24).map(|_| rg.random::<f32>()).collect();
    let exact = cpu::sum_exact_f32(&data);
    let buf = Buffer::from_slice(g, &data).unwrap();
    for r in reducers() {
        let fast = r.sum_f32(&buf, SumMode::Fast).unwrap();
        let acc = r.sum_f32(&buf, SumMode::Accurate).unwrap();
        let (ef, ea) = (
            ((fast - exact) / exact).abs(),
            ((acc - exact) / exact).abs(),
        );
        assert!(
            ef <= 1e-6,
            "fast: {fast} vs {exact}: {ef:e} (subgroups={})",
            r.uses_subgroups()
        );
        assert!(
            ea <= 1e-12,
            "accurate: {acc} vs {exact}: {ea:e} (subgroups={})",
            r.uses_subgroups()
        );
    }
}

/// Values of +-1e8 in cancelling pairs among small ones, shuffled: the condition number
/// sum|x| / |sum x| is about 2e8.
fn ill_conditioned(n_small: usize, seed: u64) -> Vec<f32> {
    let mut rg = rng(seed);
    let mut v: Vec<f32> = (0..n_small).map(|_| rg.random::<f32>()).collect();
    for _ in 0..n_small / 2 {
        v.push(1e8);
        v.push(-1e8);
    }
    for i in (1..v.len()).rev() {
        v.swap(i, rg.random_range(0..=i));
    }
    v
}

#[test]
fn compensation_survives_the_compiler_on_ill_conditioned_input() {
    let g = gpu();
    let data = ill_conditioned(1 << 20, 6);
    let exact = cpu::sum_exact_f32(&data);
    let cond = magnitude(&data, false) / exact.abs();
    assert!(cond >= 1e8, "condition number {cond:e}");
    let buf = Buffer::from_slice(g, &data).unwrap();
    for r in reducers() {
        let acc = r.sum_f32(&buf, SumMode::Accurate).unwrap();
        let fast = r.sum_f32(&buf, SumMode::Fast).unwrap();
        let (ea, ef) = (
            ((acc - exact) / exact).abs(),
            ((fast - exact) / exact).abs(),
        );
        assert!(
            ea <= 1e-6,
            "accurate {acc} vs {exact}: {ea:e} (subgroups={})",
            r.uses_subgroups()
        );
        // The input is hard: plain f32 fails on it, so the compensation is what passes.
        assert!(
            ef > 1e-6,
            "fast {fast} vs {exact}: {ef:e}: the input is not ill-conditioned enough"
        );
    }
}

#[test]
fn twosum_recovers_what_rounding_drops_within_and_across_workgroups() {
    let g = gpu();
    for r in reducers() {
        // Within one invocation: 1 vanishes next to 1e8 in f32.
        let b = Buffer::from_slice(g, &[1e8f32, 1.0, -1e8]).unwrap();
        assert_eq!(r.sum_f32(&b, SumMode::Accurate).unwrap(), 1.0);
        // Across vec4 lanes, workgroups and passes (past 4096 * 2048 elements the partials
        // take two combining passes); Fast loses 1 next to 1e8 in invocation 0, and 0.25 next
        // to -1e8 in the second combining workgroup.
        let mut v = vec![0.0f32; 4096 * 2048 + 3 * 4096 + 8];
        let last = v.len() - 1;
        v[0] = 1e8;
        v[1] = 1.0;
        v[4096 * 2048 + 1] = 0.25;
        v[last] = -1e8;
        let b = Buffer::from_slice(g, &v).unwrap();
        assert_eq!(
            r.sum_f32(&b, SumMode::Accurate).unwrap(),
            1.25,
            "subgroups={}",
            r.uses_subgroups()
        );
        assert_eq!(r.sum_f32(&b, SumMode::Fast).unwrap(), 0.0);
        // In the scalar tail, which invocation 0 adds after its vec4s.
        let mut v = vec![0.0f32; 4099];
        v[0] = 1e8;
        v[4097] = 0.5;
        v[4098] = -1e8;
        let b = Buffer::from_slice(g, &v).unwrap();
        assert_eq!(r.sum_f32(&b, SumMode::Accurate).unwrap(), 0.5);
        assert_eq!(r.sum_f32(&b, SumMode::Fast).unwrap(), 0.0);
        // Squares: 2^-13 squared is lost against 1.
        let b = Buffer::from_slice(g, &[1.0f32, (-13f32).exp2()]).unwrap();
        let s = r
            .reduce_with(&b, ReduceOp::SumSq, SumMode::Accurate)
            .unwrap()
            .value
            .as_f64();
        assert_eq!(s, 1.0 + (-26f64).exp2());
    }
}

#[test]
fn results_repeat_bit_for_bit() {
    let g = gpu();
    let data = ill_conditioned(300_000, 7);
    let buf = Buffer::from_slice(g, &data).unwrap();
    for r in reducers() {
        for (op, mode) in [
            (ReduceOp::Sum, SumMode::Fast),
            (ReduceOp::Sum, SumMode::Accurate),
            (ReduceOp::SumSq, SumMode::Fast),
        ] {
            let runs: Vec<u64> = (0..3)
                .map(|_| {
                    r.reduce_with(&buf, op, mode)
                        .unwrap()
                        .value
                        .as_f64()
                        .to_bits()
                })
                .collect();
            assert!(
                runs.windows(2).all(|w| w[0] == w[1]),
                "{op} {mode:?}: {runs:x?}"
            );
        }
    }
}

#[test]
fn empty_input_is_a_clear_error() {
    let g = gpu();
    let r = Reducer::new(g).unwrap();
    let b = Buffer::<f32>::zeroed(g, 0).unwrap();
    for op in ReduceOp::ALL {
        let e = r.reduce(&b, op).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        assert!(cpu::reduce::<f32>(&[], op, SumMode::Fast).is_err());
    }
}

#[test]
fn f32_extremes_follow_total_order() {
    let g = gpu();
    let nan = f32::from_bits(0x7fc0_0001);
    let data = [
        1.0f32,
        -0.0,
        0.0,
        nan,
        f32::NEG_INFINITY,
        3.0,
        f32::NEG_INFINITY,
    ];
    let b = Buffer::from_slice(g, &data).unwrap();
    for r in reducers() {
        let get = |op| r.reduce(&b, op).unwrap();
        assert_eq!(get(ReduceOp::ArgMin).index, Some(4));
        assert_eq!(get(ReduceOp::ArgMax).index, Some(3));
        assert!(matches!(get(ReduceOp::Max).value, Scalar::F32(v) if v.to_bits() == nan.to_bits()));
        let zeros = Buffer::from_slice(g, &[0.0f32, -0.0, 0.0]).unwrap();
        let m = r.reduce(&zeros, ReduceOp::ArgMin).unwrap();
        assert_eq!(m.index, Some(1));
        assert!(matches!(m.value, Scalar::F32(v) if v.to_bits() == (-0.0f32).to_bits()));
    }
}

#[test]
fn integer_sums_are_exact_past_64_bits() {
    let g = gpu();
    let r = Reducer::new(g).unwrap();
    let big = Buffer::from_slice(g, &vec![u32::MAX; 300]).unwrap();
    let want = 300 * (u32::MAX as i128).pow(2);
    assert!(want > u64::MAX as i128);
    assert_eq!(
        r.reduce(&big, ReduceOp::SumSq).unwrap().value,
        Scalar::Int(want)
    );
    let neg = Buffer::from_slice(g, &vec![i32::MIN; 5000]).unwrap();
    assert_eq!(
        r.reduce(&neg, ReduceOp::Sum).unwrap().value,
        Scalar::Int(5000 * i32::MIN as i128)
    );
    assert_eq!(
        r.reduce(&neg, ReduceOp::SumSq).unwrap().value,
        Scalar::Int(5000 * (i32::MIN as i128).pow(2))
    );
    assert_eq!(
        r.reduce(&neg, ReduceOp::Mean).unwrap().value,
        Scalar::F64(i32::MIN as f64)
    );
}

#[test]
fn result_feeds_another_kernel_in_the_same_submit() {
    let g = gpu();
    let r = Reducer::new(g).unwrap();
    let mut rg = rng(8);
    let data: Vec<f32> = (0..100_001).map(|_| rg.random::<f32>() * 10.0).collect();
    let x = Buffer::from_slice(g, &data).unwrap();
    let y = Buffer::<f32>::zeroed(g, data.len()).unwrap();
    // A kernel of one's own reads the record through the library's include.
    let center = g
        .kernel(
            &KernelSpec::new(
                "center.wgsl",
                "@group(0) @binding(0) var<storage, read> x: array<f32>;
                 @group(0) @binding(1) var<storage, read> rec: ReduceRecord;
                 @group(0) @binding(2) var<storage, read_write> y: array<f32>;
                 @compute @workgroup_size(64)
                 fn main(@builtin(workgroup_id) w: vec3<u32>, @builtin(num_workgroups) n: vec3<u32>,
                         @builtin(local_invocation_index) l: u32) {
                     let i = gpgpu_linear_index(w, n, l, 64u);
                     if i < arrayLength(&x) { y[i] = x[i] - reduce_value_f32(rec); }
                 }",
                "main",
            )
            .lib(&crate::SHADERS)
            .includes(&["gpgpu/index.wgsl", "kernels/reduce/result.wgsl"]),
        )
        .unwrap();
    let mut rec = g.recorder();
    let plan = r
        .reduce_to_buffer(&mut rec, &x, ReduceOp::Mean, SumMode::Accurate)
        .unwrap();
    let bind = center
        .bind(&[x.binding(), plan.output().binding(), y.binding()])
        .unwrap();
    rec.dispatch_1d(&center, &[&bind], data.len() as u64)
        .unwrap();
    rec.run().unwrap();
    let mean = plan.read().unwrap().value.as_f64();
    let exact = cpu::sum_exact_f32(&data) / data.len() as f64;
    assert!((mean - exact).abs() <= 1e-12 * exact);
    let out = y.read_blocking().unwrap();
    let m32 = f32::from_bits(plan.output().read_blocking().unwrap()[0]);
    assert!((m32 as f64 - exact).abs() <= 1e-6 * exact);
    for (i, (&o, &xi)) in out.iter().zip(&data).enumerate() {
        assert_eq!(o, xi - m32, "element {i}");
    }
    assert_eq!(plan.output().read_blocking().unwrap()[2], data.len() as u32);
}

#[test]
fn exact_oracle_is_exact() {
    assert_eq!(cpu::sum_exact_f32(&[1e8, 1.0, -1e8]), 1.0);
    assert_eq!(
        cpu::sum_exact_f32(&[f32::MAX, f32::MAX, -f32::MAX]),
        f32::MAX as f64
    );
    let tiny = f32::from_bits(1);
    assert_eq!(
        cpu::sum_exact_f32(&[tiny, 1.0, -1.0, tiny]),
        2.0 * tiny as f64
    );
    assert!(cpu::sum_exact_f32(&[f32::INFINITY, f32::NEG_INFINITY]).is_nan());
    assert_eq!(cpu::sum_exact_f32(&[f32::INFINITY, 1.0]), f64::INFINITY);
    // Multiples of 2^-24 in [0, 1): an i128 fixed-point sum is exact too.
    let mut rg = rng(10);
    let xs: Vec<f32> = (0..200_000).map(|_| rg.random::<f32>() - 0.5).collect();
    let fixed: i128 = xs
        .iter()
        .map(|&x| (x as f64 * (1u64 << 25) as f64) as i128)
        .sum();
    assert_eq!(cpu::sum_exact_f32(&xs), fixed as f64 / (1u64 << 25) as f64);
    let sq: i128 = xs
        .iter()
        .map(|&x| ((x as f64 * (1u64 << 25) as f64) as i128).pow(2))
        .sum();
    assert_eq!(cpu::sumsq_exact_f32(&xs), sq as f64 / (1u64 << 50) as f64);
    assert_eq!(cpu::sum_exact_f32(&[-3.5, 1.25]), -2.25);
}
