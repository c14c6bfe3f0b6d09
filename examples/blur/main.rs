//! A ping-ponged 3x3 blur: every step reads one buffer and writes the other, and the pair's
//! `step_grid` dispatches over the image and swaps, so no step reads what it writes.
//!
//! Run with `cargo run --release --example blur -- [W H STEPS]`.

use gpgpu_core::{Binding, BindingSpec, Buffer, Gpu, KernelSpec, PingPong, Value};

const BLUR: KernelSpec =
    KernelSpec::new("blur.wgsl", include_str!("blur.wgsl"), "blur").bindings(&[
        BindingSpec::read::<f32>("src"),
        BindingSpec::read_write::<f32>("dst"),
        BindingSpec::args("args"),
    ]);

/// The CPU twin: one step, edges clamped.
fn blur_cpu(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let at = |x: isize, y: isize| {
        src[y.clamp(0, h as isize - 1) as usize * w + x.clamp(0, w as isize - 1) as usize]
    };
    let mut out = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let s: f32 = (-1..=1)
                .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                .map(|(dx, dy)| at(x + dx, y + dy))
                .sum();
            out[y as usize * w + x as usize] = s / 9.0;
        }
    }
    out
}

fn run(w: usize, h: usize, steps: usize) -> Result<(), Box<dyn std::error::Error>> {
    let img: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 101) as f32).collect();
    let gpu = Gpu::new()?;
    let kernel = gpu.kernel(&BLUR)?;
    let mut pp = PingPong::new(
        Buffer::from_slice(&gpu, &img)?,
        Buffer::zeroed(&gpu, w * h)?,
    )?;
    let args = [("w", Value::U32(w as u32)), ("h", Value::U32(h as u32))];
    // Bind groups for both parities, built once; they refuse any other pair.
    let binds = pp.bind(&kernel, |read, write| {
        vec![
            ("src", read.binding()),
            ("dst", write.binding()),
            ("args", Binding::Args(&args)),
        ]
    })?;
    let mut rec = gpu.recorder();
    for _ in 0..steps {
        pp.step_grid(&mut rec, &binds, &[], [w as u32, h as u32, 1])?;
    }
    rec.run()?;
    let got = pp.front().read_blocking()?;
    let want = (0..steps).fold(img, |im, _| blur_cpu(&im, w, h));
    let err = got
        .iter()
        .zip(&want)
        .map(|(g, c)| (g - c).abs())
        .fold(0.0, f32::max);
    println!(
        "blur {w}x{h}, {steps} steps on {}: max |gpu - cpu| = {err:e}",
        gpu.info().name
    );
    if err > 1e-4 {
        return Err(format!("GPU and CPU twin differ by {err}").into());
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    match a.as_slice() {
        [] => run(640, 480, 10),
        [w, h, s] => run(*w, *h, *s),
        _ => Err("usage: blur [W H STEPS]".into()),
    }
}

#[test]
fn matches_its_cpu_twin() {
    run(37, 19, 3).unwrap();
    run(16, 16, 4).unwrap();
}
