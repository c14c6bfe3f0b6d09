//! Output files: never half-written, never silently overwritten.

use std::path::Path;

pub use gpgpu_core::fsutil::{Overwrite, write_atomic, write_atomic_with};

/// Refuses to replace an existing file unless `force`.
pub fn check_overwrite(path: &Path, force: bool) -> Result<(), String> {
    if path.exists() && !force {
        Err(format!(
            "{} already exists; pass --force to overwrite it",
            path.display()
        ))
    } else {
        Ok(())
    }
}
