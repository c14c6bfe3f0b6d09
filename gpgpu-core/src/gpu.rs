//! The headless GPU context: adapter choice, device with the adapter's real limits, and what it can do.

use std::sync::{Arc, Mutex};

use serde::Serialize;

use crate::cache::Cache;
use crate::error::{Error, Result};
use crate::shader::Registry;

/// Optional features the layer turns on whenever the adapter has them.
const WANTED_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY
    .union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS)
    .union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES)
    .union(wgpu::Features::SUBGROUP)
    .union(wgpu::Features::SHADER_F64)
    .union(wgpu::Features::SHADER_INT64)
    .union(wgpu::Features::FLOAT32_FILTERABLE)
    .union(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM)
    .union(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES)
    .union(wgpu::Features::INDIRECT_FIRST_INSTANCE);

/// How to pick an adapter. [`GpuOptions::from_env`] reads `GPGPU_ADAPTER` and `WGPU_BACKEND`.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Case-insensitive substring of the adapter name to insist on.
    pub adapter: Option<String>,
    /// Backends to search; all of them when `None`.
    pub backends: Option<wgpu::Backends>,
}

impl GpuOptions {
    /// Options from `GPGPU_ADAPTER=<name substring>` and `WGPU_BACKEND=vulkan|gl|...`.
    pub fn from_env() -> Result<Self> {
        let adapter = std::env::var("GPGPU_ADAPTER")
            .ok()
            .filter(|s| !s.trim().is_empty());
        let backends = match std::env::var("WGPU_BACKEND") {
            Ok(s) if !s.trim().is_empty() => Some(parse_backends(&s)?),
            _ => None,
        };
        Ok(Self { adapter, backends })
    }
}

/// Parses a comma list of backend names as `WGPU_BACKEND` takes it.
pub fn parse_backends(s: &str) -> Result<wgpu::Backends> {
    let b = wgpu::Backends::from_comma_list(s);
    if b.is_empty() {
        Err(Error::BadBackend(s.to_string()))
    } else {
        Ok(b)
    }
}

/// One adapter as `gpgpu info` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterSummary {
    /// Adapter name.
    pub name: String,
    /// Backend (Vulkan, Gl, ...).
    pub backend: String,
    /// Discrete, integrated, virtual, CPU or other.
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version details.
    pub driver_info: String,
    /// Whether this is the adapter the rules pick.
    pub chosen: bool,
}

/// What the chosen adapter is and can do.
#[derive(Debug, Clone, Serialize)]
pub struct GpuInfo {
    /// Adapter name.
    pub name: String,
    /// Backend (Vulkan, Gl, ...).
    pub backend: String,
    /// Discrete, integrated, virtual, CPU or other.
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version details.
    pub driver_info: String,
    /// Why this adapter was chosen.
    pub reason: String,
    /// The limits the device was opened with (the adapter's own).
    #[serde(skip)]
    pub limits: wgpu::Limits,
    /// The optional features the device was opened with.
    #[serde(skip)]
    pub features: wgpu::Features,
    /// Smallest and largest subgroup size, when subgroups are supported.
    pub subgroup_size: Option<(u32, u32)>,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
}

impl GpuInfo {
    /// Whether GPU timestamps can time passes.
    pub fn has_timestamps(&self) -> bool {
        self.features.contains(wgpu::Features::TIMESTAMP_QUERY)
    }
    /// Whether WGSL subgroup operations are available.
    pub fn has_subgroups(&self) -> bool {
        self.features.contains(wgpu::Features::SUBGROUP)
    }
    /// Whether `f64` arithmetic is available in shaders.
    pub fn has_f64(&self) -> bool {
        self.features.contains(wgpu::Features::SHADER_F64)
    }
    /// The enabled feature names.
    pub fn feature_names(&self) -> Vec<String> {
        self.features
            .iter_names()
            .map(|(n, _)| n.to_string())
            .collect()
    }
    /// The limits as (name, value) pairs, for reports.
    pub fn limit_table(&self) -> Vec<(&'static str, u64)> {
        let l = &self.limits;
        vec![
            ("max_buffer_size", l.max_buffer_size),
            (
                "max_storage_buffer_binding_size",
                l.max_storage_buffer_binding_size,
            ),
            (
                "max_uniform_buffer_binding_size",
                l.max_uniform_buffer_binding_size,
            ),
            (
                "max_storage_buffers_per_shader_stage",
                l.max_storage_buffers_per_shader_stage as u64,
            ),
            (
                "max_storage_textures_per_shader_stage",
                l.max_storage_textures_per_shader_stage as u64,
            ),
            ("max_bind_groups", l.max_bind_groups as u64),
            (
                "max_compute_workgroups_per_dimension",
                l.max_compute_workgroups_per_dimension as u64,
            ),
            (
                "max_compute_invocations_per_workgroup",
                l.max_compute_invocations_per_workgroup as u64,
            ),
            (
                "max_compute_workgroup_size_x",
                l.max_compute_workgroup_size_x as u64,
            ),
            (
                "max_compute_workgroup_size_y",
                l.max_compute_workgroup_size_y as u64,
            ),
            (
                "max_compute_workgroup_size_z",
                l.max_compute_workgroup_size_z as u64,
            ),
            (
                "max_compute_workgroup_storage_size",
                l.max_compute_workgroup_storage_size as u64,
            ),
            (
                "max_texture_dimension_2d",
                l.max_texture_dimension_2d as u64,
            ),
            (
                "max_texture_dimension_3d",
                l.max_texture_dimension_3d as u64,
            ),
            (
                "min_storage_buffer_offset_alignment",
                l.min_storage_buffer_offset_alignment as u64,
            ),
            (
                "min_uniform_buffer_offset_alignment",
                l.min_uniform_buffer_offset_alignment as u64,
            ),
        ]
    }
}

pub(crate) struct GpuInner {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) adapter: wgpu::Adapter,
    pub(crate) info: GpuInfo,
    pub(crate) kernels: Cache,
    pub(crate) shaders: Mutex<Registry>,
    /// Errors no scope caught; wgpu's default handler would panic on them.
    pub(crate) uncaptured: Arc<Mutex<Vec<String>>>,
    pub(crate) lost: Arc<Mutex<Option<String>>>,
    /// `GPGPU_RUNTIME_CHECKS=1`: every kernel keeps wgpu's runtime checks.
    pub(crate) force_checks: bool,
    // Keeps the instance alive as long as the device.
    _instance: wgpu::Instance,
}

/// The headless GPU: instance, adapter, device and queue. Cheap to clone.
#[derive(Clone)]
pub struct Gpu {
    pub(crate) inner: Arc<GpuInner>,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu")
            .field("name", &self.inner.info.name)
            .field("backend", &self.inner.info.backend)
            .finish()
    }
}

fn type_rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

fn backend_rank(b: wgpu::Backend) -> u32 {
    match b {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        wgpu::Backend::Gl => 3,
        _ => 4,
    }
}

fn type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Cpu => "CPU (software)",
        wgpu::DeviceType::Other => "other",
    }
}

/// A backend's name in words: Vulkan, Metal, DirectX 12, OpenGL, WebGPU.
pub fn backend_name(b: wgpu::Backend) -> &'static str {
    match b {
        wgpu::Backend::Vulkan => "Vulkan",
        wgpu::Backend::Metal => "Metal",
        wgpu::Backend::Dx12 => "DirectX 12",
        wgpu::Backend::Gl => "OpenGL",
        wgpu::Backend::BrowserWebGpu => "WebGPU",
        wgpu::Backend::Noop => "no-op",
    }
}

/// A set of backends in words, `Vulkan, OpenGL`.
fn backends_names(set: wgpu::Backends) -> String {
    let names: Vec<&str> = [
        wgpu::Backend::Vulkan,
        wgpu::Backend::Metal,
        wgpu::Backend::Dx12,
        wgpu::Backend::Gl,
        wgpu::Backend::BrowserWebGpu,
        wgpu::Backend::Noop,
    ]
    .into_iter()
    .filter(|&b| set.contains(wgpu::Backends::from(b)))
    .map(backend_name)
    .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn summary(a: &wgpu::AdapterInfo, chosen: bool) -> AdapterSummary {
    AdapterSummary {
        name: a.name.clone(),
        backend: backend_name(a.backend).to_string(),
        device_type: type_name(a.device_type).to_string(),
        driver: a.driver.clone(),
        driver_info: a.driver_info.clone(),
        chosen,
    }
}

fn make_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    // Validation layers are slow and print to stderr; errors reach us through error scopes anyway.
    desc.flags = wgpu::InstanceFlags::empty();
    wgpu::Instance::new(desc)
}

/// Orders adapters by the layer's rule and returns the index chosen and why.
fn choose(infos: &[wgpu::AdapterInfo], wanted: Option<&str>) -> Result<(usize, String)> {
    let candidates: Vec<usize> = match wanted {
        Some(w) => {
            let wl = w.to_lowercase();
            let hits: Vec<usize> = (0..infos.len())
                .filter(|&i| infos[i].name.to_lowercase().contains(&wl))
                .collect();
            if hits.is_empty() {
                let available = infos
                    .iter()
                    .map(|i| format!("{} ({})", i.name, backend_name(i.backend)))
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(Error::AdapterNotFound {
                    wanted: w.to_string(),
                    available: if available.is_empty() {
                        "none".into()
                    } else {
                        available
                    },
                });
            }
            hits
        }
        None => (0..infos.len()).collect(),
    };
    let best = candidates
        .iter()
        .copied()
        .min_by_key(|&i| {
            (
                type_rank(infos[i].device_type),
                backend_rank(infos[i].backend),
                i,
            )
        })
        .ok_or_else(|| Error::NoAdapter {
            backends: "all".into(),
        })?;
    let i = &infos[best];
    let mut reason = format!(
        "{} on {}: discrete > integrated > virtual > CPU, Vulkan first",
        type_name(i.device_type),
        backend_name(i.backend)
    );
    if let Some(w) = wanted {
        reason = format!("GPGPU_ADAPTER={w:?} matched; then {reason}");
    }
    if candidates.len() == 1 && wanted.is_none() {
        reason = format!("the only adapter: {}", type_name(i.device_type));
    }
    Ok((best, reason))
}

impl Gpu {
    /// Opens the best adapter, honouring `GPGPU_ADAPTER` and `WGPU_BACKEND`.
    pub fn new() -> Result<Self> {
        Self::with_options(&GpuOptions::from_env()?)
    }

    /// Opens an adapter chosen by `opts`.
    pub fn with_options(opts: &GpuOptions) -> Result<Self> {
        futures::executor::block_on(Self::open(opts))
    }

    /// Every adapter the rules would consider, in enumeration order, the chosen one marked.
    pub fn enumerate(opts: &GpuOptions) -> Result<Vec<AdapterSummary>> {
        let backends = opts.backends.unwrap_or(wgpu::Backends::all());
        let instance = make_instance(backends);
        let adapters = futures::executor::block_on(instance.enumerate_adapters(backends));
        let infos: Vec<_> = adapters.iter().map(|a| a.get_info()).collect();
        let chosen = choose(&infos, opts.adapter.as_deref()).ok().map(|c| c.0);
        Ok(adapters
            .iter()
            .enumerate()
            .map(|(i, a)| summary(&a.get_info(), Some(i) == chosen))
            .collect())
    }

    async fn open(opts: &GpuOptions) -> Result<Self> {
        let backends = opts.backends.unwrap_or(wgpu::Backends::all());
        let instance = make_instance(backends);
        let mut adapters = instance.enumerate_adapters(backends).await;
        if adapters.is_empty() {
            return Err(Error::NoAdapter {
                backends: backends_names(backends),
            });
        }
        let infos: Vec<_> = adapters.iter().map(|a| a.get_info()).collect();
        let (idx, reason) = choose(&infos, opts.adapter.as_deref())?;
        let adapter = adapters.swap_remove(idx);
        let ainfo = adapter.get_info();
        let features = adapter.features() & WANTED_FEATURES;
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("gpgpu"),
                required_features: features,
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| Error::RequestDevice {
                adapter: ainfo.name.clone(),
                message: e.to_string(),
            })?;

        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        let lost = Arc::new(Mutex::new(None));
        let lost_sink = lost.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if let Ok(mut l) = lost_sink.lock() {
                *l = Some(match reason {
                    wgpu::DeviceLostReason::Destroyed => format!("destroyed: {msg}"),
                    wgpu::DeviceLostReason::Unknown => msg.to_string(),
                });
            }
        });

        let subgroup_size = features
            .contains(wgpu::Features::SUBGROUP)
            .then_some((ainfo.subgroup_min_size, ainfo.subgroup_max_size));
        let info = GpuInfo {
            name: ainfo.name.clone(),
            backend: backend_name(ainfo.backend).to_string(),
            device_type: type_name(ainfo.device_type).to_string(),
            driver: ainfo.driver.clone(),
            driver_info: ainfo.driver_info.clone(),
            reason,
            limits,
            features,
            subgroup_size,
            timestamp_period_ns: queue.get_timestamp_period(),
        };
        Ok(Self {
            inner: Arc::new(GpuInner {
                device,
                queue,
                adapter,
                info,
                kernels: Cache::default(),
                shaders: Mutex::new(Registry::default()),
                uncaptured,
                lost,
                force_checks: std::env::var("GPGPU_RUNTIME_CHECKS").is_ok_and(|v| v.trim() == "1"),
                _instance: instance,
            }),
        })
    }

    /// What the adapter is and can do.
    pub fn info(&self) -> &GpuInfo {
        &self.inner.info
    }
    /// The limits the device was opened with.
    pub fn limits(&self) -> &wgpu::Limits {
        &self.inner.info.limits
    }
    /// The raw wgpu device, for what the layer does not wrap.
    pub fn device(&self) -> &wgpu::Device {
        &self.inner.device
    }
    /// The raw wgpu queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.inner.queue
    }
    /// The raw wgpu adapter.
    pub fn adapter(&self) -> &wgpu::Adapter {
        &self.inner.adapter
    }

    /// Number of distinct kernels compiled so far on this Gpu (the cache's size).
    pub fn compiled_kernels(&self) -> usize {
        self.inner.kernels.len()
    }

    /// Blocks until all submitted work is done.
    pub fn wait_idle(&self) -> Result<()> {
        self.inner
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Poll(e.to_string()))?;
        self.check()
    }

    /// Fails if the device was lost or an error escaped every scope.
    pub fn check(&self) -> Result<()> {
        if let Some(l) = self.inner.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(Error::DeviceLost(l));
        }
        if let Ok(mut v) = self.inner.uncaptured.lock()
            && !v.is_empty()
        {
            let msg = v.join("; ");
            v.clear();
            return Err(Error::Validation(msg));
        }
        Ok(())
    }

    /// Runs `f` inside validation, out-of-memory and internal error scopes and returns what they caught.
    pub fn scoped<R>(&self, f: impl FnOnce() -> R) -> Result<R> {
        let d = &self.inner.device;
        let oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let internal = d.push_error_scope(wgpu::ErrorFilter::Internal);
        let val = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let r = f();
        let ev = futures::executor::block_on(val.pop());
        let ei = futures::executor::block_on(internal.pop());
        let eo = futures::executor::block_on(oom.pop());
        // On a lost device every call fails validation ("buffer is invalid"); report the cause.
        if let Some(l) = self.inner.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(Error::DeviceLost(l));
        }
        if let Some(e) = eo.or(ev).or(ei) {
            return Err(Error::from_wgpu(e));
        }
        self.check()?;
        Ok(r)
    }

    /// Refuses `requested` if it is past `max`, naming the limit.
    pub(crate) fn check_limit(
        &self,
        limit: &'static str,
        what: &str,
        requested: u64,
        max: u64,
    ) -> Result<()> {
        if requested > max {
            Err(Error::LimitExceeded {
                limit,
                what: what.to_string(),
                requested,
                max,
            })
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::{AdapterInfo, Backend, DeviceType};

    fn info(name: &str, t: DeviceType, b: Backend) -> AdapterInfo {
        let mut i = AdapterInfo::new(t, b);
        i.name = name.into();
        i
    }

    #[test]
    fn discrete_beats_integrated_beats_cpu_and_vulkan_beats_gl() {
        let list = [
            info("soft", DeviceType::Cpu, Backend::Vulkan),
            info("igpu-gl", DeviceType::IntegratedGpu, Backend::Gl),
            info("dgpu-gl", DeviceType::DiscreteGpu, Backend::Gl),
            info("dgpu-vk", DeviceType::DiscreteGpu, Backend::Vulkan),
            info("virt", DeviceType::VirtualGpu, Backend::Vulkan),
        ];
        assert_eq!(choose(&list, None).unwrap().0, 3);
        assert_eq!(choose(&list[..3], None).unwrap().0, 2);
        assert_eq!(
            choose(&[list[0].clone(), list[4].clone()], None).unwrap().0,
            1
        );
        assert_eq!(
            choose(&[list[0].clone(), list[1].clone()], None).unwrap().0,
            1
        );
    }

    #[test]
    fn backends_and_the_reason_are_named_in_words() {
        assert_eq!(backend_name(Backend::Gl), "OpenGL");
        assert_eq!(backend_name(Backend::Dx12), "DirectX 12");
        assert_eq!(
            backends_names(wgpu::Backends::VULKAN | wgpu::Backends::GL),
            "Vulkan, OpenGL"
        );
        let list = [
            info("igpu-gl", DeviceType::IntegratedGpu, Backend::Gl),
            info("soft", DeviceType::Cpu, Backend::Vulkan),
        ];
        let (_, why) = choose(&list, None).unwrap();
        assert!(why.starts_with("integrated GPU on OpenGL:"), "{why}");
        let e = choose(&list, Some("radeon")).unwrap_err().to_string();
        assert!(e.contains("igpu-gl (OpenGL)"), "{e}");
    }

    #[test]
    fn name_override_is_a_case_insensitive_substring() {
        let list = [
            info("NVIDIA H100", DeviceType::DiscreteGpu, Backend::Vulkan),
            info("llvmpipe", DeviceType::Cpu, Backend::Vulkan),
        ];
        let (i, why) = choose(&list, Some("LLVM")).unwrap();
        assert_eq!(i, 1);
        assert!(why.contains("GPGPU_ADAPTER"), "{why}");
        let e = choose(&list, Some("radeon")).unwrap_err().to_string();
        assert!(
            e.contains("radeon") && e.contains("NVIDIA H100") && e.contains("llvmpipe"),
            "{e}"
        );
    }

    #[test]
    fn bad_backend_names_are_refused() {
        assert!(matches!(
            parse_backends("nonsense"),
            Err(Error::BadBackend(_))
        ));
        assert!(parse_backends("gl").unwrap().contains(wgpu::Backends::GL));
        assert!(
            parse_backends("vulkan,gl")
                .unwrap()
                .contains(wgpu::Backends::VULKAN | wgpu::Backends::GL)
        );
    }
}
