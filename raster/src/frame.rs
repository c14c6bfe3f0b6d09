//! One frame's GPU resources (uniforms, targets, bind groups) and the passes recorded with
//! them: the shadow maps, the G-buffer and the reference's accumulation.

use gpgpu_core::{Binding, Buffer, Gpu, Recorder, Result, Value, wgpu};

use crate::renderer::{DEPTH_FORMAT, GBUF, Renderer, SHADOW, STRIDE};
use crate::scene::{Drawable, Scene};
use crate::shadow::{FrameUniform, Technique, View, frame_uniform};

/// The sky as a clear colour.
pub(crate) fn sky_srgb_clear() -> wgpu::Color {
    // The clear colour of an sRGB target is linear.
    let s = crate::shadow::SKY;
    wgpu::Color {
        r: s[0] as f64,
        g: s[1] as f64,
        b: s[2] as f64,
        a: 1.0,
    }
}

/// A depth attachment cleared to the far plane, not kept.
pub(crate) fn depth_attachment(
    view: &wgpu::TextureView,
) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store: wgpu::StoreOp::Discard,
        }),
        stencil_ops: None,
    }
}

/// Copies a `w` x `h` texture into `buf`, rows `padded` bytes apart.
pub(crate) fn copy_to_buffer(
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

/// [`copy_to_buffer`] for the G-buffer's and the map's raw bits.
pub(crate) fn copy_bytes(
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
pub(crate) struct Frame {
    gpu: Gpu,
    pub(crate) uniform: FrameUniform,
    frame_buf: Buffer<FrameUniform>,
    offsets: Vec<glam::Vec2>,
    pub(crate) map: wgpu::Texture,
    map_view: wgpu::TextureView,
    map_depth_view: wgpu::TextureView,
    pub(crate) gpos: wgpu::Texture,
    pub(crate) gnrm: wgpu::Texture,
    pub(crate) vis: Buffer<f32>,
    pub(crate) frame_group: wgpu::BindGroup,
    /// Per draw: its positions and normals.
    mesh_groups: Vec<wgpu::BindGroup>,
    depth_group: wgpu::BindGroup,
    draw_group: wgpu::BindGroup,
    map_group: wgpu::BindGroup,
    width: u32,
    height: u32,
}

impl Frame {
    pub(crate) fn new(r: &Renderer, scene: &Scene, view: &View) -> Result<Frame> {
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

    pub(crate) fn texture(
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
    pub(crate) fn readback_buffer(&self, w: u32, h: u32) -> Result<(Buffer<u32>, u32)> {
        self.readback_buffer_bytes(w * 4, h)
    }

    pub(crate) fn readback_buffer_bytes(&self, row: u32, h: u32) -> Result<(Buffer<u32>, u32)> {
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let b = Buffer::zeroed_labelled(&self.gpu, "raster readback", (padded / 4 * h) as usize)?;
        Ok((b, padded))
    }

    pub(crate) fn draw_all(&self, pass: &mut wgpu::RenderPass<'_>, scene: &Scene) {
        for (i, d) in scene.draws.iter().enumerate() {
            pass.set_bind_group(1, &self.draw_group, &[(i as u64 * STRIDE) as u32]);
            pass.set_bind_group(2, &self.mesh_groups[i], &[]);
            draw(pass, d);
        }
    }

    /// The shadow map of the map eye `k` (0: the light's centre, or the reference's first).
    pub(crate) fn shadow_pass(&self, _r: &Renderer, rec: &mut Recorder, scene: &Scene, k: usize) {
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

    pub(crate) fn gbuffer_pass(
        &self,
        r: &Renderer,
        rec: &mut Recorder,
        scene: &Scene,
    ) -> Result<()> {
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

    pub(crate) fn vis_bind(&self, r: &Renderer, args: &[(&str, Value)]) -> Result<wgpu::BindGroup> {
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
    pub(crate) fn reference(&self, r: &Renderer, rec: &mut Recorder, scene: &Scene) -> Result<()> {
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
