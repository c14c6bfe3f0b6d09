//! Where a mesh collider's field comes from: a mesh file or a built-in mesh, baked (on the GPU
//! by [`prepare`], else by the CPU twin) and cached by content, or a field file read as it is.
//!
//! A baked field is keyed by a BLAKE3 hash of everything it depends on: the mesh file's bytes
//! (or the built-in's name), the scale, the resolution, the sign and the padding. Within a
//! process a key is baked once while any cloth holds its field; across processes the field is
//! kept as an R32F KTX2 file in the cache folder: `$GPGPU_CACHE_DIR` (`off` for none), else
//! `$XDG_CACHE_HOME/gpgpu`, else `~/.cache/gpgpu`, under `sdf/`. The cache only saves time: a
//! file that cannot be written or read is baked again.
//!
//! The box fits the scaled mesh with `resolution` voxels along its longest side, padded so that
//! every point within the contact distance (the scene's thickness plus the collider's margin)
//! of the surface has voxel centres on all sides.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};

use distmap::sdf::{Domain, Prepared, Sdf, SdfBaker, SdfOptions, Sign, sdf_cpu};
use mesh::Mesh;

use super::Volume;
use crate::scene::{ColliderSpec, Scene, SdfSign, ShapeKind};

/// A mesh collider's `mesh` names a built-in mesh with this prefix.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// The built-in meshes a collider can name as `builtin:NAME`, with what they are.
pub const BUILTIN_MESHES: &[(&str, &str)] = &[
    (
        "torus_knot",
        "a (2, 3) torus knot tube, 1.2 m across and 0.16 m thick, 98,304 triangles",
    ),
    (
        "displaced_sphere",
        "a sphere of radius 0.5 m with bumps of 0.06 m, 81,920 triangles",
    ),
    ("sphere", "a sphere of radius 0.5 m, 1,280 triangles"),
];

/// The voxels along the longest side when a collider gives none.
pub const DEFAULT_RESOLUTION: u32 = 64;

fn builtin_mesh(name: &str) -> Option<Mesh> {
    Some(match name {
        "torus_knot" => mesh::shapes::torus_knot(2, 3, 0.6, 0.08, 1024, 48),
        "displaced_sphere" => mesh::shapes::displaced_sphere(0.5, 0.06, 9.0, 6),
        "sphere" => mesh::shapes::icosphere(0.5, 3),
        _ => return None,
    })
}

type Key = [u8; 32];

/// Fields baked in this process, by key, while a cloth holds them.
static BAKED: Mutex<Option<HashMap<Key, Weak<Volume>>>> = Mutex::new(None);

/// Bakes (on `gpu`) the field of every mesh collider of `scene` that is not cached yet, so that
/// building the cloth finds them; the fields stay cached while the returned handles live.
pub fn prepare(scene: &Scene, gpu: Option<&gpgpu_core::Gpu>) -> crate::Result<Vec<Arc<Volume>>> {
    scene
        .colliders
        .iter()
        .enumerate()
        .filter(|(_, c)| c.shape == ShapeKind::Mesh)
        .map(|(i, c)| resolve(c, i, reach(scene, c), gpu))
        .collect()
}

/// The contact distance of collider `c` in `scene`: what the padding must cover.
pub(crate) fn reach(scene: &Scene, c: &ColliderSpec) -> f32 {
    scene.collision.thickness + c.margin.unwrap_or(0.0)
}

/// The field of mesh collider `c` (collider `index` of its scene, for messages): from the cache,
/// else baked on `gpu` or the CPU twin, else read from its `sdf` file.
pub fn resolve(
    c: &ColliderSpec,
    index: usize,
    reach: f32,
    gpu: Option<&gpgpu_core::Gpu>,
) -> crate::Result<Arc<Volume>> {
    let fail = |file: &str, message: String| crate::Error::Collider {
        index,
        file: file.to_string(),
        message,
    };
    let scale = c.scale.unwrap_or(1.0);
    if let Some(file) = &c.sdf {
        let bytes = std::fs::read(file).map_err(|e| fail(file, format!("cannot read it: {e}")))?;
        let field = match &c.bounds {
            Some(b) => Sdf::from_npy(&bytes, [b[0], b[1], b[2]], [b[3], b[4], b[5]]),
            None if file.to_ascii_lowercase().ends_with(".ktx2") => Sdf::from_ktx2(&bytes),
            None => Err("a field is read from .ktx2, or .npy with `bounds`".to_string()),
        }
        .map_err(|m| fail(file, m))?;
        let v =
            volume_of(field, scale, None, format!("field {file}")).map_err(|m| fail(file, m))?;
        return Ok(Arc::new(v));
    }
    let name = c.mesh.as_deref().unwrap_or_default();
    let resolution = c.resolution.unwrap_or(DEFAULT_RESOLUTION);
    let sign = c.sign.unwrap_or_default();
    // What the field is made from: a built-in's name, or a file's bytes. The mesh itself is
    // made or parsed only where the field is not held in memory.
    let (source, builtin) = match name.strip_prefix(BUILTIN_PREFIX) {
        Some(b) => {
            if !BUILTIN_MESHES.iter().any(|(n, _)| *n == b) {
                let known: Vec<_> = BUILTIN_MESHES.iter().map(|(n, _)| *n).collect();
                return Err(fail(
                    name,
                    format!(
                        "no built-in mesh `{b}`; built-in meshes: {}",
                        known.join(", ")
                    ),
                ));
            }
            (name.as_bytes().to_vec(), Some(b))
        }
        None => (
            std::fs::read(name).map_err(|e| fail(name, format!("cannot read it: {e}")))?,
            None,
        ),
    };
    let mesh_of = || -> Result<Mesh, String> {
        if let Some(b) = builtin {
            return builtin_mesh(b).ok_or_else(|| format!("no built-in mesh `{b}`"));
        }
        let path = Path::new(name);
        let format = mesh::load::Format::from_path(path).map_err(|e| e.to_string())?;
        let loaded = mesh::load_bytes(&source, format, path).map_err(|e| e.to_string())?;
        Ok(loaded.merged(name))
    };
    let mut h = blake3::Hasher::new();
    h.update(concat!("gpgpu cloth volume 1 ", env!("CARGO_PKG_VERSION"), "\0").as_bytes());
    h.update(&(source.len() as u64).to_le_bytes());
    h.update(&source);
    h.update(&scale.to_le_bytes());
    h.update(&resolution.to_le_bytes());
    h.update(&[sign as u8]);
    h.update(&reach.to_le_bytes());
    let key: Key = *h.finalize().as_bytes();

    let mut baked = BAKED.lock().unwrap_or_else(|e| e.into_inner());
    let map = baked.get_or_insert_with(HashMap::new);
    if let Some(v) = map.get(&key).and_then(Weak::upgrade) {
        return Ok(v);
    }
    let mesh = mesh_of().map_err(|m| fail(name, m))?;
    let repair = mesh::repair(&mesh, &mesh::RepairOptions::default())
        .map_err(|e| fail(name, e.to_string()))?;
    let scaled = repair
        .mesh
        .transformed(glam::Mat4::from_scale(glam::Vec3::splat(scale)));
    let label = format!("mesh {name}: {}", repair.summary());
    let disk = cache_file(&key);
    let field = match disk.as_deref().and_then(read_cached) {
        Some(f) => f,
        None => {
            let f = bake(&scaled, resolution, sign, reach, gpu).map_err(|m| fail(name, m))?;
            if let Some(p) = &disk {
                write_cached(p, &f);
            }
            f
        }
    };
    // The field is in metres already: the mesh was scaled before baking.
    let v = Arc::new(volume_of(field, 1.0, Some(scaled), label).map_err(|m| fail(name, m))?);
    map.retain(|_, w| w.strong_count() > 0);
    map.insert(key, Arc::downgrade(&v));
    Ok(v)
}

fn bake(
    m: &Mesh,
    resolution: u32,
    sign: SdfSign,
    reach: f32,
    gpu: Option<&gpgpu_core::Gpu>,
) -> Result<Sdf, String> {
    let sign = match sign {
        SdfSign::Winding => Sign::Winding,
        SdfSign::Pseudonormal => Sign::Pseudonormal,
    };
    let prep = Prepared::new(m, sign).map_err(|e| e.to_string())?;
    let (lo, hi) = m.bounds().ok_or("the mesh has no vertices")?;
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0f32, f32::max);
    if extent.is_nan() || extent <= 0.0 {
        return Err("the mesh has no extent: all its vertices are one point".into());
    }
    // The voxel that gives the longest side `resolution` voxels, then padding for the reach.
    let voxel = extent / resolution as f32;
    let padding = ((reach / voxel).ceil() as usize + 2).max(3);
    let domain = Domain::with_voxel(m, voxel, padding).map_err(|e| e.to_string())?;
    let opts = SdfOptions {
        sign,
        ..SdfOptions::default()
    };
    match gpu {
        Some(g) => SdfBaker::new(g)
            .and_then(|b| b.bake(&prep, &domain, &opts))
            .map_err(|e| format!("baking its field on the GPU: {e}")),
        None => Ok(sdf_cpu(&prep, &domain, sign)),
    }
}

/// A field scaled by `scale` (box and values), checked for the solver.
fn volume_of(f: Sdf, scale: f32, mesh: Option<Mesh>, label: String) -> Result<Volume, String> {
    let d = f.domain;
    if d.dims.iter().any(|&n| n < 2) {
        return Err(format!(
            "a field of {} x {} x {} voxels: trilinear sampling needs at least 2 along each axis",
            d.dims[0], d.dims[1], d.dims[2]
        ));
    }
    if d.dims.iter().any(|&n| n > u32::MAX as usize) || f.values.len() > (u32::MAX / 2) as usize {
        return Err("the field has too many voxels for the solver's u32 indices".into());
    }
    let v = d.voxel();
    Ok(Volume {
        lo: d.lo.map(|x| x * scale),
        voxel: [v.x * scale, v.y * scale, v.z * scale],
        dims: d.dims.map(|n| n as u32),
        values: if scale == 1.0 {
            f.values
        } else {
            f.values.into_iter().map(|x| x * scale).collect()
        },
        band: f.band * scale,
        far_bound: f.far_bound * scale,
        mesh,
        label,
    })
}

/// The cache file of `key`, or `None` when there is no cache folder.
fn cache_file(key: &Key) -> Option<PathBuf> {
    let dir = match std::env::var_os("GPGPU_CACHE_DIR") {
        Some(d) if d == "off" || d.is_empty() => return None,
        Some(d) => PathBuf::from(d),
        None => match std::env::var_os("XDG_CACHE_HOME") {
            Some(d) if !d.is_empty() => PathBuf::from(d).join("gpgpu"),
            _ => PathBuf::from(std::env::var_os("HOME")?).join(".cache/gpgpu"),
        },
    };
    let hex: String = key.iter().map(|b| format!("{b:02x}")).collect();
    Some(dir.join("sdf").join(format!("{hex}.ktx2")))
}

fn read_cached(p: &Path) -> Option<Sdf> {
    Sdf::from_ktx2(&std::fs::read(p).ok()?).ok()
}

fn write_cached(p: &Path, f: &Sdf) {
    let Ok((bytes, _)) = f.ktx2_bytes(distmap::MapFormat::R32F) else {
        return;
    };
    if let Some(dir) = p.parent()
        && std::fs::create_dir_all(dir).is_ok()
    {
        // Another process may write the same key at once: both write the same bytes.
        let _ = gpgpu_core::fsutil::write_atomic(p, &bytes, gpgpu_core::fsutil::Overwrite::Replace);
    }
}
