//! `gpgpu scan`: the prefix sum of an NPY array on the GPU.

use std::path::PathBuf;

use clap::Args;
use gpgpu_core::Gpu;
use kernels::Element;
use kernels::scan::{ScanKind, Scanner};
use ndarray::{ArrayD, IxDyn};

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy::{self, NpyArray};

/// Arguments of `gpgpu scan`.
#[derive(Args)]
pub struct ScanArgs {
    /// An NPY file of float32, int32 or uint32 (scanned over all elements in C order).
    input: PathBuf,
    /// Where to write the result, an NPY file of the input's dtype and shape.
    #[arg(long)]
    out: PathBuf,
    /// Inclusive prefix sums (out[i] includes x[i]); exclusive by default.
    #[arg(long)]
    inclusive: bool,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

fn scan_array<T: Element + ndarray_npy::WritableElement>(
    scanner: &Scanner,
    x: &ArrayD<T>,
    kind: ScanKind,
    out: &std::path::Path,
    force: bool,
) -> CliResult {
    let v = scanner.scan_slice(&npy::flat(x), kind)?;
    let y = ArrayD::from_shape_vec(IxDyn(x.shape()), v)?;
    npy::write_atomic(out, y.view(), force)
}

/// Runs `gpgpu scan`.
pub fn run(a: ScanArgs) -> CliResult {
    files::check_output(&a.out, a.force)?;
    let arr = npy::read_any(&a.input)?;
    let kind = if a.inclusive {
        ScanKind::Inclusive
    } else {
        ScanKind::Exclusive
    };
    let gpu = Gpu::new()?;
    let scanner = Scanner::new(&gpu)?;
    match &arr {
        NpyArray::F32(x) => scan_array(&scanner, x, kind, &a.out, a.force)?,
        NpyArray::I32(x) => scan_array(&scanner, x, kind, &a.out, a.force)?,
        NpyArray::U32(x) => scan_array(&scanner, x, kind, &a.out, a.force)?,
    }
    let n: usize = arr.shape().iter().product();
    println!(
        "{} scan of {n} {} -> {}",
        if a.inclusive {
            "inclusive"
        } else {
            "exclusive"
        },
        arr.dtype(),
        a.out.display()
    );
    Ok(())
}
