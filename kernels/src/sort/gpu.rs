//! The sort on the GPU: the kernels' specs, the sorter and its plans.

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelOptions, KernelSpec, Recorder, Result, Value,
};

use super::{
    AUTO_ITEMS, Algorithm, GH_GROUPS, GH_ITEMS, Order, SortOptions, Tuning, WG, counter_words,
    workgroup_words,
};
use crate::element::{ElemKind, Element};
use crate::scan::{ScanKind, ScanPlan, Scanner};

gpgpu_core::host_struct! {
    /// The parameters of one dispatch (`Params` in sort.wgsl).
    struct Params {
        n: u32,
        tiles: u32,
        shift: u32,
        width: u32,
        flags: u32,
        kind: u32,
        passes: u32,
        begin: u32,
        end: u32,
        row: u32,
        groups: u32,
        pad: u32,
    }
}

const MAP_IN: u32 = 1;
const MAP_OUT: u32 = 2;
const IOTA: u32 = 4;
const DESC: u32 = 8;

/// The look-back keeps counts in 30 bits.
const ONESWEEP_MAX: usize = (1 << 30) - 1;

const BINDINGS: [BindingSpec<'static>; 8] = [
    BindingSpec::uniform::<Params>("p"),
    // Keys as their bits, whatever their type.
    BindingSpec::storage("src", None, true),
    BindingSpec::storage("dst", None, false),
    BindingSpec::read::<u32>("src_vals"),
    BindingSpec::read_write::<u32>("dst_vals"),
    BindingSpec::read_write::<u32>("status"),
    BindingSpec::read::<u32>("table"),
    BindingSpec::read_write::<u32>("counts"),
];

/// Every entry of the sort, one module; the ranking is included before it.
const SORT: KernelSpec<'static> = KernelSpec::new(
    "kernels/sort/sort.wgsl",
    include_str!("wgsl/sort.wgsl"),
    "onesweep",
)
.lib(&crate::SHADERS)
.bindings(&BINDINGS)
// SAFETY: ranks are a permutation of the tile's slots, digits index 256-entry tables, counter
// words stay below the subgroup count times 128 (CNT is sized for the smallest subgroup) or 8 per
// invocation; every loop runs a fixed count, over a bounded range, or (the look-back) gives up
// after SPINS polls. Every workgroup array is written before it is read.
.options(unsafe { KernelOptions::DEFAULT.uninit_workgroup_memory().unchecked() });

/// The entries of sort.wgsl.
const ENTRIES: [&str; 4] = ["global_hist", "upsweep", "onesweep", "downsweep"];

/// Calls `f` with the spec of `entry`: the one place the sort's kernels are declared, for the
/// sorter and for the test that validates every variant. `subgroup_min` is the smallest
/// subgroup size the ranking must serve (`None`: no subgroups).
fn with_spec<R>(
    subgroup_min: Option<u32>,
    narrow: bool,
    items: u32,
    spins: u32,
    kv: bool,
    entry: &str,
    f: impl FnOnce(&KernelSpec<'_>) -> R,
) -> R {
    let includes = [if subgroup_min.is_some() {
        "kernels/sort/rank_subgroup.wgsl"
    } else {
        "kernels/sort/rank_tree.wgsl"
    }];
    let defines = [
        ("ITEMS", Value::U32(items)),
        ("GH_ITEMS", Value::U32(GH_ITEMS)),
    ];
    let constants = [
        ("WG", Value::U32(WG)),
        ("TILE", Value::U32(WG * items)),
        ("SPINS", Value::U32(spins)),
        ("KV", Value::Bool(kv)),
        ("CNT", Value::U32(counter_words(subgroup_min))),
        // Declared by the subgroup ranking only.
        ("NARROW", Value::Bool(narrow)),
    ];
    let constants = if subgroup_min.is_some() {
        &constants[..]
    } else {
        &constants[..5]
    };
    f(&SORT
        .entry(entry)
        .includes(&includes)
        .defines(&defines)
        .constants(constants))
}

/// Calls `f` with the spec of every sort kernel (every entry, keys alone and with values) for
/// tiles of `items` per invocation, ranked for subgroups of at least `subgroup_min` lanes
/// (`None`: without subgroups), with 4-word ballots and, where `subgroup_min` is at most 32,
/// with 1-word ballots too.
pub fn for_each_spec(
    subgroup_min: Option<u32>,
    items: u32,
    mut f: impl FnMut(&KernelSpec<'_>) -> Result<()>,
) -> Result<()> {
    let narrow: &[bool] = match subgroup_min {
        Some(s) if s <= 32 => &[false, true],
        _ => &[false],
    };
    for &nw in narrow {
        for kv in [false, true] {
            for entry in ENTRIES {
                with_spec(subgroup_min, nw, items, 256, kv, entry, &mut f)?;
            }
        }
    }
    Ok(())
}

/// Compiles and caches the sort's kernels for one Gpu; plans sorts.
pub struct Sorter {
    gpu: Gpu,
    // The smallest subgroup the ranking serves; None: no subgroups.
    subgroup_min: Option<u32>,
    // No subgroup has more than 32 lanes: 1-word ballots.
    narrow: bool,
    tuning: Tuning,
    items: u32,
    scanner: Scanner,
    dummy_read: Buffer<u32>,
    dummy_write: [Buffer<u32>; 4],
}

impl std::fmt::Debug for Sorter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sorter")
            .field("subgroup_min", &self.subgroup_min)
            .field("tuning", &self.tuning)
            .field("items", &self.items)
            .finish()
    }
}

/// Whether the ranking can use subgroups on this adapter: the reduction's rule, at most 128
/// lanes (one ballot), and its counters fitting beside the smallest tile.
fn subgroup_min(gpu: &Gpu) -> Option<u32> {
    let (lo, hi) = gpu.info().subgroup_size?;
    let limit = gpu.limits().max_compute_workgroup_storage_size;
    (crate::reduce::subgroups_usable(gpu, WG)
        && hi <= 128
        && lo >= 4
        && 4 * workgroup_words(1, Some(lo)) <= limit)
        .then_some(lo)
}

struct Pass {
    kernel: Kernel,
    bind: gpgpu_core::wgpu::BindGroup,
    groups: u64,
}

enum Step {
    // Zero the plan's buffer of this index.
    Clear(usize),
    Dispatch(Pass),
    // The plan's scan of the tile counts.
    Scan,
    Copy {
        src: gpgpu_core::wgpu::Buffer,
        dst: gpgpu_core::wgpu::Buffer,
        bytes: u64,
    },
}

/// A prepared sort; record it into any number of submits. It sorts the buffers it was planned
/// for in place, each time it runs.
pub struct SortPlan {
    steps: Vec<Step>,
    cleared: Vec<Buffer<u32>>,
    scan: Option<ScanPlan>,
    len: usize,
    algorithm: Algorithm,
    passes: u32,
    // Temporaries and parameters the bind groups use.
    _keep: Vec<gpgpu_core::wgpu::Buffer>,
}

impl std::fmt::Debug for SortPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SortPlan")
            .field("len", &self.len)
            .field("algorithm", &self.algorithm)
            .field("passes", &self.passes)
            .finish()
    }
}

impl SortPlan {
    /// Records the sort into `rec`.
    pub fn record(&self, rec: &mut Recorder) -> Result<()> {
        for s in &self.steps {
            match s {
                Step::Clear(i) => rec.clear(&self.cleared[*i]),
                Step::Dispatch(p) => {
                    rec.dispatch_1d(&p.kernel, &[&p.bind], p.groups * WG as u64)?
                }
                Step::Scan => {
                    if let Some(plan) = &self.scan {
                        plan.record(rec)?;
                    }
                }
                Step::Copy { src, dst, bytes } => {
                    rec.raw_encoder()
                        .copy_buffer_to_buffer(src, 0, dst, 0, *bytes);
                }
            }
        }
        Ok(())
    }

    /// The algorithm this plan runs (never `Auto`).
    pub fn algorithm(&self) -> Algorithm {
        self.algorithm
    }

    /// Digit passes (0 for fewer than two elements).
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// Dispatches per record.
    pub fn dispatch_count(&self) -> usize {
        self.steps
            .iter()
            .map(|s| match s {
                Step::Dispatch(_) => 1,
                Step::Scan => self.scan.as_ref().map_or(0, |p| p.pass_count()),
                _ => 0,
            })
            .sum()
    }
}

/// What travels with the keys.
#[derive(Clone, Copy)]
enum Payload<'a> {
    None,
    Values(&'a Buffer<u32>),
    Indices(&'a Buffer<u32>),
}

impl Sorter {
    /// A sorter using subgroups where the adapter has usable ones, tuned by
    /// [`Tuning::from_env`].
    pub fn new(gpu: &Gpu) -> Result<Self> {
        Self::build(gpu, subgroup_min(gpu), Tuning::from_env()?)
    }

    /// A sorter with these knobs.
    pub fn with_tuning(gpu: &Gpu, tuning: Tuning) -> Result<Self> {
        Self::build(gpu, subgroup_min(gpu), tuning)
    }

    /// A sorter that ranks in workgroup memory alone, even where subgroups exist.
    pub fn without_subgroups(gpu: &Gpu, tuning: Tuning) -> Result<Self> {
        Self::build(gpu, None, tuning)
    }

    fn build(gpu: &Gpu, subgroup_min: Option<u32>, tuning: Tuning) -> Result<Self> {
        let limit = gpu.limits().max_compute_workgroup_storage_size;
        let fits = |items: u32| 4 * workgroup_words(items, subgroup_min) <= limit;
        let items = match tuning.items {
            0 => (1..=AUTO_ITEMS).rev().find(|&i| fits(i)).ok_or_else(|| {
                Error::invalid(format!(
                    "sort: even tiles of {WG} elements need more workgroup memory than this adapter's max_compute_workgroup_storage_size of {limit}"
                ))
            })?,
            i if i > 32 => {
                return Err(Error::invalid(format!(
                    "sort tuning: {i} elements per invocation is out of range: 1 to 32"
                )));
            }
            i if !fits(i) => {
                return Err(Error::invalid(format!(
                    "sort tuning: items={i} stages {} bytes of workgroup memory a tile, past this adapter's max_compute_workgroup_storage_size of {limit}",
                    4 * workgroup_words(i, subgroup_min)
                )));
            }
            i => i,
        };
        if tuning.spins > 65536 {
            return Err(Error::invalid(
                "sort tuning: spins is out of range: 0 to 65536",
            ));
        }
        let scanner = if subgroup_min.is_some() {
            Scanner::new(gpu)?
        } else {
            Scanner::without_subgroups(gpu)?
        };
        let narrow = subgroup_min.is_some()
            && !tuning.wide_ballots
            && gpu.info().subgroup_size.is_some_and(|(_, hi)| hi <= 32);
        Ok(Self {
            gpu: gpu.clone(),
            subgroup_min,
            narrow,
            tuning,
            items,
            scanner,
            dummy_read: Buffer::zeroed(gpu, 4)?,
            dummy_write: [
                Buffer::zeroed(gpu, 4)?,
                Buffer::zeroed(gpu, 4)?,
                Buffer::zeroed(gpu, 4)?,
                Buffer::zeroed(gpu, 4)?,
            ],
        })
    }

    /// Its knobs.
    pub fn tuning(&self) -> Tuning {
        self.tuning
    }

    /// Elements per invocation (a tile is 256 times this).
    pub fn items(&self) -> u32 {
        self.items
    }

    /// Whether the ranking uses subgroup operations.
    pub fn uses_subgroups(&self) -> bool {
        self.subgroup_min.is_some()
    }

    /// The Gpu it runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The algorithm a sort of `len` elements takes.
    pub fn algorithm_for(&self, len: usize) -> Algorithm {
        let a = match self.tuning.algorithm {
            Algorithm::Auto => Algorithm::ReduceThenScan,
            a => a,
        };
        if len > ONESWEEP_MAX {
            Algorithm::ReduceThenScan
        } else {
            a
        }
    }

    fn kernel(&self, kv: bool, entry: &str) -> Result<Kernel> {
        with_spec(
            self.subgroup_min,
            self.narrow,
            self.items,
            self.tuning.spins,
            kv,
            entry,
            |spec| self.gpu.kernel(spec),
        )
    }

    /// Prepares a sort of `keys` in place.
    pub fn plan<K: Element>(&self, keys: &Buffer<K>, opts: &SortOptions) -> Result<SortPlan> {
        self.build_plan(keys, Payload::None, opts)
    }

    /// Prepares a sort of `keys` in place, `values` moved with them.
    pub fn plan_pairs<K: Element>(
        &self,
        keys: &Buffer<K>,
        values: &Buffer<u32>,
        opts: &SortOptions,
    ) -> Result<SortPlan> {
        self.build_plan(keys, Payload::Values(values), opts)
    }

    /// Prepares a sort of `keys` in place that writes into `indices` where each sorted key was
    /// in the input (an argsort; `indices` is only written).
    pub fn plan_argsort<K: Element>(
        &self,
        keys: &Buffer<K>,
        indices: &Buffer<u32>,
        opts: &SortOptions,
    ) -> Result<SortPlan> {
        self.build_plan(keys, Payload::Indices(indices), opts)
    }

    fn run(&self, plan: &SortPlan) -> Result<()> {
        let mut rec = self.gpu.recorder();
        plan.record(&mut rec)?;
        rec.run()?;
        Ok(())
    }

    /// Sorts `keys` in place, blocking until done.
    pub fn sort<K: Element>(&self, keys: &Buffer<K>, opts: &SortOptions) -> Result<()> {
        self.run(&self.plan(keys, opts)?)
    }

    /// Sorts `keys` and `values` by key in place, blocking until done.
    pub fn sort_pairs<K: Element>(
        &self,
        keys: &Buffer<K>,
        values: &Buffer<u32>,
        opts: &SortOptions,
    ) -> Result<()> {
        self.run(&self.plan_pairs(keys, values, opts)?)
    }

    /// Uploads `keys`, sorts them and reads them back.
    pub fn sort_slice<K: Element>(&self, keys: &[K], opts: &SortOptions) -> Result<Vec<K>> {
        let k = Buffer::from_slice(&self.gpu, keys)?;
        self.sort(&k, opts)?;
        k.read_blocking()
    }

    /// Uploads `keys` and `values`, sorts them by key and reads both back.
    pub fn sort_pairs_slice<K: Element>(
        &self,
        keys: &[K],
        values: &[u32],
        opts: &SortOptions,
    ) -> Result<(Vec<K>, Vec<u32>)> {
        let k = Buffer::from_slice(&self.gpu, keys)?;
        let v = Buffer::from_slice(&self.gpu, values)?;
        self.sort_pairs(&k, &v, opts)?;
        Ok((k.read_blocking()?, v.read_blocking()?))
    }

    /// The permutation that sorts `keys` (stable: ties in input order).
    pub fn argsort<K: Element>(&self, keys: &[K], opts: &SortOptions) -> Result<Vec<u32>> {
        let k = Buffer::from_slice(&self.gpu, keys)?;
        let idx = Buffer::<u32>::zeroed(&self.gpu, keys.len())?;
        self.run(&self.plan_argsort(&k, &idx, opts)?)?;
        idx.read_blocking()
    }

    fn build_plan<K: Element>(
        &self,
        keys: &Buffer<K>,
        payload: Payload<'_>,
        opts: &SortOptions,
    ) -> Result<SortPlan> {
        opts.check()?;
        let n = keys.len();
        let vals = match payload {
            Payload::None => None,
            Payload::Values(v) | Payload::Indices(v) => Some(v),
        };
        if let Some(v) = vals {
            if v.len() != n {
                return Err(Error::invalid(format!(
                    "sort of {n} keys with {} values",
                    v.len()
                )));
            }
            if v.raw() == keys.raw() {
                return Err(Error::invalid(
                    "sort keys and values must be different buffers",
                ));
            }
        }
        let algorithm = self.algorithm_for(n);
        let tile = (WG * self.items) as usize;
        if n > u32::MAX as usize - tile {
            return Err(Error::invalid(format!(
                "sort of {n} elements: at most {} (32-bit indices)",
                u32::MAX as usize - tile
            )));
        }
        let empty = || SortPlan {
            steps: Vec::new(),
            cleared: Vec::new(),
            scan: None,
            len: n,
            algorithm,
            passes: 0,
            _keep: Vec::new(),
        };
        if n == 0 {
            return Ok(empty());
        }
        let gpu = &self.gpu;
        let kv = vals.is_some();
        let passes = opts.passes();
        let tiles = n.div_ceil(tile);
        let kind = match K::KIND {
            ElemKind::U32 => 0,
            ElemKind::I32 => 1,
            ElemKind::F32 => 2,
        };
        let base_flags = if opts.order == Order::Descending {
            DESC
        } else {
            0
        };
        let tmp_keys = Buffer::<u32>::zeroed(gpu, n)?;
        let tmp_vals = if kv {
            Some(Buffer::<u32>::zeroed(gpu, n)?)
        } else {
            None
        };
        let mut keep = vec![tmp_keys.raw().clone()];
        keep.extend(tmp_vals.iter().map(|b| b.raw().clone()));
        let mut steps = Vec::new();
        let params = |shift: u32, flags: u32, pass: u32, groups: u32| -> Result<Buffer<Params>> {
            Buffer::from_slice(
                gpu,
                &[Params {
                    n: n as u32,
                    tiles: tiles as u32,
                    shift,
                    width: 8.min(opts.bits.end - shift),
                    flags: base_flags | flags,
                    kind,
                    passes,
                    begin: opts.bits.start,
                    end: opts.bits.end,
                    row: pass,
                    groups,
                    pad: 0,
                }],
            )
        };
        // The ping-pong: pass q reads side q % 2 and writes the other; side 0 is the caller's.
        let keys_side = |s: usize| {
            if s == 0 {
                keys.bytes_binding()
            } else {
                tmp_keys.bytes_binding()
            }
        };
        let vals_side = |s: usize| match (s, vals, &tmp_vals) {
            (0, Some(v), _) => v.binding(),
            (1, Some(_), Some(t)) => t.binding(),
            _ => self.dummy_read.binding(),
        };
        let [dw_dst, dw_vals, dw_status, dw_counts] = &self.dummy_write;

        let onesweep = algorithm == Algorithm::OneSweep;
        // One sweep: the global histograms (cleared index 0) and the look-back's states (1);
        // reduce-then-scan: the tile counts and their scan.
        let mut cleared = Vec::new();
        let mut scan = None;
        let mut tables = Vec::new();
        if onesweep {
            cleared.push(Buffer::<u32>::zeroed(gpu, 256 * passes as usize)?);
            cleared.push(Buffer::<u32>::zeroed(gpu, 1 + 256 * tiles)?);
            let k = self.kernel(kv, "global_hist")?;
            let groups = (n as u64).div_ceil((WG * GH_ITEMS) as u64).min(GH_GROUPS);
            let p = params(0, MAP_IN, 0, groups as u32)?;
            let bind = k.bind(&[
                p.binding(),
                keys_side(0),
                dw_dst.bytes_binding(),
                self.dummy_read.binding(),
                dw_vals.binding(),
                cleared[0].binding(),
                self.dummy_read.binding(),
                dw_counts.binding(),
            ])?;
            keep.push(p.raw().clone());
            steps.push(Step::Clear(0));
            steps.push(Step::Dispatch(Pass {
                kernel: k,
                bind,
                groups,
            }));
        } else {
            tables.push(Buffer::<u32>::zeroed(gpu, 256 * tiles)?);
            tables.push(Buffer::<u32>::zeroed(gpu, 256 * tiles)?);
            scan = Some(
                self.scanner
                    .plan(&tables[0], &tables[1], ScanKind::Exclusive)?,
            );
        }
        let (main, up) = if onesweep {
            (self.kernel(kv, "onesweep")?, None)
        } else {
            (
                self.kernel(kv, "downsweep")?,
                Some(self.kernel(kv, "upsweep")?),
            )
        };
        for q in 0..passes {
            let s = (q % 2) as usize;
            let shift = opts.bits.start + 8 * q;
            let mut flags = 0;
            if q == 0 {
                flags |= MAP_IN;
                if matches!(payload, Payload::Indices(_)) {
                    flags |= IOTA;
                }
            }
            if q + 1 == passes {
                flags |= MAP_OUT;
            }
            let p = params(shift, flags, q, 0)?;
            if let Some(up) = &up {
                let bind = up.bind(&[
                    p.binding(),
                    keys_side(s),
                    dw_dst.bytes_binding(),
                    self.dummy_read.binding(),
                    dw_vals.binding(),
                    dw_status.binding(),
                    self.dummy_read.binding(),
                    tables[0].binding(),
                ])?;
                steps.push(Step::Dispatch(Pass {
                    kernel: up.clone(),
                    bind,
                    groups: tiles as u64,
                }));
                // The same scan each pass: it reads the counts as this pass left them.
                steps.push(Step::Scan);
            }
            let (src_vals, dst_vals) = if kv {
                (
                    if flags & IOTA != 0 {
                        self.dummy_read.binding()
                    } else {
                        vals_side(s)
                    },
                    vals_side(1 - s),
                )
            } else {
                (self.dummy_read.binding(), dw_vals.binding())
            };
            let bind = main.bind(&[
                p.binding(),
                keys_side(s),
                keys_side(1 - s),
                src_vals,
                dst_vals,
                if onesweep {
                    cleared[1].binding()
                } else {
                    dw_status.binding()
                },
                if onesweep {
                    cleared[0].binding()
                } else {
                    tables[1].binding()
                },
                dw_counts.binding(),
            ])?;
            keep.push(p.raw().clone());
            if onesweep {
                steps.push(Step::Clear(1));
            }
            steps.push(Step::Dispatch(Pass {
                kernel: main.clone(),
                bind,
                groups: tiles as u64,
            }));
        }
        if passes % 2 == 1 {
            steps.push(Step::Copy {
                src: tmp_keys.raw().clone(),
                dst: keys.raw().clone(),
                bytes: 4 * n as u64,
            });
            if let (Some(v), Some(t)) = (vals, &tmp_vals) {
                steps.push(Step::Copy {
                    src: t.raw().clone(),
                    dst: v.raw().clone(),
                    bytes: 4 * n as u64,
                });
            }
        }
        keep.extend(tables.iter().map(|b| b.raw().clone()));
        Ok(SortPlan {
            steps,
            cleared,
            scan,
            len: n,
            algorithm,
            passes,
            _keep: keep,
        })
    }
}
