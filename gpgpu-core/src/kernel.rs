//! Kernels: WGSL compute entry points compiled once per (source, entry, constants) and Gpu, with a
//! bind-group layout reflected from the shader itself.

use std::sync::Arc;

use wgpu::naga;

use crate::error::{Error, Result, SourceLocation};
use crate::gpu::Gpu;
use crate::include::{self, Expanded};

/// A resource to bind at one binding slot, in binding order.
#[derive(Debug, Clone)]
pub enum Binding<'a> {
    /// A storage or uniform buffer (or a range of one).
    Buffer(wgpu::BufferBinding<'a>),
    /// A sampled or storage texture view.
    Texture(&'a wgpu::TextureView),
    /// A sampler.
    Sampler(&'a wgpu::Sampler),
}

/// What to compile: WGSL source, its compute entry point and its `override` constants.
#[derive(Debug, Clone, Copy)]
pub struct KernelDesc<'a> {
    /// Name used in errors and debuggers (say, the `.wgsl` file's name).
    pub label: &'a str,
    /// WGSL source; may use `#include "name"`.
    pub source: &'a str,
    /// The `@compute` entry point.
    pub entry: &'a str,
    /// Values for WGSL `override` declarations, by name (workgroup size, feature switches).
    pub constants: &'a [(&'a str, f64)],
}

/// How a kernel is compiled beyond its source ([`Gpu::kernel_opts`]). The default is what
/// [`Gpu::kernel_with`] does: no dynamic offsets, workgroup memory zeroed, wgpu's runtime checks.
#[derive(Debug, Clone, Copy)]
pub struct KernelOptions<'a> {
    /// Buffer bindings `(group, binding)` that take a dynamic offset at each dispatch
    /// ([`crate::Recorder::dispatch_with_offsets`]): one bind group then serves many slots of a
    /// buffer (per-substep parameters, say).
    pub dynamic: &'a [(u32, u32)],
    /// Zero workgroup memory when each workgroup starts, as WGSL promises. Kernels that write
    /// every workgroup value before they read it can skip the zeroing: a store per element and a
    /// barrier for every workgroup (and, on the GL backend, one literal per element in the
    /// source, minutes of driver compile time for arrays of thousands).
    pub zero_workgroup_memory: bool,
    checks: bool,
}

impl Default for KernelOptions<'_> {
    fn default() -> Self {
        Self {
            dynamic: &[],
            zero_workgroup_memory: true,
            checks: true,
        }
    }
}

impl<'a> KernelOptions<'a> {
    /// These options with `dynamic` bindings taking dynamic offsets.
    pub fn dynamic(self, dynamic: &'a [(u32, u32)]) -> Self {
        Self { dynamic, ..self }
    }

    /// These options without zeroing workgroup memory ([`KernelOptions::zero_workgroup_memory`]).
    pub fn uninit_workgroup_memory(self) -> Self {
        Self {
            zero_workgroup_memory: false,
            ..self
        }
    }

    /// These options without the checks wgpu adds to a shader: every index into a fixed-size
    /// array clamped to its length, and every loop bounded by an extra counter. They cost
    /// instructions in every access and every iteration, where a kernel is bound by the
    /// instructions it issues. Storage buffers stay bounds-checked where the driver does that
    /// itself (Vulkan's robust buffer access). `GPGPU_RUNTIME_CHECKS=1` turns the checks back on
    /// for every kernel, to tell a kernel's out-of-bounds access from anything else.
    ///
    /// # Safety
    ///
    /// Every index the kernel computes into a workgroup, private or function array must be in
    /// bounds, and every loop must end: otherwise the shader's behaviour is undefined (garbage
    /// values, a device loss, or a driver that assumes the loop unreachable).
    pub unsafe fn unchecked(self) -> Self {
        Self {
            checks: false,
            ..self
        }
    }

    /// Whether wgpu's runtime checks stay in.
    pub fn runtime_checks(&self) -> bool {
        self.checks
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct KernelKey {
    source: String,
    entry: String,
    constants: Vec<(String, u64)>,
    dynamic: Vec<(u32, u32)>,
    zero_workgroup: bool,
    checks: bool,
}

struct KernelInner {
    label: String,
    entry: String,
    pipeline: wgpu::ComputePipeline,
    groups: Vec<wgpu::BindGroupLayout>,
    entries: Vec<Vec<wgpu::BindGroupLayoutEntry>>,
    workgroup_size: [u32; 3],
    /// Dynamic-offset bindings per group, in binding order (the offsets a dispatch passes).
    dynamic_per_group: Vec<usize>,
    device: wgpu::Device,
}

/// A compiled compute kernel. Cheap to clone; the Gpu caches it by source, entry and constants.
#[derive(Clone)]
pub struct Kernel {
    inner: Arc<KernelInner>,
}

impl std::fmt::Debug for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kernel")
            .field("label", &self.inner.label)
            .field("entry", &self.inner.entry)
            .field("workgroup_size", &self.inner.workgroup_size)
            .finish()
    }
}

impl Gpu {
    /// Compiles (or fetches from the cache) entry point `entry` of WGSL `source`.
    pub fn kernel(&self, label: &str, source: &str, entry: &str) -> Result<Kernel> {
        Kernel::new(
            self,
            &KernelDesc {
                label,
                source,
                entry,
                constants: &[],
            },
        )
    }

    /// Compiles (or fetches from the cache) a kernel with `override` constants.
    pub fn kernel_with(&self, desc: &KernelDesc<'_>) -> Result<Kernel> {
        Kernel::new(self, desc)
    }

    /// Like [`Gpu::kernel_with`], compiled with `opts` (dynamic offsets, workgroup memory left
    /// unzeroed, wgpu's runtime checks left out).
    pub fn kernel_opts(&self, desc: &KernelDesc<'_>, opts: &KernelOptions<'_>) -> Result<Kernel> {
        Kernel::build(self, desc, opts)
    }
}

fn locate(exp: &Expanded, loc: Option<naga::SourceLocation>) -> Option<SourceLocation> {
    let loc = loc?;
    let (file, line) = exp.origin(loc.line_number);
    let text = exp
        .source
        .lines()
        .nth(loc.line_number.saturating_sub(1) as usize)
        .unwrap_or("")
        .to_string();
    Some(SourceLocation {
        file,
        line,
        column: loc.line_position,
        text,
    })
}

fn compile_error(
    label: &str,
    exp: &Expanded,
    loc: Option<naga::SourceLocation>,
    message: String,
) -> Error {
    match locate(exp, loc) {
        Some(location) => Error::ShaderCompile {
            label: label.into(),
            location,
            message,
        },
        None => Error::ShaderInvalid {
            label: label.into(),
            message,
        },
    }
}

fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}

macro_rules! storage_formats {
    ($f:expr, $($n:ident),*) => {
        match $f {
            $(naga::StorageFormat::$n => Some(wgpu::TextureFormat::$n),)*
            _ => None,
        }
    };
}

fn storage_format(f: naga::StorageFormat) -> Option<wgpu::TextureFormat> {
    storage_formats!(
        f,
        R8Unorm,
        R8Snorm,
        R8Uint,
        R8Sint,
        R16Uint,
        R16Sint,
        R16Float,
        Rg8Unorm,
        Rg8Snorm,
        Rg8Uint,
        Rg8Sint,
        R32Uint,
        R32Sint,
        R32Float,
        Rg16Uint,
        Rg16Sint,
        Rg16Float,
        Rgba8Unorm,
        Rgba8Snorm,
        Rgba8Uint,
        Rgba8Sint,
        Bgra8Unorm,
        Rgb10a2Uint,
        Rgb10a2Unorm,
        R64Uint,
        Rg32Uint,
        Rg32Sint,
        Rg32Float,
        Rgba16Uint,
        Rgba16Sint,
        Rgba16Float,
        Rgba32Uint,
        Rgba32Sint,
        Rgba32Float,
        R16Unorm,
        R16Snorm,
        Rg16Unorm,
        Rg16Snorm,
        Rgba16Unorm,
        Rgba16Snorm
    )
}

fn view_dim(dim: naga::ImageDimension, arrayed: bool) -> wgpu::TextureViewDimension {
    use wgpu::TextureViewDimension as V;
    match (dim, arrayed) {
        (naga::ImageDimension::D1, _) => V::D1,
        (naga::ImageDimension::D2, false) => V::D2,
        (naga::ImageDimension::D2, true) => V::D2Array,
        (naga::ImageDimension::D3, _) => V::D3,
        (naga::ImageDimension::Cube, false) => V::Cube,
        (naga::ImageDimension::Cube, true) => V::CubeArray,
    }
}

/// The binding type of one global, from its address space and type.
fn binding_type(
    module: &naga::Module,
    var: &naga::GlobalVariable,
) -> std::result::Result<wgpu::BindingType, String> {
    use wgpu::BindingType as B;
    Ok(match var.space {
        naga::AddressSpace::Uniform => B::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        naga::AddressSpace::Storage { access } => B::Buffer {
            ty: wgpu::BufferBindingType::Storage {
                read_only: !access.contains(naga::StorageAccess::STORE),
            },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        naga::AddressSpace::Handle => match &module.types[var.ty].inner {
            naga::TypeInner::Sampler { comparison } => B::Sampler(if *comparison {
                wgpu::SamplerBindingType::Comparison
            } else {
                wgpu::SamplerBindingType::Filtering
            }),
            naga::TypeInner::Image {
                dim,
                arrayed,
                class,
            } => match class {
                naga::ImageClass::Sampled { kind, multi } => B::Texture {
                    sample_type: match kind {
                        naga::ScalarKind::Sint => wgpu::TextureSampleType::Sint,
                        naga::ScalarKind::Uint => wgpu::TextureSampleType::Uint,
                        _ => wgpu::TextureSampleType::Float { filterable: !multi },
                    },
                    view_dimension: view_dim(*dim, *arrayed),
                    multisampled: *multi,
                },
                naga::ImageClass::Depth { multi } => B::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: view_dim(*dim, *arrayed),
                    multisampled: *multi,
                },
                naga::ImageClass::Storage { format, access } => B::StorageTexture {
                    access: if access
                        .contains(naga::StorageAccess::LOAD | naga::StorageAccess::STORE)
                    {
                        wgpu::StorageTextureAccess::ReadWrite
                    } else if access.contains(naga::StorageAccess::STORE) {
                        wgpu::StorageTextureAccess::WriteOnly
                    } else {
                        wgpu::StorageTextureAccess::ReadOnly
                    },
                    format: storage_format(*format)
                        .ok_or_else(|| format!("storage format {format:?} is not supported"))?,
                    view_dimension: view_dim(*dim, *arrayed),
                },
                naga::ImageClass::External => {
                    return Err("external textures are not supported".into());
                }
            },
            other => return Err(format!("binding of type {other:?} is not supported")),
        },
        other => {
            return Err(format!(
                "a binding in address space {other:?} is not supported"
            ));
        }
    })
}

/// Evaluates one workgroup-size dimension that an `override` sets.
fn eval_override_expr(
    module: &naga::Module,
    h: naga::Handle<naga::Expression>,
    constants: &[(&str, f64)],
) -> std::result::Result<u32, String> {
    match &module.global_expressions[h] {
        naga::Expression::Literal(l) => match *l {
            naga::Literal::U32(v) => Ok(v),
            naga::Literal::I32(v) if v > 0 => Ok(v as u32),
            naga::Literal::AbstractInt(v) if v > 0 => Ok(v as u32),
            other => Err(format!(
                "workgroup size literal {other:?} is not a positive integer"
            )),
        },
        naga::Expression::Override(o) => {
            let ov = &module.overrides[*o];
            let by_name = ov
                .name
                .as_deref()
                .and_then(|n| constants.iter().find(|(k, _)| *k == n));
            let by_id = ov
                .id
                .and_then(|id| constants.iter().find(|(k, _)| *k == id.to_string()));
            if let Some((k, v)) = by_name.or(by_id) {
                if *v >= 1.0 && v.fract() == 0.0 && *v <= u32::MAX as f64 {
                    return Ok(*v as u32);
                }
                return Err(format!(
                    "override {k} = {v} is not a positive integer workgroup size"
                ));
            }
            match ov.init {
                Some(init) => eval_override_expr(module, init, constants),
                None => Err(format!(
                    "override {:?} sets the workgroup size but has no value",
                    ov.name
                )),
            }
        }
        _ => Err("workgroup size must be a literal or a plain `override` name".into()),
    }
}

fn workgroup_size(
    module: &naga::Module,
    ep: &naga::EntryPoint,
    constants: &[(&str, f64)],
) -> std::result::Result<[u32; 3], String> {
    let mut size = ep.workgroup_size;
    if let Some(ovs) = &ep.workgroup_size_overrides {
        for (d, o) in ovs.iter().enumerate() {
            if let Some(h) = o {
                size[d] = eval_override_expr(module, *h, constants)?;
            }
        }
    }
    Ok(size)
}

impl Kernel {
    /// Compiles `desc` on `gpu`, or returns the cached kernel compiled from the same
    /// (expanded source, entry, constants).
    pub fn new(gpu: &Gpu, desc: &KernelDesc<'_>) -> Result<Kernel> {
        Self::build(gpu, desc, &KernelOptions::default())
    }

    fn build(gpu: &Gpu, desc: &KernelDesc<'_>, opts: &KernelOptions<'_>) -> Result<Kernel> {
        let opts = KernelOptions {
            checks: opts.checks || gpu.inner.force_checks,
            ..*opts
        };
        let lib = gpu
            .inner
            .includes
            .lock()
            .map(|m| m.clone())
            .unwrap_or_default();
        let exp = include::expand(desc.label, desc.source, &lib)?;
        let key = KernelKey {
            source: exp.source.clone(),
            entry: desc.entry.to_string(),
            constants: desc
                .constants
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_bits()))
                .collect(),
            dynamic: opts.dynamic.to_vec(),
            zero_workgroup: opts.zero_workgroup_memory,
            checks: opts.checks,
        };
        if let Some(k) = gpu.cached_kernel(&key) {
            return Ok(k);
        }
        let k = Self::compile(gpu, desc, &exp, &opts)?;
        gpu.cache_kernel(key, k.clone());
        Ok(k)
    }

    fn compile(
        gpu: &Gpu,
        desc: &KernelDesc<'_>,
        exp: &Expanded,
        opts: &KernelOptions<'_>,
    ) -> Result<Kernel> {
        let dynamic = opts.dynamic;
        let label = desc.label;
        // Parse and validate with naga first: its errors carry spans we can map to the user's lines.
        let module = naga::front::wgsl::parse_str(&exp.source).map_err(|e| {
            compile_error(label, exp, e.location(&exp.source), e.message().to_string())
        })?;
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .map_err(|e| {
            compile_error(
                label,
                exp,
                e.location(&exp.source),
                error_chain(e.as_inner()),
            )
        })?;

        let ep = module
            .entry_points
            .iter()
            .find(|e| e.name == desc.entry && e.stage == naga::ShaderStage::Compute)
            .ok_or_else(|| Error::NoEntryPoint {
                label: label.into(),
                entry: desc.entry.into(),
                available: module
                    .entry_points
                    .iter()
                    .filter(|e| e.stage == naga::ShaderStage::Compute)
                    .map(|e| e.name.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;

        for (k, _) in desc.constants {
            let known = module.overrides.iter().any(|(_, o)| {
                o.name.as_deref() == Some(*k) || o.id.map(|i| i.to_string()).as_deref() == Some(*k)
            });
            if !known {
                let names: Vec<_> = module
                    .overrides
                    .iter()
                    .filter_map(|(_, o)| o.name.clone())
                    .collect();
                return Err(Error::invalid(format!(
                    "{label}: no `override` named {k:?} (overrides: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                )));
            }
        }

        let wg = workgroup_size(&module, ep, desc.constants).map_err(|m| Error::ShaderInvalid {
            label: label.into(),
            message: m,
        })?;
        let l = gpu.limits();
        let invocations = wg[0] as u64 * wg[1] as u64 * wg[2] as u64;
        let what = format!("{label}::{} workgroup size {wg:?}", desc.entry);
        gpu.check_limit(
            "max_compute_workgroup_size_x",
            &what,
            wg[0] as u64,
            l.max_compute_workgroup_size_x as u64,
        )?;
        gpu.check_limit(
            "max_compute_workgroup_size_y",
            &what,
            wg[1] as u64,
            l.max_compute_workgroup_size_y as u64,
        )?;
        gpu.check_limit(
            "max_compute_workgroup_size_z",
            &what,
            wg[2] as u64,
            l.max_compute_workgroup_size_z as u64,
        )?;
        gpu.check_limit(
            "max_compute_invocations_per_workgroup",
            &what,
            invocations,
            l.max_compute_invocations_per_workgroup as u64,
        )?;

        // One layout for every binding the module declares, so all entry points of a module can
        // share bind groups (auto layouts would drop bindings an entry point does not touch).
        let mut entries: Vec<Vec<wgpu::BindGroupLayoutEntry>> = Vec::new();
        for (_, var) in module.global_variables.iter() {
            let Some(rb) = &var.binding else { continue };
            let mut ty = binding_type(&module, var).map_err(|m| Error::ShaderInvalid {
                label: label.into(),
                message: format!("@group({}) @binding({}): {m}", rb.group, rb.binding),
            })?;
            if dynamic.contains(&(rb.group, rb.binding)) {
                match &mut ty {
                    wgpu::BindingType::Buffer {
                        has_dynamic_offset, ..
                    } => *has_dynamic_offset = true,
                    _ => {
                        return Err(Error::invalid(format!(
                            "{label}: @group({}) @binding({}) is not a buffer and cannot take a dynamic offset",
                            rb.group, rb.binding
                        )));
                    }
                }
            }
            let g = rb.group as usize;
            if g >= l.max_bind_groups as usize {
                return Err(Error::LimitExceeded {
                    limit: "max_bind_groups",
                    what: format!("{label} @group({g})"),
                    requested: g as u64 + 1,
                    max: l.max_bind_groups as u64,
                });
            }
            if entries.len() <= g {
                entries.resize(g + 1, Vec::new());
            }
            entries[g].push(wgpu::BindGroupLayoutEntry {
                binding: rb.binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty,
                count: None,
            });
        }
        for e in &mut entries {
            e.sort_by_key(|b| b.binding);
        }
        for &(g, b) in dynamic {
            if !entries
                .get(g as usize)
                .is_some_and(|e| e.iter().any(|x| x.binding == b))
            {
                return Err(Error::invalid(format!(
                    "{label}: no @group({g}) @binding({b}) to make dynamic"
                )));
            }
        }
        let dynamic_per_group = entries
            .iter()
            .map(|e| {
                e.iter()
                    .filter(|x| {
                        matches!(
                            x.ty,
                            wgpu::BindingType::Buffer {
                                has_dynamic_offset: true,
                                ..
                            }
                        )
                    })
                    .count()
            })
            .collect();

        let device = gpu.device();
        let (groups, pipeline) = gpu.scoped(|| {
            let groups: Vec<wgpu::BindGroupLayout> = entries
                .iter()
                .map(|e| {
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some(label),
                        entries: e,
                    })
                })
                .collect();
            let refs: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().map(Some).collect();
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &refs,
                immediate_size: 0,
            });
            let module_desc = wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(exp.source.as_str().into()),
            };
            let shader = if opts.checks {
                device.create_shader_module(module_desc)
            } else {
                // SAFETY: only `KernelOptions::unchecked`, an unsafe fn whose caller vouches
                // for the kernel's indices and loops, turns the checks off.
                unsafe {
                    device.create_shader_module_trusted(
                        module_desc,
                        wgpu::ShaderRuntimeChecks::unchecked(),
                    )
                }
            };
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                module: &shader,
                entry_point: Some(desc.entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: desc.constants,
                    zero_initialize_workgroup_memory: opts.zero_workgroup_memory,
                },
                cache: None,
            });
            (groups, pipeline)
        })?;

        Ok(Kernel {
            inner: Arc::new(KernelInner {
                label: label.to_string(),
                entry: desc.entry.to_string(),
                pipeline,
                groups,
                entries,
                workgroup_size: wg,
                dynamic_per_group,
                device: device.clone(),
            }),
        })
    }

    /// The workgroup size, with overrides applied.
    pub fn workgroup_size(&self) -> [u32; 3] {
        self.inner.workgroup_size
    }
    /// Invocations per workgroup.
    pub fn workgroup_len(&self) -> u32 {
        let w = self.inner.workgroup_size;
        w[0] * w[1] * w[2]
    }
    /// The kernel's label.
    pub fn label(&self) -> &str {
        &self.inner.label
    }
    /// The compute pipeline.
    pub fn pipeline(&self) -> &wgpu::ComputePipeline {
        &self.inner.pipeline
    }
    /// Number of bind groups the shader declares.
    pub fn group_count(&self) -> usize {
        self.inner.groups.len()
    }
    /// Dynamic-offset bindings in each group (what a dispatch must pass, group by group).
    pub fn dynamic_offsets_per_group(&self) -> &[usize] {
        &self.inner.dynamic_per_group
    }

    /// Bind group 0 from `bindings`, given in the shader's binding order.
    pub fn bind(&self, bindings: &[Binding<'_>]) -> Result<wgpu::BindGroup> {
        self.bind_group(0, bindings)
    }

    /// Bind group `group` from `bindings`, given in the shader's binding order.
    pub fn bind_group(&self, group: usize, bindings: &[Binding<'_>]) -> Result<wgpu::BindGroup> {
        let inner = &self.inner;
        let Some(entries) = inner.entries.get(group) else {
            return Err(Error::invalid(format!(
                "{}: the shader declares no @group({group})",
                inner.label
            )));
        };
        if entries.len() != bindings.len() {
            return Err(Error::invalid(format!(
                "{}: @group({group}) declares {} bindings ({}), {} given",
                inner.label,
                entries.len(),
                entries
                    .iter()
                    .map(|e| e.binding.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                bindings.len()
            )));
        }
        let mut list = Vec::with_capacity(entries.len());
        for (e, b) in entries.iter().zip(bindings) {
            let ok = matches!(
                (&e.ty, b),
                (wgpu::BindingType::Buffer { .. }, Binding::Buffer(_))
                    | (wgpu::BindingType::Texture { .. }, Binding::Texture(_))
                    | (
                        wgpu::BindingType::StorageTexture { .. },
                        Binding::Texture(_)
                    )
                    | (wgpu::BindingType::Sampler(_), Binding::Sampler(_))
            );
            if !ok {
                return Err(Error::invalid(format!(
                    "{}: @group({group}) @binding({}) wants {:?}, got {}",
                    inner.label,
                    e.binding,
                    e.ty,
                    match b {
                        Binding::Buffer(_) => "a buffer",
                        Binding::Texture(_) => "a texture",
                        Binding::Sampler(_) => "a sampler",
                    }
                )));
            }
            let resource = match b {
                Binding::Buffer(bb) => wgpu::BindingResource::Buffer(bb.clone()),
                Binding::Texture(v) => wgpu::BindingResource::TextureView(v),
                Binding::Sampler(s) => wgpu::BindingResource::Sampler(s),
            };
            list.push(wgpu::BindGroupEntry {
                binding: e.binding,
                resource,
            });
        }
        let d = &inner.device;
        let oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let bg = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&inner.label),
            layout: &inner.groups[group],
            entries: &list,
        });
        let ev = futures::executor::block_on(val.pop());
        let eo = futures::executor::block_on(oom.pop());
        match eo.or(ev) {
            Some(e) => Err(Error::from_wgpu(e)),
            None => Ok(bg),
        }
    }
}
