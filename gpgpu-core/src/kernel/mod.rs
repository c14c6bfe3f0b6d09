//! Kernels: a [`KernelSpec`] compiled once per Gpu into a compute pipeline, with a bind-group
//! layout and binding checks reflected from the shader itself.

use std::hash::{Hash, Hasher};
use std::sync::Arc;

use crate::cache::KernelKey;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::spec::KernelSpec;

mod bind;
mod front;
mod layout;

use front::{entry_point, front};
use layout::{BindInfo, check_spec, reflect_bindings};

pub(crate) struct KernelInner {
    pub(super) label: String,
    entry: String,
    /// The spec's own source, to tell a cache hit from a hash collision.
    source: String,
    pipeline: wgpu::ComputePipeline,
    groups: Vec<wgpu::BindGroupLayout>,
    /// Per group, in binding order.
    bindings: Vec<Vec<BindInfo>>,
    workgroup_size: [u32; 3],
    /// Dynamic-offset bindings per group, in binding order (the offsets a dispatch passes).
    dynamic_per_group: Vec<usize>,
    // The device, not the Gpu: the Gpu's cache holds this kernel.
    device: wgpu::Device,
}

/// A compiled compute kernel. Cheap to clone; the Gpu caches it per distinct [`KernelSpec`].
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
    /// Compiles `spec` (or fetches it from the cache: the key is the spec itself, its source
    /// hashed, never the source expanded).
    pub fn kernel(&self, spec: &KernelSpec<'_>) -> Result<Kernel> {
        let checks = spec.options.checks || self.inner.force_checks;
        // The label only names the kernel: two specs that differ in it alone share a pipeline.
        let key = KernelKey {
            lib: spec.lib.namespace,
            source_hash: {
                let mut h = std::collections::hash_map::DefaultHasher::new();
                spec.source.hash(&mut h);
                h.finish()
            },
            entry: spec.entry.to_string(),
            includes: spec.includes.iter().map(|s| s.to_string()).collect(),
            defines: spec
                .defines
                .iter()
                .map(|(k, v)| (k.to_string(), v.key()))
                .collect(),
            constants: spec
                .constants
                .iter()
                .map(|(k, v)| (k.to_string(), v.key()))
                .collect(),
            dynamic: spec.options.dynamic.iter().map(|s| s.to_string()).collect(),
            zero_workgroup: spec.options.zero_workgroup_memory,
            checks,
        };
        let cached = self
            .inner
            .kernels
            .get(&key)
            .and_then(|k| k.downcast::<KernelInner>().ok())
            .filter(|k| k.source == spec.source);
        match cached {
            Some(inner) => {
                // The spec's bindings are checked even where another spec compiled the kernel.
                check_spec(spec.label, &inner.bindings, spec.bindings)?;
                Ok(Kernel { inner })
            }
            None => {
                let k = compile(self, spec, checks)?;
                self.inner.kernels.insert(key, k.inner.clone());
                Ok(k)
            }
        }
    }

    /// Registers a WGSL snippet that kernels include as `user/<name>`; returns that full name.
    /// A name keeps the first text registered under it (other text is an error), so that
    /// cached kernels stay true to their includes.
    pub fn register_include(&self, name: &str, source: &str) -> Result<String> {
        self.inner
            .shaders
            .lock()
            .map_err(|_| Error::invalid("the shader registry is poisoned"))?
            .add(name, source)
    }
}

impl Gpu {
    /// A shader module for a render pipeline: `spec`'s source expanded in its library (includes
    /// and defines, as for a kernel) and validated by naga first, so that an error names the file
    /// and line written; its entry points are the caller's (vertex and fragment stages), and its
    /// bindings are not reflected (a render pipeline takes wgpu's own layout).
    pub fn shader_module(&self, spec: &KernelSpec<'_>) -> Result<wgpu::ShaderModule> {
        let m = {
            let mut reg = self
                .inner
                .shaders
                .lock()
                .map_err(|_| Error::invalid("the shader registry is poisoned"))?;
            reg.load(spec.lib)?;
            front(&reg, spec)?
        };
        self.scoped(|| {
            self.device()
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(spec.label),
                    source: wgpu::ShaderSource::Wgsl(m.exp.source.as_str().into()),
                })
        })
    }
}

/// What [`crate::validate::render_module`] checks: the module front to back; returns the files
/// the expansion pulled in.
pub(crate) fn check_render_module(
    registry: &crate::shader::Registry,
    spec: &KernelSpec<'_>,
) -> Result<Vec<String>> {
    let m = front(registry, spec)?;
    let mut files: Vec<String> = m.exp.lines.iter().map(|(f, _)| f.clone()).collect();
    files.sort_unstable();
    files.dedup();
    Ok(files)
}

/// What [`crate::validate::spec`] checks: the module front to back, its entry point and its
/// bindings against the spec's; returns the files the expansion pulled in.
pub(crate) fn check_module(
    registry: &crate::shader::Registry,
    spec: &KernelSpec<'_>,
) -> Result<Vec<String>> {
    let m = front(registry, spec)?;
    entry_point(&m, spec)?;
    reflect_bindings(&m, spec)?;
    let mut files: Vec<String> = m.exp.lines.iter().map(|(f, _)| f.clone()).collect();
    files.sort_unstable();
    files.dedup();
    Ok(files)
}

fn compile(gpu: &Gpu, spec: &KernelSpec<'_>, checks: bool) -> Result<Kernel> {
    let label = spec.label;
    let m = {
        let mut reg = gpu
            .inner
            .shaders
            .lock()
            .map_err(|_| Error::invalid("the shader registry is poisoned"))?;
        reg.load(spec.lib)?;
        front(&reg, spec)?
    };
    let ep = entry_point(&m, spec)?;
    let wg = ep.workgroup_size;
    let l = gpu.limits();
    let invocations = wg[0] as u64 * wg[1] as u64 * wg[2] as u64;
    let what = format!("{label}::{} workgroup size {wg:?}", spec.entry);
    for (limit, v, max) in [
        (
            "max_compute_workgroup_size_x",
            wg[0] as u64,
            l.max_compute_workgroup_size_x,
        ),
        (
            "max_compute_workgroup_size_y",
            wg[1] as u64,
            l.max_compute_workgroup_size_y,
        ),
        (
            "max_compute_workgroup_size_z",
            wg[2] as u64,
            l.max_compute_workgroup_size_z,
        ),
        (
            "max_compute_invocations_per_workgroup",
            invocations,
            l.max_compute_invocations_per_workgroup,
        ),
    ] {
        gpu.check_limit(limit, &what, v, max as u64)?;
    }

    let bindings = reflect_bindings(&m, spec)?;
    if bindings.len() > l.max_bind_groups as usize {
        return Err(Error::LimitExceeded {
            limit: "max_bind_groups",
            what: format!("{label} @group({})", bindings.len() - 1),
            requested: bindings.len() as u64,
            max: l.max_bind_groups as u64,
        });
    }
    let dynamic_per_group = bindings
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
        let groups: Vec<wgpu::BindGroupLayout> = bindings
            .iter()
            .map(|e| {
                let entries: Vec<_> = e
                    .iter()
                    .map(|b| wgpu::BindGroupLayoutEntry {
                        binding: b.binding,
                        visibility: wgpu::ShaderStages::COMPUTE,
                        ty: b.ty,
                        count: None,
                    })
                    .collect();
                device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries: &entries,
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
            source: wgpu::ShaderSource::Wgsl(m.exp.source.as_str().into()),
        };
        let shader = if checks {
            device.create_shader_module(module_desc)
        } else {
            // SAFETY: only `KernelOptions::unchecked`, an unsafe fn whose caller vouches for
            // the kernel's indices and loops, turns the checks off.
            unsafe {
                device.create_shader_module_trusted(
                    module_desc,
                    wgpu::ShaderRuntimeChecks::unchecked(),
                )
            }
        };
        let constants: Vec<(&str, f64)> = spec
            .constants
            .iter()
            .map(|(k, v)| (*k, v.as_f64()))
            .collect();
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            module: &shader,
            entry_point: Some(spec.entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                zero_initialize_workgroup_memory: spec.options.zero_workgroup_memory,
            },
            cache: None,
        });
        (groups, pipeline)
    })?;

    Ok(Kernel {
        inner: Arc::new(KernelInner {
            label: label.to_string(),
            entry: spec.entry.to_string(),
            source: spec.source.to_string(),
            pipeline,
            groups,
            bindings,
            workgroup_size: wg,
            dynamic_per_group,
            device: device.clone(),
        }),
    })
}

impl Kernel {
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
    /// The names of group `group`'s bindings, in binding order.
    pub fn binding_names(&self, group: usize) -> Vec<&str> {
        self.inner
            .bindings
            .get(group)
            .map(|b| b.iter().map(|b| b.name.as_str()).collect())
            .unwrap_or_default()
    }
    /// Whether two handles are the same compiled kernel.
    pub fn same(&self, other: &Kernel) -> bool {
        Arc::ptr_eq(&self.inner, &other.inner)
    }

    fn err(&self, msg: String) -> Error {
        Error::invalid(format!("{}: {msg}", self.inner.label))
    }
}
