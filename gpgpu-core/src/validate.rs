//! Validation of kernel specs without a GPU: what a test runs over every spec a crate can build,
//! so that a shader that does not compile under some set of constants fails in CI.

use crate::error::{Error, Result};
use crate::shader::Registry;
use crate::spec::KernelSpec;

/// Parses and validates `spec` with naga as [`crate::Gpu::kernel`] would (includes expanded in
/// its library, defines and constants applied, the entry point found, the spec's bindings
/// checked against the shader's), and returns the names of the files it pulled in.
pub fn spec(spec: &KernelSpec<'_>) -> Result<Vec<String>> {
    let mut reg = Registry::default();
    reg.load(spec.lib)?;
    crate::kernel::check_module(&reg, spec)
}

/// Parses and validates a render module's `spec` as [`crate::Gpu::shader_module`] would
/// (includes and defines applied); returns the names of the files it pulled in.
pub fn render_module(spec: &KernelSpec<'_>) -> Result<Vec<String>> {
    let mut reg = Registry::default();
    reg.load(spec.lib)?;
    crate::kernel::check_render_module(&reg, spec)
}

/// Fails naming the files of `lib` that no
/// validated spec pulled in: every file must be covered by some kernel's validation.
pub fn coverage(lib: &crate::ShaderLib, covered: &std::collections::HashSet<String>) -> Result<()> {
    let missing: Vec<String> = lib
        .entries()
        .map(|(n, _)| n)
        .filter(|n| !covered.contains(n))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "no validated kernel includes {}",
            missing.join(", ")
        )))
    }
}
