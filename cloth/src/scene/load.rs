//! Reading scenes (the built-ins, files, TOML text) and writing them back.

use std::path::Path;

use toml::de::DeTable;

use super::schema::Scene;
use super::toml_span::{line_col, span_of, toml_error};
use super::validate::key_string;
use crate::error::{Error, Result};

const BUILTINS: &[(&str, &str)] = &[
    ("drape", include_str!("../../scenes/drape.toml")),
    ("hang", include_str!("../../scenes/hang.toml")),
    ("curtain", include_str!("../../scenes/curtain.toml")),
    ("flag", include_str!("../../scenes/flag.toml")),
    ("tear", include_str!("../../scenes/tear.toml")),
    ("fold", include_str!("../../scenes/fold.toml")),
    ("layers", include_str!("../../scenes/layers.toml")),
    ("pile", include_str!("../../scenes/pile.toml")),
    ("knot", include_str!("../../scenes/knot.toml")),
    ("turntable", include_str!("../../scenes/turntable.toml")),
];

impl Scene {
    /// Names of the built-in scenes; the first is the default.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTINS.iter().map(|(n, _)| *n).collect()
    }

    /// The TOML text of a built-in scene, as shipped in `cloth/scenes/`.
    pub fn builtin_source(name: &str) -> Result<&'static str> {
        BUILTINS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, src)| *src)
            .ok_or_else(|| Error::UnknownScene {
                name: name.to_string(),
                known: Self::builtin_names().join(", "),
            })
    }

    /// A built-in scene by name (`drape`, `hang`, `curtain`, `flag`, `tear`).
    pub fn builtin(name: &str) -> Result<Scene> {
        let src = Self::builtin_source(name)?;
        Self::from_toml_named(src, &format!("builtin:{name}"))
    }

    /// The default scene, `drape`.
    pub fn default_scene() -> Scene {
        // The built-ins are tested to parse and validate; fall back to a minimal scene rather
        // than panic should that ever break.
        Self::builtin("drape").unwrap_or_else(|_| Scene::minimal(32, 32))
    }

    /// Parse and validate a scene from TOML text.
    pub fn from_toml_str(src: &str) -> Result<Scene> {
        Self::from_toml_named(src, "<string>")
    }

    /// Read, parse and validate a scene file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let src = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut scene = Self::from_toml_named(&src, &path.display().to_string())?;
        // A mesh collider's file is named relative to the scene file.
        if let Some(dir) = path.parent() {
            for c in &mut scene.colliders {
                for f in [&mut c.mesh, &mut c.sdf].into_iter().flatten() {
                    if !f.starts_with(crate::volume::BUILTIN_PREFIX) && Path::new(f).is_relative() {
                        *f = dir.join(&*f).display().to_string();
                    }
                }
            }
        }
        Ok(scene)
    }

    /// Parse and validate; `source_name` only labels errors.
    pub fn from_toml_named(src: &str, source_name: &str) -> Result<Scene> {
        let scene: Scene = match toml::from_str(src) {
            Ok(s) => s,
            Err(e) => return Err(toml_error(src, source_name, &e)),
        };
        if let Err(inv) = scene.check() {
            // Locate the key in the text; a key left at its default has no line.
            let (line, column) = match DeTable::parse(src) {
                Ok(doc) => match span_of(doc.get_ref(), &inv.path) {
                    Some(span) => {
                        let (l, c) = line_col(src, span.start);
                        (Some(l), Some(c))
                    }
                    None => (None, None),
                },
                Err(_) => (None, None),
            };
            return Err(Error::Scene {
                source_name: source_name.to_string(),
                line,
                column,
                key: key_string(&inv.path),
                message: inv.message,
            });
        }
        Ok(scene)
    }

    /// Serialize back to TOML (for `--dump-scene` style tooling and round-trip tests).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| Error::Scene {
            source_name: self.name.clone(),
            line: None,
            column: None,
            key: String::new(),
            message: e.to_string(),
        })
    }
}
