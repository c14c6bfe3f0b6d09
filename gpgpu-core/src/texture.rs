//! 2D and 3D textures for kernels that sample (filtered) or write texels.

use crate::binding::{Binding, TextureBinding};
use crate::error::{Error, Result};
use crate::gpu::Gpu;

/// Texel formats the layer supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TexFormat {
    /// 8-bit unsigned normalised, one channel.
    R8Unorm,
    /// 16-bit unsigned normalised, one channel (needs TEXTURE_FORMAT_16BIT_NORM).
    R16Unorm,
    /// 16-bit float, one channel.
    R16Float,
    /// 32-bit float, one channel.
    R32Float,
    /// 8-bit unsigned normalised RGBA.
    Rgba8Unorm,
    /// 16-bit float RGBA.
    Rgba16Float,
    /// 32-bit float RGBA.
    Rgba32Float,
}

impl TexFormat {
    /// The wgpu format.
    pub fn wgpu(self) -> wgpu::TextureFormat {
        match self {
            TexFormat::R8Unorm => wgpu::TextureFormat::R8Unorm,
            TexFormat::R16Unorm => wgpu::TextureFormat::R16Unorm,
            TexFormat::R16Float => wgpu::TextureFormat::R16Float,
            TexFormat::R32Float => wgpu::TextureFormat::R32Float,
            TexFormat::Rgba8Unorm => wgpu::TextureFormat::Rgba8Unorm,
            TexFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
            TexFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        }
    }
    /// Bytes per texel.
    pub fn texel_bytes(self) -> u32 {
        match self {
            TexFormat::R8Unorm => 1,
            TexFormat::R16Unorm | TexFormat::R16Float => 2,
            TexFormat::R32Float | TexFormat::Rgba8Unorm => 4,
            TexFormat::Rgba16Float => 8,
            TexFormat::Rgba32Float => 16,
        }
    }
}

/// A 2D or 3D texture with one mip level, usable as sampled and (where the format allows) storage.
pub struct Texture {
    raw: wgpu::Texture,
    view: wgpu::TextureView,
    size: [u32; 3],
    three_d: bool,
    format: TexFormat,
    gpu: Gpu,
}

impl std::fmt::Debug for Texture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Texture")
            .field("size", &self.size)
            .field("format", &self.format)
            .finish()
    }
}

impl Texture {
    /// A zeroed `w` x `h` 2D texture.
    pub fn new_2d(gpu: &Gpu, w: u32, h: u32, format: TexFormat) -> Result<Self> {
        Self::new(gpu, [w, h, 1], false, format)
    }

    /// A zeroed `w` x `h` x `d` 3D texture.
    pub fn new_3d(gpu: &Gpu, w: u32, h: u32, d: u32, format: TexFormat) -> Result<Self> {
        Self::new(gpu, [w, h, d], true, format)
    }

    fn new(gpu: &Gpu, size: [u32; 3], three_d: bool, format: TexFormat) -> Result<Self> {
        if size.contains(&0) {
            return Err(Error::invalid(format!(
                "texture size {size:?} has a zero dimension"
            )));
        }
        let l = gpu.limits();
        let (limit, max) = if three_d {
            ("max_texture_dimension_3d", l.max_texture_dimension_3d)
        } else {
            ("max_texture_dimension_2d", l.max_texture_dimension_2d)
        };
        let what = format!("texture of {size:?}");
        for s in size {
            gpu.check_limit(limit, &what, s as u64, max as u64)?;
        }
        let wf = format.wgpu();
        let allowed = gpu.adapter().get_texture_format_features(wf).allowed_usages;
        if !gpu
            .device()
            .features()
            .contains(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM)
            && format == TexFormat::R16Unorm
        {
            return Err(Error::invalid(
                "R16Unorm textures need TEXTURE_FORMAT_16BIT_NORM, which this adapter lacks",
            ));
        }
        let mut usage = wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST;
        let storage_ok = allowed.contains(wgpu::TextureUsages::STORAGE_BINDING)
            && (gpu
                .device()
                .features()
                .contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES)
                || matches!(
                    format,
                    TexFormat::R32Float
                        | TexFormat::Rgba8Unorm
                        | TexFormat::Rgba16Float
                        | TexFormat::Rgba32Float
                ));
        if storage_ok {
            usage |= wgpu::TextureUsages::STORAGE_BINDING;
        }
        let raw = gpu.scoped(|| {
            gpu.device().create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: size[2],
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: if three_d {
                    wgpu::TextureDimension::D3
                } else {
                    wgpu::TextureDimension::D2
                },
                format: wf,
                usage,
                view_formats: &[],
            })
        })?;
        let view = raw.create_view(&Default::default());
        Ok(Self {
            raw,
            view,
            size,
            three_d,
            format,
            gpu: gpu.clone(),
        })
    }

    /// Size in texels (depth 1 for 2D).
    pub fn size(&self) -> [u32; 3] {
        self.size
    }
    /// The texel format.
    pub fn format(&self) -> TexFormat {
        self.format
    }
    /// Whether this is a 3D texture.
    pub fn is_3d(&self) -> bool {
        self.three_d
    }
    /// Whether kernels may write it as a storage texture.
    pub fn is_storage(&self) -> bool {
        self.raw
            .usage()
            .contains(wgpu::TextureUsages::STORAGE_BINDING)
    }
    /// The raw wgpu texture.
    pub fn raw(&self) -> &wgpu::Texture {
        &self.raw
    }
    /// Binds the texture's view (sampled or storage, as the shader declares it).
    pub fn binding(&self) -> Binding<'_> {
        let dim = if self.three_d {
            wgpu::TextureViewDimension::D3
        } else {
            wgpu::TextureViewDimension::D2
        };
        Binding::Texture(TextureBinding {
            view: &self.view,
            info: Some((dim, self.format.wgpu())),
        })
    }

    fn texel_count(&self) -> u64 {
        self.size.iter().map(|&s| s as u64).product()
    }

    /// Uploads tightly packed texels (rows of `width * texel_bytes`, then rows, then slices).
    pub fn upload<T: bytemuck::Pod>(&self, data: &[T]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let want = self.texel_count() * self.format.texel_bytes() as u64;
        if bytes.len() as u64 != want {
            return Err(Error::invalid(format!(
                "texture of {:?} {:?} holds {want} bytes, {} given",
                self.size,
                self.format,
                bytes.len()
            )));
        }
        let row = self.size[0] * self.format.texel_bytes();
        self.gpu.scoped(|| {
            self.gpu.queue().write_texture(
                self.raw.as_image_copy(),
                bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(self.size[1]),
                },
                self.raw.size(),
            )
        })
    }

    /// Downloads the texels, tightly packed, as `T` (whose size must divide the texel data).
    pub fn download<T: bytemuck::Pod>(&self) -> Result<Vec<T>> {
        let tb = self.format.texel_bytes();
        let row = self.size[0] * tb;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let rows = self.size[1] as u64 * self.size[2] as u64;
        let gpu = &self.gpu;
        let staging = gpu.scoped(|| {
            let staging = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpgpu texture readback"),
                size: padded as u64 * rows,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut enc = gpu.device().create_command_encoder(&Default::default());
            enc.copy_texture_to_buffer(
                self.raw.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &staging,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(self.size[1]),
                    },
                },
                self.raw.size(),
            );
            gpu.queue().submit([enc.finish()]);
            staging
        })?;
        let (tx, rx) = std::sync::mpsc::channel();
        staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        gpu.device()
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Poll(e.to_string()))?;
        rx.recv()
            .map_err(|e| Error::Map(e.to_string()))?
            .map_err(|e| Error::Map(e.to_string()))?;
        let mut out = Vec::with_capacity((row as u64 * rows) as usize);
        {
            let view = staging
                .slice(..)
                .get_mapped_range()
                .map_err(|e| Error::Map(e.to_string()))?;
            for r in 0..rows as usize {
                let s = r * padded as usize;
                out.extend_from_slice(&view[s..s + row as usize]);
            }
        }
        staging.unmap();
        gpu.check()?;
        if out.len() % size_of::<T>() != 0 {
            return Err(Error::invalid(
                "texel data is not a whole number of the element type",
            ));
        }
        Ok(bytemuck::pod_collect_to_vec(&out))
    }
}

/// How a sampler filters and wraps. The default: nearest texel, clamped to the edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SamplerDesc {
    /// Linear (trilinear in 3D) filtering rather than nearest.
    pub linear: bool,
    /// Repeat (tiling) rather than clamp-to-edge addressing.
    pub repeat: bool,
}

impl Gpu {
    /// A sampler for sampled textures.
    pub fn sampler(&self, desc: SamplerDesc) -> wgpu::Sampler {
        let filter = if desc.linear {
            wgpu::FilterMode::Linear
        } else {
            wgpu::FilterMode::Nearest
        };
        let address = if desc.repeat {
            wgpu::AddressMode::Repeat
        } else {
            wgpu::AddressMode::ClampToEdge
        };
        self.device().create_sampler(&wgpu::SamplerDescriptor {
            label: None,
            address_mode_u: address,
            address_mode_v: address,
            address_mode_w: address,
            mag_filter: filter,
            min_filter: filter,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        })
    }
}
