//! `gpgpu sort`: a stable radix sort of an NPY array on the GPU, keys alone, with values, or as
//! an argsort.

use std::path::{Path, PathBuf};

use clap::Args;
use gpgpu_core::{Buffer, Gpu};
use kernels::Element;
use kernels::sort::{Order, SortOptions, Sorter};
use ndarray::{ArrayD, IxDyn};

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy::{self, NpyArray};

/// Arguments of `gpgpu sort`.
#[derive(Args)]
pub struct SortArgs {
    /// The keys: a one-dimensional NPY array of float32, int32 or uint32. float32 sorts as NumPy
    /// does (-0.0 before +0.0, every NaN last); equal keys keep their order (a stable sort).
    input: PathBuf,
    /// Where to write the sorted keys (or, with --argsort, the permutation).
    #[arg(long)]
    out: PathBuf,
    /// Values to carry with the keys: an NPY array of the keys' length, of any 32-bit dtype
    /// (moved bit for bit).
    #[arg(long, requires = "values_out")]
    values: Option<PathBuf>,
    /// Where to write the values in the keys' sorted order.
    #[arg(long, requires = "values")]
    values_out: Option<PathBuf>,
    /// Largest first (equal keys still in input order).
    #[arg(long)]
    descending: bool,
    /// Write the stable permutation that sorts the keys (int64, as numpy.argsort) instead of the
    /// keys.
    #[arg(long, conflicts_with = "values")]
    argsort: bool,
    /// Overwrite the output files if they exist.
    #[arg(long)]
    force: bool,
}

/// Values carried by a sort: any 32-bit dtype, moved as bits.
fn values_bits(path: &Path, n: usize) -> CliResult<(Vec<u32>, NpyArray)> {
    let v = npy::read_any(path)?;
    let len: usize = v.shape().iter().product();
    if v.shape().len() != 1 || len != n {
        return Err(format!(
            "{}: the values must be a one-dimensional array of the keys' length {n}; this one has shape {:?}",
            path.display(),
            v.shape()
        )
        .into());
    }
    let bits = match &v {
        NpyArray::F32(a) => npy::flat(a).iter().map(|x| x.to_bits()).collect(),
        NpyArray::I32(a) => npy::flat(a).iter().map(|x| *x as u32).collect(),
        NpyArray::U32(a) => npy::flat(a),
    };
    Ok((bits, v))
}

/// Writes `bits` back in the dtype of `like`.
fn write_like(out: &Path, bits: Vec<u32>, like: &NpyArray, force: bool) -> CliResult {
    let shape = IxDyn(&[bits.len()]);
    match like {
        NpyArray::F32(_) => {
            let a = ArrayD::from_shape_vec(shape, bits.into_iter().map(f32::from_bits).collect())?;
            npy::write_atomic(out, a.view(), force)
        }
        NpyArray::I32(_) => {
            let a = ArrayD::from_shape_vec(shape, bits.into_iter().map(|b| b as i32).collect())?;
            npy::write_atomic(out, a.view(), force)
        }
        NpyArray::U32(_) => {
            let a = ArrayD::from_shape_vec(shape, bits)?;
            npy::write_atomic(out, a.view(), force)
        }
    }
}

fn sort_keys<K: Element + ndarray_npy::WritableElement>(
    sorter: &Sorter,
    keys: &ArrayD<K>,
    a: &SortArgs,
    opts: &SortOptions,
) -> CliResult {
    let gpu = sorter.gpu();
    let k = Buffer::from_slice(gpu, &npy::flat(keys))?;
    let n = k.len();
    if a.argsort {
        let idx = Buffer::<u32>::zeroed(gpu, n)?;
        let plan = sorter.plan_argsort(&k, &idx, opts)?;
        let mut rec = gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        let perm: Vec<i64> = idx.read_blocking()?.into_iter().map(i64::from).collect();
        let out = ArrayD::from_shape_vec(IxDyn(&[n]), perm)?;
        return npy::write_atomic(&a.out, out.view(), a.force);
    }
    let carried = match &a.values {
        Some(p) => Some(values_bits(p, n)?),
        None => None,
    };
    let mut rec = gpu.recorder();
    let vb = match &carried {
        Some((bits, _)) => {
            let vb = Buffer::from_slice(gpu, bits)?;
            sorter.plan_pairs(&k, &vb, opts)?.record(&mut rec)?;
            Some(vb)
        }
        None => {
            sorter.plan(&k, opts)?.record(&mut rec)?;
            None
        }
    };
    rec.run()?;
    let sorted = ArrayD::from_shape_vec(IxDyn(&[n]), k.read_blocking()?)?;
    npy::write_atomic(&a.out, sorted.view(), a.force)?;
    if let (Some(vb), Some((_, like)), Some(vo)) = (vb, &carried, &a.values_out) {
        write_like(vo, vb.read_blocking()?, like, a.force)?;
    }
    Ok(())
}

/// Runs `gpgpu sort`.
pub fn run(a: SortArgs) -> CliResult {
    files::check_output(&a.out, a.force)?;
    if let Some(vo) = &a.values_out {
        files::check_output(vo, a.force)?;
        if vo == &a.out {
            return Err("--values-out and --out name the same file".into());
        }
    }
    let keys = npy::read_any(&a.input)?;
    if keys.shape().len() != 1 {
        return Err(format!(
            "{}: sort takes a one-dimensional array; this one has shape {:?} (flatten it first, e.g. numpy.ravel)",
            a.input.display(),
            keys.shape()
        )
        .into());
    }
    let opts = SortOptions::default().order(if a.descending {
        Order::Descending
    } else {
        Order::Ascending
    });
    let gpu = Gpu::new()?;
    let sorter = Sorter::new(&gpu)?;
    let n = keys.shape()[0];
    match &keys {
        NpyArray::F32(k) => sort_keys(&sorter, k, &a, &opts)?,
        NpyArray::I32(k) => sort_keys(&sorter, k, &a, &opts)?,
        NpyArray::U32(k) => sort_keys(&sorter, k, &a, &opts)?,
    }
    println!(
        "{} {n} {} keys{}{} ({}) -> {}",
        if a.argsort { "argsorted" } else { "sorted" },
        keys.dtype(),
        if a.descending { ", descending" } else { "" },
        if a.values.is_some() {
            " with their values"
        } else {
            ""
        },
        match sorter.algorithm_for(n) {
            kernels::sort::Algorithm::OneSweep => "one sweep",
            _ => "reduce-then-scan",
        },
        a.out.display()
    );
    Ok(())
}
