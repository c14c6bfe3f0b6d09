//! Where the time goes within one transform: each dispatch timed on its own.

use std::time::Duration;

use gpgpu_core::Result;

use super::{Edt, Mask, Method, Options};

/// Times each dispatch of `method` on `mask` on its own: `reps` recordings in one submit, every
/// dispatch in its own timing scope. Returns (dispatch name, median) in dispatch order; where the
/// time goes within one transform.
pub fn time_passes(
    edt: &Edt,
    mask: &Mask,
    method: Method,
    opts: &Options,
    reps: usize,
) -> Result<Vec<(String, Duration)>> {
    let reps = reps.max(1);
    let plan = edt.plan(mask.grid(), method, opts)?;
    plan.upload(mask)?;
    let mut warm = edt.gpu().recorder();
    plan.record(&mut warm)?;
    warm.run()?;
    let mut rec = edt.gpu().recorder();
    for r in 0..reps {
        for (i, s) in plan.steps().iter().enumerate() {
            rec.scope(&format!("{r}/{i}"), |rec| s.record(rec))?;
        }
    }
    let t = rec.run()?;
    let n = plan.steps().len();
    let mut out = Vec::with_capacity(n);
    for (i, s) in plan.steps().iter().enumerate() {
        let d: Vec<Duration> = t
            .scopes
            .iter()
            .skip(i)
            .step_by(n)
            .map(|s| s.duration)
            .collect();
        out.push((s.name.clone(), gpgpu_core::stats::median(&d)));
    }
    Ok(out)
}
