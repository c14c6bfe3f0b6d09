//! Per-frame measurements of a mesh cloth, the rows of its `stats.csv`.

use super::bending::{angle_diff, dihedral};
use super::model::MeshCloth;
use crate::geometry::collider_sdf;

/// One frame's measurements.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshFrameMetrics {
    pub frame: u64,
    /// s.
    pub time: f64,
    /// Largest `(|d| - rest) / rest` over the edges.
    pub max_strain: f32,
    /// Mean `|(|d| - rest) / rest|` over the edges.
    pub mean_strain: f32,
    /// Largest departure of a hinge from its rest angle, rad.
    pub max_bend: f32,
    /// J, from the last substep's velocities `(pos - prev) / h`.
    pub kinetic_energy: f64,
    /// m/s.
    pub max_speed: f32,
    /// Lowest world y of a particle, m.
    pub min_y: f64,
    /// Deepest particle inside a collider's thickness, m.
    pub max_penetration: f32,
}

impl MeshFrameMetrics {
    /// The CSV header of [`MeshFrameMetrics::csv_row`].
    pub const CSV_HEADER: &'static str = "frame,time_s,max_strain,mean_strain,max_bend_rad,kinetic_energy_j,max_speed_m_s,min_y_m,max_penetration_m";

    /// One CSV row.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6e}",
            self.frame,
            self.time,
            self.max_strain,
            self.mean_strain,
            self.max_bend,
            self.kinetic_energy,
            self.max_speed,
            self.min_y,
            self.max_penetration
        )
    }
}

/// Measures the cloth at the end of frame `frame` (time `time`).
pub fn measure(cloth: &MeshCloth, frame: u64, time: f64) -> MeshFrameMetrics {
    let v = |i: usize| glam::Vec3::new(cloth.pos[i][0], cloth.pos[i][1], cloth.pos[i][2]);
    let c = &cloth.constraints;
    let (mut max_strain, mut sum) = (0.0f32, 0.0f64);
    for e in &c.edges {
        if e.rest > 0.0 {
            let s = ((v(e.j as usize) - v(e.i as usize)).length() - e.rest) / e.rest;
            max_strain = max_strain.max(s);
            sum += s.abs() as f64;
        }
    }
    let max_bend = c
        .bends
        .iter()
        .filter_map(|b| {
            dihedral(b.v.map(|k| v(k as usize))).map(|(t, _)| angle_diff(t, b.rest).abs())
        })
        .fold(0.0f32, f32::max);
    let h = cloth.substep_len();
    let (mut ke, mut vmax) = (0.0f64, 0.0f32);
    for i in 0..cloth.len() {
        let q = cloth.prev[i];
        let d = v(i) - glam::Vec3::new(q[0], q[1], q[2]);
        let s = d.length() / h as f32;
        vmax = vmax.max(s);
        ke += 0.5 * cloth.mass[i] as f64 * (s as f64).powi(2);
    }
    let min_y = (0..cloth.len())
        .map(|i| cloth.world(i)[1])
        .fold(f64::INFINITY, f64::min);
    let colliders = cloth.colliders_at(time, h);
    let thickness = cloth.scene.collision.thickness;
    let mut pen = 0.0f32;
    for i in 0..cloth.len() {
        for col in &colliders {
            pen = pen.max(thickness - collider_sdf(col, &[], v(i)).0);
        }
    }
    MeshFrameMetrics {
        frame,
        time,
        max_strain,
        mean_strain: (sum / c.edges.len().max(1) as f64) as f32,
        max_bend,
        kinetic_energy: ke,
        max_speed: vmax,
        min_y,
        max_penetration: pen.max(0.0),
    }
}
