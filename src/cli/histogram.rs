//! `gpgpu histogram`: counts of an NPY array's values in N bins on the GPU.

use std::path::PathBuf;

use clap::Args;
use gpgpu_core::Gpu;
use kernels::histogram::{Histogram, Histogrammer};
use ndarray::{ArrayD, IxDyn};

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy::{self, NpyArray};

/// Arguments of `gpgpu histogram`.
#[derive(Args)]
pub struct HistogramArgs {
    /// The values, an NPY array of any shape: uint32 or non-negative int32 values count in bin
    /// `v` (as numpy.bincount; values from N on are counted apart), float32 values in N equal
    /// bins over --range.
    input: PathBuf,
    /// Number of bins.
    #[arg(long, value_parser = parse_bins)]
    bins: u32,
    /// `lo,hi`: the bins' range for float32 values, `[lo, hi)` in N equal bins (values below,
    /// above and NaNs are counted apart).
    #[arg(long, value_parser = parse_range, allow_hyphen_values = true)]
    range: Option<(f32, f32)>,
    /// Where to write the counts: an NPY array of N int64, as numpy.histogram and bincount give.
    #[arg(long)]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

fn parse_bins(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(0) => Err("the number of bins must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!(
            "{s:?} is not a number of bins (a whole number, at least 1)"
        )),
    }
}

fn parse_range(s: &str) -> Result<(f32, f32), String> {
    let bad = || format!("{s:?} is not a range: write lo,hi with lo < hi, both finite");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let (lo, hi): (f32, f32) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad());
    }
    Ok((lo, hi))
}

/// Runs `gpgpu histogram`.
pub fn run(a: HistogramArgs) -> CliResult {
    files::check_output(&a.out, a.force)?;
    let arr = npy::read_any(&a.input)?;
    let gpu = Gpu::new()?;
    let h = Histogrammer::new(&gpu)?;
    let path = a.input.display();
    let counts: Histogram = match (&arr, a.range) {
        (NpyArray::F32(x), Some((lo, hi))) => h.histogram_f32(&npy::flat(x), a.bins, lo, hi)?,
        (NpyArray::F32(_), None) => {
            return Err(
                format!("{path}: float32 values need --range lo,hi (the bins' extent)").into(),
            );
        }
        (_, Some(_)) => {
            return Err(format!(
                "{path}: --range is for float32 values; {} values count in bin v (as numpy.bincount)",
                arr.dtype()
            )
            .into());
        }
        (NpyArray::F64(_), None) => {
            return Err(format!(
                "{path}: float64 values: the GPU histogram bins float32 (convert with \
                 .astype(numpy.float32) and give --range lo,hi)"
            )
            .into());
        }
        (ints, None) => {
            let range = "0 to 4294967295: counts in bins take non-negative values (as \
                         numpy.bincount) of 32 bits";
            let v: Vec<u32> = npy::exact_ints(&a.input, ints, range)?
                .ok_or_else(|| format!("{path}: unsupported dtype {}", ints.dtype()))?;
            h.histogram_u32(&v, a.bins)?
        }
    };
    let out = ArrayD::from_shape_vec(
        IxDyn(&[counts.bins.len()]),
        counts.bins.iter().map(|&c| c as i64).collect(),
    )?;
    npy::write_atomic(&a.out, out.view(), a.force)?;
    let n: usize = arr.shape().iter().product();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "values": n,
                "bins": a.bins,
                "in_bins": counts.bins.iter().map(|&c| c as u64).sum::<u64>(),
                "below": counts.below,
                "above": counts.above,
                "nan": counts.nan,
                "out": a.out.display().to_string(),
            })
        );
    } else {
        println!(
            "{n} {} values in {} bins -> {}; outside the bins: {} below, {} above, {} NaN",
            arr.dtype(),
            a.bins,
            a.out.display(),
            counts.below,
            counts.above,
            counts.nan
        );
    }
    Ok(())
}
