//! The shader registry: WGSL files by name, one namespace per crate, and `#include` expansion.
//!
//! Each crate declares its WGSL files once, in one [`ShaderLib`] (`gpgpu/…` here, `kernels/…`,
//! `cloth/…`, `distmap/…`), naming the libraries its files include from. A kernel names its
//! library ([`crate::KernelSpec::lib`]); the first kernel of a library on a [`crate::Gpu`] loads
//! it, and its dependencies, into that Gpu's one [`Registry`]. Runtime snippets
//! ([`crate::Gpu::register_include`]) go into the same registry under a namespace of their own.
//!
//! A name holds one text for the life of a Gpu (registering other text under a name that has
//! some is an error), so a kernel's cache key needs only its own source and the names it
//! includes, never the expansion.
//!
//! `#include "name"` pulls a file in once (later includes of it are dropped), so files can
//! include each other freely. A line map remembers where every expanded line came from, so
//! compile errors point at the file and line the user wrote.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use crate::error::{Error, Result};

/// A crate's WGSL files under one namespace.
#[derive(Debug)]
pub struct ShaderLib {
    /// The namespace: every file is included as `namespace/path`.
    pub namespace: &'static str,
    /// `(path, source)` pairs.
    pub files: &'static [(&'static str, &'static str)],
    /// Libraries these files include from.
    pub deps: &'static [&'static ShaderLib],
}

impl ShaderLib {
    /// Every file's full name (`namespace/path`) with its source, for tests that validate a
    /// library's files.
    pub fn entries(&self) -> impl Iterator<Item = (String, &'static str)> + '_ {
        self.files
            .iter()
            .map(|(p, s)| (format!("{}/{p}", self.namespace), *s))
    }
}

/// The layer's own WGSL: `gpgpu/index.wgsl` gives kernels their linear index when the layer
/// folds a large 1D dispatch into a 2D or 3D grid.
pub static SHADERS: ShaderLib = ShaderLib {
    namespace: "gpgpu",
    files: &[("index.wgsl", include_str!("wgsl/index.wgsl"))],
    deps: &[],
};

/// Namespace of snippets registered at run time.
pub const USER_NAMESPACE: &str = "user";

/// WGSL files by full name, as one Gpu knows them.
#[derive(Debug, Default)]
pub struct Registry {
    files: HashMap<String, Arc<str>>,
    libs: HashSet<&'static str>,
}

impl Registry {
    /// A registry holding exactly `files` (full name, source), for tools and tests that expand
    /// sources without a Gpu.
    pub fn from_sources(files: impl IntoIterator<Item = (String, String)>) -> Self {
        Self {
            files: files.into_iter().map(|(k, v)| (k, Arc::from(v))).collect(),
            libs: HashSet::new(),
        }
    }

    /// Loads `lib` and its dependencies (once each).
    pub fn load(&mut self, lib: &'static ShaderLib) -> Result<()> {
        if self.libs.contains(lib.namespace) {
            return Ok(());
        }
        for dep in lib.deps {
            self.load(dep)?;
        }
        if lib.namespace == USER_NAMESPACE {
            return Err(Error::invalid(format!(
                "shader library namespace {USER_NAMESPACE:?} is kept for runtime snippets"
            )));
        }
        for (name, src) in lib.entries() {
            self.files.insert(name, Arc::from(src));
        }
        self.libs.insert(lib.namespace);
        Ok(())
    }

    /// Adds a runtime snippet as `user/<name>`. A name keeps its first text.
    pub fn add(&mut self, name: &str, source: &str) -> Result<String> {
        let full = format!("{USER_NAMESPACE}/{name}");
        match self.files.get(&full) {
            Some(old) if &**old != source => Err(Error::invalid(format!(
                "shader {full:?} is already registered with other text; a name keeps one text"
            ))),
            Some(_) => Ok(full),
            None => {
                self.files.insert(full.clone(), Arc::from(source));
                Ok(full)
            }
        }
    }

    /// The source registered under `name`.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.files.get(name).map(|s| &**s)
    }

    fn known(&self) -> String {
        let mut k: Vec<_> = self.files.keys().map(String::as_str).collect();
        k.sort_unstable();
        k.join(", ")
    }

    /// Expands the `#include` directives of `source` (labelled `file`), after the `prelude`
    /// lines (a kernel's declared includes and constants).
    pub fn expand(&self, file: &str, prelude: &[String], source: &str) -> Result<Expanded> {
        let mut out = Expanded {
            source: String::with_capacity(source.len() * 2),
            lines: Vec::new(),
        };
        let mut seen = HashSet::new();
        for line in prelude {
            self.expand_into(file, line, &mut seen, &mut out, 0, Some(0))?;
        }
        self.expand_into(file, source, &mut seen, &mut out, 0, None)?;
        Ok(out)
    }

    /// `at_line`: the line number every line of `source` reports (prelude lines report line 0).
    fn expand_into(
        &self,
        file: &str,
        source: &str,
        seen: &mut HashSet<String>,
        out: &mut Expanded,
        depth: usize,
        at_line: Option<u32>,
    ) -> Result<()> {
        for (i, line) in source.lines().enumerate() {
            let lineno = at_line.unwrap_or(i as u32 + 1);
            // `lines` strips "\r\n" but not a "\r" left before it or at the very end: drop trailing
            // carriage returns, so that every line of the expansion reads the same however the file
            // ended its lines (and re-splitting the expansion gives the same lines).
            let line = line.trim_end_matches('\r');
            match directive(line) {
                None => {
                    out.source.push_str(line);
                    out.source.push('\n');
                    out.lines.push((file.to_string(), lineno));
                }
                Some(Err(msg)) => {
                    return Err(Error::Include {
                        file: file.into(),
                        line: lineno,
                        message: msg.into(),
                    });
                }
                Some(Ok(name)) => {
                    if depth >= MAX_DEPTH {
                        return Err(Error::Include {
                            file: file.into(),
                            line: lineno,
                            message: format!("includes nested deeper than {MAX_DEPTH}"),
                        });
                    }
                    let Some(text) = self.get(name) else {
                        return Err(Error::Include {
                            file: file.into(),
                            line: lineno,
                            message: format!(
                                "unknown include {name:?} (known: {}); a kernel's library names the libraries it includes from",
                                self.known()
                            ),
                        });
                    };
                    // Keep line numbers stable: the directive line becomes an empty line.
                    out.source.push('\n');
                    out.lines.push((file.to_string(), lineno));
                    if seen.insert(name.to_string()) {
                        self.expand_into(name, text, seen, out, depth + 1, None)?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// WGSL after include expansion, with where each line came from.
#[derive(Debug, Clone)]
pub struct Expanded {
    /// The expanded source.
    pub source: String,
    /// For each line of `source`: (file, 1-based line; 0 for a kernel's prelude).
    pub lines: Vec<(String, u32)>,
}

impl Expanded {
    /// Maps a 1-based line of the expanded source back to (file, line).
    pub fn origin(&self, line: u32) -> (String, u32) {
        self.lines
            .get(line.saturating_sub(1) as usize)
            .cloned()
            .unwrap_or_else(|| ("<unknown>".into(), line))
    }
}

/// Parses `#include "name"` (or `<name>`); `None` when the line is no directive.
fn directive(line: &str) -> Option<std::result::Result<&str, &'static str>> {
    let rest = line.trim_start().strip_prefix("#include")?;
    let rest = rest.trim();
    let name = match (rest.chars().next(), rest.chars().last()) {
        (Some('"'), Some('"')) if rest.len() >= 2 => &rest[1..rest.len() - 1],
        (Some('<'), Some('>')) if rest.len() >= 2 => &rest[1..rest.len() - 1],
        _ => return Some(Err("expected #include \"name\"")),
    };
    if name.is_empty() {
        return Some(Err("empty include name"));
    }
    Some(Ok(name))
}

const MAX_DEPTH: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;

    static A: ShaderLib = ShaderLib {
        namespace: "t",
        files: &[
            ("a", "#include \"t/b\"\nfn a() {}"),
            ("b", "#include \"t/a\"\nfn b() {}"),
        ],
        deps: &[&SHADERS],
    };

    fn reg() -> Registry {
        let mut r = Registry::default();
        r.load(&A).unwrap();
        r
    }

    #[test]
    fn includes_once_and_maps_lines() {
        let e = reg()
            .expand(
                "main",
                &[],
                "#include \"t/a\"\n#include \"t/b\"\nfn main() {}",
            )
            .unwrap();
        assert_eq!(e.source.matches("fn a()").count(), 1);
        assert_eq!(e.source.matches("fn b()").count(), 1);
        let last = e.source.lines().count() as u32;
        assert_eq!(e.origin(last), ("main".to_string(), 3));
        let b_line = e.source.lines().position(|l| l == "fn b() {}").unwrap() as u32 + 1;
        assert_eq!(e.origin(b_line), ("t/b".to_string(), 2));
    }

    #[test]
    fn prelude_lines_come_first_and_report_line_zero() {
        let e = reg()
            .expand("k", &["#include \"t/a\"".into()], "fn k() {}")
            .unwrap();
        assert!(e.source.find("fn a()").unwrap() < e.source.find("fn k()").unwrap());
        assert_eq!(e.origin(1), ("k".to_string(), 0));
        let k = e.source.lines().position(|l| l == "fn k() {}").unwrap() as u32 + 1;
        assert_eq!(e.origin(k), ("k".to_string(), 1));
    }

    #[test]
    fn unknown_include_names_file_and_line() {
        let err = reg()
            .expand("k.wgsl", &[], "fn x() {}\n#include \"nope\"")
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("k.wgsl:2:"), "{msg}");
        assert!(
            msg.contains("nope") && msg.contains("gpgpu/index.wgsl"),
            "{msg}"
        );
    }

    #[test]
    fn malformed_directive_is_an_error() {
        assert!(reg().expand("k", &[], "#include nope").is_err());
        assert!(reg().expand("k", &[], "#include \"\"").is_err());
    }

    #[test]
    fn a_name_keeps_its_first_text() {
        let mut r = reg();
        assert_eq!(r.add("x.wgsl", "fn x() {}").unwrap(), "user/x.wgsl");
        assert!(r.add("x.wgsl", "fn x() {}").is_ok());
        let e = r.add("x.wgsl", "fn y() {}").unwrap_err().to_string();
        assert!(e.contains("user/x.wgsl"), "{e}");
    }
}
