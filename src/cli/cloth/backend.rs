//! Which solver a cloth command runs: the GPU one, or the CPU twin.

use cloth::{CpuSolver, Scene, Solver};

use crate::cli::error::CliResult;

/// Makes solvers: the GPU one by default, the CPU twin with `--cpu` or when no GPU opens.
pub struct Backend {
    /// Opened once: the sweep makes a solver per run.
    gpu: Option<gpgpu_core::Gpu>,
    /// Why the GPU was asked for and not used, for the summary.
    pub fallback: Option<String>,
}

impl Backend {
    pub fn new(cpu: bool) -> CliResult<Backend> {
        if cpu {
            return Ok(Backend {
                gpu: None,
                fallback: None,
            });
        }
        // A bad GPGPU_ADAPTER or WGPU_BACKEND is the user's mistake and an error; a machine
        // with no adapter at all still runs, on the CPU twin, and says so.
        let opts = gpgpu_core::GpuOptions::from_env()?;
        Ok(match gpgpu_core::Gpu::with_options(&opts) {
            Ok(gpu) => Backend {
                gpu: Some(gpu),
                fallback: None,
            },
            Err(e) => {
                eprintln!("note: no GPU could be opened, running the CPU twin: {e}");
                Backend {
                    gpu: None,
                    fallback: Some("no GPU could be opened".into()),
                }
            }
        })
    }

    /// Solvers on this Gpu.
    pub fn on(gpu: gpgpu_core::Gpu) -> Backend {
        Backend {
            gpu: Some(gpu),
            fallback: None,
        }
    }

    /// Where its solvers run, in words: the adapter and its backend, or the CPU.
    pub fn describe(&self) -> String {
        match &self.gpu {
            Some(g) => format!("{} ({})", g.info().name, g.info().backend),
            None => "the CPU twin".into(),
        }
    }

    /// The GPU the solvers run on, where one opened.
    pub fn gpu(&self) -> Option<&gpgpu_core::Gpu> {
        self.gpu.as_ref()
    }

    /// The one place the runner and the sweep make a solver. A tearing sheet runs on the CPU
    /// twin, the only solver that splits a torn cloth, and says so.
    pub fn solver(&self, scene: &Scene) -> CliResult<Box<dyn Solver>> {
        // Mesh colliders' fields are baked here on the GPU (the cloth's build would bake them
        // on the CPU), and held until the solver holds them.
        let _fields = cloth::volume::prepare(scene, self.gpu.as_ref())?;
        let splits = scene.tearing.is_some() && scene.cloth.width >= 2 && scene.cloth.height >= 2;
        Ok(match &self.gpu {
            Some(_) if splits => {
                eprintln!(
                    "note: scene `{}` tears, and only the CPU twin splits a torn cloth: running \
                     it on the CPU",
                    scene.name
                );
                Box::new(CpuSolver::new(scene)?)
            }
            Some(gpu) => Box::new(cloth::GpuSolver::new(gpu, scene)?),
            None => Box::new(CpuSolver::new(scene)?),
        })
    }
}
