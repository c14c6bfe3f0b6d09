//! The CPU twin of the stencil, rows in parallel: the specification and the tests' oracle.

use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis, Zip};

use super::{Boundary, Weights};

/// One step from `src` into `dst` (both `(height, width)`), in the GPU's order of additions.
pub fn step(src: ArrayView2<'_, f32>, mut dst: ArrayViewMut2<'_, f32>, w: Weights, b: Boundary) {
    let (h, wd) = src.dim();
    let at = |x: isize, y: isize| -> f32 {
        let (wi, hi) = (wd as isize, h as isize);
        let (xx, yy) = match b {
            Boundary::Clamp => (x.clamp(0, wi - 1), y.clamp(0, hi - 1)),
            Boundary::Wrap => (x.rem_euclid(wi), y.rem_euclid(hi)),
            Boundary::Fixed(v) => {
                if x < 0 || x >= wi || y < 0 || y >= hi {
                    return v;
                }
                (x, y)
            }
        };
        src[[yy as usize, xx as usize]]
    };
    Zip::indexed(dst.axis_iter_mut(Axis(0))).par_for_each(|y, mut row| {
        let y = y as isize;
        for (x, out) in row.iter_mut().enumerate() {
            let x = x as isize;
            let s = (at(x - 1, y) + at(x + 1, y)) + (at(x, y - 1) + at(x, y + 1));
            *out = w.center * src[[y as usize, x as usize]] + w.neighbor * s;
        }
    });
}

/// `steps` steps from `init`.
pub fn run(init: ArrayView2<'_, f32>, steps: u32, w: Weights, b: Boundary) -> Array2<f32> {
    let mut a = init.to_owned();
    let mut tmp = Array2::<f32>::zeros(a.dim());
    for _ in 0..steps {
        step(a.view(), tmp.view_mut(), w, b);
        std::mem::swap(&mut a, &mut tmp);
    }
    a
}
