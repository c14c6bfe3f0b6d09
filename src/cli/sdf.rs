//! `gpgpu sdf`: a triangle mesh to a signed distance field on the GPU (or the CPU twin).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use distmap::MapFormat;
use distmap::sdf::{Domain, Prepared, SdfBaker, SdfOptions, Sign, TwinErrors, sdf_cpu};
use gpgpu_core::Gpu;
use mesh::clean::{RepairOptions, Weld};
use ndarray::{ArrayD, IxDyn};

use crate::cli::error::CliResult;
use crate::cli::files;
use crate::cli::npy;

/// How the sign is found.
#[derive(Clone, Copy, ValueEnum)]
enum SignArg {
    /// Angle-weighted pseudonormals of the nearest feature: closed, consistently wound meshes.
    Pseudonormal,
    /// Generalised winding numbers: any mesh, with holes, open or self-intersecting.
    Winding,
    /// Unsigned distances (any mesh, open ones too).
    None,
}

/// How a KTX2 field stores its values.
#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    /// 16-bit floats.
    R16f,
    /// 32-bit floats.
    R32f,
}

/// What the field is written as, from the output's name.
enum OutKind {
    Npy,
    Ktx2(MapFormat),
}

/// Arguments of `gpgpu sdf`.
#[derive(Args)]
pub struct SdfArgs {
    /// The mesh: .obj, .gltf, .glb, .ply or .stl; every object of the file is part of the field.
    mesh: PathBuf,
    /// Voxels along the box's longest side (padding included).
    #[arg(long, conflicts_with = "voxel")]
    resolution: Option<usize>,
    /// The side of a (cubic) voxel, in mesh units.
    #[arg(long)]
    voxel: Option<f32>,
    /// Voxels of empty space around the mesh's bounds at each end.
    #[arg(long, default_value_t = 2)]
    padding: usize,
    /// `x0,y0,z0,x1,y1,z1`: the box exactly (then --resolution counts voxels along its longest
    /// side, and voxels may be slightly anisotropic to fit the box).
    #[arg(long, value_parser = parse_bounds, allow_hyphen_values = true, conflicts_with = "voxel")]
    bounds: Option<([f32; 3], [f32; 3])>,
    /// The band of exact distances, in voxels (of the largest side); more than a voxel diagonal.
    #[arg(long, default_value_t = 3.0)]
    band: f32,
    /// How the sign is found.
    #[arg(long, value_enum, default_value_t = SignArg::Pseudonormal)]
    sign: SignArg,
    /// Weld vertices within this distance (mesh units) before baking; by default a millionth of
    /// the mesh's bounding-box diagonal.
    #[arg(long)]
    weld: Option<f32>,
    /// Bake on the CPU twin (exact everywhere) instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// The field, in mesh units, negative inside: .npy (float32, [z][y][x]) or .ktx2 (a 3D
    /// texture in --format, its box in a `gpgpu.sdf` entry).
    #[arg(long)]
    out: PathBuf,
    /// The KTX2 texels: r32f, or r16f (half the size; the largest rounding error is printed).
    #[arg(long, value_enum)]
    format: Option<FormatArg>,
    /// Also bake on the CPU twin and print the GPU's largest errors in the band and beyond it.
    #[arg(long)]
    report: bool,
    /// Bake N times and print the median GPU time.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: u32,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

fn parse_bounds(s: &str) -> Result<([f32; 3], [f32; 3]), String> {
    let bad =
        || format!("{s:?} is not a box: write x0,y0,z0,x1,y1,z1 with x0 < x1, y0 < y1, z0 < z1");
    let v: Vec<f32> = s
        .split(',')
        .map(|t| t.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    if v.len() != 6 || !v.iter().all(|x| x.is_finite()) || !(0..3).all(|k| v[k] < v[k + 3]) {
        return Err(bad());
    }
    Ok(([v[0], v[1], v[2]], [v[3], v[4], v[5]]))
}

/// Runs `gpgpu sdf`.
pub fn run(a: SdfArgs) -> CliResult {
    let kind = match (a.out.extension().and_then(|e| e.to_str()), a.format) {
        (Some("npy"), None) => OutKind::Npy,
        (Some("npy"), Some(_)) => {
            return Err(format!(
                "{}: an NPY field is float32; --format is for a .ktx2 output",
                a.out.display()
            )
            .into());
        }
        (Some("ktx2"), f) => OutKind::Ktx2(match f {
            Some(FormatArg::R16f) => MapFormat::R16F,
            Some(FormatArg::R32f) | None => MapFormat::R32F,
        }),
        _ => {
            return Err(format!(
                "{}: the field is written as NPY or KTX2: the name must end in .npy or .ktx2",
                a.out.display()
            )
            .into());
        }
    };
    files::check_output(&a.out, a.force)?;
    let loaded = mesh::load(&a.mesh)?;
    // Every object of the file is one surface.
    let whole = loaded.merged(a.mesh.display().to_string());
    let weld = match a.weld {
        Some(t) if t.is_finite() && t >= 0.0 => Weld::Absolute(t),
        Some(t) => {
            return Err(
                format!("--weld {t}: the tolerance must be a distance of 0 or more").into(),
            );
        }
        None => RepairOptions::default().weld,
    };
    let repair = mesh::repair(&whole, &RepairOptions { weld })?;
    let sign = match a.sign {
        SignArg::Pseudonormal => Sign::Pseudonormal,
        SignArg::Winding => Sign::Winding,
        SignArg::None => Sign::None,
    };
    let prep = Prepared::new(&repair.mesh, sign)?;
    let domain = match (a.bounds, a.resolution, a.voxel) {
        (Some((lo, hi)), res, _) => {
            let n = res.unwrap_or(128);
            let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max);
            let dims =
                [0, 1, 2].map(|k| (((hi[k] - lo[k]) / longest * n as f32).round() as usize).max(1));
            Domain::new(lo, hi, dims)?
        }
        (None, _, Some(v)) => Domain::with_voxel(&repair.mesh, v, a.padding)?,
        (None, res, None) => Domain::fit(&repair.mesh, res.unwrap_or(128), a.padding)?,
    };
    let opts = SdfOptions { band: a.band, sign };
    println!(
        "{}: {} object{}, {}{}",
        a.mesh.display(),
        loaded.meshes.len(),
        if loaded.meshes.len() == 1 { "" } else { "s" },
        repair.summary(),
        if prep.turned {
            "; wound inward, turned"
        } else {
            ""
        }
    );
    let [nx, ny, nz] = domain.dims;
    let v = domain.voxel();
    println!(
        "box ({}, {}, {}) to ({}, {}, {}), {nx} x {ny} x {nz} voxels of {} x {} x {}",
        domain.lo[0],
        domain.lo[1],
        domain.lo[2],
        domain.hi[0],
        domain.hi[1],
        domain.hi[2],
        v.x,
        v.y,
        v.z
    );
    let (field, time) = if a.cpu {
        let t = Instant::now();
        let f = sdf_cpu(&prep, &domain, sign);
        (
            f,
            format!("CPU twin {:.3} ms (wall)", t.elapsed().as_secs_f64() * 1e3),
        )
    } else {
        let gpu = Gpu::new()?;
        let baker = SdfBaker::new(&gpu)?;
        let plan = baker.plan(&prep, &domain, &opts)?;
        let mut times = Vec::new();
        // The bake's stages (band, edt, finish, and sign with winding numbers), in the order recorded, and their times.
        let mut stages: Vec<(String, Vec<Duration>)> = Vec::new();
        for _ in 0..a.repeat {
            let mut rec = gpu.recorder();
            plan.record(&mut rec)?;
            let t = rec.run()?;
            times.push(t.total());
            for s in &t.scopes {
                match stages.iter_mut().find(|(n, _)| *n == s.name) {
                    Some((_, d)) => d.push(s.duration),
                    None => stages.push((s.name.clone(), vec![s.duration])),
                }
            }
        }
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let median: Duration = gpgpu_core::stats::median(&times);
        let split: Vec<String> = (stages.iter())
            .map(|(n, d)| format!("{n} {:.3}", ms(gpgpu_core::stats::median(d))))
            .collect();
        let f = plan.read()?;
        (
            f,
            format!(
                "GPU {:.3} ms ({}; median of {} runs, {})",
                ms(median),
                split.join(", "),
                a.repeat,
                gpu.info().name
            ),
        )
    };
    let stored = match kind {
        OutKind::Npy => {
            let arr = ArrayD::from_shape_vec(IxDyn(&domain.shape()), field.values.clone())?;
            npy::write_atomic(&a.out, arr.view(), a.force)?;
            String::new()
        }
        OutKind::Ktx2(format) => {
            let (bytes, worst) = field.ktx2_bytes(format)?;
            files::write_bytes(&a.out, &bytes, a.force)?;
            format!(
                "{} texels{}",
                format.name(),
                if worst > 0.0 {
                    format!(", stored within {worst:e} of the field")
                } else {
                    String::new()
                }
            )
        }
    };
    let time = if stored.is_empty() {
        time
    } else {
        format!("{stored}; {time}")
    };
    if a.cpu {
        println!("exact everywhere -> {}; {time}", a.out.display());
    } else {
        println!(
            "exact within {} of the surface; beyond, at most {} above the exact distance -> {}; {time}",
            field.band,
            field.far_bound,
            a.out.display()
        );
    }
    if a.report && !a.cpu {
        let twin = sdf_cpu(&prep, &domain, sign);
        let e = TwinErrors::of(field.values.iter().copied().zip(twin.values), field.band);
        let (band, far, signs) = (e.band, e.far, e.signs);
        println!(
            "against the CPU twin: largest error {band:e} in the band, {far:e} beyond it (bound {}), {signs} voxels of the other sign",
            field.far_bound
        );
    }
    Ok(())
}
