//! A new GPGPU kernel in a few lines: y = a x + y on the GPU, checked against its CPU twin;
//! then the same as an elementwise kernel, from its expression alone.
//!
//! Run with `cargo run --release --example saxpy -- [N]`.

use gpgpu_core::{
    Binding, BindingSpec, Buffer, Elementwise, ElementwiseArgs, Gpu, KernelSpec, Value,
};

/// The kernel, declared once: source, entry, includes, constants and bindings by name.
const SAXPY: KernelSpec = KernelSpec::new("saxpy.wgsl", include_str!("saxpy.wgsl"), "saxpy")
    .includes(&["gpgpu/index.wgsl"])
    .constants(&[("WG", Value::U32(256))])
    .bindings(&[
        BindingSpec::read::<f32>("x"),
        BindingSpec::read_write::<f32>("y"),
        // Scalars the layer packs by name into the shader's `Args` (no Rust struct needed).
        BindingSpec::args("args"),
    ]);

/// The CPU twin: the kernel's specification.
fn saxpy_cpu(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn run(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let a = 2.5f32;
    let x: Vec<f32> = (0..n).map(|i| (i % 1000) as f32 * 0.001).collect();
    let y0: Vec<f32> = (0..n).map(|i| (i % 7) as f32).collect();
    let gpu = Gpu::new()?;
    let kernel = gpu.kernel(&SAXPY)?;
    let (xb, yb) = (
        Buffer::from_slice(&gpu, &x)?,
        Buffer::from_slice(&gpu, &y0)?,
    );
    let args = [("a", Value::F32(a)), ("n", Value::U32(n as u32))];
    let bind = kernel.bind_named(&[
        ("x", xb.binding()),
        ("y", yb.binding()),
        ("args", Binding::Args(&args)),
    ])?;
    let mut rec = gpu.recorder();
    rec.scope("saxpy", |r| r.dispatch_1d(&kernel, &[&bind], n as u64))?;
    let timings = rec.run()?;
    let gpu_y = yb.read_blocking()?;

    // The same kernel from its expression: the layer writes index, bounds check and bindings.
    let ew = Elementwise::new(
        &gpu,
        "saxpy",
        "x: array<f32>, a: f32",
        "y: array<f32>",
        "y = a * x + y;",
    )?;
    let yb2 = Buffer::from_slice(&gpu, &y0)?;
    ew.run(
        &ElementwiseArgs::new()
            .array("x", &xb)
            .scalar("a", a)
            .array("y", &yb2),
    )?;

    let mut y = y0;
    saxpy_cpu(a, &x, &mut y);
    for (what, got) in [("kernel", gpu_y), ("elementwise", yb2.read_blocking()?)] {
        let err = got
            .iter()
            .zip(&y)
            .map(|(g, c)| (g - c).abs())
            .fold(0.0, f32::max);
        println!(
            "saxpy ({what}) n={n} on {}: max |gpu - cpu| = {err:e}",
            gpu.info().name
        );
        if err > 1e-6 {
            return Err(format!("{what}: GPU and CPU twin differ by {err}").into());
        }
    }
    println!(
        "kernel time {:?} ({:?})",
        timings.get("saxpy").unwrap_or_default(),
        timings.source
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run(std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1_000_003))
}

#[test]
fn matches_its_cpu_twin() {
    for n in [1, 255, 257, 10_007] {
        run(n).unwrap();
    }
}
