//! The spatial hash grid on the GPU.

use gpgpu_core::{BindingSpec, Buffer, Error, Gpu, Kernel, KernelSpec, Recorder, Result, Value};

use super::{GridSpec, HashGridParams, WG, cpu};
use crate::sort::{SortOptions, SortPlan, Sorter};

const GRID: KernelSpec<'static> = KernelSpec::new(
    "kernels/hash/grid.wgsl",
    include_str!("wgsl/grid.wgsl"),
    "cells_of",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<HashGridParams>("grid"),
    BindingSpec::read::<[f32; 4]>("points"),
    BindingSpec::read_write::<u32>("keys"),
    BindingSpec::read::<u32>("order"),
    BindingSpec::read_write::<[u32; 2]>("hash_ranges"),
    BindingSpec::read_write::<[f32; 4]>("sorted"),
]);

const ENTRIES: [&str; 3] = ["cells_of", "ranges_of", "gather"];

fn with_spec<R>(entry: &str, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    f(&GRID.entry(entry).constants(&[("WG", Value::U32(WG))]))
}

/// Calls `f` with the spec of every kernel that builds a grid.
pub fn for_each_spec(mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>) -> Result<()> {
    for e in ENTRIES {
        with_spec(e, &mut f)?;
    }
    Ok(())
}

/// Builds spatial hash grids on one Gpu.
#[derive(Debug)]
pub struct GridBuilder {
    gpu: Gpu,
    sorter: Sorter,
}

struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
}

/// A prepared grid over a buffer of points; record it into any number of submits (each run
/// bins the points the buffer holds then).
pub struct GridPlan {
    spec: GridSpec,
    n: usize,
    params: Buffer<HashGridParams>,
    keys: Buffer<u32>,
    order: Buffer<u32>,
    ranges: Buffer<[u32; 2]>,
    sorted: Buffer<[f32; 4]>,
    cells: Option<Pass>,
    sort: SortPlan,
    after: Vec<Pass>,
}

impl std::fmt::Debug for GridPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridPlan")
            .field("spec", &self.spec)
            .field("n", &self.n)
            .field("sort", &self.sort)
            .finish()
    }
}

impl GridPlan {
    /// Records the build into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        rec.clear(&self.ranges);
        let n = self.n as u64;
        if let Some(p) = &self.cells {
            rec.dispatch_1d(&p.kernel, &[&p.bind], n)?;
        }
        self.sort.record(rec)?;
        for p in &self.after {
            rec.dispatch_1d(&p.kernel, &[&p.bind], n)?;
        }
        Ok(())
    }

    /// The grid's layout.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// The `HashGrid` uniform of `kernels/hash/neighbors.wgsl`.
    pub fn params(&self) -> &Buffer<HashGridParams> {
        &self.params
    }

    /// The sorted points' table entries, ascending.
    pub fn cells(&self) -> &Buffer<u32> {
        &self.keys
    }

    /// The sorted points' indices in the input.
    pub fn order(&self) -> &Buffer<u32> {
        &self.order
    }

    /// Per table entry, `[start, end)` of its sorted points (the include's `hash_ranges`).
    pub fn ranges(&self) -> &Buffer<[u32; 2]> {
        &self.ranges
    }

    /// The points in sorted order (one stale point for an empty grid).
    pub fn sorted(&self) -> &Buffer<[f32; 4]> {
        &self.sorted
    }

    /// The sort inside the build.
    pub fn sort_plan(&self) -> &SortPlan {
        &self.sort
    }

    /// Reads the grid back (after the recorder holding this plan ran).
    pub fn read(&self) -> Result<cpu::Grid> {
        Ok(cpu::Grid {
            cells: self.keys.read_blocking()?,
            order: self.order.read_blocking()?,
            ranges: self.ranges.read_blocking()?,
            sorted: self.sorted.read_blocking()?[..self.n].to_vec(),
        })
    }
}

impl GridBuilder {
    /// A builder with the Gpu's default sorter.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Self::with_sorter(Sorter::new(gpu)?)
    }

    /// A builder that sorts with `sorter` (its algorithm, tuning and subgroups).
    pub fn with_sorter(sorter: Sorter) -> Result<Self> {
        Ok(Self {
            gpu: sorter.gpu().clone(),
            sorter,
        })
    }

    /// Prepares the grid of `points` (xyz; w travels along) laid out by `spec`.
    pub fn plan(&self, points: &Buffer<[f32; 4]>, spec: &GridSpec) -> Result<GridPlan> {
        spec.check()?;
        let gpu = &self.gpu;
        let n = points.len();
        let entries = spec.entries();
        if entries > Buffer::<[u32; 2]>::max_len(gpu) as u64 {
            return Err(Error::invalid(format!(
                "hash grid of {entries} cells: past the largest buffer of ranges, {}",
                Buffer::<[u32; 2]>::max_len(gpu)
            )));
        }
        let params = Buffer::from_slice(gpu, &[spec.params(n)])?;
        let keys = Buffer::<u32>::zeroed_labelled(gpu, "hash grid cells", n)?;
        let order = Buffer::<u32>::zeroed_labelled(gpu, "hash grid order", n)?;
        let ranges =
            Buffer::<[u32; 2]>::zeroed_labelled(gpu, "hash grid ranges", entries as usize)?;
        // One point at least, so that a kernel of one's own can bind it for any n.
        let sorted = Buffer::<[f32; 4]>::zeroed_labelled(gpu, "hash grid points", n.max(1))?;
        let opts = SortOptions::for_max_key((entries - 1) as u32);
        let sort = self.sorter.plan_argsort(&keys, &order, &opts)?;
        let mut passes = Vec::new();
        if n > 0 {
            for e in ENTRIES {
                let kernel = with_spec(e, |s| gpu.kernel(s))?;
                let bind = kernel.bind(&[
                    params.binding(),
                    points.binding(),
                    keys.binding(),
                    order.binding(),
                    ranges.binding(),
                    sorted.binding(),
                ])?;
                passes.push(Pass { kernel, bind });
            }
        }
        let mut it = passes.into_iter();
        let cells = it.next();
        Ok(GridPlan {
            spec: *spec,
            n,
            params,
            keys,
            order,
            ranges,
            sorted,
            cells,
            sort,
            after: it.collect(),
        })
    }

    /// Uploads `points`, builds their grid and reads it back.
    pub fn build(&self, points: &[[f32; 4]], spec: &GridSpec) -> Result<cpu::Grid> {
        let p = Buffer::from_slice(&self.gpu, points)?;
        let plan = self.plan(&p, spec)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        plan.read()
    }
}
