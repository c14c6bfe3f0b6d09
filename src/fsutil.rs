//! Output files: never half-written, never silently overwritten.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to a temporary name beside `path`, then renames it into place, so a crash
/// leaves either the old file or the new one, never half of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_name(path);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// A hidden temporary name in the same directory as `path`.
pub fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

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
