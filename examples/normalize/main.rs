//! A library primitive and a kernel of one's own in one submit: the sum of squares of x from
//! `kernels::reduce`, then y = x / |x| in a kernel that reads the reduction's result on the GPU
//! through the library's `kernels/reduce/result.wgsl`.
//!
//! Run with `cargo run --release --example normalize -- [N]`.

use gpgpu_core::{BindingSpec, Buffer, Gpu, KernelSpec};
use kernels::reduce::{ReduceOp, Reducer, SumMode};

const NORMALIZE: KernelSpec = KernelSpec::new(
    "normalize.wgsl",
    include_str!("normalize.wgsl"),
    "normalize",
)
.lib(&kernels::SHADERS)
.includes(&["gpgpu/index.wgsl", "kernels/reduce/result.wgsl"])
.bindings(&[
    BindingSpec::read::<f32>("x"),
    BindingSpec::read::<u32>("sumsq"),
    BindingSpec::read_write::<f32>("y"),
]);

fn run(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let x: Vec<f32> = (0..n)
        .map(|i| ((i * 37) % 1001) as f32 * 0.01 - 5.0)
        .collect();
    let gpu = Gpu::new()?;
    let reducer = Reducer::new(&gpu)?;
    let kernel = gpu.kernel(&NORMALIZE)?;
    let xb = Buffer::from_slice(&gpu, &x)?;
    let yb = Buffer::<f32>::zeroed(&gpu, n)?;

    let mut rec = gpu.recorder();
    let plan = reducer.reduce_to_buffer(&mut rec, &xb, ReduceOp::SumSq, SumMode::Accurate)?;
    let bind = kernel.bind_named(&[
        ("x", xb.binding()),
        ("sumsq", plan.output().binding()),
        ("y", yb.binding()),
    ])?;
    rec.dispatch_1d(&kernel, &[&bind], n as u64)?;
    rec.run()?;

    // The CPU twin: the norm in f64, each element divided by it.
    let norm = x.iter().map(|&v| v as f64 * v as f64).sum::<f64>().sqrt();
    let got = yb.read_blocking()?;
    let err = got
        .iter()
        .zip(&x)
        .map(|(g, &v)| (*g as f64 - v as f64 / norm).abs())
        .fold(0.0, f64::max);
    let len2: f64 = got.iter().map(|&v| v as f64 * v as f64).sum();
    println!(
        "normalize n={n} on {}: max |gpu - cpu| = {err:e}, |y|^2 = {len2}",
        gpu.info().name
    );
    if err > 1e-6 || (len2 - 1.0).abs() > 1e-4 {
        return Err(format!("GPU and CPU twin differ by {err} (|y|^2 = {len2})").into());
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run(std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1 << 20))
}

#[test]
fn matches_its_cpu_twin() {
    for n in [1, 3, 1000, 65_537] {
        run(n).unwrap();
    }
}
