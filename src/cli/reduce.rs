//! `gpgpu reduce`: one reduction of an NPY array on the GPU.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gpgpu_core::Gpu;
use kernels::reduce::{ReduceOp, ReduceResult, Reducer, Scalar, SumMode};

use crate::cli::error::CliResult;
use crate::cli::npy::{self, NpyArray};

/// The reduction, as the command line spells it.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum OpArg {
    /// Sum of the elements.
    Sum,
    /// Smallest element (f32: IEEE totalOrder, -0.0 < +0.0).
    Min,
    /// Largest element.
    Max,
    /// Index of the first smallest element.
    Argmin,
    /// Index of the first largest element.
    Argmax,
    /// Arithmetic mean.
    Mean,
    /// Sum of the squares.
    Sumsq,
}

impl From<OpArg> for ReduceOp {
    fn from(o: OpArg) -> Self {
        match o {
            OpArg::Sum => ReduceOp::Sum,
            OpArg::Min => ReduceOp::Min,
            OpArg::Max => ReduceOp::Max,
            OpArg::Argmin => ReduceOp::ArgMin,
            OpArg::Argmax => ReduceOp::ArgMax,
            OpArg::Mean => ReduceOp::Mean,
            OpArg::Sumsq => ReduceOp::SumSq,
        }
    }
}

/// How float32 sums are accumulated.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// A float32 tree.
    Fast,
    /// Compensated (TwoSum pairs), printed as float64.
    Accurate,
}

/// Arguments of `gpgpu reduce`.
#[derive(Args)]
pub struct ReduceArgs {
    /// What to compute.
    #[arg(long, value_enum)]
    op: OpArg,
    /// Accumulation of float32 sums, means and sums of squares (integers are always exact).
    #[arg(long, value_enum, default_value = "fast")]
    mode: ModeArg,
    /// An NPY file of float32, int32 or uint32, any shape (reduced over all elements).
    input: PathBuf,
    /// Print JSON for scripts.
    #[arg(long)]
    json: bool,
}

/// Runs `gpgpu reduce`.
pub fn run(a: ReduceArgs) -> CliResult {
    let op = ReduceOp::from(a.op);
    let mode = match a.mode {
        ModeArg::Fast => SumMode::Fast,
        ModeArg::Accurate => SumMode::Accurate,
    };
    let arr = npy::read_any(&a.input)?;
    if arr.shape().iter().product::<usize>() == 0 {
        return Err(format!(
            "{}: the array is empty ({op} needs at least one element)",
            a.input.display()
        )
        .into());
    }
    let gpu = Gpu::new()?;
    let reducer = Reducer::new(&gpu)?;
    let r = match &arr {
        NpyArray::F32(x) => reducer.reduce_slice(&npy::flat(x), op, mode)?,
        NpyArray::I32(x) => reducer.reduce_slice(&npy::flat(x), op, mode)?,
        NpyArray::U32(x) => reducer.reduce_slice(&npy::flat(x), op, mode)?,
    };
    let shape = arr.shape().to_vec();
    let nd_index = r.index.map(|i| unravel(i as usize, &shape));
    if a.json {
        let v = serde_json::json!({
            "op": op.name(),
            "mode": mode.name(),
            "dtype": arr.dtype(),
            "shape": shape,
            "len": r.len,
            "value": json_value(&r),
            "exact": match r.value { Scalar::Int(v) => Some(v.to_string()), _ => None },
            "index": r.index,
            "nd_index": nd_index,
            "device": gpu.info().name,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    match (r.index, nd_index) {
        (Some(i), Some(nd)) if shape.len() > 1 => println!("{op} = {i} {nd:?} (value {})", r.value),
        (Some(i), _) => println!("{op} = {i} (value {})", r.value),
        _ => println!("{op} = {}", r.value),
    }
    Ok(())
}

fn json_value(r: &ReduceResult) -> serde_json::Value {
    match r.value {
        Scalar::Int(v) => match i64::try_from(v) {
            Ok(i) => i.into(),
            Err(_) => (v as f64).into(),
        },
        Scalar::I32(v) => v.into(),
        Scalar::U32(v) => v.into(),
        // JSON has no NaN or infinity.
        other => {
            let f = other.as_f64();
            if f.is_finite() {
                f.into()
            } else {
                other.to_string().into()
            }
        }
    }
}

/// The C-order multi-index of flat index `i` in `shape`.
fn unravel(mut i: usize, shape: &[usize]) -> Vec<usize> {
    let mut idx = vec![0; shape.len()];
    for (d, &s) in shape.iter().enumerate().rev() {
        if s > 0 {
            idx[d] = i % s;
            i /= s;
        }
    }
    idx
}
