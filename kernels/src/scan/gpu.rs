//! The scans on the GPU: reduce-then-scan and the chained scan's kernels, plans and compaction.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::{CARRY, COMPACT, INCLUSIVE, PREDICATE, ScanKind, TOTAL, Tuning, WG, workgroup_bytes};
use crate::element::{ElemKind, Element};

gpgpu_core::host_struct! {
    /// The parameters of one pass (`Params` in scan.wgsl).
    struct Params {
        n: u32,
        flags: u32,
        group_size: u32,
        max_dim: u32,
        groups: u32,
        n4: u32,
        row_len: u32,
        row_tiles: u32,
    }
}

gpgpu_core::host_struct! {
    /// The shape of a batched transpose (`Dims` in transpose.wgsl).
    struct Dims {
        rows: u32,
        cols: u32,
        tiles_r: u32,
        tiles_c: u32,
        groups: u32,
        pad0: u32,
        pad1: u32,
        pad2: u32,
    }
}

/// The scan's bindings over elements of `T`.
const fn bindings<T: gpgpu_core::GpuType>() -> [BindingSpec<'static>; 7] {
    [
        BindingSpec::read::<T>("src"),
        BindingSpec::read_write::<T>("dst"),
        BindingSpec::read::<T>("carry"),
        BindingSpec::read_write::<u32>("totals"),
        BindingSpec::uniform::<Params>("p"),
        BindingSpec::read_write::<u32>("status"),
        BindingSpec::read::<[u32; 4]>("src4"),
    ]
}

/// Every pass of every scan, one module: the element type and the workgroup scan are included
/// before it.
const SCAN: KernelSpec<'static> = KernelSpec::new(
    "kernels/scan/scan.wgsl",
    include_str!("wgsl/scan.wgsl"),
    "reduce_blocks",
)
.lib(&crate::SHADERS)
// SAFETY: the scan kernels index their tile and workgroup arrays by lane, subgroup and tile
// slot, below the array lengths; every loop runs a fixed count or, in the look-back, gives up
// after SPINS polls (the fallback that cannot deadlock).
.options(unsafe { KernelOptions::DEFAULT.unchecked() });

/// The batched transpose that takes a scan along any axis to one along the last and back.
const TRANSPOSE: KernelSpec<'static> = KernelSpec::new(
    "kernels/scan/transpose.wgsl",
    include_str!("wgsl/transpose.wgsl"),
    "transpose",
)
.lib(&crate::SHADERS);

/// The transpose's side of a tile (`SIDE` in transpose.wgsl).
const SIDE: u64 = 16;

/// Compiles and caches the scan kernels of one Gpu.
pub struct Scanner {
    gpu: Gpu,
    subgroups: bool,
    tuning: Tuning,
    dummy_read: Buffer<u32>,
    dummy_write: Buffer<u32>,
    dummy_status: Buffer<u32>,
    // Stands in for the vec4 view of an input of fewer than four elements.
    dummy_vec4: Buffer<u32>,
}

impl std::fmt::Debug for Scanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scanner")
            .field("subgroups", &self.subgroups)
            .field("tuning", &self.tuning)
            .finish()
    }
}
struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    groups: u64,
    // A uniform the bind group uses, where the plan does not hold it otherwise.
    _params: Option<gpgpu_core::wgpu::Buffer>,
}

impl Pass {
    fn record(&self, rec: &mut Recorder) -> Result<()> {
        let wg = self.kernel.workgroup_len() as u64;
        rec.dispatch_1d(&self.kernel, &[&self.bind], self.groups * wg)
    }
}

/// A prepared scan along one axis of an N-D array ([`Scanner::plan_axis`]); record it into any
/// number of submits.
pub struct AxisScanPlan {
    plan: ScanPlan,
    // Into (outer, inner, len) before the scan and back after it; none along the last axis.
    transposes: Vec<Pass>,
    // The transposed input and its scan.
    _tmp: Vec<gpgpu_core::wgpu::Buffer>,
}

impl std::fmt::Debug for AxisScanPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AxisScanPlan")
            .field("scan", &self.plan)
            .field("transposed", &!self.transposes.is_empty())
            .finish()
    }
}

impl AxisScanPlan {
    /// Records the transposes (where there are any) and the scan into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        match &self.transposes[..] {
            [there, back] => {
                there.record(rec)?;
                self.plan.record(rec)?;
                back.record(rec)
            }
            _ => self.plan.record(rec),
        }
    }

    /// Dispatches per record.
    pub fn pass_count(&self) -> usize {
        self.plan.pass_count() + self.transposes.len()
    }
}

/// A prepared scan; record it into any number of submits.
pub struct ScanPlan {
    passes: Vec<Pass>,
    // The chained scan's tile states, zeroed before every run.
    status: Option<Buffer<u32>>,
    totals: Buffer<u32>,
    len: usize,
    // Level buffers and parameters the bind groups use, held for clarity of ownership.
    _keep: Vec<gpgpu_core::wgpu::Buffer>,
}

impl std::fmt::Debug for ScanPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScanPlan")
            .field("len", &self.len)
            .field("passes", &self.passes.len())
            .finish()
    }
}

impl ScanPlan {
    /// Records the passes into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        if let Some(s) = &self.status {
            rec.clear(s);
        }
        for p in &self.passes {
            p.record(rec)?;
        }
        Ok(())
    }

    /// Dispatches per record.
    pub fn pass_count(&self) -> usize {
        self.passes.len()
    }

    /// Whether this plan is the chained scan with decoupled look-back (one pass).
    pub fn is_chained(&self) -> bool {
        self.status.is_some()
    }

    /// Four words: the bits of the grand total (in the element type), then (for compaction) the
    /// indirect-dispatch arguments.
    pub fn totals(&self) -> &Buffer<u32> {
        &self.totals
    }

    /// Reads the grand total back (after the recorder holding this plan ran).
    pub fn read_total<T: Element>(&self) -> Result<T> {
        Ok(T::from_bits(self.totals.read_blocking()?[0]))
    }
}

impl Scanner {
    /// A scanner using subgroup operations where the adapter has them.
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Self::build(
            gpu,
            crate::reduce::subgroups_usable(gpu, WG),
            Tuning::from_env()?,
        )
    }

    /// A scanner with these knobs.
    pub fn with_tuning(gpu: &Gpu, tuning: Tuning) -> Result<Self> {
        Self::build(gpu, crate::reduce::subgroups_usable(gpu, WG), tuning)
    }

    /// A scanner that uses workgroup memory only, even where subgroups exist.
    pub fn without_subgroups(gpu: &Gpu) -> Result<Self> {
        Self::build(gpu, false, Tuning::from_env()?)
    }

    pub(super) fn build(gpu: &Gpu, subgroups: bool, tuning: Tuning) -> Result<Self> {
        if !crate::tuning::ITEMS.contains(&tuning.items) {
            return Err(Error::invalid(format!(
                "scan tuning: {} elements per invocation is out of range: 1 to 32",
                tuning.items
            )));
        }
        let bytes = workgroup_bytes(tuning, subgroups);
        let limit = gpu.limits().max_compute_workgroup_storage_size as u64;
        if bytes > limit {
            return Err(Error::invalid(format!(
                "scan tuning: items={} stages {bytes} bytes of workgroup memory a tile, past this adapter's max_compute_workgroup_storage_size of {limit}",
                tuning.items
            )));
        }
        Ok(Self {
            gpu: gpu.clone(),
            subgroups,
            tuning,
            dummy_read: Buffer::zeroed(gpu, 4)?,
            dummy_write: Buffer::zeroed(gpu, 4)?,
            dummy_status: Buffer::zeroed(gpu, 4)?,
            dummy_vec4: Buffer::zeroed(gpu, 4)?,
        })
    }

    /// Its knobs.
    pub fn tuning(&self) -> Tuning {
        self.tuning
    }

    /// Whether this scanner's kernels use subgroup operations.
    pub fn uses_subgroups(&self) -> bool {
        self.subgroups
    }

    fn with_spec<R>(&self, elem: ElemKind, entry: &str, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
        with_spec(self.subgroups, self.tuning, elem, entry, f)
    }

    fn kernel(&self, elem: ElemKind, entry: &str) -> Result<Kernel> {
        self.with_spec(elem, entry, |spec| self.gpu.kernel(spec))
    }

    /// Prepares a scan of `input` into `output` (same length, another buffer).
    pub fn plan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
    ) -> Result<ScanPlan> {
        self.build_plan(input, output, kind, None, input.len())
    }

    /// Prepares a scan of each row of `row_len` consecutive elements on its own (a segmented
    /// scan of fixed-length rows: NumPy's `cumsum` along the last axis of a C-order array of
    /// `input.len() / row_len` rows). No carry crosses from a row into the next; every element
    /// is still read twice and written once, and a row longer than a tile is cut into tiles
    /// as a whole input is. The plan's totals are not written for more than one row.
    pub fn plan_rows<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
        row_len: usize,
    ) -> Result<ScanPlan> {
        if row_len == 0 || input.len() % row_len != 0 {
            return Err(Error::invalid(format!(
                "a scan of rows of {row_len} elements over {} elements: the length must be a \
                 positive divisor of the input's",
                input.len()
            )));
        }
        self.build_plan(input, output, kind, None, row_len)
    }

    /// Prepares a scan along axis `axis` of the C-order array of shape `shape` in `input`
    /// (NumPy's `cumsum(x, axis)`, or its exclusive twin): each lane along that axis is scanned
    /// on its own. Along the last axis it is [`Scanner::plan_rows`]; along another, the array
    /// is viewed as `(outer, len, inner)`, transposed to `(outer, inner, len)` (coalesced
    /// 16 x 16 tiles in workgroup memory), scanned as rows of `len`, and transposed back, all
    /// in one record: two more reads and writes of the array than a scan along the last axis,
    /// every pass coalesced and spread over the whole GPU whatever the shape.
    pub fn plan_axis<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        shape: &[usize],
        axis: usize,
        kind: ScanKind,
    ) -> Result<AxisScanPlan> {
        let n: usize = shape.iter().product();
        if n != input.len() {
            return Err(Error::invalid(format!(
                "a scan of shape {shape:?} ({n} elements) over a buffer of {}",
                input.len()
            )));
        }
        if axis >= shape.len() {
            return Err(Error::invalid(format!(
                "a scan along axis {axis} of a {}D array",
                shape.len()
            )));
        }
        let len = shape[axis];
        let inner: usize = shape[axis + 1..].iter().product();
        if inner <= 1 || n == 0 {
            let plan = self.build_plan(input, output, kind, None, len.max(1))?;
            return Ok(AxisScanPlan {
                plan,
                transposes: Vec::new(),
                _tmp: Vec::new(),
            });
        }
        let outer = n / (len * inner);
        let gpu = &self.gpu;
        let a = Buffer::<T>::zeroed(gpu, n)?;
        let b = Buffer::<T>::zeroed(gpu, n)?;
        let file = elem_file(T::KIND);
        let there = self.transpose_pass(file, input, &a, outer, len, inner)?;
        let plan = self.build_plan(&a, &b, kind, None, len)?;
        let back = self.transpose_pass(file, &b, output, outer, inner, len)?;
        Ok(AxisScanPlan {
            plan,
            transposes: vec![there, back],
            _tmp: vec![a.raw().clone(), b.raw().clone()],
        })
    }

    /// Uploads `data` (C order, of `shape`), scans it along `axis` and reads the result back.
    pub fn scan_axis_slice<T: Element>(
        &self,
        data: &[T],
        shape: &[usize],
        axis: usize,
        kind: ScanKind,
    ) -> Result<Vec<T>> {
        let input = Buffer::from_slice(&self.gpu, data)?;
        let output = Buffer::<T>::zeroed(&self.gpu, data.len())?;
        let plan = self.plan_axis(&input, &output, shape, axis, kind)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        output.read_blocking()
    }

    /// The pass that writes each of the `batch` matrices of `rows x cols` in `src` transposed
    /// into `dst`, elements of `T` as the WGSL file `elem` declares `E`.
    fn transpose_pass<T: gpgpu_core::GpuType>(
        &self,
        elem: &str,
        src: &Buffer<T>,
        dst: &Buffer<T>,
        batch: usize,
        rows: usize,
        cols: usize,
    ) -> Result<Pass> {
        let kernel = with_transpose_spec::<T, _>(elem, |spec| self.gpu.kernel(spec))?;
        let (tiles_r, tiles_c) = ((rows as u64).div_ceil(SIDE), (cols as u64).div_ceil(SIDE));
        let groups = batch as u64 * tiles_r * tiles_c;
        let dims = Buffer::from_slice(
            &self.gpu,
            &[Dims {
                rows: rows as u32,
                cols: cols as u32,
                tiles_r: tiles_r as u32,
                tiles_c: tiles_c as u32,
                groups: u32::try_from(groups).map_err(|_| {
                    Error::invalid(format!(
                        "a transpose of {batch} matrices of {rows} x {cols} takes {groups} workgroups, past 32-bit indices"
                    ))
                })?,
                pad0: 0,
                pad1: 0,
                pad2: 0,
            }],
        )?;
        let bind = kernel.bind(&[src.binding(), dst.binding(), dims.binding()])?;
        Ok(Pass {
            kernel,
            bind,
            groups,
            _params: Some(dims.raw().clone()),
        })
    }

    /// Scans `input` into `output`, blocking until done.
    pub fn scan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
    ) -> Result<()> {
        let plan = self.plan(input, output, kind)?;
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        Ok(())
    }

    /// Uploads `data`, scans it and reads the result back.
    pub fn scan_slice<T: Element>(&self, data: &[T], kind: ScanKind) -> Result<Vec<T>> {
        let input = Buffer::from_slice(&self.gpu, data)?;
        let output = Buffer::<T>::zeroed(&self.gpu, data.len())?;
        self.scan(&input, &output, kind)?;
        output.read_blocking()
    }

    /// Prepares a compaction of `flags` whose indirect arguments suit kernels of `group_size`
    /// invocations per workgroup.
    pub fn compact_plan(&self, flags: &Buffer<u32>, group_size: u32) -> Result<Compaction> {
        if group_size == 0 {
            return Err(Error::invalid("compaction: group_size must be at least 1"));
        }
        let indices = Buffer::<u32>::zeroed(&self.gpu, flags.len())?;
        let n = flags.len();
        let plan = self.build_plan(flags, &indices, ScanKind::Exclusive, Some(group_size), n)?;
        Ok(Compaction {
            plan,
            indices,
            group_size,
        })
    }

    /// Compacts `flags`, blocking until done.
    pub fn compact(&self, flags: &Buffer<u32>, group_size: u32) -> Result<Compaction> {
        let c = self.compact_plan(flags, group_size)?;
        let mut rec = self.gpu.recorder();
        c.record(&mut rec)?;
        rec.run()?;
        Ok(c)
    }

    fn build_plan<T: Element>(
        &self,
        input: &Buffer<T>,
        output: &Buffer<T>,
        kind: ScanKind,
        compact: Option<u32>,
        row_len: usize,
    ) -> Result<ScanPlan> {
        let n = input.len();
        if output.len() != n {
            return Err(Error::invalid(format!(
                "scan of {n} elements into a buffer of {}",
                output.len()
            )));
        }
        if input.raw() == output.raw() {
            return Err(Error::invalid(
                "scan input and output must be different buffers",
            ));
        }
        let tile = self.tuning.tile();
        if n as u64 > u32::MAX as u64 - tile {
            return Err(Error::invalid(format!(
                "scan of {n} elements: at most {} (32-bit indices)",
                u32::MAX as u64 - tile
            )));
        }
        let gpu = &self.gpu;
        let totals = Buffer::from_slice(gpu, &[0u32, 0, 1, 1])?;
        if n == 0 {
            return Ok(ScanPlan {
                passes: Vec::new(),
                status: None,
                totals,
                len: n,
                _keep: Vec::new(),
            });
        }
        let max_dim = gpu.limits().max_compute_workgroups_per_dimension;
        let pred = if compact.is_some() { PREDICATE } else { 0 };
        let last_flags = pred
            | if compact.is_some() { COMPACT } else { 0 }
            | if kind == ScanKind::Inclusive {
                INCLUSIVE
            } else {
                0
            };
        if row_len == 0 || n % row_len != 0 {
            return Err(Error::invalid(format!(
                "scan of rows of {row_len} elements over {n} elements"
            )));
        }
        let rows = (n / row_len) as u64;
        // The grand total means something for one row only (and one workgroup writes it).
        let total = if rows == 1 { TOTAL } else { 0 };
        let groups = (n as u64).div_ceil(tile);
        let chained = self.tuning.lookback && T::KIND != ElemKind::F32 && groups > 1 && rows == 1;
        let status = if chained {
            Some(Buffer::<u32>::zeroed(gpu, 1 + 2 * groups as usize)?)
        } else {
            None
        };

        // The row length at each level: level l + 1 has a tile sum per tile of level l, row by
        // row, so its rows are as many, each as long as a row of level l has tiles.
        let mut row_lens = vec![row_len as u64];
        while let Some(&last) = row_lens.last().filter(|&&l| l > tile) {
            row_lens.push(last.div_ceil(tile));
        }
        let lens: Vec<u64> = row_lens.iter().map(|&l| rows * l).collect();
        let top = if chained { 0 } else { lens.len() - 1 };
        // Level l >= 1 holds the tile sums of level l - 1 (sums[l - 1]) and their exclusive scan
        // (prefix[l - 1]).
        let mut sums = Vec::new();
        let mut prefix = Vec::new();
        for &l in &lens[1..=top] {
            sums.push(Buffer::<T>::zeroed(gpu, l as usize)?);
            prefix.push(Buffer::<T>::zeroed(gpu, l as usize)?);
        }
        let mut passes = Vec::new();
        let mut keep = Vec::new();
        let mut push = |kernel: &Kernel,
                        src: &Buffer<T>,
                        dst: &Buffer<T>,
                        carry: Option<&Buffer<T>>,
                        flags: u32,
                        level: usize|
         -> Result<()> {
            let (n, row_len) = (lens[level], row_lens[level]);
            let row_tiles = row_len.div_ceil(tile).max(1);
            let groups = rows * row_tiles;
            // Whole vec4s of src; the vec4 view covers those only (a binding of fewer than 16
            // bytes would not validate).
            let n4 = n / 4;
            let params = Buffer::from_slice(
                gpu,
                &[Params {
                    n: n as u32,
                    flags,
                    group_size: if flags & TOTAL != 0 {
                        compact.unwrap_or(0)
                    } else {
                        0
                    },
                    max_dim,
                    groups: groups as u32,
                    n4: n4 as u32,
                    row_len: row_len as u32,
                    row_tiles: row_tiles as u32,
                }],
            )?;
            let carry = carry
                .map(|c| c.binding())
                .unwrap_or_else(|| self.dummy_read.bytes_binding());
            let out = if flags & TOTAL != 0 {
                &totals
            } else {
                &self.dummy_write
            };
            let src4 = if n4 > 0 {
                src.binding_range(0, 4 * n4 as usize)?
            } else {
                self.dummy_vec4.bytes_binding()
            };
            let bind = kernel.bind(&[
                src.binding(),
                dst.binding(),
                carry,
                out.binding(),
                params.binding(),
                status.as_ref().unwrap_or(&self.dummy_status).binding(),
                src4,
            ])?;
            passes.push(Pass {
                kernel: kernel.clone(),
                bind,
                groups,
                _params: None,
            });
            keep.push(params.raw().clone());
            Ok(())
        };

        if chained {
            let k = self.kernel(T::KIND, "chained")?;
            push(&k, input, output, None, last_flags | TOTAL, 0)?;
        } else {
            let reduce = self.kernel(T::KIND, "reduce_blocks")?;
            let down = self.kernel(T::KIND, "downsweep")?;
            for l in 0..top {
                let src = if l == 0 { input } else { &sums[l - 1] };
                push(
                    &reduce,
                    src,
                    &sums[l],
                    None,
                    if l == 0 { pred } else { 0 },
                    l,
                )?;
            }
            if top == 0 {
                push(&down, input, output, None, last_flags | total, 0)?;
            } else {
                push(&down, &sums[top - 1], &prefix[top - 1], None, total, top)?;
                for l in (1..top).rev() {
                    push(
                        &down,
                        &sums[l - 1],
                        &prefix[l - 1],
                        Some(&prefix[l]),
                        CARRY,
                        l,
                    )?;
                }
                push(
                    &down,
                    input,
                    output,
                    Some(&prefix[0]),
                    last_flags | CARRY,
                    0,
                )?;
            }
        }
        keep.extend(sums.iter().chain(&prefix).map(|b| b.raw().clone()));
        Ok(ScanPlan {
            passes,
            status,
            totals,
            len: n,
            _keep: keep,
        })
    }
}

/// Calls `f` with the spec of `entry` over `elem`: the one place the scan's kernels are
/// declared, for the scanner and for the test that validates every variant.
fn with_spec<R>(
    subgroups: bool,
    tuning: Tuning,
    elem: ElemKind,
    entry: &str,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let (e, b) = match elem {
        ElemKind::F32 => (elem_file(elem), bindings::<f32>()),
        ElemKind::I32 => (elem_file(elem), bindings::<i32>()),
        ElemKind::U32 => (elem_file(elem), bindings::<u32>()),
    };
    // src4 is src's vec4 view.
    let b = b.map(|s| match (s.name, elem) {
        ("src4", ElemKind::F32) => BindingSpec::read::<[f32; 4]>("src4"),
        ("src4", ElemKind::I32) => BindingSpec::read::<[i32; 4]>("src4"),
        _ => s,
    });
    let includes = [
        e,
        if subgroups {
            "kernels/scan/wg_subgroup.wgsl"
        } else {
            "kernels/scan/wg_tree.wgsl"
        },
    ];
    // Lengths of private and function arrays: WGSL takes no override there.
    let defines = [
        ("ITEMS", Value::U32(tuning.items)),
        ("LOOK", Value::U32(tuning.window)),
    ];
    let constants = [("WG", Value::U32(WG)), ("SPINS", Value::U32(tuning.spins))];
    f(&SCAN
        .entry(entry)
        .bindings(&b)
        .includes(&includes)
        .defines(&defines)
        .constants(&constants))
}

/// Calls `f` with the spec of every scan kernel (every element type and entry point) for
/// `subgroups` and `tuning`.
pub fn for_each_spec(
    subgroups: bool,
    tuning: Tuning,
    mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>,
) -> Result<()> {
    for elem in [ElemKind::F32, ElemKind::I32, ElemKind::U32] {
        for entry in ["reduce_blocks", "downsweep", "chained"] {
            with_spec(subgroups, tuning, elem, entry, &mut f)?;
        }
    }
    with_transpose_spec::<f32, _>(elem_file(ElemKind::F32), &mut f)?;
    with_transpose_spec::<i32, _>(elem_file(ElemKind::I32), &mut f)?;
    with_transpose_spec::<u32, _>(elem_file(ElemKind::U32), &mut f)?;
    Ok(())
}

/// The WGSL file declaring the element type `E` as `elem`.
fn elem_file(elem: ElemKind) -> &'static str {
    match elem {
        ElemKind::F32 => "kernels/scan/elem_f32.wgsl",
        ElemKind::I32 => "kernels/scan/elem_i32.wgsl",
        ElemKind::U32 => "kernels/scan/elem_u32.wgsl",
    }
}

/// Calls `f` with the spec of the batched transpose over elements of `T`, which the WGSL file
/// `elem` declares as `E`.
fn with_transpose_spec<T: gpgpu_core::GpuType, R>(
    elem: &str,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let b = transpose_bindings::<T>();
    f(&TRANSPOSE.bindings(&b).includes(&[elem]))
}

/// The transpose's bindings over elements of `T`.
const fn transpose_bindings<T: gpgpu_core::GpuType>() -> [BindingSpec<'static>; 3] {
    [
        BindingSpec::read::<T>("src"),
        BindingSpec::read_write::<T>("dst"),
        BindingSpec::uniform::<Dims>("d"),
    ]
}

/// A prepared compaction: the indices of the set flags, their count, and indirect arguments.
pub struct Compaction {
    plan: ScanPlan,
    indices: Buffer<u32>,
    group_size: u32,
}

impl std::fmt::Debug for Compaction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Compaction")
            .field("len", &self.plan.len)
            .field("group_size", &self.group_size)
            .finish()
    }
}

impl Compaction {
    /// Where the indirect arguments start in [`Compaction::totals`].
    pub const ARGS_OFFSET: usize = 1;

    /// Records the compaction into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        self.plan.record(rec)
    }

    /// The indices of the set flags, ascending; entries past the count are stale.
    pub fn indices(&self) -> &Buffer<u32> {
        &self.indices
    }

    /// Four words: the count, then the indirect-dispatch arguments `[x, y, z]` (at
    /// [`Compaction::ARGS_OFFSET`]). Bind it to read the count in a kernel.
    pub fn totals(&self) -> &Buffer<u32> {
        self.plan.totals()
    }

    /// Dispatches per record.
    pub fn pass_count(&self) -> usize {
        self.plan.pass_count()
    }

    /// The workgroup size the indirect arguments were computed for.
    pub fn group_size(&self) -> u32 {
        self.group_size
    }

    /// Records `kernel` dispatched over the set elements only, with the arguments the GPU wrote.
    /// The kernel recovers its element with `gpgpu_linear_index` and must check it against the
    /// count (the grid may be folded into 2D and its last workgroup is partial).
    pub fn dispatch(
        &self,
        rec: &mut Recorder,
        kernel: &Kernel,
        bind_groups: &[&gpgpu_core::wgpu::BindGroup],
    ) -> Result<()> {
        if kernel.workgroup_len() != self.group_size {
            return Err(Error::invalid(format!(
                "{}: workgroups of {} invocations, but the arguments were computed for {}",
                kernel.label(),
                kernel.workgroup_len(),
                self.group_size
            )));
        }
        rec.dispatch_indirect(kernel, bind_groups, self.totals(), Self::ARGS_OFFSET)
    }

    /// Reads the count back.
    pub fn read_count(&self) -> Result<u32> {
        Ok(self.totals().read_blocking()?[0])
    }

    /// Reads the indirect arguments back.
    pub fn read_args(&self) -> Result<[u32; 3]> {
        let t = self.totals().read_blocking()?;
        Ok([t[1], t[2], t[3]])
    }

    /// Reads the indices of the set flags back.
    pub fn read_indices(&self) -> Result<Vec<u32>> {
        let count = self.read_count()? as usize;
        let mut v = self.indices.read_blocking()?;
        v.truncate(count);
        Ok(v)
    }
}
