//! What a frame of the displacement renderer is asked for: the method ([`Method`]), and the
//! iterations, image size, camera and switches ([`Settings`]).

use super::camera::{self, Camera};
use crate::{Error, Result};

/// The most iterations a frame may ask for.
pub const MAX_ITERATIONS: u32 = 1024;

/// The iterations a frame takes unless told otherwise: the chapter's 16, which `gpgpu distmap
/// sweep` measures by default.
pub const DEFAULT_ITERATIONS: u32 = 16;
/// The largest image side.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// How a pixel finds where its ray meets the relief.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Bump mapping: no displacement, only the normal map.
    Bump,
    /// Parallax mapping with offset limiting (Welsh 2004).
    Parallax,
    /// Linear search: uniform steps along the ray.
    Linear,
    /// Relief mapping: linear search, then binary search (Policarpo et al. 2005).
    Relief,
    /// Parallax occlusion mapping: linear search, then the secant (Tatarchuk 2006).
    Pom,
    /// Sphere tracing the distance map (Donnelly 2005).
    Sphere,
    /// Sphere tracing, then the bilinear height field probed around the stop and the crossing
    /// bisected: the hit on the surface the reference meets, not on the distance map's voxel
    /// staircase (see `refine` in `wgsl/render.wgsl`).
    SphereBisect,
    /// Cone step mapping (Dummer 2006) on a conservative cone map, finished with the bisection
    /// of relaxed cone stepping (Policarpo and Oliveira 2007).
    Cone,
    /// Relaxed cone stepping (Policarpo and Oliveira 2007): steps to the side of cones that may
    /// hold relief a ray crosses once ([`super::cone::bake_relaxed_cones`]), then bisection.
    RelaxedCone,
    /// The CPU ground truth, shaded on the GPU.
    Reference,
}

impl Method {
    /// The method to use unless told otherwise (`gpgpu distmap render`'s default): sphere
    /// tracing finished on the bilinear height field. At [`DEFAULT_ITERATIONS`] it has the
    /// lowest mean hit error of the traced methods, so [`super::sweep::pareto`] puts it on the front
    /// of GPU time against error; and its shadow rays, finished the same way, start on the
    /// surface the reference meets, not on the distance map's voxel staircase, so
    /// self-shadowing draws no terraces on smooth slopes as plain [`Method::Sphere`]'s does.
    /// The README's sweep tables have the figures.
    pub const DEFAULT: Method = Method::SphereBisect;

    /// Every method the GPU traces, cheapest first.
    pub const TRACED: [Method; 9] = [
        Method::Bump,
        Method::Parallax,
        Method::Linear,
        Method::Relief,
        Method::Pom,
        Method::Cone,
        Method::RelaxedCone,
        Method::Sphere,
        Method::SphereBisect,
    ];

    /// The CLI's name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bump => "bump",
            Method::Parallax => "parallax",
            Method::Linear => "linear",
            Method::Relief => "relief",
            Method::Pom => "pom",
            Method::Sphere => "sphere",
            Method::SphereBisect => "sphere-bisect",
            Method::Cone => "cone",
            Method::RelaxedCone => "relaxed-cone",
            Method::Reference => "reference",
        }
    }

    pub(super) fn code(self) -> u32 {
        match self {
            Method::Bump => 0,
            Method::Parallax => 1,
            Method::Linear => 2,
            Method::Relief => 3,
            Method::Pom => 4,
            Method::Sphere => 5,
            Method::Reference => 6,
            Method::Cone => 7,
            Method::SphereBisect => 8,
            Method::RelaxedCone => 9,
        }
    }

    /// Whether the iteration count changes what the method does.
    pub fn iterates(self) -> bool {
        matches!(
            self,
            Method::Linear
                | Method::Relief
                | Method::Pom
                | Method::Sphere
                | Method::SphereBisect
                | Method::Cone
                | Method::RelaxedCone
        )
    }

    /// `(linear steps or iterations, binary steps)` of `n` iterations.
    pub fn steps(self, n: u32) -> (u32, u32) {
        match self {
            Method::Relief | Method::Cone | Method::RelaxedCone | Method::SphereBisect => {
                (n - n / 3, n / 3)
            }
            _ => (n, 0),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let t = s.trim().to_ascii_lowercase();
        Method::TRACED
            .into_iter()
            .chain([Method::Reference])
            .find(|m| m.name() == t)
            .ok_or_else(|| {
                format!(
                    "unknown method {s:?} (methods: sphere, sphere-bisect, relief, linear, parallax, pom, cone, relaxed-cone, bump, reference)"
                )
            })
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The method.
    pub method: Method,
    /// Iterations per pixel (see the module's conventions), 1 to [`MAX_ITERATIONS`].
    pub iterations: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The camera.
    pub camera: Camera,
    /// Direction toward the directional light, world space (normalised when used).
    pub light: [f64; 3],
    /// Self-shadowing: each method traces toward the light too (not bump or parallax mapping).
    pub shadows: bool,
    /// Sphere tracing stops once a step falls under this, texel widths.
    pub epsilon: f64,
    /// A hit is lit when the trace from the light gets within this of it, texel widths.
    pub shadow_tolerance: f64,
    /// Ambient share of the diffuse light, specular weight, and shininess.
    pub material: [f32; 3],
    /// Filter the distance map (eight loads) and the height map (four) by hand, with f32
    /// weights, as the CPU twins do, rather than with the sampler (faster; fixed-point weights
    /// on most GPUs).
    pub manual_filter: bool,
    /// Anisotropic filtering (16x) of the colour and normal maps: sharper at grazing angles,
    /// several times the shading cost on a software GPU.
    pub anisotropic: bool,
}

impl Settings {
    /// The defaults for a method, iteration count, image size and camera: light from the upper
    /// left, no shadows, epsilon 1/50 texel.
    pub fn new(method: Method, iterations: u32, width: u32, height: u32, camera: Camera) -> Self {
        Self {
            method,
            iterations,
            width,
            height,
            camera,
            light: [-0.4, 0.5, 0.75],
            shadows: false,
            epsilon: 0.02,
            shadow_tolerance: 1.0,
            material: [0.25, 0.25, 32.0],
            manual_filter: false,
            anisotropic: false,
        }
    }

    /// Checks the ranges.
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return Err(Error::invalid(format!(
                "{} iterations is out of range: 1 to {MAX_ITERATIONS}",
                self.iterations
            )));
        }
        for (what, v) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(Error::invalid(format!(
                    "image {what} {v} is out of range: 1 to {MAX_IMAGE_SIDE} pixels"
                )));
            }
        }
        if !self.light.iter().all(|v| v.is_finite()) || camera::norm(self.light) < 1e-9 {
            return Err(Error::invalid(
                "the light direction must be a finite, non-zero vector",
            ));
        }
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return Err(Error::invalid(format!(
                "epsilon {} must be a non-negative number",
                self.epsilon
            )));
        }
        if !(self.shadow_tolerance.is_finite() && self.shadow_tolerance >= 0.0) {
            return Err(Error::invalid(format!(
                "shadow tolerance {} must be a non-negative number",
                self.shadow_tolerance
            )));
        }
        self.camera.check()
    }

    pub(super) fn light_texel(&self) -> [f64; 3] {
        camera::world_dir_to_texel(self.light)
    }
}
