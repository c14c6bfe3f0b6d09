//! The stencil on the GPU against its CPU twin.

use std::f64::consts::PI;

use ndarray::Array2;
use rand::Rng;

use super::*;
use crate::testutil::{gpu, rng};

const BOUNDARIES: [Boundary; 3] = [Boundary::Clamp, Boundary::Wrap, Boundary::Fixed(0.75)];

fn max_diff(a: &Array2<f32>, b: &Array2<f32>) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn steps_match_the_twin_for_every_boundary() {
    let g = gpu();
    let mut rg = rng(1);
    for &(w, h) in &[
        (1usize, 1usize),
        (1, 7),
        (4, 1),
        (4, 5),
        (5, 3),
        (8, 2),
        (33, 17),
        (64, 64),
        (130, 70),
        (132, 37),
    ] {
        let init = Array2::from_shape_fn((h, w), |_| rg.random::<f32>());
        for b in BOUNDARIES {
            for weights in [Weights::heat(0.2), Weights::jacobi()] {
                let st = Stencil::new(g, w, h, weights, b).unwrap();
                assert_eq!(st.steps_quads(), w % 4 == 0);
                // Odd and even step counts end in either buffer of the pair.
                for steps in [0u32, 1, 2, 7] {
                    let gpu_out = st.run(init.view(), steps).unwrap();
                    let cpu_out = cpu::run(init.view(), steps, weights, b);
                    let d = max_diff(&gpu_out, &cpu_out);
                    assert!(
                        d <= 1e-5,
                        "{w}x{h} {b:?} {weights:?} {steps} steps: max diff {d}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_constant_field_stays_constant() {
    let g = gpu();
    let c = 0.625f32;
    for b in [Boundary::Clamp, Boundary::Wrap, Boundary::Fixed(c)] {
        let st = Stencil::new(g, 37, 21, Weights::heat(0.125), b).unwrap();
        let out = st.run(Array2::from_elem((21, 37), c).view(), 50).unwrap();
        // 0.125 and 0.5 are exact, so every step is exact too.
        assert!(out.iter().all(|&v| v == c), "{b:?}");
    }
}

/// Checks that `steps` steps scale `mode` (a discrete eigenfunction for the boundary) by
/// `factor^steps`.
fn check_mode(
    b: Boundary,
    w: usize,
    h: usize,
    mode: impl Fn(usize, usize) -> f64,
    theta: (f64, f64),
) {
    let g = gpu();
    let weights = Weights::heat(0.2);
    let steps = 25;
    let init = Array2::from_shape_fn((h, w), |(y, x)| mode(x, y) as f32);
    let st = Stencil::new(g, w, h, weights, b).unwrap();
    let out = st.run(init.view(), steps).unwrap();
    let f = weights.mode_factor(theta.0, theta.1).powi(steps as i32);
    assert!(
        f < 0.9 && f > 0.01,
        "factor {f}: pick a mode that decays visibly"
    );
    for ((y, x), &v) in out.indexed_iter() {
        let want = f * mode(x, y);
        assert!(
            (v as f64 - want).abs() <= 2e-6,
            "{b:?} ({x}, {y}): {v} vs {want}"
        );
    }
}

#[test]
fn fourier_mode_decays_by_the_known_factor_with_wrap() {
    let (w, h, kx, ky) = (64, 32, 3.0, 2.0);
    let tx = 2.0 * PI * kx / w as f64;
    let ty = 2.0 * PI * ky / h as f64;
    check_mode(
        Boundary::Wrap,
        w,
        h,
        |x, y| (tx * x as f64).cos() * (ty * y as f64 + 0.3).cos(),
        (tx, ty),
    );
}

#[test]
fn sine_mode_decays_by_the_known_factor_with_fixed_zero() {
    // Zero ghost cells at -1 and w are the nodes of sin(pi k (x + 1) / (w + 1)).
    let (w, h, kx, ky) = (40, 23, 2.0, 3.0);
    let tx = PI * kx / (w + 1) as f64;
    let ty = PI * ky / (h + 1) as f64;
    check_mode(
        Boundary::Fixed(0.0),
        w,
        h,
        |x, y| (tx * (x + 1) as f64).sin() * (ty * (y + 1) as f64).sin(),
        (tx, ty),
    );
}

#[test]
fn cosine_mode_decays_by_the_known_factor_with_clamp() {
    // Repeating the edge cell is the mirror symmetry of cos(pi k (x + 1/2) / w).
    let (w, h, kx, ky) = (48, 30, 2.0, 1.0);
    let tx = PI * kx / w as f64;
    let ty = PI * ky / h as f64;
    check_mode(
        Boundary::Clamp,
        w,
        h,
        |x, y| (tx * (x as f64 + 0.5)).cos() * (ty * (y as f64 + 0.5)).cos(),
        (tx, ty),
    );
}

#[test]
fn many_steps_in_one_submit_and_recording_continues() {
    let g = gpu();
    let mut rg = rng(2);
    let init = Array2::from_shape_fn((50, 60), |_| rg.random::<f32>());
    let st = Stencil::new(g, 60, 50, Weights::jacobi(), Boundary::Fixed(1.0)).unwrap();
    let mut field = st.field(init.view()).unwrap();
    let mut rec = g.recorder();
    st.record(&mut rec, &mut field, 100).unwrap();
    assert_eq!(rec.dispatch_count(), 100);
    rec.run().unwrap();
    let mut rec = g.recorder();
    st.record(&mut rec, &mut field, 3).unwrap();
    rec.run().unwrap();
    let d = max_diff(
        &field.read().unwrap(),
        &cpu::run(init.view(), 103, Weights::jacobi(), Boundary::Fixed(1.0)),
    );
    assert!(d <= 1e-5, "{d}");
}

#[test]
fn bad_shapes_are_errors() {
    let g = gpu();
    assert!(Stencil::new(g, 0, 5, Weights::jacobi(), Boundary::Wrap).is_err());
    let st = Stencil::new(g, 4, 3, Weights::jacobi(), Boundary::Wrap).unwrap();
    let e = st
        .field(Array2::<f32>::zeros((4, 3)).view())
        .unwrap_err()
        .to_string();
    assert!(e.contains("(3, 4)"), "{e}");
    let other = Stencil::new(g, 5, 3, Weights::jacobi(), Boundary::Wrap).unwrap();
    let mut f = other.field(Array2::<f32>::zeros((3, 5)).view()).unwrap();
    let mut rec = g.recorder();
    assert!(st.record(&mut rec, &mut f, 1).is_err());
}
