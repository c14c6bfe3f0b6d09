//! The GPU solver's knobs, set without a rebuild for sweeps on real hardware.

use gpgpu_core::Gpu;

use crate::error::{Error, Result};

/// Knobs of the GPU solver. `GPGPU_CLOTH_TUNING` (see [`Tuning::parse`]) sets them without a
/// rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Width of the fused pass's tile of particles (`TILE_W` in step.wgsl): a workgroup
    /// predicts its tile and a two-particle ring around it once, in workgroup memory.
    pub tile_w: u32,
    /// Height of that tile.
    pub tile_h: u32,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            tile_w: 16,
            tile_h: 8,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_CLOTH_TUNING` where it is set.
    pub fn from_env() -> Result<Self> {
        gpgpu_core::tuning::from_env().map_err(Error::from)
    }

    /// The defaults, overridden by a comma list of `tile_w=N` and `tile_h=N` (1 to 64 each).
    pub fn parse(spec: &str) -> Result<Self> {
        gpgpu_core::tuning::parse(spec).map_err(Error::from)
    }

    /// Checks the tile against the adapter's workgroup limits.
    pub(super) fn check(&self, gpu: &Gpu) -> gpgpu_core::Result<()> {
        let l = gpu.limits();
        let n = self.tile_w * self.tile_h;
        if n > l.max_compute_invocations_per_workgroup
            || self.tile_w > l.max_compute_workgroup_size_x
        {
            return Err(gpgpu_core::Error::invalid(format!(
                "cloth tuning: a {} x {} tile is {n} invocations a workgroup; this adapter allows {} ({} along x)",
                self.tile_w,
                self.tile_h,
                l.max_compute_invocations_per_workgroup,
                l.max_compute_workgroup_size_x
            )));
        }
        Ok(())
    }
}

impl gpgpu_core::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_CLOTH_TUNING";
    const WHAT: &'static str = "cloth tuning";
    const EXPECTED: &'static str = "tile_w=N or tile_h=N (1 to 64)";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "tile_w" if (1..=64).contains(&v) => self.tile_w = v,
            "tile_h" if (1..=64).contains(&v) => self.tile_h = v,
            _ => return false,
        }
        true
    }
}
