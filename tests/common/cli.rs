//! Helpers for the command-line tests: run the binary, temporary folders, assertions on
//! success and on clean failures.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh directory per test, removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    /// `<tmp>/gpgpu-<name>-<pid>`, emptied.
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("gpgpu-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
    /// A path inside it.
    pub fn path(&self, f: &str) -> PathBuf {
        self.0.join(f)
    }
    /// The directory itself.
    pub fn dir(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the `gpgpu` binary with `args`.
pub fn gpgpu(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpgpu"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs the `gpgpu` binary with `args` and the environment variables `envs` set.
pub fn gpgpu_env(args: &[&str], envs: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpgpu"))
        .args(args)
        .envs(envs.iter().copied())
        .output()
        .unwrap()
}

/// Asserts that no line of `text` is wider than `width` characters.
pub fn fits(text: &str, width: usize) {
    for l in text.lines() {
        let n = l.chars().count();
        assert!(
            n <= width,
            "a line of {n} columns (at most {width}): {l}\nin:\n{text}"
        );
    }
}

/// A path as a command-line argument.
pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Asserts success and returns stdout.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts a clean failure (non-zero exit, no panic) whose message contains every one of
/// `needles`; returns the message.
pub fn fails_with(o: &Output, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !o.status.success(),
        "should have failed; stdout: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!err.contains("panicked at"), "panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
    err
}
