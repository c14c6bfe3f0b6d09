//! `gpgpu edt` against SciPy's `distance_transform_edt` on the same random masks with unequal
//! spacings, in 2D and 3D: `--sampling` takes the spacings in the array's axis order (rows
//! first, `z,y,x` for a volume), as SciPy's `sampling` does, or named (`x=..,y=..,z=..`).
//!
//! SciPy is a dependency of this test, not an option: without python3, NumPy and SciPy it fails,
//! saying what to install (`.ci/run` installs `python3-numpy` and `python3-scipy`).
//! `GPGPU_PYTHON=/path/to/python3` picks the interpreter; otherwise the first of `python3` and
//! `/usr/bin/python3` that imports SciPy.

mod common;

use std::path::Path;
use std::process::Command;

use common::cli::{TempDir, gpgpu, ok, p};
use ndarray::{ArrayD, Dimension, IxDyn};
use ndarray_npy::{read_npy, write_npy};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// SciPy's transform of `mask` with `sampling` (the array's axis order), as float64.
const SCIPY: &str = "import sys, numpy as np
from scipy.ndimage import distance_transform_edt
mask = np.load(sys.argv[1])
sampling = [float(s) for s in sys.argv[2].split(',')]
np.save(sys.argv[3], distance_transform_edt(mask, sampling=sampling).astype(np.float64))
";

/// A python3 that imports NumPy and SciPy, or a panic naming what is missing.
fn python() -> String {
    let mut candidates: Vec<String> = Vec::new();
    if let Ok(p) = std::env::var("GPGPU_PYTHON") {
        candidates.push(p);
    }
    candidates.extend(["python3".to_string(), "/usr/bin/python3".to_string()]);
    let mut why = Vec::new();
    for c in &candidates {
        match Command::new(c)
            .args(["-c", "import numpy, scipy.ndimage"])
            .output()
        {
            Ok(o) if o.status.success() => return c.clone(),
            Ok(o) => {
                let err = String::from_utf8_lossy(&o.stderr);
                let missing = if err.contains("No module named 'numpy'") {
                    "NumPy (python3-numpy)"
                } else {
                    "SciPy (python3-scipy)"
                };
                why.push(format!("{c}: no {missing}: {}", err.trim()));
            }
            Err(e) => why.push(format!("{c}: not runnable: {e}")),
        }
    }
    panic!(
        "this test compares `gpgpu edt` with SciPy and needs python3 with NumPy and SciPy \
         (Debian: apt-get install python3-numpy python3-scipy; .ci/run installs them; \
         GPGPU_PYTHON picks another interpreter):\n  {}",
        why.join("\n  ")
    );
}

fn scipy_edt(py: &str, mask: &Path, sampling: &str, out: &Path) -> ArrayD<f64> {
    let o = Command::new(py)
        .args(["-c", SCIPY, p(mask), sampling, p(out)])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "SciPy failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    read_npy(out).unwrap()
}

/// A random mask of `shape` with about one element in `one_in` a zero (a seed).
fn random_mask(shape: &[usize], one_in: u32, seed: u64) -> ArrayD<u8> {
    let mut r = StdRng::seed_from_u64(seed);
    let n = shape.iter().product();
    let v: Vec<u8> = (0..n)
        .map(|_| u8::from(r.random_range(0..one_in) != 0))
        .collect();
    ArrayD::from_shape_vec(IxDyn(shape), v).unwrap()
}

/// The largest difference between gpgpu's float32 distances and SciPy's float64 ones, relative
/// to the distance (at least 1).
fn worst(got: &ArrayD<f32>, want: &ArrayD<f64>) -> (f64, Vec<usize>) {
    assert_eq!(got.shape(), want.shape());
    let mut worst = (0.0f64, Vec::new());
    for ((i, &g), &w) in got.indexed_iter().zip(want.iter()) {
        let e = (g as f64 - w).abs() / w.max(1.0);
        if e > worst.0 {
            worst = (e, i.slice().to_vec());
        }
    }
    worst
}

/// Runs `gpgpu edt` on `mask` with each spelling of the spacings (and on the CPU twin too),
/// and compares every result with SciPy's for `scipy_sampling`.
fn check(name: &str, mask: &ArrayD<u8>, scipy_sampling: &str, spellings: &[&str]) {
    let py = python();
    let d = TempDir::new(&format!("edt-scipy-{name}"));
    let m = d.path("mask.npy");
    write_npy(&m, mask).unwrap();
    let want = scipy_edt(&py, &m, scipy_sampling, &d.path("scipy.npy"));
    let mut k = 0;
    for sampling in spellings {
        for cpu in [false, true] {
            k += 1;
            let out = d.path(&format!("d{k}.npy"));
            let mut args = vec!["edt", p(&m), "--sampling", sampling, "--out", p(&out)];
            if cpu {
                args.push("--cpu");
            }
            ok(&gpgpu(&args));
            let got: ArrayD<f32> = read_npy(&out).unwrap();
            let (e, at) = worst(&got, &want);
            assert!(
                e <= 1e-5,
                "{name} {:?} mask, --sampling {sampling}{}: off SciPy's sampling=({scipy_sampling}) \
                 by {e:.3e} (relative) at {at:?}: gpgpu {} against SciPy {}",
                mask.shape(),
                if cpu { " --cpu" } else { "" },
                got[IxDyn(&at)],
                want[IxDyn(&at)]
            );
        }
    }
}

#[test]
fn unequal_spacings_in_2d_match_scipy() {
    // 60 rows of 90: rows 0.5 apart, columns 2 apart (SciPy's sampling=(0.5, 2)).
    let mask = random_mask(&[60, 90], 40, 1);
    check("2d", &mask, "0.5,2", &["0.5,2", "x=2,y=0.5", "y=0.5, x=2"]);
    // The other way round, so that a transposed reading cannot pass both.
    check("2d-swapped", &mask, "2,0.5", &["2,0.5", "x=0.5,y=2"]);
}

#[test]
fn unequal_spacings_in_3d_match_scipy() {
    // 9 slices of 14 rows of 21: z 2 apart, y 0.5, x 1.25 (SciPy's sampling=(2, 0.5, 1.25)).
    let mask = random_mask(&[9, 14, 21], 60, 2);
    check(
        "3d",
        &mask,
        "2,0.5,1.25",
        &["2,0.5,1.25", "x=1.25,y=0.5,z=2", "z=2,y=0.5,x=1.25"],
    );
}
