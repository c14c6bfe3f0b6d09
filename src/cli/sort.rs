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
    /// The keys: a one-dimensional NPY array of float32, of integers (int8 to int64, uint8 to
    /// uint64, whose values fit 32 bits) or of bool, written back in their dtype. float32 sorts
    /// as NumPy does (-0.0 before +0.0, every NaN last); equal keys keep their order (stable).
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
        other => return Err(unsupported(path, other, VALUES)),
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
        other => Err(unsupported(out, other, VALUES)),
    }
}

/// The key dtypes the sort takes (its kernels move 32-bit keys).
const KEYS: &str = "float32, bool and integers of up to 64 bits whose values fit 32 bits";
/// The value dtypes it carries (moved as 32-bit words).
const VALUES: &str = "float32, int32, uint32";

/// The refusal of a dtype the sort does not take.
fn unsupported(path: &Path, a: &NpyArray, supported: &str) -> Box<dyn std::error::Error> {
    format!(
        "{}: unsupported dtype {} for a sort (supported: {supported})",
        path.display(),
        a.dtype()
    )
    .into()
}

/// Writes `v` as a one-dimensional NPY array.
fn write_vec<T: ndarray_npy::WritableElement>(out: &Path, v: Vec<T>, force: bool) -> CliResult {
    let a = ArrayD::from_shape_vec(IxDyn(&[v.len()]), v)?;
    npy::write_atomic(out, a.view(), force)
}

/// Writes sorted 32-bit integer keys in the dtype `like` they were read from (exact: every key
/// came from that dtype).
fn write_ints_like<K: Into<i64> + Copy>(
    out: &Path,
    like: &NpyArray,
    s: &[K],
    force: bool,
) -> CliResult {
    let w = |k: &K| (*k).into();
    match like {
        NpyArray::Bool(_) => write_vec(out, s.iter().map(|k| w(k) != 0).collect(), force),
        NpyArray::I8(_) => write_vec(out, s.iter().map(|k| w(k) as i8).collect(), force),
        NpyArray::I16(_) => write_vec(out, s.iter().map(|k| w(k) as i16).collect(), force),
        NpyArray::I32(_) => write_vec(out, s.iter().map(|k| w(k) as i32).collect(), force),
        NpyArray::I64(_) => write_vec(out, s.iter().map(w).collect::<Vec<i64>>(), force),
        NpyArray::U8(_) => write_vec(out, s.iter().map(|k| w(k) as u8).collect(), force),
        NpyArray::U16(_) => write_vec(out, s.iter().map(|k| w(k) as u16).collect(), force),
        NpyArray::U32(_) => write_vec(out, s.iter().map(|k| w(k) as u32).collect(), force),
        NpyArray::U64(_) => write_vec(out, s.iter().map(|k| w(k) as u64).collect(), force),
        other => Err(unsupported(out, other, KEYS)),
    }
}

/// Sorts `keys` (with `--values`, or as an argsort, which it writes itself); the sorted keys,
/// or `None` after an argsort.
fn sort_keys<K: Element>(
    sorter: &Sorter,
    keys: &[K],
    a: &SortArgs,
    opts: &SortOptions,
) -> CliResult<Option<Vec<K>>> {
    let gpu = sorter.gpu();
    let k = Buffer::from_slice(gpu, keys)?;
    let n = k.len();
    if a.argsort {
        let idx = Buffer::<u32>::zeroed(gpu, n)?;
        let plan = sorter.plan_argsort(&k, &idx, opts)?;
        let mut rec = gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        let perm: Vec<i64> = idx.read_blocking()?.into_iter().map(i64::from).collect();
        write_vec(&a.out, perm, a.force)?;
        return Ok(None);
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
    if let (Some(vb), Some((_, like)), Some(vo)) = (vb, &carried, &a.values_out) {
        write_like(vo, vb.read_blocking()?, like, a.force)?;
    }
    Ok(Some(k.read_blocking()?))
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
    let signed = matches!(
        keys,
        NpyArray::I8(_) | NpyArray::I16(_) | NpyArray::I32(_) | NpyArray::I64(_)
    );
    match &keys {
        NpyArray::F32(k) => {
            if let Some(s) = sort_keys(&sorter, &npy::flat(k), &a, &opts)? {
                write_vec(&a.out, s, a.force)?;
            }
        }
        NpyArray::F64(_) => {
            return Err(format!(
                "{}: float64 keys: the GPU sort takes 32-bit keys (convert with \
                 .astype(numpy.float32), which rounds them, to sort them here)",
                a.input.display()
            )
            .into());
        }
        ints if signed => {
            let range = "int32's range (the GPU sort takes 32-bit keys)";
            let k: Vec<i32> = npy::exact_ints(&a.input, ints, range)?
                .ok_or_else(|| unsupported(&a.input, ints, KEYS))?;
            if let Some(s) = sort_keys(&sorter, &k, &a, &opts)? {
                write_ints_like(&a.out, ints, &s, a.force)?;
            }
        }
        ints => {
            let range = "uint32's range (the GPU sort takes 32-bit keys)";
            let k: Vec<u32> = npy::exact_ints(&a.input, ints, range)?
                .ok_or_else(|| unsupported(&a.input, ints, KEYS))?;
            if let Some(s) = sort_keys(&sorter, &k, &a, &opts)? {
                write_ints_like(&a.out, ints, &s, a.force)?;
            }
        }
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
