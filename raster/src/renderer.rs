//! The renderer: its pipelines, and what it draws (the shaded image, the visibility image), each
//! recorded into one submit with a timing scope per pass (the passes themselves are in
//! `frame.rs`).

use gpgpu_core::{
    BindingSpec, Buffer, Error, Gpu, Kernel, KernelSpec, Result, Timings, Value, wgpu,
};

use crate::frame::{Frame, copy_bytes, copy_to_buffer, depth_attachment, sky_srgb_clear};
use crate::scene::Scene;
use crate::shaders::{DEPTH, SCENE, SHADERS, VISIBILITY};
use crate::shadow::{FrameUniform, Technique, View};

pub(crate) const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
// f32 bits in integer targets: the float formats are not renderable on every backend (GL).
pub(crate) const SHADOW: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
pub(crate) const GBUF: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// Bytes between per-draw and per-map uniforms (the usual dynamic-offset alignment).
pub(crate) const STRIDE: u64 = 256;
/// The samples per pixel of the shaded image where the adapter can.
pub const MSAA: u32 = 4;

const DEPTH_SPEC: KernelSpec<'static> =
    KernelSpec::new("raster/depth.wgsl", DEPTH, "vs_depth").lib(&SHADERS);
const SCENE_SPEC: KernelSpec<'static> =
    KernelSpec::new("raster/scene.wgsl", SCENE, "vs_scene").lib(&SHADERS);
const VISIBILITY_SPEC: KernelSpec<'static> =
    KernelSpec::new("raster/visibility.wgsl", VISIBILITY, "visibility_main")
        .lib(&SHADERS)
        .bindings(&[
            BindingSpec::uniform::<FrameUniform>("F"),
            BindingSpec::texture("shadow_map"),
            BindingSpec::texture("gpos"),
            BindingSpec::texture("gnrm"),
            BindingSpec::read_write::<f32>("vis"),
            BindingSpec::args("args"),
        ]);

/// Every module the renderer builds, for validation without a GPU: the render modules and the
/// visibility kernel.
pub fn for_each_spec(
    mut render: impl FnMut(&KernelSpec<'static>) -> Result<()>,
    mut kernel: impl FnMut(&KernelSpec<'static>) -> Result<()>,
) -> Result<()> {
    render(&DEPTH_SPEC)?;
    render(&SCENE_SPEC)?;
    kernel(&VISIBILITY_SPEC)
}

/// A shaded image: sRGB RGBA8 rows, top first.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width * height * 4` bytes, sRGB.
    pub rgba: Vec<u8>,
    /// Each pass's time (`shadow`, `gbuffer`, `reference`, `shade`).
    pub timings: Timings,
}

/// Per-pixel light visibility in 0..=1, -1 where no surface is (the sky).
#[derive(Clone, Debug)]
pub struct Visibility {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major, top first.
    pub vis: Vec<f32>,
    /// Each pass's time.
    pub timings: Timings,
}

/// The G-buffer and shadow map read back (for the CPU twin's tests).
#[derive(Clone)]
pub struct Buffers {
    /// World position (w 1 where a surface is) per pixel.
    pub pos: Vec<[f32; 4]>,
    /// Face normal per pixel.
    pub nrm: Vec<[f32; 4]>,
    /// The light centre's shadow map, forward depths.
    pub map: Vec<f32>,
    /// The frame uniform they were drawn with.
    pub frame: FrameUniform,
}

/// The renderer: its pipelines, on one Gpu.
pub struct Renderer {
    pub(crate) gpu: Gpu,
    msaa: u32,
    notes: Vec<String>,
    pub(crate) frame_layout: wgpu::BindGroupLayout,
    pub(crate) depth_frame_layout: wgpu::BindGroupLayout,
    pub(crate) draw_layout: wgpu::BindGroupLayout,
    pub(crate) map_layout: wgpu::BindGroupLayout,
    pub(crate) mesh_layout: wgpu::BindGroupLayout,
    pub(crate) depth: wgpu::RenderPipeline,
    pub(crate) gbuffer: wgpu::RenderPipeline,
    pub(crate) shade: wgpu::RenderPipeline,
    pub(crate) vis: Kernel,
}

fn uniform_entry(
    binding: u32,
    vis: wgpu::ShaderStages,
    dynamic: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: vis,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

fn vertex_storage(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Renderer {
    /// Builds the pipelines, checking what the adapter can render: the shaded image is 4x
    /// multisampled where the adapter can, single-sampled otherwise (said in [`Renderer::notes`]);
    /// an adapter that cannot render to R32Uint and Rgba32Uint targets is refused, naming them.
    pub fn new(gpu: &Gpu) -> Result<Renderer> {
        Self::with_samples(gpu, MSAA)
    }

    /// [`Renderer::new`] with at most `samples` per pixel of the shaded image (1 or 4).
    pub fn with_samples(gpu: &Gpu, samples: u32) -> Result<Renderer> {
        if samples != 1 && samples != MSAA {
            return Err(Error::invalid(format!(
                "{samples} samples per pixel: the renderer draws 1 or {MSAA}"
            )));
        }
        let adapter = gpu.adapter();
        for (f, what) in [
            (SHADOW, "shadow maps"),
            (GBUF, "the G-buffer"),
            (COLOR, "the image"),
        ] {
            let u = adapter.get_texture_format_features(f).allowed_usages;
            if !u.contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
                return Err(Error::invalid(format!(
                    "adapter {} cannot render to {f:?} targets, which {what} need",
                    gpu.info().name
                )));
            }
        }
        let mut notes = Vec::new();
        let ms = |f| {
            adapter
                .get_texture_format_features(f)
                .flags
                .sample_count_supported(MSAA)
        };
        let msaa = if samples == 1 {
            1
        } else if ms(COLOR) && ms(DEPTH_FORMAT) {
            MSAA
        } else {
            notes.push(format!(
                "adapter {} cannot multisample {COLOR:?} and {DEPTH_FORMAT:?} {MSAA}x: the image \
                 is drawn with one sample per pixel",
                gpu.info().name
            ));
            1
        };
        if !adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::VERTEX_STORAGE)
        {
            return Err(Error::invalid(format!(
                "adapter {} has no storage buffers in vertex shaders, which read the meshes",
                gpu.info().name
            )));
        }
        if gpu.limits().max_storage_buffers_per_shader_stage < 2 {
            return Err(Error::invalid(format!(
                "adapter {} has no storage buffers in fragment shaders, which the reference's \
                 shaded image reads",
                gpu.info().name
            )));
        }
        let device = gpu.device();
        let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let (frame_layout, depth_frame_layout, draw_layout, map_layout, mesh_layout) =
            gpu.scoped(|| {
                let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("raster frame"),
                    entries: &[
                        uniform_entry(0, vf, false),
                        wgpu::BindGroupLayoutEntry {
                            binding: 1,
                            visibility: wgpu::ShaderStages::FRAGMENT,
                            ty: wgpu::BindingType::Texture {
                                sample_type: wgpu::TextureSampleType::Uint,
                                view_dimension: wgpu::TextureViewDimension::D2,
                                multisampled: false,
                            },
                            count: None,
                        },
                        wgpu::BindGroupLayoutEntry {
                            binding: 2,
                            visibility: wgpu::ShaderStages::FRAGMENT,
                            ty: wgpu::BindingType::Buffer {
                                ty: wgpu::BufferBindingType::Storage { read_only: true },
                                has_dynamic_offset: false,
                                min_binding_size: None,
                            },
                            count: None,
                        },
                    ],
                });
                let depth_frame =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("raster depth frame"),
                        entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX, false)],
                    });
                let draw = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("raster draw"),
                    entries: &[uniform_entry(0, wgpu::ShaderStages::FRAGMENT, true)],
                });
                let map = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("raster map"),
                    entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX, true)],
                });
                let mesh = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("raster mesh"),
                    entries: &[vertex_storage(0), vertex_storage(1)],
                });
                (frame, depth_frame, draw, map, mesh)
            })?;
        let depth_module = gpu.shader_module(&DEPTH_SPEC)?;
        let scene_module = gpu.shader_module(&SCENE_SPEC)?;
        let pipeline = |label: &str,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        module: &wgpu::ShaderModule,
                        vs: &str,
                        fs: &str,
                        targets: &[Option<wgpu::ColorTargetState>],
                        samples: u32| {
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let target = |f| Some(wgpu::ColorTargetState::from(f));
        let (depth, gbuffer, shade) = gpu.scoped(|| {
            (
                pipeline(
                    "raster shadow map",
                    &[
                        Some(&depth_frame_layout),
                        Some(&map_layout),
                        Some(&mesh_layout),
                    ],
                    &depth_module,
                    "vs_depth",
                    "fs_depth",
                    &[target(SHADOW)],
                    1,
                ),
                pipeline(
                    "raster gbuffer",
                    &[Some(&frame_layout), Some(&draw_layout), Some(&mesh_layout)],
                    &scene_module,
                    "vs_scene",
                    "fs_gbuffer",
                    &[target(GBUF), target(GBUF)],
                    1,
                ),
                pipeline(
                    "raster shade",
                    &[Some(&frame_layout), Some(&draw_layout), Some(&mesh_layout)],
                    &scene_module,
                    "vs_scene",
                    "fs_shade",
                    &[target(COLOR)],
                    msaa,
                ),
            )
        })?;
        let vis = gpu.kernel(&VISIBILITY_SPEC)?;
        Ok(Renderer {
            gpu: gpu.clone(),
            msaa,
            notes,
            frame_layout,
            depth_frame_layout,
            draw_layout,
            map_layout,
            mesh_layout,
            depth,
            gbuffer,
            shade,
            vis,
        })
    }

    /// Samples per pixel of the shaded image (4, or 1 where the adapter cannot multisample).
    pub fn msaa(&self) -> u32 {
        self.msaa
    }

    /// What the renderer had to give up on this adapter, in words.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The Gpu it draws on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    fn check(&self, scene: &Scene, view: &View) -> Result<()> {
        if scene.draws.is_empty() {
            return Err(Error::invalid("the scene has nothing to draw"));
        }
        let max = self.gpu.limits().max_texture_dimension_2d;
        if view.width == 0 || view.height == 0 || view.width > max || view.height > max {
            return Err(Error::invalid(format!(
                "image size {}x{} is not from 1 to {max} a side (the adapter's largest texture)",
                view.width, view.height
            )));
        }
        view.shadows.check(max)
    }

    /// Draws `scene` from `view`: the shaded image, read back.
    pub fn render(&self, scene: &Scene, view: &View) -> Result<Image> {
        self.check(scene, view)?;
        let f = Frame::new(self, scene, view)?;
        let (w, h) = (view.width, view.height);
        let tech = view.shadows.technique;
        let mut rec = self.gpu.recorder();
        if tech == Technique::Reference {
            f.reference(self, &mut rec, scene)?;
        } else if tech != Technique::None {
            rec.scope("shadow", |r| {
                f.shadow_pass(self, r, scene, 0);
                Ok(())
            })?;
        }
        // Single-sampled, the target itself is read back.
        let color_usage = if self.msaa > 1 {
            wgpu::TextureUsages::RENDER_ATTACHMENT
        } else {
            wgpu::TextureUsages::COPY_SRC
        };
        let color = f.texture(w, h, COLOR, self.msaa, color_usage)?;
        let resolve = if self.msaa > 1 {
            Some(f.texture(w, h, COLOR, 1, wgpu::TextureUsages::COPY_SRC)?)
        } else {
            None
        };
        let depth = f.texture(w, h, DEPTH_FORMAT, self.msaa, wgpu::TextureUsages::empty())?;
        let color_view = color.create_view(&Default::default());
        let resolve_view = resolve.as_ref().map(|t| t.create_view(&Default::default()));
        let depth_view = depth.create_view(&Default::default());
        rec.scope("shade", |r| {
            let enc = r.raw_encoder();
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("raster shade"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: resolve_view.as_ref(),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(sky_srgb_clear()),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(depth_attachment(&depth_view)),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.shade);
            pass.set_bind_group(0, &f.frame_group, &[]);
            f.draw_all(&mut pass, scene);
            Ok(())
        })?;
        let out = resolve.as_ref().unwrap_or(&color);
        let (readback, padded) = f.readback_buffer(w, h)?;
        copy_to_buffer(rec.raw_encoder(), out, &readback, padded, w, h);
        let timings = rec.run()?;
        let bytes: Vec<u8> = bytemuck::cast_slice(&readback.read_blocking()?).to_vec();
        let mut rgba = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h as usize {
            let s = y * padded as usize;
            rgba.extend_from_slice(&bytes[s..s + w as usize * 4]);
        }
        Ok(Image {
            width: w,
            height: h,
            rgba,
            timings,
        })
    }

    /// The light's visibility per pixel, from the G-buffer (one sample a pixel, at its centre):
    /// what the techniques are compared by.
    pub fn visibility(&self, scene: &Scene, view: &View) -> Result<Visibility> {
        Ok(self.visibility_with(scene, view, false)?.0)
    }

    /// [`Renderer::visibility`], with the G-buffer and the light centre's map read back.
    pub fn visibility_buffers(&self, scene: &Scene, view: &View) -> Result<(Visibility, Buffers)> {
        let (v, b) = self.visibility_with(scene, view, true)?;
        Ok((v, b.expect("buffers were asked for")))
    }

    fn visibility_with(
        &self,
        scene: &Scene,
        view: &View,
        keep: bool,
    ) -> Result<(Visibility, Option<Buffers>)> {
        self.check(scene, view)?;
        let f = Frame::new(self, scene, view)?;
        let (w, h) = (view.width, view.height);
        let mut rec = self.gpu.recorder();
        if view.shadows.technique == Technique::Reference {
            f.reference(self, &mut rec, scene)?;
        } else {
            f.gbuffer_pass(self, &mut rec, scene)?;
            rec.scope("shadow", |r| {
                f.shadow_pass(self, r, scene, 0);
                Ok(())
            })?;
            let args = [
                ("mode", Value::U32(0)),
                ("width", Value::U32(w)),
                ("height", Value::U32(h)),
                ("weight", Value::F32(1.0)),
                ("off_x", Value::F32(0.0)),
                ("off_y", Value::F32(0.0)),
            ];
            let bind = f.vis_bind(self, &args)?;
            rec.scope("visibility", |r| {
                r.dispatch_grid(&self.vis, &[&bind], [w, h, 1])
            })?;
        }
        let mut kept = None;
        let readbacks = if keep {
            if view.shadows.technique == Technique::Reference {
                // The centre map for the twin: drawn last, after the reference's maps.
                f.shadow_pass(self, &mut rec, scene, 0);
            }
            let (pb, padded) = f.readback_buffer_bytes(w * 16, h)?;
            let (nb, _) = f.readback_buffer_bytes(w * 16, h)?;
            let s = view.shadows.map_size;
            let (mb, mpad) = f.readback_buffer_bytes(s * 4, s)?;
            let enc = rec.raw_encoder();
            copy_bytes(enc, &f.gpos, &pb, padded, w, h);
            copy_bytes(enc, &f.gnrm, &nb, padded, w, h);
            copy_bytes(enc, &f.map, &mb, mpad, s, s);
            Some((pb, nb, mb, padded, mpad))
        } else {
            None
        };
        let timings = rec.run()?;
        let vis = f.vis.read_blocking()?;
        if let Some((pb, nb, mb, padded, mpad)) = readbacks {
            let unpad = |b: &Buffer<u32>, pad: u32, row: u32, rows: u32| -> Result<Vec<u8>> {
                let bytes: Vec<u8> = bytemuck::cast_slice(&b.read_blocking()?).to_vec();
                let mut out = Vec::with_capacity((row * rows) as usize);
                for y in 0..rows as usize {
                    let s = y * pad as usize;
                    out.extend_from_slice(&bytes[s..s + row as usize]);
                }
                Ok(out)
            };
            let s = view.shadows.map_size;
            kept = Some(Buffers {
                pos: bytemuck::pod_collect_to_vec(&unpad(&pb, padded, w * 16, h)?),
                nrm: bytemuck::pod_collect_to_vec(&unpad(&nb, padded, w * 16, h)?),
                map: bytemuck::pod_collect_to_vec(&unpad(&mb, mpad, s * 4, s)?),
                frame: f.uniform,
            });
        }
        Ok((
            Visibility {
                width: w,
                height: h,
                vis,
                timings,
            },
            kept,
        ))
    }
}
