//! A method's errors against the reference: per-pixel hit error in texels, the share of pixels
//! off by more than half a texel, how far hits go beyond the reference along the ray, and the
//! image's error against the reference render (PSNR, mean absolute error).

use super::Frame;
use super::reference::{ReferenceHits, beyond, distance};

/// The half-texel threshold of [`Metrics::bad_share`].
pub const BAD_HIT: f64 = 0.5;

/// Errors of one frame against the reference, over the pixels where both hit the quad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Pixels compared.
    pub pixels: usize,
    /// Mean distance between the method's hit and the reference hit, texel widths.
    pub mean_hit_error: f64,
    /// Its 95th percentile.
    pub p95_hit_error: f64,
    /// Its maximum.
    pub max_hit_error: f64,
    /// Share of pixels whose hit is off by more than half a texel.
    pub bad_share: f64,
    /// The most a hit lies beyond the reference hit along the view ray (positive: deeper, under
    /// the surface), texel widths.
    pub max_beyond: f64,
    /// The most a hit lies below the reference hit's depth (`z_ref - z`, positive: deeper),
    /// texel widths. A conservative map keeps it at or under zero: no hit ends deeper than the
    /// true surface.
    pub max_deeper: f64,
    /// Mean texture samples a pixel took (the iterations it paid for).
    pub mean_samples: f64,
    /// PSNR of the image against the reference render over the quad's pixels, dB (infinite when
    /// they are equal).
    pub psnr: f64,
    /// Mean absolute difference of the RGB channels over the quad's pixels, in 0..255 levels.
    pub mae: f64,
}

/// Compares `frame` (a method's render) with `reference` (the reference hits) and
/// `reference_frame` (the reference render of the same settings).
pub fn compare(frame: &Frame, reference: &ReferenceHits, reference_frame: &Frame) -> Metrics {
    let rays = &reference.rays;
    let mut errs = Vec::with_capacity(reference.hits.len());
    let (mut beyond_max, mut samples, mut sq, mut abs, mut channels) =
        (f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0usize);
    let mut deeper_max = f64::NEG_INFINITY;
    for (i, r) in reference.hits.iter().enumerate() {
        let (Some(r), h) = (r, frame.hits[i]) else {
            continue;
        };
        if h[3] < 0.0 {
            continue;
        }
        let (px, py) = (i as u32 % rays.width, i as u32 / rays.width);
        let Some((_, v)) = rays.entry(px, py) else {
            continue;
        };
        let p = [h[0] as f64, h[1] as f64, h[2] as f64];
        errs.push(distance(p, r.p));
        beyond_max = beyond_max.max(beyond(p, r.p, v));
        deeper_max = deeper_max.max(r.p[2] - p[2]);
        samples += h[3] as f64;
        for c in 0..3 {
            let d = frame.rgba[4 * i + c] as f64 - reference_frame.rgba[4 * i + c] as f64;
            sq += d * d;
            abs += d.abs();
            channels += 1;
        }
    }
    let n = errs.len();
    if n == 0 {
        return Metrics {
            pixels: 0,
            mean_hit_error: 0.0,
            p95_hit_error: 0.0,
            max_hit_error: 0.0,
            bad_share: 0.0,
            max_beyond: 0.0,
            max_deeper: 0.0,
            mean_samples: 0.0,
            psnr: f64::INFINITY,
            mae: 0.0,
        };
    }
    let mean = errs.iter().sum::<f64>() / n as f64;
    let bad = errs.iter().filter(|&&e| e > BAD_HIT).count() as f64 / n as f64;
    errs.sort_by(f64::total_cmp);
    let p95 = errs[((n - 1) as f64 * 0.95).round() as usize];
    let mse = sq / channels as f64;
    Metrics {
        pixels: n,
        mean_hit_error: mean,
        p95_hit_error: p95,
        max_hit_error: errs[n - 1],
        bad_share: bad,
        max_beyond: beyond_max,
        max_deeper: deeper_max,
        mean_samples: samples / n as f64,
        psnr: psnr(mse),
        mae: abs / channels as f64,
    }
}

/// PSNR of 8-bit channels with mean squared error `mse`.
pub fn psnr(mse: f64) -> f64 {
    if mse <= 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}
