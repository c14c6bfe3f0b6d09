//! Input and output paths of every command: inputs read with errors that name the file, outputs
//! refused before any work when they cannot be written (a missing folder, an existing file
//! without `--force`). The writing itself is [`gpgpu_core::fsutil`]'s.

use std::path::{Path, PathBuf};

use crate::cli::error::CliResult;

/// Reads a whole input file, with errors that name it (missing, a directory, unreadable).
pub fn read_file(path: &Path) -> CliResult<Vec<u8>> {
    if path.is_dir() {
        return Err(format!("{}: is a directory, not a file", path.display()).into());
    }
    std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("{}: no such file", path.display()).into()
        } else {
            format!("{}: cannot read: {e}", path.display()).into()
        }
    })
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

/// Refuses an output path early (before any work): an existing file without `force`, or a missing
/// directory.
pub fn check_output(out: &Path, force: bool) -> CliResult<()> {
    if out.is_dir() {
        return Err(format!("{}: is a directory, not an output file", out.display()).into());
    }
    check_overwrite(out, force)?;
    let dir = parent(out);
    if !dir.is_dir() {
        return Err(format!(
            "{}: directory {} does not exist",
            out.display(),
            dir.display()
        )
        .into());
    }
    Ok(())
}

fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates `dir`, refusing one that is not empty unless `force`.
pub fn prepare_out_dir(dir: &Path, force: bool) -> CliResult {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("{} exists and is not a folder", dir.display()).into());
    }
    if dir.is_dir() {
        let mut entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        if entries.next().is_some() {
            check_overwrite(dir, force).map_err(|_| {
                format!(
                    "{} is not empty; pass --force to write into it",
                    dir.display()
                )
            })?;
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    Ok(())
}

/// Writes `bytes` to `path` whole or not at all (over an existing file only with `force`).
pub fn write_bytes(path: &Path, bytes: &[u8], force: bool) -> CliResult {
    gpgpu_core::fsutil::write_atomic(path, bytes, gpgpu_core::fsutil::Overwrite::forced(force))
        .map_err(|e| format!("{}: cannot write: {e}", path.display()).into())
}
