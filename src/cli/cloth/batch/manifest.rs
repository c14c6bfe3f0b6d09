//! Batch manifests: JSON lines (one job a line) or TOML (`[defaults]`, `[[job]]` tables and
//! `[[sweep]]` tables whose list values expand as a product), read into [`Job`]s, each checked
//! by building its scene before anything runs.
//!
//! A job's keys are `gpgpu cloth`'s options (`scene`, `frames`, `size`, `substeps`,
//! `iterations`, `solver`, `every`, `format`), an optional `name`, and scene keys, dotted
//! (`"constraints.bending" = 0.5`) or nested (`constraints = { bending = 0.5 }`).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use cloth::Scene;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::super::options::{Overrides, parse_size};
use crate::cli::error::CliResult;

/// Most jobs one manifest may expand to.
pub const MAX_JOBS: usize = 1_000_000;

/// One job, resolved: what `job.json` in its folder holds, and what a rerun compares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Unique in the manifest; its folder is [`Job::folder`].
    pub name: String,
    /// A built-in scene's name, or a scene file (relative paths from the manifest's folder).
    pub scene: String,
    pub frames: u64,
    pub size: Option<String>,
    pub substeps: Option<u32>,
    pub iterations: Option<u32>,
    pub solver: Option<String>,
    pub every: u64,
    pub format: String,
    /// Scene keys, dotted, and their values.
    pub keys: BTreeMap<String, Value>,
}

impl Job {
    /// The job's folder name: its name with anything but ASCII letters, digits, `-`, `_` and
    /// `.` replaced by `_` (and no leading `.`).
    pub fn folder(&self) -> String {
        folder_name(&self.name)
    }

    /// The job's scene: the named scene, its keys set, then the options applied, validated.
    pub fn scene(&self, base: &Path) -> CliResult<Scene> {
        let builtins = Scene::builtin_names();
        let mut scene = if builtins.contains(&self.scene.as_str()) {
            Scene::builtin(&self.scene)?
        } else {
            let path = base.join(&self.scene);
            if !path.is_file() {
                return Err(format!(
                    "job {}: scene {:?} is neither a built-in scene ({}) nor a file ({} does \
                     not exist)",
                    self.name,
                    self.scene,
                    builtins.join(", "),
                    path.display()
                )
                .into());
            }
            Scene::from_file(&path)?
        };
        if !self.keys.is_empty() {
            let mut table: toml::Table = toml::from_str(&scene.to_toml()?)
                .map_err(|e| format!("job {}: scene {}: {e}", self.name, self.scene))?;
            for (key, v) in &self.keys {
                set_key(&mut table, key, v)
                    .map_err(|e| format!("job {}: scene key {key}: {e}", self.name))?;
            }
            let text = toml::to_string(&table).map_err(|e| format!("job {}: {e}", self.name))?;
            // The text is made here: a line and column in it would mean nothing to the user.
            scene = Scene::from_toml_named(&text, &self.name).map_err(|e| match e {
                cloth::Error::Scene { key, message, .. } => {
                    format!("job {}: scene key {key}: {message}", self.name)
                }
                e => format!("job {}: {e}", self.name),
            })?;
        }
        let size = match &self.size {
            Some(s) => Some(parse_size(s).map_err(|e| format!("job {}: size: {e}", self.name))?),
            None => None,
        };
        let method = match self.solver.as_deref() {
            None => None,
            Some("jacobi") => Some(cloth::SolverMethod::Jacobi),
            Some("colored") => Some(cloth::SolverMethod::Colored),
            Some(s) => {
                return Err(format!(
                    "job {}: solver {s:?}: expected jacobi or colored",
                    self.name
                )
                .into());
            }
        };
        Overrides {
            size,
            substeps: self.substeps,
            iterations: self.iterations,
            method,
        }
        .apply(&mut scene)
        .map_err(|e| format!("job {}: {e}", self.name))?;
        Ok(scene)
    }
}

fn folder_name(name: &str) -> String {
    let t: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let t = t.trim_start_matches('.');
    if t.is_empty() { "job".into() } else { t.into() }
}

/// Sets the dotted `key` of a TOML table to the JSON value `v`.
fn set_key(table: &mut toml::Table, key: &str, v: &Value) -> Result<(), String> {
    let value = toml::Value::try_from(v).map_err(|e| format!("{v}: not a TOML value: {e}"))?;
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(format!("{p} is not a table of the scene")),
        };
    }
    let last = parts[parts.len() - 1];
    // A whole number where the scene holds a float (`bending = 1`) is that float.
    let value = match (t.get(last), value) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    };
    t.insert(last.to_string(), value);
    Ok(())
}

/// The option keys a job takes besides scene keys.
const OPTIONS: [&str; 9] = [
    "name",
    "scene",
    "frames",
    "size",
    "substeps",
    "iterations",
    "solver",
    "every",
    "format",
];

/// Reads a manifest: `.jsonl` (or `.json`) as JSON lines, `.toml` as TOML. Every job is checked
/// (its scene built and validated) before this returns.
pub fn read(path: &Path) -> CliResult<Vec<Job>> {
    let text = String::from_utf8(crate::cli::files::read_file(path)?)
        .map_err(|_| format!("{}: not UTF-8 text", path.display()))?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let raw = match ext {
        "jsonl" | "json" | "ndjson" => json_lines(&text, path)?,
        "toml" => toml_jobs(&text, path)?,
        _ => {
            return Err(format!(
                "{}: a manifest is .jsonl (one JSON job a line) or .toml ([[job]] and [[sweep]] \
                 tables)",
                path.display()
            )
            .into());
        }
    };
    if raw.is_empty() {
        return Err(format!("{}: no jobs", path.display()).into());
    }
    let base = base_of(path);
    let mut jobs = Vec::with_capacity(raw.len());
    let mut names: HashMap<String, String> = HashMap::new();
    let mut folders: HashMap<String, String> = HashMap::new();
    // Scenes are parsed once per distinct source; each job's own scene is built to check it.
    for (i, (origin, fields)) in raw.into_iter().enumerate() {
        let job = resolve(i, fields).map_err(|e| format!("{origin}: {e}"))?;
        if let Some(first) = names.insert(job.name.clone(), origin.clone()) {
            return Err(format!("{origin}: job name {:?} is also at {first}", job.name).into());
        }
        if let Some(first) = folders.insert(job.folder(), job.name.clone()) {
            return Err(format!(
                "{origin}: job {:?} would share folder {:?} with job {first:?}; rename one",
                job.name,
                job.folder()
            )
            .into());
        }
        let scene = job.scene(&base).map_err(|e| format!("{origin}: {e}"))?;
        if job.format == "usd" {
            crate::cli::cloth::run::Outputs::new(&[crate::cli::cloth::run::FormatArg::Usd])
                .check(&scene)
                .map_err(|e| format!("{origin}: job {}: {e}", job.name))?;
        }
        jobs.push(job);
    }
    Ok(jobs)
}

/// The folder a manifest's relative scene paths start from.
pub fn base_of(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}

type Fields = Map<String, Value>;

fn json_lines(text: &str, path: &Path) -> CliResult<Vec<(String, Fields)>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let origin = format!("{}:{}", path.display(), i + 1);
        if line.trim().is_empty() {
            continue;
        }
        let v: Value =
            serde_json::from_str(line).map_err(|e| format!("{origin}: not JSON: {e}"))?;
        let Value::Object(o) = v else {
            return Err(format!("{origin}: a job is a JSON object, not {v}").into());
        };
        let mut fields = Fields::new();
        flatten("", o, &mut fields).map_err(|e| format!("{origin}: {e}"))?;
        out.push((origin, fields));
        if out.len() > MAX_JOBS {
            return Err(format!("{}: more than {MAX_JOBS} jobs", path.display()).into());
        }
    }
    Ok(out)
}

/// Nested objects become dotted keys; a key given twice (nested and dotted) is an error.
fn flatten(prefix: &str, o: Map<String, Value>, out: &mut Fields) -> Result<(), String> {
    for (k, v) in o {
        let key = if prefix.is_empty() {
            k
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Object(inner) if !OPTIONS.contains(&key.as_str()) => flatten(&key, inner, out)?,
            v => {
                if out.insert(key.clone(), v).is_some() {
                    return Err(format!("key {key} is given twice"));
                }
            }
        }
    }
    Ok(())
}

fn toml_jobs(text: &str, path: &Path) -> CliResult<Vec<(String, Fields)>> {
    let doc: toml::Table =
        toml::from_str(text).map_err(|e| format!("{}: not TOML: {e}", path.display()))?;
    let name = path.display();
    let as_fields = |what: &str, v: toml::Value| -> CliResult<Fields> {
        let json = serde_json::to_value(v).map_err(|e| format!("{name}: {what}: {e}"))?;
        let Value::Object(o) = json else {
            return Err(format!("{name}: {what} is not a table").into());
        };
        let mut f = Fields::new();
        flatten("", o, &mut f).map_err(|e| format!("{name}: {what}: {e}"))?;
        Ok(f)
    };
    let tables = |key: &str, v: Option<toml::Value>| -> CliResult<Vec<toml::Value>> {
        Ok(match v {
            None => Vec::new(),
            Some(toml::Value::Array(a)) => a,
            Some(t @ toml::Value::Table(_)) => vec![t],
            Some(other) => {
                return Err(format!(
                    "{name}: {key} must be a table ([{key}] or [[{key}]]), not {}",
                    other.type_str()
                )
                .into());
            }
        })
    };
    let mut doc = doc;
    let defaults = match doc.remove("defaults") {
        None => Fields::new(),
        Some(v) => as_fields("[defaults]", v)?,
    };
    let jobs = tables("job", doc.remove("job"))?;
    let sweeps = tables("sweep", doc.remove("sweep"))?;
    if let Some(k) = doc.keys().next() {
        return Err(format!(
            "{name}: unknown key {k:?} at the top: a manifest holds [defaults], [[job]] and \
             [[sweep]] tables"
        )
        .into());
    }
    let with_defaults = |f: Fields| {
        let mut all = defaults.clone();
        all.extend(f);
        all
    };
    let mut out = Vec::new();
    for (i, j) in jobs.into_iter().enumerate() {
        let what = format!("[[job]] {}", i + 1);
        let f = as_fields(&what, j)?;
        out.push((format!("{name}: {what}"), with_defaults(f)));
    }
    for (i, s) in sweeps.into_iter().enumerate() {
        let what = format!("[[sweep]] {}", i + 1);
        let f = as_fields(&what, s)?;
        let mut axes: Vec<(String, Vec<Value>)> = Vec::new();
        let mut fixed = Fields::new();
        for (k, v) in f {
            match v {
                Value::Array(a) if a.is_empty() => {
                    return Err(format!("{name}: {what}: {k} is an empty list").into());
                }
                Value::Array(a) => axes.push((k, a)),
                v => {
                    fixed.insert(k, v);
                }
            }
        }
        let count = axes
            .iter()
            .try_fold(1usize, |n, (_, a)| n.checked_mul(a.len()))
            .filter(|&n| n <= MAX_JOBS)
            .ok_or_else(|| format!("{name}: {what} expands to more than {MAX_JOBS} jobs"))?;
        let stem = match fixed.get("name") {
            Some(Value::String(s)) => s.clone(),
            Some(v) => return Err(format!("{name}: {what}: name {v} is not a string").into()),
            None => match fixed.get("scene").or(defaults.get("scene")) {
                Some(Value::String(s)) => s.clone(),
                _ => format!("sweep{}", i + 1),
            },
        };
        for c in 0..count {
            let mut f = fixed.clone();
            let mut label = stem.clone();
            let mut rest = c;
            // The last axis varies fastest.
            let mut picks = vec![0; axes.len()];
            for (a, (_, vals)) in axes.iter().enumerate().rev() {
                picks[a] = rest % vals.len();
                rest /= vals.len();
            }
            for ((k, vals), &p) in axes.iter().zip(&picks) {
                let v = vals[p].clone();
                label.push_str(&format!("-{k}={}", plain(&v)));
                f.insert(k.clone(), v);
            }
            f.insert("name".into(), Value::String(label));
            out.push((format!("{name}: {what} #{}", c + 1), with_defaults(f)));
        }
        if out.len() > MAX_JOBS {
            return Err(format!("{name}: more than {MAX_JOBS} jobs").into());
        }
    }
    Ok(out)
}

/// A value as a job name shows it: strings without quotes.
fn plain(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

fn resolve(index: usize, mut f: Fields) -> Result<Job, String> {
    let mut take = |k: &str| f.remove(k);
    let string = |k: &str, v: Option<Value>| -> Result<Option<String>, String> {
        match v {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(format!("{k}: expected a string, not {v}")),
        }
    };
    let uint = |k: &str, v: Option<Value>, lo: u64, hi: u64| -> Result<Option<u64>, String> {
        match v {
            None => Ok(None),
            Some(Value::Number(n)) => match n.as_u64() {
                Some(x) if (lo..=hi).contains(&x) => Ok(Some(x)),
                _ => Err(format!("{k}: {n} is out of range: {lo} to {hi}")),
            },
            Some(v) => Err(format!("{k}: expected a whole number, not {v}")),
        }
    };
    let scene = string("scene", take("scene"))?.unwrap_or_else(|| "drape".into());
    let name = string("name", take("name"))?.unwrap_or_else(|| format!("job{:05}", index + 1));
    if name.trim().is_empty() {
        return Err("name is empty".into());
    }
    let frames = uint("frames", take("frames"), 1, u32::MAX as u64)?.unwrap_or(240);
    let every = uint("every", take("every"), 1, u32::MAX as u64)?.unwrap_or(20);
    let size = match take("size") {
        // `size = [32, 32]` as well as "32x32".
        Some(Value::Array(a)) if a.len() == 2 && a.iter().all(Value::is_u64) => {
            Some(format!("{}x{}", a[0], a[1]))
        }
        v => string("size", v)?,
    };
    let substeps = uint("substeps", take("substeps"), 1, 1000)?.map(|v| v as u32);
    let iterations = uint("iterations", take("iterations"), 1, 1000)?.map(|v| v as u32);
    let solver = string("solver", take("solver"))?;
    let format = string("format", take("format"))?.unwrap_or_else(|| "obj".into());
    if !["obj", "ply", "usd"].contains(&format.as_str()) {
        return Err(format!("format {format:?}: expected obj, ply or usd"));
    }
    let mut keys = BTreeMap::new();
    for (k, v) in f {
        if !k.contains('.') {
            return Err(format!(
                "unknown key {k:?}: a job takes {} and scene keys with their table, as \
                 constraints.bending",
                OPTIONS.join(", ")
            ));
        }
        keys.insert(k, v);
    }
    Ok(Job {
        name,
        scene,
        frames,
        size,
        substeps,
        iterations,
        solver,
        every,
        format,
        keys,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toml_names(src: &str) -> Vec<String> {
        toml_jobs(src, Path::new("m.toml"))
            .unwrap()
            .into_iter()
            .enumerate()
            .map(|(i, (_, f))| resolve(i, f).unwrap().name)
            .collect()
    }

    #[test]
    fn sweeps_expand_as_a_product_with_the_last_key_fastest() {
        let names = toml_names(
            "[defaults]\nframes = 3\n[[sweep]]\nscene = \"hang\"\nsize = [\"8x8\", \"12x8\"]\n\
             \"solver.iterations\" = [2, 4, 8]\n",
        );
        assert_eq!(names.len(), 6);
        assert_eq!(names[0], "hang-size=8x8-solver.iterations=2");
        assert_eq!(names[1], "hang-size=8x8-solver.iterations=4");
        assert_eq!(names[5], "hang-size=12x8-solver.iterations=8");
    }

    #[test]
    fn nested_tables_become_dotted_keys_and_defaults_apply() {
        let jobs = toml_jobs(
            "[defaults]\nframes = 7\n[[job]]\nname = \"a\"\n[job.constraints]\nbending = 0.5\n",
            Path::new("m.toml"),
        )
        .unwrap();
        let job = resolve(0, jobs[0].1.clone()).unwrap();
        assert_eq!(job.frames, 7);
        assert_eq!(job.keys.get("constraints.bending"), Some(&Value::from(0.5)));
    }

    #[test]
    fn bad_jobs_name_their_key() {
        let f = |s: &str| {
            let Value::Object(o) = serde_json::from_str::<Value>(s).unwrap() else {
                unreachable!()
            };
            resolve(0, o).unwrap_err()
        };
        assert!(f(r#"{"frame": 3}"#).contains("unknown key \"frame\""));
        assert!(f(r#"{"frames": 0}"#).contains("frames: 0 is out of range"));
        assert!(f(r#"{"format": "stl"}"#).contains("expected obj, ply or usd"));
        assert!(f(r#"{"substeps": "4"}"#).contains("substeps: expected a whole number"));
    }

    #[test]
    fn folders_are_file_name_safe() {
        assert_eq!(folder_name("drape-size=32x32"), "drape-size_32x32");
        assert_eq!(folder_name("../x"), "_x");
        assert_eq!(folder_name(""), "job");
    }
}
