//! Per-frame measurements: what the GPU solver reduces on the device and the CPU twin reduces
//! here, with the same definitions.
//!
//! - strain of a constraint: its stretch `max(0, len - rest) / rest`, over alive constraints with
//!   `rest > 0`, each counted once. Compression is left out on purpose: a draped or folded sheet
//!   must compress where it wrinkles below the grid's resolution, which is not solver error;
//!   stretch is (and is what the tear threshold and the stretch limit bound). A link along a
//!   crack, which each side keeps a copy of, counts once per copy;
//! - kinetic energy: `sum 1/2 m |v|^2` over free particles, `v = (x - x_prev) / h` of the last
//!   substep (pinned particles have infinite mass and are left out);
//! - penetration: deepest `max(0, -sdf)` over free particles and colliders (into the surface
//!   itself, not the thickness shell), colliders placed at the frame's end time;
//! - non-finite count: NaN or infinite components among `pos` and `prev` xyz.

use rayon::prelude::*;

use crate::geometry::{collider_sdf, v3};
use crate::model::{Cloth, DIRS, GpuCollider, dir_type, rest_length};
use crate::topology::Links;

/// Strain of one constraint type.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StrainStats {
    pub max: f32,
    pub mean: f32,
}

/// One frame's measurements.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameMetrics {
    /// Frames completed, counting this one (the first frame is 1).
    pub frame: u64,
    /// Simulation time at the end of the frame, s.
    pub time: f64,
    /// Per type: structural, shear, bending.
    pub strain: [StrainStats; 3],
    /// J.
    pub kinetic_energy: f64,
    /// Largest particle speed, m/s (what sleeping watches).
    pub max_speed: f32,
    /// m.
    pub max_penetration: f32,
    pub nan_count: u64,
    /// Constraints broken so far (all types).
    pub broken: u64,
    /// True when this frame was skipped because the solver sleeps.
    pub sleeping: bool,
    /// Self-collision on, where the checker ran ([`crate::selfcol::check_cloth`]): pairs of
    /// triangles sharing no vertex that intersect.
    pub intersections: Option<u64>,
    /// The checker's smallest distance between non-neighbour triangles (below the thickness;
    /// infinite when none is that close), m.
    pub min_distance: Option<f64>,
}

/// Strain within this of a stretch limit counts as at it: the clamp projects a link onto the
/// limit, up to rounding.
pub const LIMIT_TOLERANCE: f32 = 1e-4;

impl FrameMetrics {
    /// The largest strain over all types.
    pub fn max_strain(&self) -> f32 {
        self.strain.iter().map(|s| s.max).fold(0.0, f32::max)
    }

    /// Whether some constraint ends this frame stretched past `limit` (by more than
    /// [`LIMIT_TOLERANCE`]).
    pub fn over_stretch_limit(&self, limit: f32) -> bool {
        self.max_strain() > limit + LIMIT_TOLERANCE
    }

    /// Column names of [`FrameMetrics::csv_row`].
    pub const CSV_HEADER: &'static str = "frame,time,max_strain_structural,mean_strain_structural,\
max_strain_shear,mean_strain_shear,max_strain_bending,mean_strain_bending,kinetic_energy,\
max_speed,max_penetration,nan_count,broken,sleeping";

    /// The columns [`FrameMetrics::csv_row_with_check`] adds when self-collision is on.
    pub const CSV_CHECK_HEADER: &'static str = "intersections,min_distance";

    /// Store the checker's report (none: self-collision off).
    pub fn set_check(&mut self, r: Option<crate::selfcol::CheckReport>) {
        self.intersections = r.map(|r| r.intersections);
        self.min_distance = r.map(|r| r.min_distance);
    }

    /// [`FrameMetrics::csv_row`] and the checker's two columns (empty where it did not run).
    pub fn csv_row_with_check(&self) -> String {
        let opt = |v: Option<String>| v.unwrap_or_default();
        format!(
            "{},{},{}",
            self.csv_row(),
            opt(self.intersections.map(|v| v.to_string())),
            opt(self.min_distance.map(|v| format!("{v:e}")))
        )
    }

    /// One CSV line (no newline).
    pub fn csv_row(&self) -> String {
        let s = &self.strain;
        format!(
            "{},{:.6},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{}",
            self.frame,
            self.time,
            s[0].max,
            s[0].mean,
            s[1].max,
            s[1].mean,
            s[2].max,
            s[2].mean,
            self.kinetic_energy,
            self.max_speed,
            self.max_penetration,
            self.nan_count,
            self.broken,
            u8::from(self.sleeping)
        )
    }
}

#[derive(Clone, Copy, Default)]
struct RowAcc {
    max: [f32; 3],
    sum: [f64; 3],
    count: [u64; 3],
    ke: f64,
    speed: f32,
    pen: f32,
    nan: u64,
}

/// Measure the cloth's current state over the particles in use. `links` are the cloth's
/// ([`Cloth::links`]), `h` is the substep length, `colliders` the colliders at the current time
/// (as from [`Cloth::colliders_at`]).
pub fn measure(cloth: &Cloth, links: &Links, colliders: &[GpuCollider], h: f64) -> FrameMetrics {
    let w = cloth.width as usize;
    let rows = cloth.len() / w;
    let spacing = cloth.spacing4();
    let inv_h = 1.0 / h;
    let row = |y: usize| {
        let mut a = RowAcc::default();
        for x in 0..w {
            let i = y * w + x;
            if !links.used(i) {
                continue;
            }
            let p = cloth.pos[i];
            let q = cloth.prev[i];
            a.nan += p[..3]
                .iter()
                .chain(q[..3].iter())
                .filter(|v| !v.is_finite())
                .count() as u64;
            let xi = v3(p);
            let m = links.mask[i];
            for d in (0..DIRS).step_by(2) {
                if m & (1 << d) == 0 {
                    continue;
                }
                let t = dir_type(d);
                let rest = rest_length(spacing, d);
                if rest <= 0.0 {
                    continue;
                }
                let Some(j) = links.partner(i, d) else {
                    continue;
                };
                let len = (v3(cloth.pos[j]) - xi).length();
                let strain = (len - rest).max(0.0) / rest;
                a.max[t] = a.max[t].max(strain);
                a.sum[t] += strain as f64;
                a.count[t] += 1;
            }
            let wi = p[3];
            if wi > 0.0 {
                let v = ((xi - v3(q)).as_dvec3()) * inv_h;
                let v2 = v.length_squared();
                a.ke += 0.5 * v2 / wi as f64;
                a.speed = a.speed.max(v2.sqrt() as f32);
                for c in colliders {
                    let (sd, _) = collider_sdf(c, cloth.volume_data(), xi);
                    a.pen = a.pen.max(-sd);
                }
            }
        }
        a
    };
    // Per-row partials, summed in row order: the result does not depend on the thread count.
    let parts: Vec<RowAcc> = if cloth.len() >= 1 << 14 {
        (0..rows).into_par_iter().map(row).collect()
    } else {
        (0..rows).map(row).collect()
    };
    let mut tot = RowAcc::default();
    for a in &parts {
        for t in 0..3 {
            tot.max[t] = tot.max[t].max(a.max[t]);
            tot.sum[t] += a.sum[t];
            tot.count[t] += a.count[t];
        }
        tot.ke += a.ke;
        tot.speed = tot.speed.max(a.speed);
        tot.pen = tot.pen.max(a.pen);
        tot.nan += a.nan;
    }
    let mut strain = [StrainStats::default(); 3];
    for (t, st) in strain.iter_mut().enumerate() {
        *st = StrainStats {
            max: tot.max[t],
            mean: if tot.count[t] > 0 {
                (tot.sum[t] / tot.count[t] as f64) as f32
            } else {
                0.0
            },
        };
    }
    FrameMetrics {
        strain,
        kinetic_energy: tot.ke,
        max_speed: tot.speed,
        max_penetration: tot.pen.max(0.0),
        nan_count: tot.nan,
        ..FrameMetrics::default()
    }
}
