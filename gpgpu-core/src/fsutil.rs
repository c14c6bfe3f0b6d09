//! Output files written whole or not at all, and never over an existing file unless asked: every
//! crate of the workspace writes its results through these.
//!
//! An output is written to a hidden temporary name in its own directory, synced, then published
//! under its real name. With [`Overwrite::Replace`] publishing is a rename, which replaces an
//! existing file atomically (a reader sees the old file or the new one, never half of one).
//! With [`Overwrite::Refuse`] it is a hard link to the real name, which fails when that name is
//! taken, even by a file that appeared while the output was being written, then the removal of
//! the temporary name; a crash in between leaves the output and a stray temporary file, never a
//! clobbered one. Where the filesystem has no hard links, the real name is first claimed with an
//! exclusive create (which fails the same way) and the temporary file renamed over the claim, so
//! a reader may briefly see an empty file there, but an existing file is still never replaced.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What publishing an output does when its name is already taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overwrite {
    /// Keep the existing file and fail with [`ErrorKind::AlreadyExists`].
    Refuse,
    /// Replace it.
    Replace,
}

impl Overwrite {
    /// [`Overwrite::Replace`] when `force` (a `--force` flag), else [`Overwrite::Refuse`].
    pub fn forced(force: bool) -> Overwrite {
        if force {
            Overwrite::Replace
        } else {
            Overwrite::Refuse
        }
    }
}

/// A hidden temporary name in the same directory as `path` (the same filesystem, so publishing
/// is atomic), unique to this process and call (two threads writing one path do not share it).
pub fn temp_name(path: &Path) -> PathBuf {
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.tmp{}-{call}", std::process::id()))
}

/// Writes `bytes` to `path` whole, as [`AtomicFile`] does.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: Overwrite) -> io::Result<()> {
    write_atomic_with(path, overwrite, |w| w.write_all(bytes))
}

/// Writes through `body` (buffered) to `path` whole, as [`AtomicFile`] does; on any error the
/// temporary file is removed and `path` is left as it was.
pub fn write_atomic_with(
    path: &Path,
    overwrite: Overwrite,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    let mut f = AtomicFile::create(path, overwrite)?;
    body(f.writer())?;
    f.commit()
}

/// An output being written: a temporary file beside `path` that [`AtomicFile::commit`]
/// publishes under `path` (see the module docs for how). Dropped without a commit, the
/// temporary file is removed and `path` is left as it was.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    overwrite: Overwrite,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file. An existing `path` is not looked at until the commit.
    pub fn create(path: &Path, overwrite: Overwrite) -> io::Result<AtomicFile> {
        let tmp = temp_name(path);
        let out = BufWriter::new(File::create(&tmp)?);
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            overwrite,
            out: Some(out),
        })
    }

    /// The name the output is published under.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where to write the contents.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.out
            .as_mut()
            .expect("an AtomicFile is only consumed by commit")
    }

    /// Flushes and syncs the contents, then publishes them under the path.
    pub fn commit(mut self) -> io::Result<()> {
        let out = self
            .out
            .take()
            .expect("an AtomicFile is only consumed by commit");
        let r = out
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .and_then(|()| publish(&self.tmp, &self.path, self.overwrite));
        if r.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        r
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Moves the finished temporary file `tmp` to `path`. On success `tmp` is gone; on an error the
/// caller removes it.
fn publish(tmp: &Path, path: &Path, overwrite: Overwrite) -> io::Result<()> {
    if overwrite == Overwrite::Replace {
        return std::fs::rename(tmp, path);
    }
    match std::fs::hard_link(tmp, path) {
        Ok(()) => {
            // The output is in place; a temporary name that cannot be removed is only clutter.
            let _ = std::fs::remove_file(tmp);
            Ok(())
        }
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Err(exists(path)),
        Err(_) => {
            // No hard links here (some network and FAT filesystems): claim the name with an
            // exclusive create, which fails as the link would, then move the contents over it.
            match OpenOptions::new().write(true).create_new(true).open(path) {
                Ok(_) => std::fs::rename(tmp, path).inspect_err(|_| {
                    let _ = std::fs::remove_file(path);
                }),
                Err(e) if e.kind() == ErrorKind::AlreadyExists => Err(exists(path)),
                Err(e) => Err(e),
            }
        }
    }
}

fn exists(path: &Path) -> io::Error {
    io::Error::new(
        ErrorKind::AlreadyExists,
        format!("{} already exists and was left as it is", path.display()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("gpgpu-fsutil-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = temp_dir("fail");
        let path = dir.join("out.txt");
        write_atomic(&path, b"old", Overwrite::Refuse).unwrap();
        let err = write_atomic_with(&path, Overwrite::Replace, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "disk full");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        // Nothing but the file itself is left in the folder.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        assert_ne!(temp_name(&path), temp_name(&path));
        write_atomic(&path, b"new", Overwrite::Replace).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_existing_file_is_kept_unless_replacing() {
        let dir = temp_dir("keep");
        let path = dir.join("out.txt");
        std::fs::write(&path, b"theirs").unwrap();
        let e = write_atomic(&path, b"ours", Overwrite::Refuse).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::AlreadyExists);
        assert!(e.to_string().contains("out.txt"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"theirs");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        write_atomic(&path, b"ours", Overwrite::Replace).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"ours");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_that_appears_while_writing_is_not_clobbered() {
        // The race a check-then-rename writer loses: the name is free when the output starts
        // and taken by the time it is published.
        let dir = temp_dir("race");
        let path = dir.join("out.npy");
        let mut f = AtomicFile::create(&path, Overwrite::Refuse).unwrap();
        f.writer().write_all(b"ours").unwrap();
        std::fs::write(&path, b"theirs").unwrap();
        let e = f.commit().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::AlreadyExists);
        assert_eq!(std::fs::read(&path).unwrap(), b"theirs");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "a temporary was left"
        );

        // Many writers racing for one free name: exactly one wins, whole, and no temporary is
        // left behind.
        let free = dir.join("contended.bin");
        let wins: usize = std::thread::scope(|s| {
            let hs: Vec<_> = (0..8u8)
                .map(|k| {
                    let free = &free;
                    s.spawn(move || write_atomic(free, &[k; 4096], Overwrite::Refuse).is_ok())
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap() as usize).sum()
        });
        assert_eq!(wins, 1);
        let got = std::fs::read(&free).unwrap();
        assert!(got.len() == 4096 && got.iter().all(|&b| b == got[0]));
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn dropping_an_uncommitted_file_leaves_nothing() {
        let dir = temp_dir("drop");
        let path = dir.join("out.txt");
        let mut f = AtomicFile::create(&path, Overwrite::Replace).unwrap();
        f.writer().write_all(b"never published").unwrap();
        assert_eq!(f.path(), path);
        drop(f);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
