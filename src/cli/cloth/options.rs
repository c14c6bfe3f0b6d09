//! What `gpgpu cloth` and `gpgpu cloth sweep` both take from the command line: the solver and
//! grid flags, the scene they name, and the changes they make to it.

use std::path::Path;

use clap::ValueEnum;
use cloth::scene::MAX_SIDE;
use cloth::{Scene, SolverMethod};
use gpgpu::sizes::Shape;

/// Constraint solver, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Jacobi-gather: one fused pass per iteration, averaged and over-relaxed.
    Jacobi,
    /// Graph-coloured Gauss-Seidel: 12 independent batches per iteration.
    Colored,
}

impl From<MethodArg> for SolverMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Jacobi => SolverMethod::Jacobi,
            MethodArg::Colored => SolverMethod::Colored,
        }
    }
}

/// Parses WIDTHxHEIGHT within the grid limits.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let shape = Shape::new(["WIDTH", "HEIGHT"], "64x64").at_most(MAX_SIDE as usize);
    let [w, h] = shape.parse(s)?.map(|v| v as u32);
    if w * h < 2 {
        return Err(format!(
            "{s:?}: a 1x1 grid has no constraints; one side must be at least 2"
        ));
    }
    Ok((w, h))
}

/// A scene file when `spec` names an existing file or ends in `.toml`, else a built-in name.
pub fn load_scene(spec: &str) -> cloth::Result<Scene> {
    let p = Path::new(spec);
    if p.is_file() || spec.ends_with(".toml") {
        Scene::from_file(p)
    } else {
        Scene::builtin(spec)
    }
}

/// Command-line changes to a scene, validated together once applied.
#[derive(Clone, Copy, Default)]
pub struct Overrides {
    pub size: Option<(u32, u32)>,
    pub substeps: Option<u32>,
    pub iterations: Option<u32>,
    pub method: Option<SolverMethod>,
}

impl Overrides {
    pub fn apply(&self, scene: &mut Scene) -> cloth::Result<()> {
        if let Some((w, h)) = self.size {
            scene.resize(w, h);
        }
        if let Some(s) = self.substeps {
            scene.solver.substeps = s;
        }
        if let Some(i) = self.iterations {
            scene.solver.iterations = i;
        }
        if let Some(m) = self.method {
            scene.solver.method = m;
        }
        scene.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_within_limits() {
        assert_eq!(parse_size("64x32"), Ok((64, 32)));
        assert_eq!(parse_size("1X8"), Ok((1, 8)));
        for bad in ["64", "0x4", "1x1", "4096x4", "ax4", "4x"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}
