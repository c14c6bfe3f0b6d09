//! A module's bindings as a bind-group layout, and the checks of a kernel spec's declared
//! bindings against them.

use wgpu::naga;

use super::front::Module;
use crate::error::{Error, Result};
use crate::reflect::Shape;
use crate::spec::{BindingKind, BindingSpec, KernelSpec};

/// One binding as the shader declares it.
#[derive(Debug)]
pub(super) struct BindInfo {
    pub(super) name: String,
    pub(super) group: u32,
    pub(super) binding: u32,
    pub(super) ty: wgpu::BindingType,
    /// The buffer's WGSL type (buffers only).
    pub(super) shape: Option<Shape>,
    /// The least bytes a buffer bound here must hold.
    pub(super) min_size: u64,
}

impl BindInfo {
    /// `name` (@group(g) @binding(b), a read-only storage buffer of `array<f32>`).
    pub(super) fn describe(&self) -> String {
        let what = match &self.ty {
            wgpu::BindingType::Buffer { ty, .. } => {
                let t = self.shape.as_ref().map(Shape::wgsl).unwrap_or_default();
                match ty {
                    wgpu::BufferBindingType::Uniform => format!("a uniform buffer of `{t}`"),
                    wgpu::BufferBindingType::Storage { read_only: true } => {
                        format!("a read-only storage buffer of `{t}`")
                    }
                    wgpu::BufferBindingType::Storage { read_only: false } => {
                        format!("a read-write storage buffer of `{t}`")
                    }
                }
            }
            wgpu::BindingType::Texture { view_dimension, .. } => {
                format!("a sampled {} texture", dim_name(*view_dimension))
            }
            wgpu::BindingType::StorageTexture {
                view_dimension,
                format,
                ..
            } => format!(
                "a {} storage texture of {format:?}",
                dim_name(*view_dimension)
            ),
            wgpu::BindingType::Sampler(_) => "a sampler".into(),
            _ => "an unsupported binding".into(),
        };
        format!(
            "`{}` (@group({}) @binding({}), {what})",
            self.name, self.group, self.binding
        )
    }

    pub(super) fn read_only(&self) -> bool {
        !matches!(
            self.ty,
            wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: false },
                ..
            }
        )
    }
}

pub(super) fn dim_name(d: wgpu::TextureViewDimension) -> &'static str {
    match d {
        wgpu::TextureViewDimension::D1 => "1D",
        wgpu::TextureViewDimension::D2 => "2D",
        wgpu::TextureViewDimension::D2Array => "2D array",
        wgpu::TextureViewDimension::Cube => "cube",
        wgpu::TextureViewDimension::CubeArray => "cube array",
        wgpu::TextureViewDimension::D3 => "3D",
    }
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

/// Every binding the module declares, per group in binding order: one layout serves all entry
/// points of a module, so they can share bind groups (auto layouts would drop bindings an entry
/// point does not touch).
pub(super) fn reflect_bindings(m: &Module, spec: &KernelSpec<'_>) -> Result<Vec<Vec<BindInfo>>> {
    let label = spec.label;
    let resolved_shape = |g: u32, b: u32| {
        m.resolved.global_variables.iter().find_map(|(_, v)| {
            v.binding
                .as_ref()
                .filter(|rb| rb.group == g && rb.binding == b)
                .map(|_| Shape::of(&m.resolved, v.ty))
        })
    };
    let mut bindings: Vec<Vec<BindInfo>> = Vec::new();
    for (_, var) in m.module.global_variables.iter() {
        let Some(rb) = &var.binding else { continue };
        let mut ty = binding_type(&m.module, var).map_err(|msg| Error::ShaderInvalid {
            label: label.into(),
            message: format!("@group({}) @binding({}): {msg}", rb.group, rb.binding),
        })?;
        let name = var.name.clone().unwrap_or_default();
        let mut shape = None;
        let mut min_size = 0;
        if let wgpu::BindingType::Buffer {
            has_dynamic_offset,
            min_binding_size,
            ..
        } = &mut ty
        {
            // A binding no entry point uses is compacted away: keep its declared shape.
            let s = resolved_shape(rb.group, rb.binding)
                .unwrap_or_else(|| Shape::of(&m.module, var.ty));
            min_size = s.min_size();
            *min_binding_size = wgpu::BufferSize::new(min_size);
            *has_dynamic_offset = spec.options.dynamic.contains(&name.as_str());
            shape = Some(s);
        } else if spec.options.dynamic.contains(&name.as_str()) {
            return Err(Error::invalid(format!(
                "{label}: `{name}` is not a buffer and cannot take a dynamic offset"
            )));
        }
        let g = rb.group as usize;
        if bindings.len() <= g {
            bindings.resize_with(g + 1, Vec::new);
        }
        bindings[g].push(BindInfo {
            name,
            group: rb.group,
            binding: rb.binding,
            ty,
            shape,
            min_size,
        });
    }
    for b in &mut bindings {
        b.sort_by_key(|b| b.binding);
    }
    for d in spec.options.dynamic {
        if !bindings.iter().flatten().any(|b| b.name == *d) {
            return Err(Error::invalid(format!(
                "{label}: no binding named `{d}` to make dynamic"
            )));
        }
    }
    check_spec(label, &bindings, spec.bindings)?;
    Ok(bindings)
}

pub(super) fn check_spec(
    label: &str,
    bindings: &[Vec<BindInfo>],
    spec: &[BindingSpec<'_>],
) -> Result<()> {
    let err = |msg: String| Error::invalid(format!("{label}: {msg}"));
    if spec.is_empty() {
        return Ok(());
    }
    let all: Vec<&BindInfo> = bindings.iter().flatten().collect();
    for b in &all {
        if !spec.iter().any(|s| s.name == b.name) {
            return Err(err(format!(
                "the spec does not declare binding {}",
                b.describe()
            )));
        }
    }
    for s in spec {
        let Some(b) = all.iter().find(|b| b.name == s.name) else {
            return Err(err(format!(
                "the spec declares a binding `{}` the shader does not have (it has {})",
                s.name,
                all.iter()
                    .map(|b| format!("`{}`", b.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        let kind_ok = match (s.kind, &b.ty) {
            (
                BindingKind::Storage { read_only, .. },
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: r },
                    ..
                },
            ) => {
                if read_only != *r {
                    return Err(err(format!(
                        "the spec declares `{}` {}, the shader {}",
                        s.name,
                        if read_only { "read-only" } else { "read-write" },
                        b.describe()
                    )));
                }
                true
            }
            (
                BindingKind::Uniform(_),
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    ..
                },
            ) => true,
            (BindingKind::Texture, wgpu::BindingType::Texture { .. })
            | (BindingKind::StorageTexture, wgpu::BindingType::StorageTexture { .. })
            | (BindingKind::Sampler, wgpu::BindingType::Sampler(_)) => true,
            _ => false,
        };
        if !kind_ok {
            return Err(err(format!(
                "the spec declares `{}` as {}, the shader has {}",
                s.name,
                spec_kind_name(s.kind),
                b.describe()
            )));
        }
        let host = match s.kind {
            BindingKind::Storage { elem, .. } => elem,
            BindingKind::Uniform(ty) => ty,
            _ => None,
        };
        if let (Some(h), Some(shape)) = (host, &b.shape)
            && let Err(why) = shape.accepts(h)
        {
            return Err(err(format!(
                "the spec's {} for {} does not match: {why}",
                h.rust_name(),
                b.describe()
            )));
        }
    }
    Ok(())
}

fn spec_kind_name(k: BindingKind) -> &'static str {
    match k {
        BindingKind::Storage {
            read_only: true, ..
        } => "a read-only storage buffer",
        BindingKind::Storage { .. } => "a read-write storage buffer",
        BindingKind::Uniform(_) => "a uniform buffer",
        BindingKind::Texture => "a sampled texture",
        BindingKind::StorageTexture => "a storage texture",
        BindingKind::Sampler => "a sampler",
    }
}
