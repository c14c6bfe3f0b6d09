//! The mesh crate's errors: each names the file, the object and the element at fault.

use std::path::PathBuf;

/// What went wrong loading or checking a mesh.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A file was read but is not a mesh this crate can use.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A mesh's content is not usable (NaN coordinates, indices out of range, no triangles).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    pub(crate) fn format(path: &std::path::Path, message: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// The crate's result.
pub type Result<T> = std::result::Result<T, Error>;
