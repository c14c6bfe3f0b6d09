//! The headless per-pixel displacement renderer: a textured quad whose pixels sphere-trace the
//! distance map (or run a competitor on the same inputs), shaded with colour and normal maps,
//! one compute dispatch per frame; the CPU ground truth every method is measured against; and
//! the sweep of run time against error.
//!
//! ```no_run
//! use distmap::render::{Camera, Method, Renderer, Scene, Settings};
//! use distmap::{BakeOptions, Baker, HeightMap};
//! # fn main() -> distmap::Result<()> {
//! let gpu = gpgpu_core::Gpu::new()?;
//! let height = HeightMap::builtin();
//! let opts = BakeOptions { conservative: true, ..Default::default() };
//! let map = Baker::new(&gpu)?.bake(&height, &opts)?.map;
//! let mut renderer = Renderer::new(&gpu, &Scene::new(height, map)?)?;
//! let camera = Camera::view(45.0, 1280.0 / 1024.0, 1.0)?;
//! let frame = renderer.render(&Settings::new(Method::Sphere, 16, 1280, 1024, camera))?;
//! std::fs::write("out.png", frame.png()?).unwrap();
//! # Ok(()) }
//! ```
//!
//! # Conventions
//!
//! - **Space**: see [`camera`]: the quad is `[0, 1] x [0, H/W]` in world space, the relief under
//!   it `L / W` deep, where `L = depth * bump_depth` is the slab depth in texel widths. The
//!   tracers work in texel space, where the quad is the slab's top face `z = L`.
//! - **Iterations**: the texture samples a method may take per pixel: sphere tracing takes up to
//!   `n` distance samples (fewer where the step falls under `epsilon`); linear search `n` height
//!   samples along the ray from the quad to the floor; relief mapping `n - n/3` linear steps then
//!   `n/3` bisection steps; parallax occlusion mapping `n` linear steps (plus the entry sample)
//!   and the secant of the last step; cone stepping `n - n/3` steps (a cone-map and a height
//!   sample each where it may cross the surface) then `n/3` bisection steps; sphere tracing
//!   with bisection `n - n/3` distance samples, up to 33 height samples from the stop, then
//!   `n/3` bisection steps; parallax mapping 2 samples and bump mapping none, whatever `n`.
//! - **Hits** are texel-space points: the ray's end for the tracers, the shifted coordinate on
//!   the surface for parallax mapping, the ray's entry on the quad for bump mapping.

pub mod camera;
pub mod cone;
pub mod metrics;
pub mod reference;
pub mod settings;
pub mod sweep;

use std::time::Duration;

use gpgpu_core::{
    Binding, BindingSpec, Buffer, Gpu, Kernel, KernelSpec, TexFormat, Texture, TimingSource,
    Timings, Value, wgpu,
};

pub use camera::{Camera, Rays};
pub use metrics::{Metrics, compare};
pub use reference::{REFINE, ReferenceHits, Relief, reference, refine_cpu, sphere_cpu};
pub use settings::{DEFAULT_ITERATIONS, MAX_IMAGE_SIDE, MAX_ITERATIONS, Method, Settings};

use crate::{DistanceMap, Error, HeightMap, MapFormat, Result};

/// The inputs of a render: the height field, its distance map, and optional colour and normal
/// maps (any size; sampled over the quad). Without a colour map the relief is tinted by height;
/// without a normal map normals come from the height field.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The height field (what the competitors and the reference trace).
    pub height: HeightMap,
    /// Its distance map (what sphere tracing samples).
    pub map: DistanceMap,
    /// The colour map, RGBA8.
    pub color: Option<image::RgbaImage>,
    /// The tangent-space normal map, RGB = `n * 0.5 + 0.5` (x along rows, y down the rows, z up).
    pub normal: Option<image::RgbaImage>,
}

impl Scene {
    /// A scene of a height map and the map baked from it (their sizes must agree).
    pub fn new(height: HeightMap, map: DistanceMap) -> Result<Self> {
        let g = &map.geometry;
        if (g.width, g.height) != (height.width(), height.height()) {
            return Err(Error::invalid(format!(
                "the distance map is {}x{}x{} but the height map is {}x{}; bake the map from this height map",
                g.width,
                g.height,
                g.depth,
                height.width(),
                height.height()
            )));
        }
        Ok(Self {
            height,
            map,
            color: None,
            normal: None,
        })
    }

    /// With a colour map.
    pub fn with_color(mut self, color: image::RgbaImage) -> Self {
        self.color = Some(color);
        self
    }

    /// With a normal map.
    pub fn with_normal(mut self, normal: image::RgbaImage) -> Self {
        self.normal = Some(normal);
        self
    }
}

/// Loads a colour or normal map (PNG, 8 or 16 bits, grey or RGB(A)) as RGBA8.
pub fn load_image(path: &std::path::Path) -> Result<image::RgbaImage> {
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            Error::Format {
                path: path.into(),
                message: "no such file".into(),
            }
        } else {
            Error::Io {
                path: path.into(),
                source: e,
            }
        }
    })?;
    let img =
        image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).map_err(|e| {
            Error::Format {
                path: path.into(),
                message: format!("not a readable PNG: {e}"),
            }
        })?;
    if img.width() > MAX_IMAGE_SIDE || img.height() > MAX_IMAGE_SIDE {
        return Err(Error::Format {
            path: path.into(),
            message: format!(
                "{}x{} is larger than {MAX_IMAGE_SIDE} pixels a side",
                img.width(),
                img.height()
            ),
        });
    }
    Ok(img.to_rgba8())
}

/// A rendered frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA8 pixels, row-major, top row first.
    pub rgba: Vec<u8>,
    /// Per pixel the texel-space hit `(x, y, z)` and the texture samples taken; samples -1
    /// where the ray misses the quad (background).
    pub hits: Vec<[f32; 4]>,
    /// The frame's `render` scope.
    pub timings: Timings,
}

impl Frame {
    /// GPU time of the dispatch (wall time where the adapter has no timestamps).
    pub fn gpu_time(&self) -> Option<Duration> {
        self.timings.get("render")
    }

    /// Mean samples per pixel on the quad.
    pub fn mean_samples(&self) -> f64 {
        let on: Vec<f64> = self
            .hits
            .iter()
            .filter(|h| h[3] >= 0.0)
            .map(|h| h[3] as f64)
            .collect();
        if on.is_empty() {
            0.0
        } else {
            on.iter().sum::<f64>() / on.len() as f64
        }
    }

    /// The frame as an RGB8 PNG.
    pub fn png(&self) -> Result<Vec<u8>> {
        let rgb: Vec<u8> = self
            .rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let mut out = Vec::new();
        image::write_buffer_with_format(
            &mut std::io::Cursor::new(&mut out),
            &rgb,
            self.width,
            self.height,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::invalid(format!("PNG encoding failed: {e}")))?;
        Ok(out)
    }
}

/// GPU time per frame over repeated renders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTime {
    /// Median.
    pub median: Duration,
    /// Fastest.
    pub min: Duration,
    /// Slowest.
    pub max: Duration,
    /// Host wall time per frame, recording to done: median, fastest, slowest.
    pub wall: [Duration; 3],
    /// Frames timed (after one warm-up frame).
    pub reps: usize,
    /// GPU timestamps, or wall time where the adapter has none.
    pub source: TimingSource,
}

gpgpu_core::host_struct! {
    /// `Params` in `wgsl/render.wgsl`.
    struct Params {
        eye: [f32; 4],
        dir0: [f32; 4],
        ddx: [f32; 4],
        ddy: [f32; 4],
        light: [f32; 4],
        slab: [f32; 4],
        shade: [f32; 4],
        bg: [f32; 4],
        counts: [u32; 4],
        /// The relief's steepest slopes along x and y (texel widths per texel), for the finish's
        /// safe steps.
        slopes: [f32; 4],
    }
}

/// One frame of any method; the method and its options are overrides.
const RENDER: KernelSpec<'static> = KernelSpec::new(
    "distmap/render.wgsl",
    include_str!("wgsl/render.wgsl"),
    "render",
)
.lib(&crate::SHADERS)
.bindings(&[
    BindingSpec::uniform::<Params>("params"),
    BindingSpec::texture("dist_tex"),
    BindingSpec::texture("height_tex"),
    BindingSpec::texture("color_tex"),
    BindingSpec::texture("normal_tex"),
    BindingSpec::sampler("map_samp"),
    BindingSpec::sampler("mat_samp"),
    BindingSpec::read_write::<u32>("out_rgba"),
    BindingSpec::read_write::<[f32; 4]>("out_hit"),
    BindingSpec::read::<[f32; 4]>("ref_hit"),
    BindingSpec::texture("cone_tex"),
]);

/// The renderer's switches: the method, self-shadowing, filtering by hand, a map that wraps,
/// writing the hits.
#[derive(Debug, Clone, Copy)]
struct Switches {
    method: Method,
    shadows: bool,
    manual_filter: bool,
    wrap: bool,
    hits: bool,
}

/// Calls `f` with the renderer's spec for `s`: the one place its constants are set.
fn render_spec<R>(s: Switches, f: impl FnOnce(&KernelSpec<'_>) -> R) -> R {
    let (wrap, hits) = (s.wrap, s.hits);
    f(&RENDER.constants(&[
        ("METHOD", Value::U32(s.method.code())),
        ("SHADOWS", Value::Bool(s.shadows)),
        ("MANUAL_FILTER", Value::Bool(s.manual_filter)),
        ("WRAP", Value::Bool(wrap)),
        ("WRITE_HITS", Value::Bool(hits)),
        ("WGX", Value::U32(WGX)),
        ("WGY", Value::U32(WGY)),
        ("REFINE_MIN_STEP", Value::F32(REFINE.0 as f32)),
        ("REFINE_PROBES", Value::U32(REFINE.1)),
    ]))
}

/// Calls `f` with the spec of every renderer kernel (every method and switch).
pub fn for_each_spec(
    mut f: impl FnMut(&KernelSpec<'_>) -> gpgpu_core::Result<()>,
) -> gpgpu_core::Result<()> {
    let methods = [
        Method::Bump,
        Method::Parallax,
        Method::Linear,
        Method::Relief,
        Method::Pom,
        Method::Sphere,
        Method::SphereBisect,
        Method::Cone,
        Method::RelaxedCone,
        Method::Reference,
    ];
    for method in methods {
        for bits in 0..16u32 {
            let s = Switches {
                method,
                shadows: bits & 1 != 0,
                manual_filter: bits & 2 != 0,
                wrap: bits & 4 != 0,
                hits: bits & 8 != 0,
            };
            render_spec(s, &mut f)?;
        }
    }
    Ok(())
}

const BACKGROUND: [f32; 3] = [0.08, 0.09, 0.11];
const WGX: u32 = 8;
const WGY: u32 = 8;

struct Target {
    width: u32,
    height: u32,
    rgba: Buffer<u32>,
    hits: Buffer<[f32; 4]>,
}

/// A scene on the GPU: the distance map as a filterable 3D texture, the height field, the colour
/// and normal maps (mipmapped), samplers and output buffers. Pipelines are compiled per method
/// and options, once per [`Gpu`].
pub struct Renderer {
    gpu: Gpu,
    height: HeightMap,
    map: DistanceMap,
    map_format: TexFormat,
    map_tex: Texture,
    height_tex: Texture,
    color: (wgpu::Texture, wgpu::TextureView),
    normal: (wgpu::Texture, wgpu::TextureView),
    map_samp: wgpu::Sampler,
    /// Trilinear, and 16x anisotropic.
    mat_samp: [wgpu::Sampler; 2],
    params: Buffer<Params>,
    no_ref: Buffer<[f32; 4]>,
    /// The cone map, baked when cone stepping first runs; a 1x1 stand-in until then.
    cones: Texture,
    /// Which cone map `cones` holds (conservative or relaxed), once one is baked.
    cones_baked: Option<Method>,
    target: Option<Target>,
    /// [`Relief::slopes`] of the height field.
    slopes: [f64; 2],
}

impl Renderer {
    /// Uploads `scene`. The map is stored in a format the adapter can filter: R8 and R16F as
    /// they are, R16 as R16Unorm where the adapter has 16-bit norm textures, R32F as R32Float
    /// where it filters 32-bit floats; otherwise as R16F, rounded down (still conservative).
    pub fn new(gpu: &Gpu, scene: &Scene) -> Result<Self> {
        let g = scene.map.geometry;
        if (g.width, g.height) != (scene.height.width(), scene.height.height()) {
            return Err(Error::invalid(format!(
                "the distance map is {}x{} but the height map is {}x{}",
                g.width,
                g.height,
                scene.height.width(),
                scene.height.height()
            )));
        }
        let features = gpu.device().features();
        let f32_filter = features.contains(wgpu::Features::FLOAT32_FILTERABLE);
        let norm16 = features.contains(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM);
        let (map, map_format) = match scene.map.format {
            MapFormat::R8 => (scene.map.clone(), TexFormat::R8Unorm),
            MapFormat::R16 if norm16 => (scene.map.clone(), TexFormat::R16Unorm),
            MapFormat::R32F if f32_filter => (scene.map.clone(), TexFormat::R32Float),
            MapFormat::R16F => (scene.map.clone(), TexFormat::R16Float),
            _ => (scene.map.converted(MapFormat::R16F), TexFormat::R16Float),
        };
        let map_tex = Texture::new_3d(
            gpu,
            g.width as u32,
            g.height as u32,
            g.depth as u32,
            map_format,
        )?;
        map_tex.upload(&map.encoded())?;

        let (w, h) = (scene.height.width() as u32, scene.height.height() as u32);
        let data = scene.height.data();
        let height_tex = if f32_filter {
            let t = Texture::new_2d(gpu, w, h, TexFormat::R32Float)?;
            t.upload(data)?;
            t
        } else if norm16 {
            let t = Texture::new_2d(gpu, w, h, TexFormat::R16Unorm)?;
            let v: Vec<u16> = data.iter().map(|&x| (x * 65535.0).round() as u16).collect();
            t.upload(&v)?;
            t
        } else {
            let t = Texture::new_2d(gpu, w, h, TexFormat::R16Float)?;
            let v: Vec<u16> = data
                .iter()
                .map(|&x| half::f16::from_f32(x).to_bits())
                .collect();
            t.upload(&v)?;
            t
        };

        let relief = g.slab_depth();
        let color = match &scene.color {
            Some(c) => c.clone(),
            None => tint(&scene.height),
        };
        let normal = match &scene.normal {
            Some(n) => n.clone(),
            None => {
                let rgb = scene.height.normal_map_rgb8(relief, g.wrap);
                image::RgbaImage::from_fn(w, h, |x, y| {
                    let i = 3 * (y * w + x) as usize;
                    image::Rgba([rgb[i], rgb[i + 1], rgb[i + 2], 255])
                })
            }
        };
        let color = mip_texture(gpu, &color)?;
        let normal = mip_texture(gpu, &normal)?;

        let address = if g.wrap {
            wgpu::AddressMode::Repeat
        } else {
            wgpu::AddressMode::ClampToEdge
        };
        // z always clamps: the slab has a top and a floor.
        let map_samp = gpu.device().create_sampler(&wgpu::SamplerDescriptor {
            label: Some("distmap render map"),
            address_mode_u: address,
            address_mode_v: address,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        let mat_samp = |anisotropy: u16| {
            gpu.device().create_sampler(&wgpu::SamplerDescriptor {
                label: Some("distmap render material"),
                address_mode_u: address,
                address_mode_v: address,
                address_mode_w: address,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Linear,
                anisotropy_clamp: anisotropy,
                ..Default::default()
            })
        };
        let mat_samp = [mat_samp(1), mat_samp(16)];
        Ok(Self {
            gpu: gpu.clone(),
            height: scene.height.clone(),
            map,
            map_format,
            map_tex,
            height_tex,
            color,
            normal,
            map_samp,
            mat_samp,
            params: Buffer::zeroed(gpu, 1)?,
            no_ref: Buffer::from_slice(gpu, &[[0.0f32, 0.0, 0.0, -1.0]])?,
            cones: Texture::new_2d(gpu, 1, 1, TexFormat::Rgba16Float)?,
            cones_baked: None,
            target: None,
            slopes: Relief::new(&scene.height, relief as f64, g.wrap).slopes(),
        })
    }

    /// The map as the GPU samples it (after any format conversion): what the CPU twin traces.
    pub fn map(&self) -> &DistanceMap {
        &self.map
    }
    /// The distance map's texture format.
    pub fn map_format(&self) -> TexFormat {
        self.map_format
    }
    /// The height field.
    pub fn height(&self) -> &HeightMap {
        &self.height
    }
    /// The Gpu.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The rays of `settings` over this scene.
    pub fn rays(&self, s: &Settings) -> Result<Rays> {
        s.check()?;
        let g = &self.map.geometry;
        Rays::new(
            &s.camera,
            s.width,
            s.height,
            g.width,
            g.height,
            g.slab_depth() as f64,
        )
    }

    /// The CPU reference hits of `settings` (shadows included when it asks for them).
    pub fn reference(&self, s: &Settings) -> Result<ReferenceHits> {
        let rays = self.rays(s)?;
        let g = &self.map.geometry;
        let relief = Relief::new(&self.height, g.slab_depth() as f64, g.wrap);
        let light = s.shadows.then(|| (s.light_texel(), s.shadow_tolerance));
        Ok(reference(&relief, &rays, light))
    }

    /// Renders a frame (for [`Method::Reference`], traces the reference on the CPU first).
    pub fn render(&mut self, s: &Settings) -> Result<Frame> {
        if s.method == Method::Reference {
            let r = self.reference(s)?;
            return self.render_reference(s, &r);
        }
        self.run(s, None, true)
    }

    /// Shades reference hits traced for `s` (with [`Renderer::reference`]).
    pub fn render_reference(&mut self, s: &Settings, r: &ReferenceHits) -> Result<Frame> {
        if r.rays != self.rays(s)? {
            return Err(Error::invalid(
                "these reference hits were traced for another camera or image size",
            ));
        }
        let mut s = s.clone();
        s.method = Method::Reference;
        self.run(&s, Some(r), true)
    }

    /// GPU time per frame: untimed frames until the GPU's clock has come up
    /// ([`gpgpu_core::warm_up`]), then `reps` frames each timed on its own (GPU timestamps where
    /// the adapter has them), colour only (no hit buffer written).
    pub fn time_frame(&mut self, s: &Settings, reps: usize) -> Result<FrameTime> {
        if s.method == Method::Reference {
            return Err(Error::invalid(
                "the reference runs on the CPU; time a GPU method",
            ));
        }
        let reps = reps.max(1);
        let (kernel, bind) = self.prepare(s, None, false)?;
        let grid = [s.width, s.height, 1];
        gpgpu_core::warm_up(&self.gpu, |k| -> Result<(usize, std::time::Duration)> {
            let mut rec = self.gpu.recorder();
            rec.scope("warm-up", |r| {
                (0..k).try_for_each(|_| r.dispatch_grid(&kernel, &[&bind], grid))
            })?;
            Ok((k, rec.run()?.total()))
        })?;
        let mut times = Vec::with_capacity(reps);
        let mut walls = Vec::with_capacity(reps);
        let mut source = gpgpu_core::TimingSource::Wall;
        for _ in 0..reps {
            let mut rec = self.gpu.recorder();
            rec.scope("render", |r| r.dispatch_grid(&kernel, &[&bind], grid))?;
            let t = rec.run()?;
            source = t.source;
            times.push(t.get("render").unwrap_or(t.wall));
            walls.push(t.wall);
        }
        times.sort();
        walls.sort();
        Ok(FrameTime {
            median: gpgpu_core::stats::median(&times),
            min: times[0],
            max: times[times.len() - 1],
            wall: [
                gpgpu_core::stats::median(&walls),
                walls[0],
                walls[walls.len() - 1],
            ],
            reps,
            source,
        })
    }

    /// The fewest iterations (up to `max`) whose frame's mean hit error is at most `target`
    /// texel widths, with that frame's metrics: doubling, then bisection (which assumes the
    /// error falls as iterations rise, as it does for the tracers). `None` when even `max` misses
    /// the target.
    pub fn fewest_iterations(
        &mut self,
        s: &Settings,
        reference: &ReferenceHits,
        reference_frame: &Frame,
        target: f64,
        max: u32,
    ) -> Result<Option<(u32, Metrics)>> {
        let mut s = s.clone();
        let mut eval = |n: u32, me: &mut Self| -> Result<Metrics> {
            s.iterations = n;
            let f = me.render(&s)?;
            Ok(compare(&f, reference, reference_frame))
        };
        let max = max.clamp(1, MAX_ITERATIONS);
        let (mut lo, mut hi) = (0u32, 1u32);
        let mut best;
        loop {
            let m = eval(hi, self)?;
            if m.mean_hit_error <= target {
                best = m;
                break;
            }
            if hi >= max {
                return Ok(None);
            }
            lo = hi;
            hi = (hi * 2).min(max);
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            let m = eval(mid, self)?;
            if m.mean_hit_error <= target {
                hi = mid;
                best = m;
            } else {
                lo = mid;
            }
        }
        Ok(Some((hi, best)))
    }

    fn kernel(&self, s: &Settings, hits: bool) -> Result<Kernel> {
        let sw = Switches {
            method: s.method,
            shadows: s.shadows,
            manual_filter: s.manual_filter,
            wrap: self.map.geometry.wrap,
            hits,
        };
        Ok(render_spec(sw, |spec| self.gpu.kernel(spec))?)
    }

    /// Writes the parameters, sizes the outputs, compiles and binds.
    fn prepare(
        &mut self,
        s: &Settings,
        r: Option<&Buffer<[f32; 4]>>,
        hits: bool,
    ) -> Result<(Kernel, wgpu::BindGroup)> {
        let rays = self.rays(s)?;
        let coned = matches!(s.method, Method::Cone | Method::RelaxedCone);
        if coned && self.cones_baked != Some(s.method) {
            let g = self.map.geometry;
            let (depth, wrap) = (g.slab_depth() as f64, g.wrap);
            let cones = if s.method == Method::Cone {
                cone::bake_cones(&self.height, depth, wrap)
            } else {
                cone::bake_relaxed_cones(&self.height, depth, wrap)
            };
            let t = Texture::new_2d(
                &self.gpu,
                g.width as u32,
                g.height as u32,
                TexFormat::Rgba16Float,
            )?;
            t.upload(&cones.rgba16f())?;
            self.cones = t;
            self.cones_baked = Some(s.method);
        }
        let g = &self.map.geometry;
        let f4 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32, 0.0];
        let (n, bin) = s.method.steps(s.iterations);
        let l = s.light_texel();
        let p = Params {
            eye: f4(rays.eye),
            dir0: f4(rays.dir0),
            ddx: f4(rays.ddx),
            ddy: f4(rays.ddy),
            light: f4(l),
            slab: [
                g.width as f32,
                g.height as f32,
                g.slab_depth(),
                s.epsilon as f32,
            ],
            shade: [
                s.material[0],
                s.material[1],
                s.material[2],
                s.shadow_tolerance as f32,
            ],
            bg: [BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 1.0],
            counts: [s.width, s.height, n, bin],
            slopes: [self.slopes[0] as f32, self.slopes[1] as f32, 0.0, 0.0],
        };
        self.params.write(0, &[p])?;
        if self
            .target
            .as_ref()
            .is_none_or(|t| (t.width, t.height) != (s.width, s.height))
        {
            let px = s.width as usize * s.height as usize;
            self.target = None;
            self.target = Some(Target {
                width: s.width,
                height: s.height,
                rgba: Buffer::zeroed(&self.gpu, px)?,
                hits: Buffer::zeroed(&self.gpu, px)?,
            });
        }
        let t = self.target.as_ref().expect("just sized");
        let kernel = self.kernel(s, hits)?;
        let bind = kernel.bind(&[
            self.params.binding(),
            self.map_tex.binding(),
            self.height_tex.binding(),
            Binding::texture_view(&self.color.1),
            Binding::texture_view(&self.normal.1),
            Binding::Sampler(&self.map_samp),
            Binding::Sampler(&self.mat_samp[s.anisotropic as usize]),
            t.rgba.binding(),
            t.hits.binding(),
            r.unwrap_or(&self.no_ref).binding(),
            self.cones.binding(),
        ])?;
        Ok((kernel, bind))
    }

    fn run(&mut self, s: &Settings, r: Option<&ReferenceHits>, hits: bool) -> Result<Frame> {
        let rbuf = match r {
            Some(r) => Some(Buffer::from_slice(&self.gpu, &r.packed())?),
            None => None,
        };
        let (kernel, bind) = self.prepare(s, rbuf.as_ref(), hits)?;
        let mut rec = self.gpu.recorder();
        rec.scope("render", |rr| {
            rr.dispatch_grid(&kernel, &[&bind], [s.width, s.height, 1])
        })?;
        let timings = rec.run()?;
        let t = self.target.as_ref().expect("prepared");
        let words = t.rgba.read_blocking()?;
        let hits = t.hits.read_blocking()?;
        Ok(Frame {
            width: s.width,
            height: s.height,
            rgba: bytemuck::cast_slice(&words).to_vec(),
            hits,
            timings,
        })
    }
}

/// The colour of a scene without a colour map: a stone ramp from dark (floor) to light (top).
fn tint(h: &HeightMap) -> image::RgbaImage {
    let (lo, hi) = ([70.0f32, 62.0, 58.0], [220.0f32, 205.0, 180.0]);
    image::RgbaImage::from_fn(h.width() as u32, h.height() as u32, |x, y| {
        let t = h.get(x as usize, y as usize);
        let c = |i: usize| (lo[i] + (hi[i] - lo[i]) * t).round() as u8;
        image::Rgba([c(0), c(1), c(2), 255])
    })
}

/// An RGBA8 texture with a full mip chain (2x2 box filter, edges clamped on odd sides), so
/// sampling with the unperturbed coordinates' derivatives filters as a fragment shader would.
fn mip_texture(gpu: &Gpu, img: &image::RgbaImage) -> Result<(wgpu::Texture, wgpu::TextureView)> {
    let (w, h) = img.dimensions();
    let max = gpu.limits().max_texture_dimension_2d;
    if w > max || h > max {
        return Err(Error::invalid(format!(
            "a {w}x{h} texture is larger than this adapter's {max} pixels a side"
        )));
    }
    let levels = 32 - w.max(h).leading_zeros();
    let tex = gpu.scoped(|| {
        gpu.device().create_texture(&wgpu::TextureDescriptor {
            label: Some("distmap render material"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        })
    })?;
    let mut level = img.clone();
    for mip in 0..levels {
        let (lw, lh) = level.dimensions();
        gpu.scoped(|| {
            gpu.queue().write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &tex,
                    mip_level: mip,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                level.as_raw(),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * lw),
                    rows_per_image: Some(lh),
                },
                wgpu::Extent3d {
                    width: lw,
                    height: lh,
                    depth_or_array_layers: 1,
                },
            )
        })?;
        let (nw, nh) = ((lw / 2).max(1), (lh / 2).max(1));
        level = image::RgbaImage::from_fn(nw, nh, |x, y| {
            let mut acc = [0u32; 4];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = level.get_pixel((2 * x + dx).min(lw - 1), (2 * y + dy).min(lh - 1));
                for (a, &c) in acc.iter_mut().zip(&p.0) {
                    *a += c as u32;
                }
            }
            image::Rgba(acc.map(|a| ((a + 2) / 4) as u8))
        });
    }
    let view = tex.create_view(&Default::default());
    Ok((tex, view))
}

/// GPU time per frame of the built-in scene (256x256 cobblestones, a 16-slice R8 map baked on
/// `gpu`, tiling) for the benchmark: `method` at `iterations`, a `width x height` image, the
/// view `angle` degrees off the normal, median of `reps` frames.
pub fn time_builtin(
    gpu: &Gpu,
    method: Method,
    iterations: u32,
    width: u32,
    height: u32,
    angle: f64,
    reps: usize,
) -> Result<FrameTime> {
    let h = HeightMap::builtin();
    let opts = crate::BakeOptions {
        wrap: true,
        ..Default::default()
    };
    let map = crate::Baker::new(gpu)?.bake(&h, &opts)?.map;
    let mut r = Renderer::new(gpu, &Scene::new(h, map)?)?;
    let camera = Camera::view(angle, width as f64 / height as f64, 1.0)?;
    r.time_frame(
        &Settings::new(method, iterations, width, height, camera),
        reps,
    )
}
