//! The knobs of the GPU transforms ([`Tuning`]), and `GPGPU_EDT_TUNING`, which sets them
//! without a rebuild.

use gpgpu_core::Result;

/// Knobs of the exact GPU transform. The defaults suit large grids; tests shrink the bands to
/// exercise deep merge trees on small ones, and `GPGPU_EDT_TUNING` (see [`Tuning::from_env`])
/// sets them without a rebuild, for sweeps on real hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Target sites per envelope band (rounded to an even count; at most 256 bands a line).
    pub band: u32,
    /// Elements per band of the first pass's scan.
    pub scan_band: u32,
    /// Workgroup memory an envelope workgroup aims at, in bytes (more lines per workgroup
    /// coalesce better along y and z, fewer let more workgroups share a multiprocessor). A line
    /// that alone needs more still gets a workgroup to itself, up to the adapter's limit.
    pub workgroup_bytes: u32,
    /// A line whose values and stacks would take more workgroup memory than this keeps them in
    /// global memory instead: one such line to a workgroup leaves too few workgroups resident.
    /// On an H100 that made the x pass of 4096^2 almost twice as fast (BENCHMARKS.md); a line of
    /// 2048 takes 15 KiB, one of 512 about 4 KiB.
    pub global_bytes: u32,
    /// Keep envelope values and stacks in global memory even where workgroup memory would do.
    pub force_global: bool,
    /// Search the splits of the merge tree's upper levels (fewer nodes than invocations) with
    /// all of a line's invocations at once, rather than one invocation per node.
    pub parallel_splits: bool,
    /// Jump flooding takes four elements along x per invocation where the width is a multiple
    /// of 4 (`jfa4.wgsl`).
    pub quads: bool,
    /// Jump flooding's quads visit rows (and planes) in residue classes of the step where the
    /// rows a pass reads span more than this many bytes, so that each of them is fetched from
    /// memory about once, not three times (large steps otherwise revisit a row only after the L2
    /// cache has let it go). The default, 12 MiB, is about a quarter of an H100's L2: at 4096^2
    /// the order speeds up the passes of steps 2048 and 1024 and leaves smaller steps in the
    /// natural order, where it no longer pays.
    pub jfa_rows_span: u32,
    /// Jump flooding's workgroup, in quads along x and rows (`jfa_wgx=N`, `jfa_wgy=N`: powers
    /// of two, at most 256 invocations in all). One given alone makes the other fill 256
    /// invocations; neither: 256x1 in 2D and 16x16 in 3D, the fastest shapes timed on an H100.
    pub jfa_workgroup: [Option<u32>; 2],
    /// Jump flooding's quads run a pass in the natural row order backwards (last workgroup
    /// first) where the pass before ran forwards in that order, so that it starts on the rows
    /// the pass before wrote last, which the L2 cache still holds (`jfa_back=0|1`).
    pub jfa_back: bool,
    /// The exact transform's envelope passes over a volume first try each element's sites up
    /// to this many positions away, and build envelopes only in workgroups where that does not
    /// settle every element; 0: envelopes always. 32 by default: it settles scattered seeds as
    /// a larger radius does, and on a shell of seeds, where an element far from it costs a
    /// probe per position of distance, it gives up sooner.
    pub brute: u32,
    /// The same for 2D grids. 0 by default: on an H100 the brute force halved the time of
    /// 512x512x64 but slowed 2048^2 (BENCHMARKS.md has the figures).
    pub brute_2d: u32,
}

impl Default for Tuning {
    fn default() -> Self {
        // From H100 sweeps: band 16 with 16 KiB workgroups was the fastest or within 10% of it
        // on every benchmarked grid (band 32 / 32 KiB was up to 2x slower on 2048^2 and
        // 512x512x64).
        Self {
            band: 16,
            scan_band: 32,
            workgroup_bytes: 16 << 10,
            global_bytes: 8 << 10,
            force_global: false,
            parallel_splits: true,
            quads: true,
            jfa_rows_span: 12 << 20,
            jfa_workgroup: [None, None],
            jfa_back: true,
            brute: 32,
            brute_2d: 0,
        }
    }
}

impl Tuning {
    /// The defaults, overridden by `GPGPU_EDT_TUNING` (see [`Tuning::parse`]) where it is set.
    pub fn from_env() -> Result<Self> {
        crate::tuning::from_env()
    }

    /// The defaults, overridden by a comma list of `band=N`, `scan_band=N`, `workgroup_bytes=N`,
    /// `global_bytes=N`, `global=0|1`, `parallel=0|1`, `quads=0|1`, `jfa_rows_span=N`, `jfa_wgx=N`, `jfa_wgy=N`,
    /// `jfa_back=0|1`, `brute=N` and `brute2d=N`.
    pub fn parse(spec: &str) -> Result<Self> {
        crate::tuning::parse(spec)
    }
}

impl crate::tuning::Knobs for Tuning {
    const VAR: &'static str = "GPGPU_EDT_TUNING";
    const WHAT: &'static str = "edt tuning";
    const EXPECTED: &'static str = "band=N, scan_band=N, workgroup_bytes=N, global_bytes=N, global=0|1, parallel=0|1, quads=0|1, jfa_rows_span=N, jfa_wgx=N, jfa_wgy=N (powers of two to 256), jfa_back=0|1, brute=N or brute2d=N";

    fn set(&mut self, key: &str, v: u32) -> bool {
        match key {
            "band" if v >= 1 => self.band = v,
            "scan_band" if v >= 1 => self.scan_band = v,
            "workgroup_bytes" => self.workgroup_bytes = v,
            "global_bytes" => self.global_bytes = v,
            "global" if v <= 1 => self.force_global = v == 1,
            "parallel" if v <= 1 => self.parallel_splits = v == 1,
            "quads" if v <= 1 => self.quads = v == 1,
            "jfa_rows_span" => self.jfa_rows_span = v,
            "jfa_wgx" if v.is_power_of_two() && v <= 256 => self.jfa_workgroup[0] = Some(v),
            "jfa_wgy" if v.is_power_of_two() && v <= 256 => self.jfa_workgroup[1] = Some(v),
            "jfa_back" if v <= 1 => self.jfa_back = v == 1,
            "brute" if v <= MAX_BRUTE => self.brute = v,
            "brute2d" if v <= MAX_BRUTE => self.brute_2d = v,
            _ => return false,
        }
        true
    }
}

/// The largest `brute` offset (a line's positions fit u16).
const MAX_BRUTE: u32 = u16::MAX as u32;
