//! `gpgpu scan`: the prefix sums of an NPY array along one axis on the GPU (NumPy's
//! `cumsum(x, axis)`, or its exclusive twin).

use std::path::{Path, PathBuf};

use clap::Args;
use gpgpu_core::Gpu;
use kernels::Element;
use kernels::scan::{ScanKind, Scanner, wide};
use ndarray::{ArrayD, IxDyn};
use ndarray_npy::WritableElement;

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy::{self, NpyArray};

/// Arguments of `gpgpu scan`.
#[derive(Args)]
pub struct ScanArgs {
    /// An NPY file of any numeric dtype or bool. Integers are scanned exactly in 32 bits (a
    /// value, or a lane's sum of magnitudes, past that is refused, never wrapped); float64 is
    /// scanned through exact integer digits (the precision is printed).
    input: PathBuf,
    /// Where to write the result, an NPY file of the input's shape and dtype (bool, int8 and
    /// int16 give int64, uint8 and uint16 uint64, as NumPy's cumsum).
    #[arg(long)]
    out: PathBuf,
    /// The axis to scan along, each lane on its own (negative counts from the last, as
    /// NumPy's): the last by default, as `numpy.cumsum`.
    #[arg(long, default_value_t = -1, allow_negative_numbers = true)]
    axis: i64,
    /// Inclusive prefix sums (out[i] includes x[i]); exclusive by default.
    #[arg(long)]
    inclusive: bool,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// What one run scans: the array, its lanes and where the result goes.
struct Job<'a> {
    scanner: &'a Scanner,
    input: &'a Path,
    /// The file's shape (a 0-d array is scanned as one element).
    shape: Vec<usize>,
    axis: usize,
    kind: ScanKind,
    out: &'a Path,
    force: bool,
}

impl Job<'_> {
    /// Scans `data` in its 32-bit type and writes each result converted by `to`.
    fn run<T: Element, O: WritableElement>(&self, data: Vec<T>, to: impl Fn(T) -> O) -> CliResult {
        let lanes = lanes_shape(&self.shape);
        let v = self
            .scanner
            .scan_axis_slice(&data, &lanes, self.axis, self.kind)?;
        self.write(v.into_iter().map(to).collect())
    }

    fn write<O: WritableElement>(&self, v: Vec<O>) -> CliResult {
        let y = ArrayD::from_shape_vec(IxDyn(&self.shape), v)?;
        npy::write_atomic(self.out, y.view(), self.force)
    }

    /// Refuses integers whose lane along the axis sums past `limit` in magnitude: their
    /// prefix sums could overflow the 32-bit scan.
    fn check_lanes(&self, data: &[i128], limit: i128, name: &str) -> CliResult {
        let lanes = lanes_shape(&self.shape);
        let len = lanes[self.axis];
        let inner: usize = lanes[self.axis + 1..].iter().product();
        let block = len * inner;
        if block == 0 {
            return Ok(());
        }
        for (b, chunk) in data.chunks(block).enumerate() {
            for i in 0..inner {
                let s: i128 = (0..len).map(|k| chunk[k * inner + i].abs()).sum();
                if s > limit {
                    let first = b * block + i;
                    return Err(format!(
                        "{}: the lane along axis {} from index {} sums to {s} in magnitude, past \
                         {name}: its prefix sums could overflow the exact 32-bit scan (refused \
                         rather than wrapped)",
                        self.input.display(),
                        self.axis,
                        index_text(first, &self.shape),
                    )
                    .into());
                }
            }
        }
        Ok(())
    }

    /// 64-bit integers in 32 bits, or an error naming the first that does not fit.
    fn narrow<W, N>(&self, data: &[W], wide: &str, name: &str) -> CliResult<Vec<N>>
    where
        W: Copy + std::fmt::Display,
        N: TryFrom<W>,
    {
        data.iter()
            .enumerate()
            .map(|(i, &v)| {
                N::try_from(v).map_err(|_| {
                    format!(
                        "{}: index {} holds {v}, past {name}: {wide} is scanned in 32 bits, \
                         exact only where every value fits {name}",
                        self.input.display(),
                        index_text(i, &self.shape),
                    )
                    .into()
                })
            })
            .collect()
    }
}

/// The shape the kernels scan: a 0-d array is one element.
fn lanes_shape(shape: &[usize]) -> Vec<usize> {
    if shape.is_empty() {
        vec![1]
    } else {
        shape.to_vec()
    }
}

/// A flat index, with its multi-index where the array has more than one axis.
fn index_text(i: usize, shape: &[usize]) -> String {
    if shape.len() <= 1 {
        return i.to_string();
    }
    let mut idx = vec![0; shape.len()];
    let mut r = i;
    for (d, &s) in shape.iter().enumerate().rev() {
        if s > 0 {
            idx[d] = r % s;
            r /= s;
        }
    }
    let idx: Vec<String> = idx.iter().map(|v| v.to_string()).collect();
    format!("{i} ({})", idx.join(", "))
}

fn wide_ints<T: Copy + Into<i128>>(a: &ArrayD<T>) -> Vec<i128> {
    a.iter().map(|&v| v.into()).collect()
}

/// Runs `gpgpu scan`.
pub fn run(a: ScanArgs) -> CliResult {
    files::check_output(&a.out, a.force)?;
    let arr = npy::read_any(&a.input)?;
    let shape = arr.shape().to_vec();
    let nd = shape.len().max(1) as i64;
    if !(-nd..nd).contains(&a.axis) {
        return Err(format!(
            "--axis {}: the array has {nd} {} ({} to {}, or {} to -1)",
            a.axis,
            if nd == 1 { "axis" } else { "axes" },
            0,
            nd - 1,
            -nd
        )
        .into());
    }
    let axis = a.axis.rem_euclid(nd) as usize;
    let kind = if a.inclusive {
        ScanKind::Inclusive
    } else {
        ScanKind::Exclusive
    };
    let gpu = Gpu::new()?;
    let scanner = Scanner::new(&gpu)?;
    let job = Job {
        scanner: &scanner,
        input: &a.input,
        shape: shape.clone(),
        axis,
        kind,
        out: &a.out,
        force: a.force,
    };
    let (i32max, u32max) = (i32::MAX as i128, u32::MAX as i128);
    let mut precision = None;
    let out_dtype = match &arr {
        NpyArray::F32(x) => {
            job.run(npy::flat(x), |v| v)?;
            "float32"
        }
        NpyArray::F64(x) => {
            let (v, p) =
                wide::scan_f64_axis(&scanner, &npy::flat(x), &lanes_shape(&shape), axis, kind)?;
            job.write(v)?;
            precision = Some(p);
            "float64"
        }
        NpyArray::I32(x) => {
            job.check_lanes(&wide_ints(x), i32max, "int32")?;
            job.run(npy::flat(x), |v| v)?;
            "int32"
        }
        NpyArray::U32(x) => {
            job.check_lanes(&wide_ints(x), u32max, "uint32")?;
            job.run(npy::flat(x), |v| v)?;
            "uint32"
        }
        NpyArray::I64(x) => {
            let v: Vec<i32> = job.narrow(&npy::flat(x), "int64", "int32")?;
            job.check_lanes(&wide_ints(x), i32max, "int32")?;
            job.run(v, i64::from)?;
            "int64"
        }
        NpyArray::U64(x) => {
            let v: Vec<u32> = job.narrow(&npy::flat(x), "uint64", "uint32")?;
            job.check_lanes(&wide_ints(x), u32max, "uint32")?;
            job.run(v, u64::from)?;
            "uint64"
        }
        NpyArray::Bool(x) => {
            let v: Vec<i32> = x.iter().map(|&b| b as i32).collect();
            job.check_lanes(
                &v.iter().map(|&b| b as i128).collect::<Vec<_>>(),
                i32max,
                "int32",
            )?;
            job.run(v, i64::from)?;
            "int64"
        }
        NpyArray::I8(x) => {
            job.check_lanes(&wide_ints(x), i32max, "int32")?;
            job.run(x.iter().map(|&v| v as i32).collect(), i64::from)?;
            "int64"
        }
        NpyArray::I16(x) => {
            job.check_lanes(&wide_ints(x), i32max, "int32")?;
            job.run(x.iter().map(|&v| v as i32).collect(), i64::from)?;
            "int64"
        }
        NpyArray::U8(x) => {
            job.check_lanes(&wide_ints(x), u32max, "uint32")?;
            job.run(x.iter().map(|&v| v as u32).collect(), u64::from)?;
            "uint64"
        }
        NpyArray::U16(x) => {
            job.check_lanes(&wide_ints(x), u32max, "uint32")?;
            job.run(x.iter().map(|&v| v as u32).collect(), u64::from)?;
            "uint64"
        }
    };
    let n: usize = shape.iter().product();
    println!(
        "{} scan along axis {axis} of {n} {} {shape:?} -> {} ({out_dtype})",
        if a.inclusive {
            "inclusive"
        } else {
            "exclusive"
        },
        arr.dtype(),
        a.out.display()
    );
    if let Some(p) = precision {
        println!("precision: {p}");
    }
    Ok(())
}
