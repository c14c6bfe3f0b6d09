//! Mesh distance fields: torus knots of about 1k, 100k and 1M triangles (made by code) baked
//! into cubes of voxels on the GPU against the exact CPU twin (`distmap::sdf::sdf_cpu`). The
//! error is the largest difference in the band (mesh units), the far field's largest
//! overestimate beside it, and the share of voxels whose sign differs from the twin's.
//!
//! Sizes: voxels along the box's longest side. The mesh of a case is named in its label.

use distmap::sdf::{Domain, Prepared, SdfBaker, SdfOptions, Sign, TwinErrors, sdf_cpu_voxels};
use gpgpu_core::{Gpu, Recorder};
use indicatif::ProgressBar;
use mesh::Mesh;

use super::edt::set_gpu;
use super::harness::{Settings, time_cpu, time_gpu};
use super::report::Row;

type BoxResult<T> = Result<T, Box<dyn std::error::Error>>;

/// The largest side `--sizes` takes.
pub const MAX_SIDE: usize = 1024;

/// The most voxels the CPU twin computes for one row.
const TWIN_VOXELS: usize = 1 << 22;

/// The meshes of a mode, by triangle count: torus knots of `2 * segments * sides` triangles.
fn meshes(s: &Settings) -> Vec<(u32, u32)> {
    s.pick(
        vec![(50, 10)],
        vec![(50, 10), (1000, 50)],
        vec![(50, 10), (1000, 50), (5000, 100)],
    )
}

/// (mesh, side) of every row.
pub fn plan(s: &Settings) -> Vec<((u32, u32), usize)> {
    let sides = s
        .sizes
        .clone()
        .unwrap_or_else(|| s.pick(vec![64], vec![128], vec![128, 256, 512]));
    meshes(s)
        .into_iter()
        .flat_map(|m| sides.iter().map(move |&n| (m, n)))
        .collect()
}

/// Units of work for the progress bar: one per row.
pub fn units(s: &Settings) -> u64 {
    plan(s).len() as u64
}

/// Refuses a side the bake cannot take.
pub fn check_side(n: usize) -> Result<(), String> {
    if !(8..=MAX_SIDE).contains(&n) {
        return Err(format!(
            "sdf: a box side must be 8 to {MAX_SIDE} voxels, not {n}"
        ));
    }
    Ok(())
}

fn knot((segments, sides): (u32, u32)) -> Mesh {
    mesh::shapes::torus_knot(2, 3, 1.0, 0.2, segments, sides)
}

/// The sdf rows of `gpgpu bench`.
pub fn rows(gpu: &Gpu, s: &Settings, pb: &ProgressBar) -> BoxResult<Vec<Row>> {
    let baker = SdfBaker::new(gpu)?;
    let opts = SdfOptions::default();
    let mut rows = Vec::new();
    for (m, side) in plan(s) {
        let mesh = knot(m);
        let tris = mesh.triangles.len();
        let label = format!("torus knot {tris} triangles {side}^3");
        pb.set_message(format!("sdf {label}"));
        let prep = Prepared::new(&mesh, Sign::Pseudonormal)?;
        let domain = Domain::fit(&mesh, side, 2)?;
        let plan = baker.plan(&prep, &domain, &opts)?;
        let t = time_gpu(gpu, s.warmup, s.gpu_reps, false, |rec: &mut Recorder| {
            plan.record(rec)
        })?;
        let got = plan.read()?;
        // Past TWIN_VOXELS the twin checks every k-th voxel, and its time is scaled up to the
        // whole field: the exact field of a 512^3 box takes minutes on the CPU.
        let every = domain.len().div_ceil(TWIN_VOXELS);
        let sample: Vec<usize> = (0..domain.len()).step_by(every).collect();
        let (cpu_t, twin) = time_cpu(s.cpu_reps.min(3), s.cpu_budget, || {
            sdf_cpu_voxels(&prep, &domain, Sign::Pseudonormal, &sample)
        });
        let cpu_t = cpu_t.scaled(domain.len() as f64 / sample.len() as f64);
        let e = TwinErrors::of(sample.iter().map(|&v| got.values[v]).zip(twin), got.band);
        let over = e.far;
        let mut row = Row::new("sdf", &label, domain.len() as u64);
        row.series = format!("torus knot {tris} triangles");
        set_gpu(&mut row, &t);
        row.cpu = Some(cpu_t);
        row.cpu_threads = rayon::current_num_threads();
        row.error = Some(e.band as f64);
        row.error_kind = "largest band error, mesh units".into();
        row.max_over = Some(over as f64);
        row.cpu_error = Some(e.signs as f64 / sample.len() as f64);
        let checked = if every > 1 {
            format!("; the twin on one voxel in {every}, its time scaled to the whole box")
        } else {
            String::new()
        };
        row.note = format!(
            "{} x {} x {} voxels; band {:.4} exact, far field within {:.4} (largest {over:.4}); share of signs unlike the twin's in the CPU error column{checked}",
            domain.dims[0], domain.dims[1], domain.dims[2], got.band, got.far_bound
        );
        rows.push(row);
        pb.inc(1);
    }
    Ok(rows)
}
