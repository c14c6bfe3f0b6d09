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

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelSpec, PingPong, PingPongBindings, Recorder,
    Result, Value,
};
use ndarray::{Array2, ArrayView2};

pub mod cpu;
#[cfg(test)]
mod tests;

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

impl std::fmt::Display for Boundary {
    /// In words: "clamp", "wrap" or "fixed at 0.7".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Boundary::Clamp => f.write_str("clamp"),
            Boundary::Wrap => f.write_str("wrap"),
            Boundary::Fixed(v) => write!(f, "fixed at {v}"),
        }
    }
}

impl Boundary {
    fn code(self) -> u32 {
        match self {
            Boundary::Clamp => 0,
            Boundary::Wrap => 1,
            Boundary::Fixed(_) => 2,
        }
    }
}

/// The largest diffusion number `alpha = diffusivity * dt / dx^2` at which the explicit 5-point
/// heat step is stable: von Neumann's amplification of the wave `(kx, ky)` is
/// `1 - 4 alpha (sin^2(kx / 2) + sin^2(ky / 2))`, at worst (the checkerboard) `1 - 8 alpha`,
/// within [-1, 1] for `0 <= alpha <= 1/4` only.
pub const HEAT_STABLE_ALPHA: f32 = 0.25;

/// The stencil's two weights.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Weights {
    /// Weight of the cell itself.
    pub center: f32,
    /// Weight of each of its four neighbours.
    pub neighbor: f32,
}

impl Weights {
    /// Explicit heat diffusion with `alpha = diffusivity * dt / dx^2` (stable for
    /// `0 <= alpha <=` [`HEAT_STABLE_ALPHA`]).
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

gpgpu_core::host_struct! {
    /// The grid and the weights (`Params` in common.wgsl).
    struct Params {
        w: u32,
        h: u32,
        center: f32,
        neighbor: f32,
        fixed: f32,
        pad: [u32; 3],
    }
}

const BINDINGS: &[BindingSpec<'static>] = &[
    BindingSpec::read::<f32>("src"),
    BindingSpec::read_write::<f32>("dst"),
    BindingSpec::uniform::<Params>("p"),
];

/// One cell an invocation, any width.
const STEP: KernelSpec<'static> = KernelSpec::new(
    "kernels/stencil/stencil.wgsl",
    include_str!("wgsl/stencil.wgsl"),
    "step",
)
.lib(&crate::SHADERS)
.bindings(BINDINGS);

/// Four cells an invocation, for widths that are a multiple of 4.
const STEP4: KernelSpec<'static> = KernelSpec::new(
    "kernels/stencil/stencil4.wgsl",
    include_str!("wgsl/stencil4.wgsl"),
    "step4",
)
.lib(&crate::SHADERS)
.bindings(BINDINGS);

const WGX: u32 = 32;
const WGY: u32 = 8;

/// Calls `f` with the spec of the stencil kernel for `quads` and `boundary`: the one place its
/// constants are set, for [`Stencil::new`] and for the test that validates every variant.
fn with_spec<R>(quads: bool, boundary: Boundary, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    let constants = [
        ("WGX", Value::U32(WGX)),
        ("WGY", Value::U32(WGY)),
        ("BOUNDARY", Value::U32(boundary.code())),
    ];
    f(&if quads { STEP4 } else { STEP }.constants(&constants))
}

/// Calls `f` with the spec of every stencil kernel (both widths, every boundary).
pub fn for_each_spec(mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    for quads in [false, true] {
        for b in [Boundary::Clamp, Boundary::Wrap, Boundary::Fixed(0.0)] {
            with_spec(quads, b, &mut f)?;
        }
    }
    Ok(())
}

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
        let quads = width % 4 == 0;
        let kernel = with_spec(quads, boundary, |s| gpu.kernel(s))?;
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
            vec![
                ("src", r.binding()),
                ("dst", w.binding()),
                ("p", self.params.binding()),
            ]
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
        let x = if self.quads {
            self.width / 4
        } else {
            self.width
        };
        for _ in 0..steps {
            field
                .pp
                .step_grid(rec, &field.bindings, &[], [x as u32, self.height as u32, 1])?;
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
