//! Determinism: the same work on the same adapter gives bit-identical results: every
//! reduction (f32 Fast sums included, whose tree order is fixed), scans, stencil steps, and the
//! EDT's distances and features, each computed twice by freshly built kernel objects.

use kernels::edt::{Edt, Grid, JfaVariant, Mask, Method, Options};
use kernels::reduce::{ReduceOp, Reducer, Scalar, SumMode};
use kernels::scan::{ScanKind, Scanner};
use kernels::stencil::{Boundary, Stencil, Weights};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn bits(s: Scalar) -> u64 {
    match s {
        Scalar::F32(v) => v.to_bits() as u64,
        Scalar::F64(v) => v.to_bits(),
        Scalar::I32(v) => v as u32 as u64,
        Scalar::U32(v) => v as u64,
        Scalar::Int(v) => v as u64 ^ (v >> 64) as u64,
    }
}

#[test]
fn reductions_scans_stencils_and_edt_repeat_bit_for_bit() {
    let gpu = gpgpu_core::testing::gpu();
    let mut r = StdRng::seed_from_u64(42);
    // Mixed scales, so that the order of additions shows in the last bits.
    let xs: Vec<f32> = (0..(1 << 20) + 333)
        .map(|_| (r.random::<f32>() - 0.5) * 10f32.powi(r.random_range(-6..7)))
        .collect();
    let ints: Vec<i32> = (0..100_003).map(|_| r.random()).collect();

    let run_all = || {
        let red = Reducer::new(gpu).unwrap();
        let mut out = Vec::new();
        for op in ReduceOp::ALL {
            for mode in [SumMode::Fast, SumMode::Accurate] {
                let v = red.reduce_slice(&xs, op, mode).unwrap();
                out.push((bits(v.value), v.index));
                let v = red.reduce_slice(&ints, op, mode).unwrap();
                out.push((bits(v.value), v.index));
            }
        }
        let sc = Scanner::new(gpu).unwrap();
        let scan: Vec<u32> = sc
            .scan_slice(&xs, ScanKind::Inclusive)
            .unwrap()
            .into_iter()
            .map(f32::to_bits)
            .collect();
        let init = ndarray::Array2::from_shape_fn((97, 131), |(y, x)| xs[y * 131 + x]);
        let st = Stencil::new(gpu, 131, 97, Weights::heat(0.23), Boundary::Fixed(0.5)).unwrap();
        let field: Vec<u32> = st
            .run(init.view(), 25)
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let mask = Mask::random(Grid::new3(48, 40, 12), 0.02, 9).unwrap();
        let edt = Edt::new(gpu).unwrap();
        let mut e = Vec::new();
        for (method, opts) in [
            (Method::Exact, Options::default()),
            (
                Method::Exact,
                Options {
                    sampling: [1.0, 0.7, 2.5],
                    signed: true,
                    ..Options::default()
                },
            ),
            (
                Method::Jfa(JfaVariant::JfaPlus2),
                Options {
                    wrap: [true, false, true],
                    ..Options::default()
                },
            ),
        ] {
            let t = edt.run(&mask, method, &opts).unwrap();
            e.push((
                t.dist.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                t.features,
            ));
        }
        (out, scan, field, e)
    };
    let a = run_all();
    let b = run_all();
    assert_eq!(a.0, b.0, "reductions differ between two runs");
    assert!(a.1 == b.1, "scans differ between two runs");
    assert!(a.2 == b.2, "stencil fields differ between two runs");
    for (i, (x, y)) in a.3.iter().zip(&b.3).enumerate() {
        assert!(
            x.0 == y.0,
            "EDT case {i}: distances differ between two runs"
        );
        assert!(x.1 == y.1, "EDT case {i}: features differ between two runs");
    }
}
