//! What `gpgpu render` and its sweep draw: a frame of a `gpgpu cloth` output folder (the mesh
//! file read back with the `mesh` loader, or the sample of its `cloth.usda`; the colliders from
//! its `scene.toml` at the frame's time) or every object of a mesh file over a floor; and the
//! shadow options they share.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use cloth::model::GpuCollider;
use cloth::picture;
use glam::Vec3;
use gpgpu_core::Gpu;
use raster::{Drawable, LightShape, Material, Scene, ShadowOptions, Technique, View};

use crate::cli::error::CliResult;
use gpgpu::sizes::Shape;

/// A shadow technique, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TechniqueArg {
    /// No shadows.
    None,
    /// One shadow-map tap.
    Hard,
    /// A fixed filter kernel.
    Pcf,
    /// Percentage-closer soft shadows.
    Pcss,
    /// The mean of grid x grid point-light shadow maps over the light.
    Reference,
}

impl From<TechniqueArg> for Technique {
    fn from(t: TechniqueArg) -> Technique {
        match t {
            TechniqueArg::None => Technique::None,
            TechniqueArg::Hard => Technique::Hard,
            TechniqueArg::Pcf => Technique::Pcf,
            TechniqueArg::Pcss => Technique::Pcss,
            TechniqueArg::Reference => Technique::Reference,
        }
    }
}

/// The light's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShapeArg {
    Square,
    Disc,
}

/// What to draw and the light, shared by the picture and the sweep.
#[derive(Args)]
pub struct SourceArgs {
    /// A `gpgpu cloth` output folder (with --frame) or a mesh file (.obj, .gltf, .glb, .ply, .stl).
    #[arg(value_name = "SCENE_OUT_DIR|MESH", required = true)]
    pub input: Option<PathBuf>,
    /// The frame of a cloth output folder to draw (its `frame_NNNNN` mesh, or that time sample
    /// of its `cloth.usda`); the last one written by default.
    #[arg(long)]
    pub frame: Option<u64>,
    /// The area light's size (side of a square, diameter of a disc), world units; a tenth of its
    /// distance by default (the light sits four scene radii away).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub light_size: Option<f32>,
    /// The light's shape.
    #[arg(long, value_enum, default_value = "square")]
    pub light_shape: ShapeArg,
    /// Image size: WIDTHxHEIGHT, the image's NumPy shape HEIGHT,WIDTH, or x=WIDTH,y=HEIGHT.
    #[arg(long, value_name = "WxH", default_value = "960x720", value_parser = parse_size)]
    pub size: (u32, u32),
}

/// The largest image side.
pub const MAX_SIDE: usize = 8192;

/// `--size`, by the one parser of sizes.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let shape = Shape::new(["WIDTH", "HEIGHT"], "960x720")
        .at_most(MAX_SIDE)
        .axes();
    let [w, h] = shape.parse(s)?.map(|v| v as u32);
    Ok((w, h))
}

/// A scene ready to draw, with its box (framing and the light) and a line saying what it is.
pub struct Loaded {
    pub scene: Scene,
    pub lo: Vec3,
    pub hi: Vec3,
    pub what: String,
}

fn frame_files(dir: &Path) -> CliResult<Vec<(u64, PathBuf)>> {
    let mut v = Vec::new();
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: cannot list: {e}", dir.display()))?;
    for e in rd {
        let p = e.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let num = name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".obj").or_else(|| r.strip_suffix(".ply")))
            .filter(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(n) = num {
            v.push((n, p));
        }
    }
    v.sort();
    Ok(v)
}

fn load_meshes(path: &Path) -> CliResult<Vec<mesh::Mesh>> {
    let loaded = mesh::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let meshes: Vec<mesh::Mesh> = loaded
        .meshes
        .into_iter()
        .filter(|m| !m.triangles.is_empty())
        .collect();
    if meshes.is_empty() {
        return Err(format!("{}: no triangles to draw", path.display()).into());
    }
    Ok(meshes)
}

/// Loads `a.input` as a scene on `gpu`.
pub fn load(gpu: &Gpu, a: &SourceArgs) -> CliResult<Loaded> {
    let input = a
        .input
        .as_deref()
        .ok_or("SCENE_OUT_DIR or MESH is required")?;
    if input.is_dir() {
        return load_cloth_dir(gpu, input, a.frame);
    }
    if a.frame.is_some() {
        return Err(format!(
            "--frame picks a frame of a cloth output folder, and {} is a file",
            input.display()
        )
        .into());
    }
    if !input.exists() {
        return Err(format!("{}: no such file or folder", input.display()).into());
    }
    let meshes = load_meshes(input)?;
    let mut draws = Vec::new();
    for m in &meshes {
        draws.push(
            Drawable::from_mesh(gpu, m, Material::plain(picture::COLLIDER))
                .map_err(|e| format!("{}: object {:?}: {e}", input.display(), m.name))?,
        );
    }
    let mut scene = Scene {
        draws,
        receiver_plane: None,
    };
    let (lo, hi) = scene.bounds();
    let half = (hi - lo).length() * 1.5;
    let c = (lo + hi) * 0.5;
    let cell = 10f32.powf((half / 8.0).log10().floor());
    scene.draws.push(Drawable::ground(
        gpu,
        lo.y,
        [c.x, c.z],
        half,
        cell,
        picture::FLOOR,
    )?);
    scene.receiver_plane = Some((Vec3::new(c.x, lo.y, c.z), Vec3::Y));
    Ok(Loaded {
        scene,
        lo,
        hi,
        what: format!(
            "{} ({} objects, {} triangles) over a floor",
            input.display(),
            meshes.len(),
            meshes.iter().map(|m| m.triangles.len()).sum::<usize>()
        ),
    })
}

/// A cloth's colliders at a time, local to its origin.
type CollidersAt = Box<dyn Fn(f64) -> Vec<GpuCollider>>;

fn load_cloth_dir(gpu: &Gpu, dir: &Path, frame: Option<u64>) -> CliResult<Loaded> {
    let toml = dir.join("scene.toml");
    if !toml.is_file() {
        return Err(format!(
            "{}: not a `gpgpu cloth` output folder (no scene.toml)",
            dir.display()
        )
        .into());
    }
    let text = std::fs::read_to_string(&toml).map_err(|e| format!("{}: {e}", toml.display()))?;
    // A grid cloth's folder or a mesh cloth's: the origin, the colliders at a time and their
    // fields (baked on this GPU where they are not cached).
    let (dt, o, colliders_at, volumes): (f64, [f64; 3], CollidersAt, Vec<_>) =
        if cloth::mesh::MeshScene::is_mesh_scene(&text) {
            let scene = cloth::mesh::MeshScene::from_file(&toml)?;
            let cl = cloth::mesh::MeshCloth::build(&scene)?;
            let h = cl.substep_len();
            // A mesh cloth has no mesh colliders (its scene refuses them).
            let volumes = Vec::new();
            (
                scene.solver.dt,
                cl.origin,
                Box::new(move |t| cl.colliders_at(t, h)),
                volumes,
            )
        } else {
            let scene = cloth::Scene::from_file(&toml)?;
            let _fields = cloth::volume::prepare(&scene, Some(gpu))?;
            let cl = cloth::Cloth::build(&scene)?;
            let h = cl.substep_len();
            let volumes = cl.collider_volumes();
            (
                scene.solver.dt,
                cl.origin,
                Box::new(move |t| cl.colliders_at(t, h)),
                volumes,
            )
        };
    let ClothFrame {
        n,
        path,
        positions,
        triangles,
    } = cloth_frame(dir, frame)?;
    let t = n as f64 * dt;
    let positions: Vec<[f32; 3]> = (positions.iter())
        .map(|p| [0, 1, 2].map(|i| (p[i] - o[i]) as f32))
        .collect();
    let cloth_draw = Drawable::from_cpu(
        gpu,
        &positions,
        &triangles,
        Material {
            front: picture::CLOTH_FRONT,
            back: picture::CLOTH_BACK,
            checker: 0.0,
        },
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let colliders = colliders_at(t);
    // The cloth as written and the colliders at its time.
    let (mut lo, mut hi) = cloth_draw.bounds;
    let (clo, chi) = collider_bounds(&colliders, &volumes);
    lo = lo.min(clo);
    hi = hi.max(chi);
    let s = picture::scene(gpu, cloth_draw, &colliders, &volumes, (lo, hi))?;
    Ok(Loaded {
        scene: s,
        lo,
        hi,
        what: format!("{} (frame {n}, t = {t:.3} s)", path.display()),
    })
}

/// A frame of a cloth output folder.
struct ClothFrame {
    /// The frame's number.
    n: u64,
    /// The file it is read from.
    path: PathBuf,
    /// World positions.
    positions: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

/// An output folder's frame `frame` (the last one by default): the `frame_NNNNN` mesh file,
/// else the time sample of `cloth.usda`.
fn cloth_frame(dir: &Path, frame: Option<u64>) -> CliResult<ClothFrame> {
    let usd_path = dir.join(cloth::usd::FILE_NAME);
    let mut frames: Vec<(u64, Option<PathBuf>)> = (frame_files(dir)?.into_iter())
        .map(|(n, p)| (n, Some(p)))
        .collect();
    let usd = if usd_path.is_file() {
        let u = cloth::UsdCloth::open(&usd_path)?;
        for &t in &u.times {
            // Time codes are frame numbers.
            if t >= 0.0 && t.fract() == 0.0 && !frames.iter().any(|(n, _)| *n as f64 == t) {
                frames.push((t as u64, None));
            }
        }
        frames.sort();
        Some(u)
    } else {
        None
    };
    let (n, path) = match frame {
        Some(f) => frames
            .iter()
            .find(|(n, _)| *n == f)
            .cloned()
            .ok_or_else(|| {
                let have: Vec<String> = frames.iter().map(|(n, _)| n.to_string()).collect();
                format!(
                    "{}: no mesh of frame {f} (frames written: {})",
                    dir.display(),
                    if have.is_empty() {
                        "none".into()
                    } else {
                        have.join(", ")
                    }
                )
            })?,
        None => frames.last().cloned().ok_or_else(|| {
            format!(
                "{}: no frame_NNNNN mesh and no {} in it",
                dir.display(),
                cloth::usd::FILE_NAME
            )
        })?,
    };
    if let Some(path) = path {
        let meshes = load_meshes(&path)?;
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for m in &meshes {
            let base = positions.len() as u32;
            positions.extend(m.positions.iter().map(|p| p.map(f64::from)));
            triangles.extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
        }
        return Ok(ClothFrame {
            n,
            path,
            positions,
            triangles,
        });
    }
    // Frames without a file are the USD file's samples.
    let u = usd.ok_or_else(|| format!("{}: no file of frame {n}", dir.display()))?;
    let m = u.mesh_at(n as f64)?;
    Ok(ClothFrame {
        n,
        path: usd_path,
        positions: m.positions,
        triangles: m.triangles,
    })
}

/// The box of the colliders other than planes (empty where there are none).
fn collider_bounds(
    colliders: &[cloth::model::GpuCollider],
    volumes: &[Option<std::sync::Arc<cloth::volume::Volume>>],
) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for (k, c) in colliders.iter().enumerate() {
        let v = volumes.get(k).and_then(|v| v.as_deref());
        if let Some((a, b)) = picture::collider_box(c, v) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    (lo, hi)
}

/// The shadow knobs on the command line.
#[derive(Args, Clone)]
pub struct ShadowArgs {
    /// PCSS blocker-search taps.
    #[arg(long, default_value_t = 16)]
    pub blocker_samples: u32,
    /// PCSS and PCF filter taps.
    #[arg(long, default_value_t = 32)]
    pub filter_samples: u32,
    /// PCF's kernel radius, shadow-map texels.
    #[arg(long, default_value_t = 1.5)]
    pub pcf_radius: f32,
    /// Shadow-map side, texels.
    #[arg(long, default_value_t = 2048)]
    pub map_size: u32,
    /// The reference's grid x grid point-light maps (1 to 32).
    #[arg(long, default_value_t = 16)]
    pub reference_grid: u32,
}

impl ShadowArgs {
    /// Options for `technique` from these knobs.
    pub fn options(&self, technique: Technique) -> ShadowOptions {
        ShadowOptions {
            technique,
            blocker_samples: self.blocker_samples,
            filter_samples: self.filter_samples,
            pcf_radius: self.pcf_radius,
            map_size: self.map_size,
            reference_grid: self.reference_grid,
            ..ShadowOptions::default()
        }
    }
}

/// The view of a loaded scene: the camera framing its box, the light above, in front and to
/// the left.
pub fn view(l: &Loaded, a: &SourceArgs, shadows: ShadowOptions) -> CliResult<View> {
    if let Some(s) = a.light_size.filter(|s| !(s.is_finite() && *s >= 0.0)) {
        return Err(format!("--light-size {s} is not a size (0 or more)").into());
    }
    let mut v = picture::view(l.lo, l.hi, a.size.0, a.size.1, shadows, a.light_size);
    v.light.shape = match a.light_shape {
        ShapeArg::Square => LightShape::Square,
        ShapeArg::Disc => LightShape::Disc,
    };
    Ok(v)
}
