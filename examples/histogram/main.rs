//! A 256-bin histogram with workgroup atomics, its parameters a Rust struct whose layout the
//! layer checks against the WGSL struct (and the bins' buffer against `array<atomic<u32>, 256>`:
//! a buffer of fewer than 256 words is refused when bound, naming `bins`).
//!
//! Run with `cargo run --release --example histogram -- [N]`.

use gpgpu_core::{BindingSpec, Buffer, Gpu, KernelSpec, host_struct};

host_struct! {
    /// The shader's `Params`.
    struct Params { n: u32, shift: u32 }
}

const HISTOGRAM: KernelSpec = KernelSpec::new(
    "histogram.wgsl",
    include_str!("histogram.wgsl"),
    "histogram",
)
.includes(&["gpgpu/index.wgsl"])
.bindings(&[
    BindingSpec::read::<u32>("values"),
    BindingSpec::read_write::<u32>("bins"),
    BindingSpec::uniform::<Params>("params"),
]);

fn run(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let values: Vec<u32> = (0..n as u32)
        .map(|i| i.wrapping_mul(2_654_435_761) ^ (i >> 3))
        .collect();
    let shift = 8;
    let gpu = Gpu::new()?;
    let kernel = gpu.kernel(&HISTOGRAM)?;
    let vb = Buffer::from_slice(&gpu, &values)?;
    let bins = Buffer::<u32>::zeroed_labelled(&gpu, "bins", 256)?;
    let params = Buffer::from_slice(&gpu, &[Params { n: n as u32, shift }])?;
    let bind = kernel.bind_named(&[
        ("values", vb.binding()),
        ("bins", bins.binding()),
        ("params", params.binding()),
    ])?;
    let mut rec = gpu.recorder();
    rec.dispatch_1d(&kernel, &[&bind], n as u64)?;
    rec.run()?;

    // The CPU twin.
    let mut want = vec![0u32; 256];
    for v in &values {
        want[((v >> shift) & 255) as usize] += 1;
    }
    let got = bins.read_blocking()?;
    println!(
        "histogram of {n} values on {}: {} bins differ",
        gpu.info().name,
        got.iter().zip(&want).filter(|(a, b)| a != b).count()
    );
    if got != want {
        return Err("GPU and CPU twin differ".into());
    }
    // The mistake the layer catches at bind time: bins too small for the shader.
    let small = Buffer::<u32>::zeroed_labelled(&gpu, "small", 16)?;
    let e = kernel.bind_named(&[
        ("values", vb.binding()),
        ("bins", small.binding()),
        ("params", params.binding()),
    ]);
    println!(
        "binding 16 words as `bins`: {}",
        e.as_ref()
            .map_or_else(|e| e.to_string(), |_| "accepted".into())
    );
    if e.is_ok() {
        return Err("a 16-word buffer was accepted for 256 bins".into());
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run(std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1 << 22))
}

#[test]
fn matches_its_cpu_twin() {
    for n in [1, 255, 256, 70_001] {
        run(n).unwrap();
    }
}
