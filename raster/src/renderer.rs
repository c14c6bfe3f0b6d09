//! The passes: shadow maps, the G-buffer, the visibility kernel and the shaded image, recorded
//! into one submit with a timing scope per pass.

use gpgpu_core::{
    Binding, BindingSpec, Buffer, Error, Gpu, Kernel, KernelSpec, Recorder, Result, Timings, Value,
    wgpu,
};

use crate::scene::{Drawable, Scene};
use crate::shaders::{DEPTH, SCENE, SHADERS, VISIBILITY};
use crate::shadow::{FrameUniform, Technique, View, frame_uniform};

const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
// f32 bits in integer targets: the float formats are not renderable on every backend (GL).
const SHADOW: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const GBUF: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// Bytes between per-draw and per-map uniforms (the usual dynamic-offset alignment).
const STRIDE: u64 = 256;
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
    gpu: Gpu,
    msaa: u32,
    notes: Vec<String>,
    frame_layout: wgpu::BindGroupLayout,
    depth_frame_layout: wgpu::BindGroupLayout,
    draw_layout: wgpu::BindGroupLayout,
    map_layout: wgpu::BindGroupLayout,
    mesh_layout: wgpu::BindGroupLayout,
    depth: wgpu::RenderPipeline,
    gbuffer: wgpu::RenderPipeline,
    shade: wgpu::RenderPipeline,
    vis: Kernel,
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

fn sky_srgb_clear() -> wgpu::Color {
    // The clear colour of an sRGB target is linear.
    let s = crate::shadow::SKY;
    wgpu::Color {
        r: s[0] as f64,
        g: s[1] as f64,
        b: s[2] as f64,
        a: 1.0,
    }
}

fn depth_attachment(view: &wgpu::TextureView) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store: wgpu::StoreOp::Discard,
        }),
        stencil_ops: None,
    }
}

fn copy_to_buffer(
    enc: &mut wgpu::CommandEncoder,
    tex: &wgpu::Texture,
    buf: &Buffer<u32>,
    padded: u32,
    w: u32,
    h: u32,
) {
    enc.copy_texture_to_buffer(
        tex.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: buf.raw(),
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
}

fn copy_bytes(
    enc: &mut wgpu::CommandEncoder,
    tex: &wgpu::Texture,
    buf: &Buffer<u32>,
    padded: u32,
    w: u32,
    h: u32,
) {
    copy_to_buffer(enc, tex, buf, padded, w, h)
}

/// One frame's resources: uniforms, targets, bind groups.
struct Frame {
    gpu: Gpu,
    uniform: FrameUniform,
    frame_buf: Buffer<FrameUniform>,
    offsets: Vec<glam::Vec2>,
    map: wgpu::Texture,
    map_view: wgpu::TextureView,
    map_depth_view: wgpu::TextureView,
    gpos: wgpu::Texture,
    gnrm: wgpu::Texture,
    vis: Buffer<f32>,
    frame_group: wgpu::BindGroup,
    /// Per draw: its positions and normals.
    mesh_groups: Vec<wgpu::BindGroup>,
    depth_group: wgpu::BindGroup,
    draw_group: wgpu::BindGroup,
    map_group: wgpu::BindGroup,
    width: u32,
    height: u32,
}

impl Frame {
    fn new(r: &Renderer, scene: &Scene, view: &View) -> Result<Frame> {
        let gpu = &r.gpu;
        let (uniform, _) = frame_uniform(scene, view)?;
        let s = &view.shadows;
        let offsets = if s.technique == Technique::Reference {
            s.reference_offsets(&view.light)
        } else {
            vec![glam::Vec2::ZERO]
        };
        let per = (STRIDE / 16) as usize;
        let mut draws = vec![[0f32; 4]; per * scene.draws.len()];
        for (i, d) in scene.draws.iter().enumerate() {
            let m = &d.material;
            let normals = if d.normals.is_some() { 1.0 } else { 0.0 };
            draws[i * per] = [m.front[0], m.front[1], m.front[2], normals];
            draws[i * per + 1] = [m.back[0], m.back[1], m.back[2], m.checker];
        }
        let mut maps = vec![[0f32; 4]; per * offsets.len()];
        for (k, o) in offsets.iter().enumerate() {
            maps[k * per] = [o.x, o.y, 0.0, 0.0];
        }
        let frame_buf = Buffer::from_slice_labelled(gpu, "raster frame", &[uniform])?;
        let draw_buf = Buffer::from_slice_labelled(gpu, "raster draws", &draws)?;
        let map_buf = Buffer::from_slice_labelled(gpu, "raster maps", &maps)?;
        let (w, h) = (view.width, view.height);
        let vis = Buffer::zeroed_labelled(gpu, "raster visibility", (w * h) as usize)?;
        let tex = |w, h, format, usage| make_texture(gpu, w, h, format, 1, usage);
        let sampled = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC;
        let ms = s.map_size;
        let map = tex(ms, ms, SHADOW, sampled)?;
        let map_depth = tex(ms, ms, DEPTH_FORMAT, wgpu::TextureUsages::empty())?;
        let gpos = tex(w, h, GBUF, sampled)?;
        let gnrm = tex(w, h, GBUF, sampled)?;
        let map_view = map.create_view(&Default::default());
        let map_depth_view = map_depth.create_view(&Default::default());
        let device = gpu.device();
        fn ubind(buf: &wgpu::Buffer, size: u64) -> wgpu::BindingResource<'_> {
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: buf,
                offset: 0,
                size: std::num::NonZeroU64::new(size),
            })
        }
        let (frame_group, depth_group, draw_group, map_group) = gpu.scoped(|| {
            let fg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raster frame"),
                layout: &r.frame_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: frame_buf.raw().as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&map_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: vis.raw().as_entire_binding(),
                    },
                ],
            });
            let dg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raster depth frame"),
                layout: &r.depth_frame_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buf.raw().as_entire_binding(),
                }],
            });
            let drg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raster draw"),
                layout: &r.draw_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ubind(draw_buf.raw(), 32),
                }],
            });
            let mg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raster map"),
                layout: &r.map_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ubind(map_buf.raw(), 16),
                }],
            });
            (fg, dg, drg, mg)
        })?;
        let mesh_groups = gpu.scoped(|| {
            scene
                .draws
                .iter()
                .map(|d| {
                    // Without normals of its own, the positions stand in (the shader ignores them).
                    let n = d.normals.as_ref().unwrap_or(&d.positions);
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("raster mesh"),
                        layout: &r.mesh_layout,
                        entries: &[
                            wgpu::BindGroupEntry {
                                binding: 0,
                                resource: d.positions.as_entire_binding(),
                            },
                            wgpu::BindGroupEntry {
                                binding: 1,
                                resource: n.as_entire_binding(),
                            },
                        ],
                    })
                })
                .collect::<Vec<_>>()
        })?;
        Ok(Frame {
            gpu: gpu.clone(),
            uniform,
            frame_buf,
            offsets,
            map,
            map_view,
            map_depth_view,
            gpos,
            gnrm,
            vis,
            frame_group,
            mesh_groups,
            depth_group,
            draw_group,
            map_group,
            width: w,
            height: h,
        })
    }

    fn texture(
        &self,
        w: u32,
        h: u32,
        format: wgpu::TextureFormat,
        samples: u32,
        usage: wgpu::TextureUsages,
    ) -> Result<wgpu::Texture> {
        make_texture(&self.gpu, w, h, format, samples, usage)
    }

    /// A buffer for an RGBA8 image read back, with its padded row length.
    fn readback_buffer(&self, w: u32, h: u32) -> Result<(Buffer<u32>, u32)> {
        self.readback_buffer_bytes(w * 4, h)
    }

    fn readback_buffer_bytes(&self, row: u32, h: u32) -> Result<(Buffer<u32>, u32)> {
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let b = Buffer::zeroed_labelled(&self.gpu, "raster readback", (padded / 4 * h) as usize)?;
        Ok((b, padded))
    }

    fn draw_all(&self, pass: &mut wgpu::RenderPass<'_>, scene: &Scene) {
        for (i, d) in scene.draws.iter().enumerate() {
            pass.set_bind_group(1, &self.draw_group, &[(i as u64 * STRIDE) as u32]);
            pass.set_bind_group(2, &self.mesh_groups[i], &[]);
            draw(pass, d);
        }
    }

    /// The shadow map of the map eye `k` (0: the light's centre, or the reference's first).
    fn shadow_pass(&self, _r: &Renderer, rec: &mut Recorder, scene: &Scene, k: usize) {
        let enc = rec.raw_encoder();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("raster shadow map"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.map_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        // NO_BLOCKER's bits: 1e30 as an f32.
                        r: 1e30f32.to_bits() as f64,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(depth_attachment(&self.map_depth_view)),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&_r.depth);
        pass.set_bind_group(0, &self.depth_group, &[]);
        pass.set_bind_group(1, &self.map_group, &[(k as u64 * STRIDE) as u32]);
        for (i, d) in scene.draws.iter().enumerate().filter(|(_, d)| d.casts) {
            pass.set_bind_group(2, &self.mesh_groups[i], &[]);
            draw(&mut pass, d);
        }
    }

    fn gbuffer_pass(&self, r: &Renderer, rec: &mut Recorder, scene: &Scene) -> Result<()> {
        let depth = self.texture(
            self.width,
            self.height,
            DEPTH_FORMAT,
            1,
            wgpu::TextureUsages::empty(),
        )?;
        let depth_view = depth.create_view(&Default::default());
        let pv = self.gpos.create_view(&Default::default());
        let nv = self.gnrm.create_view(&Default::default());
        rec.scope("gbuffer", |rr| {
            let enc = rr.raw_encoder();
            let clear = |view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("raster gbuffer"),
                color_attachments: &[clear(&pv), clear(&nv)],
                depth_stencil_attachment: Some(depth_attachment(&depth_view)),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&r.gbuffer);
            pass.set_bind_group(0, &self.frame_group, &[]);
            self.draw_all(&mut pass, scene);
            Ok(())
        })
    }

    fn vis_bind(&self, r: &Renderer, args: &[(&str, Value)]) -> Result<wgpu::BindGroup> {
        let mv = &self.map_view;
        let pv = self.gpos.create_view(&Default::default());
        let nv = self.gnrm.create_view(&Default::default());
        r.vis.bind_named(&[
            ("F", self.frame_buf.binding()),
            ("shadow_map", Binding::texture_view(mv)),
            ("gpos", Binding::texture_view(&pv)),
            ("gnrm", Binding::texture_view(&nv)),
            ("vis", self.vis.binding()),
            ("args", Binding::Args(args)),
        ])
    }

    /// The reference: the G-buffer, then per map eye its shadow map and its hard test added in.
    fn reference(&self, r: &Renderer, rec: &mut Recorder, scene: &Scene) -> Result<()> {
        self.gbuffer_pass(r, rec, scene)?;
        let (w, h) = (self.width, self.height);
        let weight = 1.0 / self.offsets.len() as f32;
        let binds = self
            .offsets
            .iter()
            .map(|o| {
                let args = [
                    ("mode", Value::U32(1)),
                    ("width", Value::U32(w)),
                    ("height", Value::U32(h)),
                    ("weight", Value::F32(weight)),
                    ("off_x", Value::F32(o.x)),
                    ("off_y", Value::F32(o.y)),
                ];
                self.vis_bind(r, &args)
            })
            .collect::<Result<Vec<_>>>()?;
        rec.scope("reference", |rr| {
            rr.clear(&self.vis);
            for (k, b) in binds.iter().enumerate() {
                self.shadow_pass(r, rr, scene, k);
                rr.dispatch_grid(&r.vis, &[b], [w, h, 1])?;
            }
            Ok(())
        })
    }
}

fn draw(pass: &mut wgpu::RenderPass<'_>, d: &Drawable) {
    pass.set_index_buffer(d.indices.slice(..), wgpu::IndexFormat::Uint32);
    pass.draw_indexed(0..d.index_count, 0, 0..1);
}

fn make_texture(
    gpu: &Gpu,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    samples: u32,
    usage: wgpu::TextureUsages,
) -> Result<wgpu::Texture> {
    gpu.scoped(|| {
        gpu.device().create_texture(&wgpu::TextureDescriptor {
            label: Some("raster target"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: usage | wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
    })
}
