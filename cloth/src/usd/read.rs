//! Reading back what [`super::UsdAnimation`] wrote: the time samples of the cloth and its mesh
//! at one of them (for `gpgpu render` of a USD run, and for tests).

use std::path::{Path, PathBuf};

use openusd::sdf::Value;
use openusd::usd::{Stage, TimeCode};

use super::CLOTH_PRIM;
use crate::error::{Error, Result};
use crate::export::Mesh;

/// A cloth run's USD file, opened.
pub struct UsdCloth {
    path: PathBuf,
    stage: Stage,
    /// The time codes of the cloth's `points`, increasing.
    pub times: Vec<f64>,
    pub time_codes_per_second: f64,
    pub frames_per_second: f64,
    pub start_time_code: f64,
    pub end_time_code: f64,
}

impl UsdCloth {
    /// Opens `path` (`.usda`, or `.usdc` converted from one); an error names the file and what is missing.
    pub fn open(path: impl AsRef<Path>) -> Result<UsdCloth> {
        let path = path.as_ref().to_path_buf();
        let bad = |m: String| Error::Usd {
            path: path.clone(),
            message: m,
        };
        let name = path
            .to_str()
            .ok_or_else(|| bad("the path is not UTF-8".into()))?;
        let stage = Stage::open(name).map_err(|e| bad(format!("{e:#}")))?;
        let samples = stage
            .time_samples(points_path(&path)?)
            .map_err(|e| bad(format!("{CLOTH_PRIM}.points: {e:#}")))?
            .ok_or_else(|| bad(format!("{CLOTH_PRIM}.points has no time samples")))?;
        let times: Vec<f64> = samples.iter().map(|(t, _)| *t).collect();
        Ok(UsdCloth {
            time_codes_per_second: stage.time_codes_per_second(),
            frames_per_second: stage.frames_per_second(),
            start_time_code: stage.start_time_code(),
            end_time_code: stage.end_time_code(),
            times,
            stage,
            path,
        })
    }

    /// The cloth at time code `time` in world coordinates: points and normals of that sample
    /// (held from the last sample at or before it), faces as they are then. UVs are per vertex
    /// where every corner of a vertex has the same one, else left empty.
    pub fn mesh_at(&self, time: f64) -> Result<Mesh> {
        let bad = |m: String| Error::Usd {
            path: self.path.clone(),
            message: format!("{CLOTH_PRIM} at time {time}: {m}"),
        };
        let get = |name: &str| -> Result<Value> {
            let a = self.stage.attribute(
                openusd::sdf::path(format!("{CLOTH_PRIM}.{name}"))
                    .map_err(|e| bad(format!("{e:#}")))?,
            );
            // A held value: the sample at or before `time` (the file's arrays change length
            // between samples, so they are never blended).
            let held = match a
                .time_samples()
                .map_err(|e| bad(format!("{name}: {e:#}")))?
            {
                Some(s) => s
                    .iter()
                    .rev()
                    .find(|(t, _)| *t <= time)
                    .or(s.first())
                    .map(|(_, v)| v.clone()),
                None => a
                    .get_at::<Value>(None::<TimeCode>)
                    .map_err(|e| bad(format!("{name}: {e:#}")))?,
            };
            held.ok_or_else(|| bad(format!("no {name}")))
        };
        let vec3f = |name: &str| -> Result<Vec<[f32; 3]>> {
            match get(name)? {
                Value::Vec3fVec(v) => Ok(v.into_iter().map(Into::into).collect()),
                v => Err(bad(format!("{name} is not a float3 array: {v:?}"))),
            }
        };
        let ints = |name: &str| -> Result<Vec<i32>> {
            match get(name)? {
                Value::IntVec(v) => Ok(v),
                v => Err(bad(format!("{name} is not an int array: {v:?}"))),
            }
        };
        let origin = match get("xformOp:translate")? {
            Value::Vec3d(v) => [v.x, v.y, v.z],
            v => return Err(bad(format!("xformOp:translate is not a double3: {v:?}"))),
        };
        let points = vec3f("points")?;
        let normals = vec3f("normals")?;
        let counts = ints("faceVertexCounts")?;
        let indices = ints("faceVertexIndices")?;
        if let Some(c) = counts.iter().find(|&&c| c != 3) {
            return Err(bad(format!("a face of {c} vertices (expected triangles)")));
        }
        if indices.len() != counts.len() * 3 {
            return Err(bad(format!(
                "{} face vertex indices for {} triangles",
                indices.len(),
                counts.len()
            )));
        }
        let n = points.len();
        if let Some(i) = indices.iter().find(|&&i| i < 0 || i as usize >= n) {
            return Err(bad(format!("face vertex index {i} past the {n} points")));
        }
        let triangles: Vec<[u32; 3]> = indices
            .chunks_exact(3)
            .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
            .collect();
        let uvs = match get("primvars:st")? {
            Value::Vec2fVec(st) if st.len() == indices.len() => {
                let mut uv: Vec<Option<[f32; 2]>> = vec![None; n];
                let mut same = true;
                for (&i, s) in indices.iter().zip(&st) {
                    let s: [f32; 2] = (*s).into();
                    let u = &mut uv[i as usize];
                    same &= u.is_none_or(|u| u == s);
                    *u = Some(s);
                }
                if same {
                    uv.into_iter().map(|u| u.unwrap_or([0.0; 2])).collect()
                } else {
                    Vec::new()
                }
            }
            _ => Vec::new(),
        };
        Ok(Mesh {
            positions: points
                .iter()
                .map(|p| [0, 1, 2].map(|k| origin[k] + p[k] as f64))
                .collect(),
            normals,
            uvs,
            triangles,
            lines: Vec::new(),
        })
    }

    /// The number of points of the sample at `time` (an error where there is none).
    pub fn point_count(&self, time: f64) -> Result<usize> {
        Ok(self.mesh_at(time)?.positions.len())
    }
}

fn points_path(file: &Path) -> Result<openusd::sdf::Path> {
    openusd::sdf::path(format!("{CLOTH_PRIM}.points")).map_err(|e| Error::Usd {
        path: file.to_path_buf(),
        message: format!("{e:#}"),
    })
}
