//! Shadow techniques and their options, the light's shadow-map frustum, the frame uniform the
//! passes share, and the CPU twin of the visibility kernel.

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};
use gpgpu_core::{Error, Result};

use crate::scene::{Camera, Light, LightShape, Scene, up_for};

/// How the light's visibility is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Technique {
    /// No shadows.
    None,
    /// One shadow-map tap: a point light's hard shadow.
    Hard,
    /// Percentage-closer filtering over a fixed kernel ([`ShadowOptions::pcf_radius`] texels).
    Pcf,
    /// Percentage-closer soft shadows: blocker search, penumbra estimate, PCF over it.
    #[default]
    Pcss,
    /// The ground truth: the mean of many point-light shadow maps over the light's area.
    Reference,
}

impl Technique {
    /// Every technique, in order.
    pub const ALL: [Technique; 5] = [
        Technique::None,
        Technique::Hard,
        Technique::Pcf,
        Technique::Pcss,
        Technique::Reference,
    ];

    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            Technique::None => "none",
            Technique::Hard => "hard",
            Technique::Pcf => "pcf",
            Technique::Pcss => "pcss",
            Technique::Reference => "reference",
        }
    }

    /// The technique called `s`.
    pub fn parse(s: &str) -> Result<Technique> {
        Technique::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "unknown shadow technique {s:?}: none, hard, pcf, pcss or reference"
                ))
            })
    }

    fn code(self) -> u32 {
        self as u32
    }
}

/// The largest reference grid side: 32 x 32 maps.
pub const MAX_REFERENCE_GRID: u32 = 32;
/// The most samples a blocker search or filter takes.
pub const MAX_SAMPLES: u32 = 1024;

/// A technique and its knobs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowOptions {
    /// What to compute.
    pub technique: Technique,
    /// PCSS blocker-search taps.
    pub blocker_samples: u32,
    /// PCSS and PCF filter taps.
    pub filter_samples: u32,
    /// PCF's fixed kernel radius, in shadow-map texels.
    pub pcf_radius: f32,
    /// Shadow-map side in texels.
    pub map_size: u32,
    /// The reference's maps: `grid` x `grid` point lights over the light's area.
    pub reference_grid: u32,
    /// The depth bias left after the receiver-plane bias, a share of the receiver's depth.
    pub bias: f32,
}

impl Default for ShadowOptions {
    fn default() -> Self {
        ShadowOptions {
            technique: Technique::Pcss,
            blocker_samples: 16,
            filter_samples: 32,
            pcf_radius: 1.5,
            map_size: 2048,
            reference_grid: 16,
            bias: 2e-3,
        }
    }
}

impl ShadowOptions {
    /// Refuses options no pass can run, naming the one at fault.
    pub fn check(&self, max_texture: u32) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(m));
        if self.map_size < 16 || self.map_size > max_texture {
            return bad(format!(
                "shadow map size {} is not from 16 to {max_texture} (the adapter's largest texture)",
                self.map_size
            ));
        }
        for (what, n) in [
            ("blocker samples", self.blocker_samples),
            ("filter samples", self.filter_samples),
        ] {
            if n == 0 || n > MAX_SAMPLES {
                return bad(format!("{what} {n} is not from 1 to {MAX_SAMPLES}"));
            }
        }
        if self.reference_grid == 0 || self.reference_grid > MAX_REFERENCE_GRID {
            return bad(format!(
                "reference grid {} is not from 1 to {MAX_REFERENCE_GRID}",
                self.reference_grid
            ));
        }
        if !(self.pcf_radius.is_finite() && self.pcf_radius >= 0.0 && self.pcf_radius <= 64.0) {
            return bad(format!(
                "pcf radius {} is not from 0 to 64 texels",
                self.pcf_radius
            ));
        }
        if !(self.bias.is_finite() && (0.0..0.5).contains(&self.bias)) {
            return bad(format!("depth bias {} is not from 0 up to 0.5", self.bias));
        }
        Ok(())
    }

    /// The reference's map eyes, offsets from the light's centre across its axis (light view):
    /// the centres of a grid over the square, or as many Vogel-spiral points over the disc.
    pub fn reference_offsets(&self, light: &Light) -> Vec<Vec2> {
        let n = self.reference_grid.max(1);
        let s = light.size;
        match light.shape {
            LightShape::Square => (0..n * n)
                .map(|k| {
                    let (i, j) = (k % n, k / n);
                    Vec2::new(
                        ((i as f32 + 0.5) / n as f32 - 0.5) * s,
                        ((j as f32 + 0.5) / n as f32 - 0.5) * s,
                    )
                })
                .collect(),
            LightShape::Disc => {
                let m = n * n;
                (0..m)
                    .map(|k| {
                        let r = ((k as f32 + 0.5) / m as f32).sqrt() * 0.5 * s;
                        let a = k as f32 * 2.399_963_2;
                        Vec2::new(r * a.cos(), r * a.sin())
                    })
                    .collect()
            }
        }
    }
}

gpgpu_core::host_struct! {
    /// `Frame` in `wgsl/types.wgsl`: the camera, the light and the shadow options.
    pub struct FrameUniform {
        cam0: [f32; 4],
        cam1: [f32; 4],
        cam2: [f32; 4],
        cam3: [f32; 4],
        eye: [f32; 4],
        lv0: [f32; 4],
        lv1: [f32; 4],
        lv2: [f32; 4],
        lv3: [f32; 4],
        lmap: [f32; 4],
        lopt: [f32; 4],
        ldir: [f32; 4],
        counts: [u32; 4],
        sky: [f32; 4],
    }
}

/// The shadow map's view of the light's centre: world to light view, the half angle's tangent,
/// the depth range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightFrustum {
    /// World to the light's view (looking down -z).
    pub view: Mat4,
    /// Tangent of the map's half angle.
    pub tan_half: f32,
    /// Nearest depth a caster or receiver in the map has (a little less).
    pub near: f32,
    /// Farthest (a little more).
    pub far: f32,
}

impl LightFrustum {
    /// The frustum that holds the scene's casters and where their shadows fall, from every
    /// point of the light.
    pub fn fit(scene: &Scene, light: &Light) -> Result<LightFrustum> {
        if !(light.size.is_finite() && light.size >= 0.0) {
            return Err(Error::invalid(format!(
                "light size {} is not a size",
                light.size
            )));
        }
        let dir = light.target - light.position;
        if !dir.is_finite() || dir.length() < 1e-9 {
            return Err(Error::invalid(
                "the light sits on its target: it faces nowhere",
            ));
        }
        let view = Mat4::look_at_rh(light.position, light.target, up_for(dir));
        let (lo, hi) = scene.shadow_bounds(light);
        let (mut zmin, mut zmax, mut t) = (f32::INFINITY, 0f32, 0f32);
        for k in 0..8 {
            let c = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let v = view.transform_point3(c);
            let z = -v.z;
            zmin = zmin.min(z);
            zmax = zmax.max(z);
            t = t.max(v.x.abs() / z.max(1e-9)).max(v.y.abs() / z.max(1e-9));
        }
        if zmin <= 1e-6 * zmax.max(1e-6) {
            return Err(Error::invalid(format!(
                "the light at {} is inside or beside the box of what casts shadows \
                 ({} to {}): move it further out",
                xyz(light.position),
                xyz(lo),
                xyz(hi)
            )));
        }
        // The reference's map eyes sit up to size / sqrt(2) off the centre.
        let tan_half = t * 1.02 + light.size * 0.71 / zmin;
        Ok(LightFrustum {
            view,
            tan_half,
            near: zmin * 0.98,
            far: zmax * 1.02,
        })
    }
}

/// A point in words: `(x, y, z)`.
pub(crate) fn xyz(p: Vec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// Where `gpgpu` draws from: camera, light, technique, image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// The area light.
    pub light: Light,
    /// Technique and knobs.
    pub shadows: ShadowOptions,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

/// Linear sky colour behind everything.
pub const SKY: [f32; 3] = [0.62, 0.72, 0.86];
/// The ambient share of the light.
pub const AMBIENT: f32 = 0.25;
/// The specular share.
pub const SPECULAR: f32 = 0.12;

/// The frame uniform of `view` over `scene`, and the light's frustum.
pub fn frame_uniform(scene: &Scene, view: &View) -> Result<(FrameUniform, LightFrustum)> {
    let fr = LightFrustum::fit(scene, &view.light)?;
    let (lo, hi) = scene.bounds();
    let (center, radius) = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
    let vp = view
        .camera
        .view_proj(view.width as f32 / view.height as f32, center, radius);
    let col = |m: &Mat4, i: usize| m.col(i).to_array();
    let s = &view.shadows;
    let ldir = (view.light.position - view.light.target).normalize_or(Vec3::Y);
    Ok((
        FrameUniform {
            cam0: col(&vp, 0),
            cam1: col(&vp, 1),
            cam2: col(&vp, 2),
            cam3: col(&vp, 3),
            eye: [
                view.camera.eye.x,
                view.camera.eye.y,
                view.camera.eye.z,
                AMBIENT,
            ],
            lv0: col(&fr.view, 0),
            lv1: col(&fr.view, 1),
            lv2: col(&fr.view, 2),
            lv3: col(&fr.view, 3),
            lmap: [fr.tan_half, fr.near, fr.far, s.map_size as f32],
            lopt: [
                view.light.size,
                match view.light.shape {
                    LightShape::Square => 0.0,
                    LightShape::Disc => 1.0,
                },
                s.bias,
                s.pcf_radius,
            ],
            ldir: [ldir.x, ldir.y, ldir.z, SPECULAR],
            counts: [
                s.technique.code(),
                s.blocker_samples,
                s.filter_samples,
                view.width,
            ],
            sky: [SKY[0], SKY[1], SKY[2], 1.0],
        },
        fr,
    ))
}

/// The CPU twin of `wgsl/shadow.wgsl` and the visibility kernel: the same lookups in the same
/// f32 arithmetic, over a G-buffer and a shadow map read back from the GPU.
pub mod twin {
    use super::*;

    const NO_BLOCKER: f32 = 1e30;

    /// A shadow map as read back: `side` x `side` forward depths, rows top first.
    pub struct Map<'a> {
        /// The depths.
        pub depth: &'a [f32],
        /// Its side.
        pub side: u32,
    }

    struct Receiver {
        t: Vec2,
        z: f32,
        n: Vec3,
        np: f32,
    }

    fn light(f: &FrameUniform) -> Mat4 {
        Mat4::from_cols(f.lv0.into(), f.lv1.into(), f.lv2.into(), f.lv3.into())
    }

    fn receiver(f: &FrameUniform, p: Vec3, n: Vec3, off: Vec2) -> Receiver {
        let m = light(f);
        let v = (m * p.extend(1.0)).xyz() - off.extend(0.0);
        let nl = (m * n.extend(0.0)).xyz();
        let z = (-v.z).max(1e-6);
        Receiver {
            t: v.truncate() / z,
            z,
            n: nl,
            np: nl.dot(v),
        }
    }

    fn receiver_depth(r: &Receiver, t: Vec2) -> f32 {
        let den = r.n.dot(t.extend(-1.0));
        if den.abs() > 1e-6 {
            let z = r.np / den;
            if z > 0.5 * r.z && z < 2.0 * r.z {
                return z;
            }
        }
        r.z
    }

    fn texel(f: &FrameUniform, t: Vec2) -> (i32, i32) {
        let uv = Vec2::new(0.5 + 0.5 * t.x / f.lmap[0], 0.5 - 0.5 * t.y / f.lmap[0]);
        let s = uv * f.lmap[3];
        (s.x.floor() as i32, s.y.floor() as i32)
    }

    fn center(f: &FrameUniform, (x, y): (i32, i32)) -> Vec2 {
        let uv = (Vec2::new(x as f32, y as f32) + 0.5) / f.lmap[3];
        Vec2::new(
            (uv.x * 2.0 - 1.0) * f.lmap[0],
            (1.0 - uv.y * 2.0) * f.lmap[0],
        )
    }

    fn blocker(f: &FrameUniform, map: &Map, r: &Receiver, tx: (i32, i32)) -> f32 {
        let s = map.side as i32;
        let d = if tx.0 < 0 || tx.1 < 0 || tx.0 >= s || tx.1 >= s {
            NO_BLOCKER
        } else {
            map.depth[(tx.1 * s + tx.0) as usize]
        };
        let zr = receiver_depth(r, center(f, tx));
        if d < zr * (1.0 - f.lopt[2]) {
            d
        } else {
            NO_BLOCKER
        }
    }

    fn pattern(f: &FrameUniform, i: u32, n: u32, rot: f32) -> Vec2 {
        if f.lopt[1] < 0.5 {
            let a =
                (Vec2::splat(0.5) + i as f32 * Vec2::new(0.754_877_7, 0.569_840_3) + rot).fract();
            return a * 2.0 - 1.0;
        }
        let radius = ((i as f32 + 0.5) / n as f32).sqrt();
        let theta = i as f32 * 2.399_963_2 + rot * std::f32::consts::TAU;
        radius * Vec2::new(theta.cos(), theta.sin())
    }

    fn filter(f: &FrameUniform, map: &Map, r: &Receiver, radius: f32, n: u32, rot: f32) -> f32 {
        let lit = (0..n)
            .filter(|&i| {
                blocker(f, map, r, texel(f, r.t + pattern(f, i, n, rot) * radius)) >= NO_BLOCKER
            })
            .count();
        lit as f32 / n.max(1) as f32
    }

    /// The per-pixel rotation (interleaved gradient noise) of pixel centre `px`.
    pub fn pixel_rotation(px: Vec2) -> f32 {
        (52.982_918 * (px.floor().dot(Vec2::new(0.067_110_56, 0.005_837_15))).fract()).fract()
    }

    /// One map's hard visibility of `p` (face normal `n`), the map's eye `off` from the centre.
    pub fn hard(f: &FrameUniform, map: &Map, p: Vec3, n: Vec3, off: Vec2) -> f32 {
        let r = receiver(f, p, n, off);
        if blocker(f, map, &r, texel(f, r.t)) < NO_BLOCKER {
            0.0
        } else {
            1.0
        }
    }

    /// The frame's technique (none, hard, pcf or pcss) at `p`, pixel centre `px`.
    pub fn visibility(f: &FrameUniform, map: &Map, p: Vec3, n: Vec3, px: Vec2) -> f32 {
        let tech = f.counts[0];
        if tech == 0 {
            return 1.0;
        }
        if tech == 1 {
            return hard(f, map, p, n, Vec2::ZERO);
        }
        let r = receiver(f, p, n, Vec2::ZERO);
        let rot = pixel_rotation(px);
        let texel_tan = 2.0 * f.lmap[0] / f.lmap[3];
        if tech == 2 {
            return filter(f, map, &r, f.lopt[3] * texel_tan, f.counts[2], rot);
        }
        let half = 0.5 * f.lopt[0];
        let search = (half * (1.0 / f.lmap[1] - 1.0 / r.z)).max(0.5 * texel_tan);
        let (mut sum, mut count) = (0.0f32, 0u32);
        let nb = f.counts[1];
        for i in 0..nb {
            let d = blocker(f, map, &r, texel(f, r.t + pattern(f, i, nb, rot) * search));
            if d < NO_BLOCKER {
                sum += d;
                count += 1;
            }
        }
        if count == 0 {
            return 1.0;
        }
        let db = sum / count as f32;
        let radius = (half * (r.z - db) / (db * r.z)).max(0.5 * texel_tan);
        filter(f, map, &r, radius, f.counts[2], (rot + 0.5).fract())
    }
}
