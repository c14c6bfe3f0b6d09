//! `gpgpu reduce`: one reduction of an NPY array on the GPU.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gpgpu_core::Gpu;
use kernels::reduce::wide::{self, WideResult, WideValue};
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
    /// Accumulation of float32 sums, means and sums of squares (integers are always exact;
    /// float64 always takes the compensated path, its precision printed).
    #[arg(long, value_enum, default_value = "fast")]
    mode: ModeArg,
    /// An NPY file of any numeric dtype or bool, any shape (reduced over all elements): float64
    /// sums to about 2^-47 of the sum of magnitudes (stated with the result), int64 and uint64
    /// exact.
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
    let file = |e: gpgpu_core::Error| format!("{}: {e}", a.input.display());
    let r = match &arr {
        NpyArray::F32(x) => Outcome::narrow(reducer.reduce_slice(&npy::flat(x), op, mode)?),
        NpyArray::I32(x) => Outcome::narrow(reducer.reduce_slice(&npy::flat(x), op, mode)?),
        NpyArray::U32(x) => Outcome::narrow(reducer.reduce_slice(&npy::flat(x), op, mode)?),
        // Exact widenings to the 32-bit kernels.
        NpyArray::Bool(x) => {
            Outcome::narrow(reducer.reduce_slice(&widen(x, |v| v as i32), op, mode)?)
        }
        NpyArray::I8(x) => Outcome::narrow(reducer.reduce_slice(&widen(x, i32::from), op, mode)?),
        NpyArray::I16(x) => {
            Outcome::narrow(reducer.reduce_slice(&widen(x, i32::from), op, mode)?)
        }
        NpyArray::U8(x) => Outcome::narrow(reducer.reduce_slice(&widen(x, u32::from), op, mode)?),
        NpyArray::U16(x) => {
            Outcome::narrow(reducer.reduce_slice(&widen(x, u32::from), op, mode)?)
        }
        NpyArray::F64(x) => {
            Outcome::wide(wide::reduce_f64(&reducer, &npy::flat(x), op).map_err(file)?)
        }
        NpyArray::I64(x) => {
            Outcome::wide(wide::reduce_i64(&reducer, &npy::flat(x), op).map_err(file)?)
        }
        NpyArray::U64(x) => {
            Outcome::wide(wide::reduce_u64(&reducer, &npy::flat(x), op).map_err(file)?)
        }
    };
    let shape = arr.shape().to_vec();
    let nd_index = r.index.map(|i| unravel(i as usize, &shape));
    // What the value's precision is, where it is not exact or a float32 sum of the chosen mode.
    let precision = r.bound.map(|b| {
        let of = if op == ReduceOp::Mean {
            "the mean of magnitudes"
        } else {
            "the sum of magnitudes"
        };
        format!(
            "float64 through two float32 halves summed compensated: relative error at most \
             {b:.1e} of {of}"
        )
    });
    if a.json {
        let v = serde_json::json!({
            "op": op.name(),
            "mode": if r.bound.is_some() { "accurate" } else { mode.name() },
            "dtype": arr.dtype(),
            "shape": shape,
            "len": r.len,
            "value": r.json,
            "exact": r.exact,
            "index": r.index,
            "nd_index": nd_index,
            "precision": precision,
            "device": gpu.info().name,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let tail = precision.map(|p| format!(" ({p})")).unwrap_or_default();
    match (r.index, nd_index) {
        (Some(i), Some(nd)) if shape.len() > 1 => {
            println!("{op} = {i} {nd:?} (value {}){tail}", r.text)
        }
        (Some(i), _) => println!("{op} = {i} (value {}){tail}", r.text),
        _ => println!("{op} = {}{tail}", r.text),
    }
    Ok(())
}

/// A reduction's outcome for printing, from the 32-bit kernels or the 64-bit path.
struct Outcome {
    len: u64,
    index: Option<u64>,
    text: String,
    json: serde_json::Value,
    /// The exact integer, as a string (JSON numbers lose integers past 2^53).
    exact: Option<String>,
    bound: Option<f64>,
}

impl Outcome {
    fn narrow(r: ReduceResult) -> Self {
        Outcome {
            len: r.len,
            index: r.index,
            text: r.value.to_string(),
            json: json_value(&r),
            exact: match r.value {
                Scalar::Int(v) => Some(v.to_string()),
                _ => None,
            },
            bound: None,
        }
    }

    fn wide(r: WideResult) -> Self {
        let json = match r.value {
            WideValue::I64(v) => v.into(),
            WideValue::U64(v) => v.into(),
            WideValue::Int(v) => match i64::try_from(v) {
                Ok(i) => i.into(),
                Err(_) => (v as f64).into(),
            },
            WideValue::F64(f) if f.is_finite() => f.into(),
            // JSON has no NaN or infinity.
            WideValue::F64(f) => format!("{f:?}").into(),
        };
        Outcome {
            len: r.len,
            index: r.index,
            text: r.value.to_string(),
            json,
            exact: match r.value {
                WideValue::Int(v) => Some(v.to_string()),
                _ => None,
            },
            bound: r.bound,
        }
    }
}

/// The elements of `a` in C order, each widened exactly by `f`.
fn widen<S: Copy, T>(a: &ndarray::ArrayD<S>, f: impl Fn(S) -> T) -> Vec<T> {
    a.iter().map(|&v| f(v)).collect()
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
