//! A new GPGPU kernel in a few lines: y = a x + y on the GPU, checked against its CPU twin.
//!
//! Run with `cargo run --release --example saxpy -- [N]`.

use gpgpu_core::{Buffer, Gpu, KernelDesc};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    a: f32,
    n: u32,
}

/// The CPU twin: the kernel's specification.
fn saxpy_cpu(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1_000_003);
    let a = 2.5f32;
    let x: Vec<f32> = (0..n).map(|i| (i % 1000) as f32 * 0.001).collect();
    let mut y: Vec<f32> = (0..n).map(|i| (i % 7) as f32).collect();

    let gpu = Gpu::new()?;
    let kernel = gpu.kernel_with(&KernelDesc {
        label: "saxpy.wgsl",
        source: include_str!("saxpy.wgsl"),
        entry: "saxpy",
        constants: &[("WG", 256.0)],
    })?;
    let (xb, yb) = (Buffer::from_slice(&gpu, &x)?, Buffer::from_slice(&gpu, &y)?);
    let params = Buffer::from_slice(&gpu, &[Params { a, n: n as u32 }])?;
    let bind = kernel.bind(&[xb.binding(), yb.binding(), params.binding()])?;

    let mut rec = gpu.recorder();
    rec.scope("saxpy", |r| r.dispatch_1d(&kernel, &[&bind], n as u64))?;
    let timings = rec.run()?;
    let gpu_y = yb.read_blocking()?;

    saxpy_cpu(a, &x, &mut y);
    let max_err = gpu_y
        .iter()
        .zip(&y)
        .map(|(g, c)| (g - c).abs())
        .fold(0.0f32, f32::max);
    println!(
        "saxpy n={n} on {}: {:?} ({:?}), max |gpu - cpu| = {max_err:e}",
        gpu.info().name,
        timings.get("saxpy").unwrap_or_default(),
        timings.source
    );
    if max_err > 1e-6 {
        return Err(format!("GPU and CPU twin differ by {max_err}").into());
    }
    Ok(())
}
