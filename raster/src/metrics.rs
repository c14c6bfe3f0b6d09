//! Visibility errors of a technique against the reference, over the pixels where a surface is.

use crate::renderer::Visibility;
use gpgpu_core::{Error, Result};

/// The threshold of [`VisError::over_share`].
pub const BAD: f32 = 0.1;

/// A visibility image's errors against the reference's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisError {
    /// Pixels compared (a surface in both).
    pub pixels: usize,
    /// Mean absolute difference.
    pub mae: f64,
    /// Root mean square difference.
    pub rmse: f64,
    /// Share of pixels off by more than [`BAD`].
    pub over_share: f64,
    /// The largest difference.
    pub max: f64,
}

/// `image` against `reference`: the same size, compared where both see a surface.
pub fn compare(image: &Visibility, reference: &Visibility) -> Result<VisError> {
    if (image.width, image.height) != (reference.width, reference.height) {
        return Err(Error::invalid(format!(
            "visibility images of {}x{} and {}x{} cannot be compared",
            image.width, image.height, reference.width, reference.height
        )));
    }
    let (mut n, mut abs, mut sq, mut over, mut max) = (0usize, 0f64, 0f64, 0usize, 0f64);
    for (&a, &b) in image.vis.iter().zip(&reference.vis) {
        if a < -0.5 || b < -0.5 {
            continue;
        }
        let d = (a - b).abs() as f64;
        n += 1;
        abs += d;
        sq += d * d;
        max = max.max(d);
        if d > BAD as f64 {
            over += 1;
        }
    }
    if n == 0 {
        return Err(Error::invalid(
            "no pixel shows a surface in both images: nothing to compare",
        ));
    }
    Ok(VisError {
        pixels: n,
        mae: abs / n as f64,
        rmse: (sq / n as f64).sqrt(),
        over_share: over as f64 / n as f64,
        max,
    })
}
