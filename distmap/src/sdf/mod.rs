//! Signed distance fields of triangle meshes: every voxel of a box gets the distance from its
//! centre to the mesh, negative inside, on the GPU ([`SdfBaker`]) or on the CPU twin
//! ([`sdf_cpu`], exact everywhere: the specification).
//!
//! # How the GPU bakes
//!
//! 1. **Band** (exact): each triangle visits the voxels of its bounding box grown by the band
//!    radius `R` (rows of voxels, load-balanced over all triangles by a scan of their row counts)
//!    and keeps, per voxel, the smallest distance with an atomic minimum, then, in a second visit,
//!    the lowest-numbered triangle at that distance. Every voxel within `R` of the mesh gets its
//!    exact distance (to the twin's f32 rounding) and its nearest triangle.
//! 2. **Far field** (bounded): the exact EDT of the band (kernels::edt, with the voxel's
//!    spacings, its envelopes built without the brute-force first try, which costs a probe per
//!    voxel of distance from a shell of seeds) gives every other voxel its nearest band voxel, whose triangle it measures
//!    itself against. That distance is never below the exact one and at most one voxel diagonal
//!    `2h` above it (`|p - b| <= d* - R + 2h` for the nearest band voxel `b`, and `b` is within
//!    `R` of its triangle), the bound [`Sdf::far_bound`] reports.
//! 3. **Sign** (pseudonormals, Bærentzen and Aanæs): a band voxel is inside where the vector
//!    from its closest point to it points against the angle-weighted pseudonormal of the feature
//!    that point lies on (the face, an edge: the sum of its two faces' normals, a corner: the sum
//!    of its faces' normals weighted by their angles there). A far voxel takes its nearest band
//!    voxel's sign: with `R` above a voxel diagonal that band voxel is on the same side of the
//!    surface. The sign needs a closed, consistently wound mesh; a mesh wound inward is turned.
//!    Or (winding numbers, [`winding`]): the field is baked unsigned, and a last pass negates
//!    every voxel where the mesh's generalised winding number is above 1/2, for any mesh. A
//!    mesh whose signed volume is negative is turned first.
//!
//! # Conventions
//!
//! The box is `lo..hi` with `nx x ny x nz` voxels; voxel `(i, j, k)`'s centre is at
//! `lo + (i + 0.5) (hi - lo) / n` per axis. Values are f32 in mesh units, `[z][y][x]`.

mod cpu;
mod geom;
mod gpu;
pub mod winding;

use glam::Vec3;
use mesh::Mesh;

pub use cpu::{Bvh, sdf_cpu, sdf_cpu_voxels};
pub use geom::{Feature, closest_point, distance};
pub use gpu::{SdfBaker, SdfPlan, for_each_spec};

use crate::{Error, Result};

/// The voxel box of a field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// The box's lower corner.
    pub lo: [f32; 3],
    /// Its upper corner.
    pub hi: [f32; 3],
    /// Voxels along x, y and z.
    pub dims: [usize; 3],
}

/// The most voxels a field may have (indices and the EDT's feature codes are u32).
pub const MAX_VOXELS: usize = 1 << 30;

impl Domain {
    /// A box of cubic voxels around `mesh`: the longest side of the mesh's bounds gets
    /// `resolution - 2 padding` voxels, every side `padding` more at each end.
    pub fn fit(mesh: &Mesh, resolution: usize, padding: usize) -> Result<Domain> {
        if resolution <= 2 * padding {
            return Err(Error::invalid(format!(
                "a resolution of {resolution} voxels leaves none for the mesh inside a padding of {padding} at each end: it must be more than {}",
                2 * padding
            )));
        }
        let (lo, hi) = bounds(mesh)?;
        let extent = (hi - lo).max_element();
        let voxel = if extent > 0.0 {
            extent / (resolution - 2 * padding) as f32
        } else {
            1.0
        };
        Domain::around(lo, hi, voxel, padding)
    }

    /// A box of cubic voxels of side `voxel` around `mesh`, `padding` voxels beyond its bounds.
    pub fn with_voxel(mesh: &Mesh, voxel: f32, padding: usize) -> Result<Domain> {
        if !(voxel.is_finite() && voxel > 0.0) {
            return Err(Error::invalid(format!(
                "the voxel size must be a positive number, not {voxel}"
            )));
        }
        let (lo, hi) = bounds(mesh)?;
        Domain::around(lo, hi, voxel, padding)
    }

    fn around(lo: Vec3, hi: Vec3, voxel: f32, padding: usize) -> Result<Domain> {
        let mut dims = [0usize; 3];
        let (mut a, mut b) = ([0f32; 3], [0f32; 3]);
        for k in 0..3 {
            let inner = ((hi[k] - lo[k]) / voxel).ceil().max(1.0) as f64;
            let n = inner + 2.0 * padding as f64;
            if n > MAX_VOXELS as f64 {
                return Err(Error::invalid(format!(
                    "{n} voxels along one axis: choose a coarser voxel or resolution"
                )));
            }
            dims[k] = n as usize;
            let c = 0.5 * (lo[k] + hi[k]);
            a[k] = c - 0.5 * n as f32 * voxel;
            b[k] = c + 0.5 * n as f32 * voxel;
        }
        Domain::new(a, b, dims)
    }

    /// A box given exactly (`--bounds`), its voxels possibly not cubic.
    pub fn new(lo: [f32; 3], hi: [f32; 3], dims: [usize; 3]) -> Result<Domain> {
        for k in 0..3 {
            if !(lo[k].is_finite() && hi[k].is_finite() && lo[k] < hi[k]) {
                return Err(Error::invalid(format!(
                    "the box's {} range {}..{} is empty or not finite",
                    ["x", "y", "z"][k],
                    lo[k],
                    hi[k]
                )));
            }
            if dims[k] == 0 {
                return Err(Error::invalid(
                    "a box needs at least one voxel along each axis",
                ));
            }
        }
        let n = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        if n.is_none_or(|n| n > MAX_VOXELS) {
            return Err(Error::invalid(format!(
                "{} x {} x {} voxels: at most {MAX_VOXELS}",
                dims[0], dims[1], dims[2]
            )));
        }
        Ok(Domain { lo, hi, dims })
    }

    /// Voxels in all.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Never: a domain has at least one voxel.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The voxel's side along each axis.
    pub fn voxel(&self) -> Vec3 {
        (Vec3::from(self.hi) - Vec3::from(self.lo))
            / Vec3::new(
                self.dims[0] as f32,
                self.dims[1] as f32,
                self.dims[2] as f32,
            )
    }

    /// The centre of voxel `(i, j, k)`, as the GPU computes it.
    pub fn centre(&self, i: usize, j: usize, k: usize) -> Vec3 {
        let v = self.voxel();
        Vec3::from(self.lo) + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * v
    }

    /// The NumPy shape of the field: `[z, y, x]`.
    pub fn shape(&self) -> [usize; 3] {
        [self.dims[2], self.dims[1], self.dims[0]]
    }
}

fn bounds(mesh: &Mesh) -> Result<(Vec3, Vec3)> {
    let (lo, hi) = mesh
        .bounds()
        .ok_or_else(|| Error::invalid(format!("mesh {:?} has no vertices", mesh.name)))?;
    Ok((Vec3::from(lo), Vec3::from(hi)))
}

/// How the sign is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// By angle-weighted pseudonormals: for closed, consistently wound meshes.
    Pseudonormal,
    /// By the generalised winding number ([`winding`]): inside where it is above 1/2; for any
    /// mesh, open, with holes or self-intersecting.
    Winding,
    /// Unsigned distances.
    None,
}

/// What to bake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdfOptions {
    /// Band of exact distances, in voxels of the largest side; at least a voxel diagonal.
    pub band: f32,
    /// The sign.
    pub sign: Sign,
}

impl Default for SdfOptions {
    fn default() -> Self {
        SdfOptions {
            band: 3.0,
            sign: Sign::Pseudonormal,
        }
    }
}

/// A baked field.
#[derive(Debug, Clone)]
pub struct Sdf {
    /// The box.
    pub domain: Domain,
    /// Distances, `[z][y][x]`, negative inside.
    pub values: Vec<f32>,
    /// Where the distances are exact: within this distance of the mesh (mesh units).
    pub band: f32,
    /// Beyond the band a distance is at most this much above the exact one (0 from the twin).
    pub far_bound: f32,
}

/// The key of the KTX2 entry that records a field's box, band and far-field bound.
pub const KTX2_KEY: &str = "gpgpu.sdf";

impl Sdf {
    /// The field as a KTX2 3D texture (`nx x ny x nz` texels of `format`, R16F or R32F, mesh
    /// units) with a [`KTX2_KEY`] entry `lo=x,y,z;hi=x,y,z;band=R;far_bound=F`, and the largest
    /// difference between a stored value and the field's (0 for R32F). A value past the format's
    /// range is an error naming the voxel.
    pub fn ktx2_bytes(&self, format: crate::MapFormat) -> Result<(Vec<u8>, f32)> {
        use crate::MapFormat;
        if !matches!(format, MapFormat::R16F | MapFormat::R32F) {
            return Err(Error::invalid(format!(
                "a signed distance field is stored as r16f or r32f, not {}",
                format.name()
            )));
        }
        let mut data = Vec::with_capacity(self.values.len() * format.bytes());
        let mut worst = 0f32;
        for (i, &v) in self.values.iter().enumerate() {
            let at = data.len();
            format.encode_level(v, &mut data);
            let back = format.decode(&data[at..]);
            if !back.is_finite() {
                let [nx, ny, _] = self.domain.dims;
                return Err(Error::invalid(format!(
                    "voxel ({}, {}, {}) holds {v}, past what {} stores (at most 65504 in \
                     magnitude): store it as r32f, or scale the mesh",
                    i % nx,
                    (i / nx) % ny,
                    i / (nx * ny),
                    format.name()
                )));
            }
            worst = worst.max((back - v).abs());
        }
        let d = &self.domain;
        let entry = format!(
            "lo={},{},{};hi={},{},{};band={};far_bound={}",
            d.lo[0], d.lo[1], d.lo[2], d.hi[0], d.hi[1], d.hi[2], self.band, self.far_bound
        );
        let bytes = crate::export::ktx2_volume(format, d.dims, &data, &[(KTX2_KEY, entry)]);
        Ok((bytes, worst))
    }
}

impl Sdf {
    /// Reads a field written by [`Sdf::ktx2_bytes`] (`gpgpu sdf --out F.ktx2`): R16F or R32F
    /// texels with the [`KTX2_KEY`] entry that gives the box. The message of an error names
    /// what is wrong with the file.
    pub fn from_ktx2(bytes: &[u8]) -> std::result::Result<Sdf, String> {
        use crate::MapFormat;
        let reader =
            ktx2::Reader::new(bytes).map_err(|e| format!("not a readable KTX2 file: {e}"))?;
        let h = reader.header();
        let vk = h.format.map(|f| f.value()).unwrap_or(0);
        let format = MapFormat::from_vk_format(vk)
            .filter(|f| matches!(f, MapFormat::R16F | MapFormat::R32F))
            .ok_or_else(|| {
                format!("KTX2 format {vk} is not a field's (R16_SFLOAT or R32_SFLOAT)")
            })?;
        if h.supercompression_scheme.is_some() || h.layer_count > 1 || h.face_count != 1 {
            return Err("a field is one uncompressed 3D texture".into());
        }
        let dims = [
            h.pixel_width as usize,
            h.pixel_height.max(1) as usize,
            h.pixel_depth.max(1) as usize,
        ];
        let (mut lo, mut hi) = (None, None);
        let (mut band, mut far_bound) = (f32::INFINITY, 0.0);
        for (k, v) in reader.key_value_data() {
            if k != KTX2_KEY {
                continue;
            }
            let v = std::str::from_utf8(v)
                .map_err(|_| format!("{KTX2_KEY} metadata is not text"))?
                .trim_end_matches('\0');
            for item in v.split(';') {
                let (key, val) = item
                    .split_once('=')
                    .ok_or_else(|| format!("bad {KTX2_KEY} metadata entry {item:?}"))?;
                let bad = || format!("bad {key} {val:?} in {KTX2_KEY}");
                let vec3 = || -> std::result::Result<[f32; 3], String> {
                    let v: Vec<f32> = val
                        .split(',')
                        .map(|x| x.parse().map_err(|_| bad()))
                        .collect::<std::result::Result<_, _>>()?;
                    v.try_into().map_err(|_| bad())
                };
                match key {
                    "lo" => lo = Some(vec3()?),
                    "hi" => hi = Some(vec3()?),
                    "band" => band = val.parse().map_err(|_| bad())?,
                    "far_bound" => far_bound = val.parse().map_err(|_| bad())?,
                    _ => {}
                }
            }
        }
        let (Some(lo), Some(hi)) = (lo, hi) else {
            return Err(format!(
                "the KTX2 file has no {KTX2_KEY} entry with the box (lo, hi): not a field from gpgpu sdf"
            ));
        };
        let domain = Domain::new(lo, hi, dims).map_err(|e| e.to_string())?;
        let level = reader
            .levels()
            .next()
            .ok_or("the KTX2 file has no mip level")?;
        let need = domain.len() * format.bytes();
        if level.data.len() != need {
            return Err(format!(
                "the texture holds {} bytes where {} x {} x {} texels need {need}",
                level.data.len(),
                dims[0],
                dims[1],
                dims[2]
            ));
        }
        let values = level
            .data
            .chunks_exact(format.bytes())
            .map(|b| format.decode(b))
            .collect();
        Sdf::checked(domain, values, band, far_bound)
    }

    /// A field from an NPY array (float32 or float64, `[z][y][x]`, as `gpgpu sdf` writes it)
    /// on the box `lo..hi`, which the file does not hold.
    pub fn from_npy(bytes: &[u8], lo: [f32; 3], hi: [f32; 3]) -> std::result::Result<Sdf, String> {
        crate::npy::check_claim(bytes)?;
        let a =
            crate::npy::read_any(bytes).map_err(|e| format!("not a readable NPY array: {e}"))?;
        if a.is_integer() {
            return Err(format!("a field is float32 or float64, not {}", a.dtype()));
        }
        let &[nz, ny, nx] = a.shape() else {
            return Err(format!(
                "a field is a 3D array [z][y][x], not one of shape {:?}",
                a.shape()
            ));
        };
        let domain = Domain::new(lo, hi, [nx, ny, nz]).map_err(|e| e.to_string())?;
        let values = a.to_f64().into_iter().map(|v| v as f32).collect();
        Sdf::checked(domain, values, f32::INFINITY, 0.0)
    }

    fn checked(
        domain: Domain,
        values: Vec<f32>,
        band: f32,
        far_bound: f32,
    ) -> std::result::Result<Sdf, String> {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            let [nx, ny, _] = domain.dims;
            return Err(format!(
                "voxel ({}, {}, {}) holds {}: a field's values must be finite",
                i % nx,
                (i / nx) % ny,
                i / (nx * ny),
                values[i]
            ));
        }
        Ok(Sdf {
            domain,
            values,
            band,
            far_bound,
        })
    }
}

/// How a baked field differs from the exact one (the CPU twin's), voxel by voxel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TwinErrors {
    /// The largest difference of magnitudes where the exact distance is within the band.
    pub band: f32,
    /// Beyond the band, the most the baked magnitude lies above the exact one.
    pub far: f32,
    /// Voxels off the surface whose sign differs from the exact one's.
    pub signs: usize,
}

impl TwinErrors {
    /// The errors of `(baked, exact)` value pairs, the band being `band` mesh units.
    pub fn of(pairs: impl IntoIterator<Item = (f32, f32)>, band: f32) -> TwinErrors {
        let mut e = TwinErrors::default();
        for (g, c) in pairs {
            if c.abs() <= band {
                e.band = e.band.max((g.abs() - c.abs()).abs());
            } else {
                e.far = e.far.max(g.abs() - c.abs());
            }
            e.signs += ((g < 0.0) != (c < 0.0) && c != 0.0) as usize;
        }
        e
    }
}

/// A mesh ready to bake: its triangles' corners and, for the sign, the pseudonormals of each
/// triangle's face, edges and corners.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Three corners a triangle.
    pub corners: Vec<[Vec3; 3]>,
    /// Seven unit normals a triangle, in feature order: face, corners a b c, edges ab bc ca.
    pub normals: Vec<[Vec3; 7]>,
    /// Whether the winding was reversed to make the mesh's volume positive.
    pub turned: bool,
}

impl Prepared {
    /// Prepares a repaired mesh. With `sign`, the mesh must be closed (every edge shared by two
    /// triangles that traverse it in opposite directions).
    pub fn new(mesh: &Mesh, sign: Sign) -> Result<Prepared> {
        mesh.validate().map_err(|e| Error::invalid(e.to_string()))?;
        let mut corners: Vec<[Vec3; 3]> = mesh.triangles.iter().map(|t| mesh.corners(t)).collect();
        let mut tris = mesh.triangles.clone();
        let mut turned = false;
        if sign != Sign::None {
            if sign == Sign::Pseudonormal {
                check_closed(mesh)?;
            }
            let volume: f64 = corners
                .iter()
                .map(|[a, b, c]| a.as_dvec3().dot(b.as_dvec3().cross(c.as_dvec3())))
                .sum();
            if volume < 0.0 {
                turned = true;
                for (t, c) in tris.iter_mut().zip(&mut corners) {
                    t.swap(1, 2);
                    c.swap(1, 2);
                }
            }
        }
        let normals = pseudonormals(mesh.positions.len(), &tris, &corners);
        Ok(Prepared {
            corners,
            normals,
            turned,
        })
    }
}

fn check_closed(mesh: &Mesh) -> Result<()> {
    let mut directed: Vec<(u32, u32)> = mesh
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    directed.sort_unstable();
    let count = |e: (u32, u32)| {
        directed.partition_point(|&x| x <= e) - directed.partition_point(|&x| x < e)
    };
    let (mut open, mut twisted) = (0usize, 0usize);
    for &(a, b) in &directed {
        let (fwd, back) = (count((a, b)), count((b, a)));
        if back == 0 {
            open += 1;
        } else if fwd > 1 || back > 1 {
            twisted += 1;
        }
    }
    if open > 0 || twisted > 0 {
        return Err(Error::invalid(format!(
            "mesh {:?} is not closed and consistently wound ({open} edges without a twin traversed the other way, {twisted} shared by more than two triangles or wound alike): the pseudonormal sign needs a closed mesh; --sign winding signs any mesh, --sign none gives unsigned distances",
            mesh.name
        )));
    }
    Ok(())
}

fn pseudonormals(vertices: usize, tris: &[[u32; 3]], corners: &[[Vec3; 3]]) -> Vec<[Vec3; 7]> {
    let face: Vec<Vec3> = corners
        .iter()
        .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize_or_zero())
        .collect();
    let mut vertex = vec![Vec3::ZERO; vertices];
    let mut edge: std::collections::HashMap<(u32, u32), Vec3> = std::collections::HashMap::new();
    for (t, (tri, c)) in tris.iter().zip(corners).enumerate() {
        for k in 0..3 {
            let (p, q, r) = (c[k], c[(k + 1) % 3], c[(k + 2) % 3]);
            let angle = (q - p)
                .normalize_or_zero()
                .dot((r - p).normalize_or_zero())
                .clamp(-1.0, 1.0)
                .acos();
            vertex[tri[k] as usize] += angle * face[t];
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            *edge.entry((a.min(b), a.max(b))).or_default() += face[t];
        }
    }
    tris.iter()
        .enumerate()
        .map(|(t, tri)| {
            let e = |a: u32, b: u32| edge[&(a.min(b), a.max(b))].normalize_or(face[t]);
            [
                face[t],
                vertex[tri[0] as usize].normalize_or(face[t]),
                vertex[tri[1] as usize].normalize_or(face[t]),
                vertex[tri[2] as usize].normalize_or(face[t]),
                e(tri[0], tri[1]),
                e(tri[1], tri[2]),
                e(tri[2], tri[0]),
            ]
        })
        .collect()
}

/// The band radius in mesh units for `opts` on `domain`, refused where it is not above a voxel
/// diagonal (the far field's sign and bound need that).
pub fn band_radius(domain: &Domain, opts: &SdfOptions) -> Result<f32> {
    let v = domain.voxel();
    let r = opts.band * v.max_element();
    let diag = v.length();
    if !(opts.band.is_finite() && r > diag) {
        return Err(Error::invalid(format!(
            "a band of {} voxels is {r} mesh units, not above the voxel diagonal {diag}: the far field needs a band of at least {:.2} voxels",
            opts.band,
            diag / v.max_element()
        )));
    }
    Ok(r)
}
