//! A 2D 5-point stencil (heat diffusion, Jacobi relaxation) stepped through a [`PingPong`] pair:
//! N steps are N dispatches in one submit, each reading the front buffer and writing the back.
//! Grids whose width is a multiple of 4 step four cells an invocation with vec4 loads and stores
//! (`wgsl/stencil4.wgsl`); others one cell an invocation. Both add in the same order.
//!
//! A grid is an `ndarray` of shape `(height, width)`, row-major, x along the rows. One step is
//! `u' = center * u + neighbor * ((west + east) + (north + south))`; neighbours past the edge come
//! from the [`Boundary`].
//!
//! Special values follow IEEE 754 exactly as the CPU twin computes them (same operations in the
//! same order): a NaN or an infinity spreads one cell per step to its neighbours, infinities of
//! both signs meeting give NaN, and with Jacobi's zero centre weight an infinite cell becomes NaN
//! (`0 * inf`). A `Fixed` boundary value of NaN or infinity spreads in from the edge the same way.
//! Finite fields agree with the twin to about `1e-5` of the field's largest magnitude (a GPU may
//! fuse a multiply and an add, and may flush denormals to zero). The `gpgpu stencil` command
//! refuses non-finite `--alpha` and `--value`.
//!
//! ```no_run
//! use gpgpu_core::Gpu;
//! use kernels::stencil::{Boundary, Stencil, Weights};
//! # fn main() -> gpgpu_core::Result<()> {
//! let gpu = Gpu::new()?;
//! let st = Stencil::new(&gpu, 256, 128, Weights::heat(0.2), Boundary::Wrap)?;
//! let u0 = ndarray::Array2::<f32>::zeros((128, 256));
//! let u100 = st.run(u0.view(), 100)?;
//! # Ok(()) }
//! ```

use bytemuck::{Pod, Zeroable};
use gpgpu_core::{
    Buffer, Error, Gpu, Kernel, KernelDesc, PingPong, PingPongBindings, Recorder, Result,
};
use ndarray::{Array2, ArrayView2};

/// Where neighbours past the grid's edge come from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Boundary {
    /// The nearest edge cell (zero flux: heat neither enters nor leaves).
    Clamp,
    /// The opposite edge (periodic).
    Wrap,
    /// A fixed value (Dirichlet: a ghost ring held at this value).
    Fixed(f32),
}

impl Boundary {
    fn code(self) -> f64 {
        match self {
            Boundary::Clamp => 0.0,
            Boundary::Wrap => 1.0,
            Boundary::Fixed(_) => 2.0,
        }
    }
}

/// The stencil's two weights.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Weights {
    /// Weight of the cell itself.
    pub center: f32,
    /// Weight of each of its four neighbours.
    pub neighbor: f32,
}

impl Weights {
    /// Explicit heat diffusion with `alpha = diffusivity * dt / dx^2` (stable for alpha <= 1/4).
    pub fn heat(alpha: f32) -> Self {
        Self {
            center: 1.0 - 4.0 * alpha,
            neighbor: alpha,
        }
    }

    /// Jacobi relaxation of Laplace's equation: each cell becomes its neighbours' mean.
    pub fn jacobi() -> Self {
        Self {
            center: 0.0,
            neighbor: 0.25,
        }
    }

    /// The factor by which one step scales the separable mode whose 1D factors have the discrete
    /// Laplacian eigenvalues `2 cos(theta_x) - 2` and `2 cos(theta_y) - 2`:
    /// `center + 2 neighbor (cos theta_x + cos theta_y)`.
    pub fn mode_factor(&self, theta_x: f64, theta_y: f64) -> f64 {
        self.center as f64 + 2.0 * self.neighbor as f64 * (theta_x.cos() + theta_y.cos())
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Params {
    w: u32,
    h: u32,
    center: f32,
    neighbor: f32,
    fixed: f32,
    pad: [u32; 3],
}

const WGX: u32 = 32;
const WGY: u32 = 8;

/// A compiled stencil for one grid size, weights and boundary.
pub struct Stencil {
    gpu: Gpu,
    kernel: Kernel,
    // Four cells an invocation (the width is a multiple of 4).
    quads: bool,
    params: Buffer<Params>,
    width: usize,
    height: usize,
    weights: Weights,
    boundary: Boundary,
}

impl std::fmt::Debug for Stencil {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stencil")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("weights", &self.weights)
            .field("boundary", &self.boundary)
            .finish()
    }
}

/// The grid's state on the GPU: a ping-pong pair and its bind groups for both parities.
pub struct Field {
    pp: PingPong<f32>,
    bindings: PingPongBindings,
    width: usize,
    height: usize,
}

impl std::fmt::Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Field")
            .field("width", &self.width)
            .field("height", &self.height)
            .finish()
    }
}

impl Field {
    /// The buffer holding the latest state.
    pub fn front(&self) -> &Buffer<f32> {
        self.pp.front()
    }

    /// The ping-pong pair.
    pub fn pingpong(&self) -> &PingPong<f32> {
        &self.pp
    }

    /// Reads the latest state back as a `(height, width)` array.
    pub fn read(&self) -> Result<Array2<f32>> {
        let v = self.pp.front().read_blocking()?;
        Array2::from_shape_vec((self.height, self.width), v)
            .map_err(|e| Error::invalid(e.to_string()))
    }
}

impl Stencil {
    /// Compiles the stencil for a `width` x `height` grid.
    pub fn new(
        gpu: &Gpu,
        width: usize,
        height: usize,
        weights: Weights,
        boundary: Boundary,
    ) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::invalid(format!(
                "stencil grid {width}x{height}: both sides must be at least 1"
            )));
        }
        let cells = width.checked_mul(height).filter(|&c| {
            c <= u32::MAX as usize && width <= i32::MAX as usize && height <= i32::MAX as usize
        });
        let Some(cells) = cells else {
            return Err(Error::invalid(format!(
                "stencil grid {width}x{height} has more than 2^32 cells"
            )));
        };
        // Both fields of the pair are one storage binding each: refuse before anything is built.
        let max = Buffer::<f32>::max_len(gpu);
        if cells > max {
            let l = gpu.limits();
            return Err(Error::LimitExceeded {
                limit: if l.max_buffer_size < l.max_storage_buffer_binding_size {
                    "max_buffer_size"
                } else {
                    "max_storage_buffer_binding_size"
                },
                what: format!("stencil field of {width}x{height} f32 (bytes)"),
                requested: cells as u64 * 4,
                max: max as u64 * 4,
            });
        }
        crate::register_includes(gpu);
        let quads = width % 4 == 0;
        let (label, source, entry) = if quads {
            ("stencil4.wgsl", include_str!("wgsl/stencil4.wgsl"), "step4")
        } else {
            ("stencil.wgsl", include_str!("wgsl/stencil.wgsl"), "step")
        };
        let kernel = gpu.kernel_with(&KernelDesc {
            label,
            source,
            entry,
            constants: &[
                ("WGX", WGX as f64),
                ("WGY", WGY as f64),
                ("BOUNDARY", boundary.code()),
            ],
        })?;
        let fixed = match boundary {
            Boundary::Fixed(v) => v,
            _ => 0.0,
        };
        let params = Buffer::from_slice(
            gpu,
            &[Params {
                w: width as u32,
                h: height as u32,
                center: weights.center,
                neighbor: weights.neighbor,
                fixed,
                pad: [0; 3],
            }],
        )?;
        Ok(Self {
            gpu: gpu.clone(),
            kernel,
            quads,
            params,
            width,
            height,
            weights,
            boundary,
        })
    }

    /// Whether each invocation steps four cells (vec4 loads and stores): widths that are a
    /// multiple of 4.
    pub fn steps_quads(&self) -> bool {
        self.quads
    }

    /// Grid width (cells per row).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Grid height (rows).
    pub fn height(&self) -> usize {
        self.height
    }
    /// The weights.
    pub fn weights(&self) -> Weights {
        self.weights
    }
    /// The boundary.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Uploads `init` (shape `(height, width)`) into a new field.
    pub fn field(&self, init: ArrayView2<'_, f32>) -> Result<Field> {
        if init.dim() != (self.height, self.width) {
            return Err(Error::invalid(format!(
                "stencil field of shape {:?}, the stencil is for ({}, {}) (height, width)",
                init.dim(),
                self.height,
                self.width
            )));
        }
        let front = Buffer::from_array(&self.gpu, &init)?;
        let back = Buffer::<f32>::zeroed(&self.gpu, front.len())?;
        let pp = PingPong::new(front, back)?;
        let bindings = pp.bind(&self.kernel, |r, w| {
            vec![r.binding(), w.binding(), self.params.binding()]
        })?;
        Ok(Field {
            pp,
            bindings,
            width: self.width,
            height: self.height,
        })
    }

    /// Records `steps` steps of `field` into `rec`; the field's front is the result once it runs.
    pub fn record(&self, rec: &mut Recorder, field: &mut Field, steps: u32) -> Result<()> {
        if (field.width, field.height) != (self.width, self.height) {
            return Err(Error::invalid(format!(
                "field of {}x{} stepped by a stencil for {}x{}",
                field.width, field.height, self.width, self.height
            )));
        }
        for _ in 0..steps {
            let bg = field.bindings.current(&field.pp);
            let x = if self.quads {
                self.width / 4
            } else {
                self.width
            };
            rec.dispatch_grid(&self.kernel, &[bg], [x as u32, self.height as u32, 1])?;
            field.pp.swap();
        }
        Ok(())
    }

    /// Runs `steps` steps from `init` in one submit and reads the result back.
    pub fn run(&self, init: ArrayView2<'_, f32>, steps: u32) -> Result<Array2<f32>> {
        let mut field = self.field(init)?;
        let mut rec = self.gpu.recorder();
        self.record(&mut rec, &mut field, steps)?;
        rec.run()?;
        field.read()
    }
}

/// The CPU twin, rows in parallel.
pub mod cpu {
    use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis, Zip};

    use super::{Boundary, Weights};

    /// One step from `src` into `dst` (both `(height, width)`), in the GPU's order of additions.
    pub fn step(
        src: ArrayView2<'_, f32>,
        mut dst: ArrayViewMut2<'_, f32>,
        w: Weights,
        b: Boundary,
    ) {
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
}

#[cfg(test)]
mod tests {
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
}
