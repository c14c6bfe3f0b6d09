//! How far an approximate transform is from the exact one.

use gpgpu_core::{Error, Result};

use super::Transform;

/// Relative tolerance under which two distances count as equal (a few ulps: GPU square roots
/// may differ from the CPU's by one).
pub const REL_TOL: f64 = 2e-6;

/// An approximate transform against the exact one, over every element.
///
/// Errors are in distance units (voxels at unit sampling). An overestimate is the dangerous
/// direction for sphere tracing: a step that long can cross the surface.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ErrorReport {
    /// Elements compared.
    pub elements: usize,
    /// Elements whose distance differs from the exact one.
    pub wrong: usize,
    /// `wrong / elements`.
    pub wrong_share: f64,
    /// Largest absolute error.
    pub max_error: f64,
    /// Mean absolute error over all elements.
    pub mean_error: f64,
    /// Mean absolute error over the wrong elements (0 when none is wrong).
    pub mean_error_wrong: f64,
    /// Elements farther from zero than the exact distance (|approx| > |exact|).
    pub overestimated: usize,
    /// Elements nearer to zero than the exact distance.
    pub underestimated: usize,
    /// Largest overestimate (0 when none).
    pub max_over: f64,
    /// Largest underestimate (0 when none).
    pub max_under: f64,
}

impl ErrorReport {
    /// Compares `approx` against `exact` element by element.
    pub fn compare(approx: &Transform, exact: &Transform) -> Result<Self> {
        if approx.grid != exact.grid || approx.dist.len() != exact.dist.len() {
            return Err(Error::invalid(format!(
                "cannot compare transforms of grids {:?} and {:?}",
                approx.grid, exact.grid
            )));
        }
        let mut r = ErrorReport {
            elements: exact.dist.len(),
            wrong: 0,
            wrong_share: 0.0,
            max_error: 0.0,
            mean_error: 0.0,
            mean_error_wrong: 0.0,
            overestimated: 0,
            underestimated: 0,
            max_over: 0.0,
            max_under: 0.0,
        };
        let mut sum = 0.0f64;
        for (&a, &e) in approx.dist.iter().zip(&exact.dist) {
            let (a, e) = (a.abs() as f64, e.abs() as f64);
            if a == e || (a - e).abs() <= REL_TOL * e.max(1.0) {
                continue;
            }
            // inf - finite stays inf: the report says so rather than hiding it.
            let err = (a - e).abs();
            r.wrong += 1;
            sum += err;
            r.max_error = r.max_error.max(err);
            if a > e {
                r.overestimated += 1;
                r.max_over = r.max_over.max(err);
            } else {
                r.underestimated += 1;
                r.max_under = r.max_under.max(err);
            }
        }
        if r.elements > 0 {
            r.wrong_share = r.wrong as f64 / r.elements as f64;
            r.mean_error = sum / r.elements as f64;
        }
        if r.wrong > 0 {
            r.mean_error_wrong = sum / r.wrong as f64;
        }
        Ok(r)
    }

    /// Whether any element is underestimated.
    pub fn any_under(&self) -> bool {
        self.underestimated > 0
    }

    /// A fixed-width table of `(name, report)` rows.
    pub fn table(rows: &[(String, ErrorReport)]) -> String {
        let mut s = format!(
            "{:<12} {:>10} {:>10} {:>10} {:>10} {:>12} {:>10} {:>10}\n",
            "method", "wrong", "wrong %", "max err", "mean err", "mean wrong", "over", "under"
        );
        for (name, r) in rows {
            s.push_str(&format!(
                "{:<12} {:>10} {:>10.4} {:>10.4} {:>10.6} {:>12.4} {:>10} {:>10}\n",
                name,
                r.wrong,
                100.0 * r.wrong_share,
                r.max_error,
                r.mean_error,
                r.mean_error_wrong,
                r.overestimated,
                r.underestimated
            ));
        }
        s
    }
}
