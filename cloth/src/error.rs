//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in `cloth`, from a scene file to a simulation that blew up.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene could not be read: TOML syntax, an unknown key, a wrong type or a value out of
    /// range. `line` and `column` are 1-based and point at the offending key or value when the
    /// problem is in the text (a default that fails a cross-check has none).
    #[error("{}", fmt_scene(source_name, *line, *column, key, message))]
    Scene {
        /// File name, or `<string>` / `builtin:NAME`.
        source_name: String,
        line: Option<usize>,
        column: Option<usize>,
        /// Dotted key path, e.g. `colliders[1].radius`; empty when the problem has no key.
        key: String,
        message: String,
    },

    /// `Scene::builtin` was asked for a name it does not know.
    #[error("unknown built-in scene `{name}`; known scenes: {known}")]
    UnknownScene { name: String, known: String },

    /// The state went non-finite. The solver has been rolled back to the state at the start of
    /// `frame`, so what was last written is still good.
    #[error(
        "simulation went non-finite at frame {frame} (t = {time:.4} s): {count} NaN or infinite \
         values; likely cause: {cause}"
    )]
    NonFinite {
        frame: u64,
        time: f64,
        count: u64,
        cause: String,
    },

    /// The GPU solver failed (no adapter, a limit, a validation or device error): the stream
    /// layer's error, kept whole so that callers can match on it.
    #[error("GPU: {0}")]
    Gpu(#[from] gpgpu_core::Error),

    /// An argument given to the solver at run time (not through a scene) is invalid.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),

    /// A mesh collider's mesh or field could not be read or baked.
    #[error("collider {index} ({file}): {message}")]
    Collider {
        /// Its index in the scene's `colliders`.
        index: usize,
        /// The mesh or field it names.
        file: String,
        message: String,
    },

    /// A USD file could not be read as a cloth run: what is wrong, and the file.
    #[error("{}: {message}", path.display())]
    Usd { path: PathBuf, message: String },

    /// A mesh file could not be read or is not a usable triangle mesh (the mesh crate's error,
    /// which names the file, the object and the element).
    #[error("{0}")]
    Mesh(#[from] mesh::Error),

    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn fmt_scene(
    source_name: &str,
    line: Option<usize>,
    column: Option<usize>,
    key: &str,
    message: &str,
) -> String {
    let mut s = format!("scene {source_name}");
    match (line, column) {
        (Some(l), Some(c)) => s.push_str(&format!(", line {l}, column {c}")),
        (Some(l), None) => s.push_str(&format!(", line {l}")),
        _ => {}
    }
    if !key.is_empty() {
        s.push_str(&format!(": key `{key}`"));
    }
    s.push_str(": ");
    s.push_str(message);
    s
}

/// Shorthand used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
