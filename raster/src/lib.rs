//! # raster: a headless GPU rasteriser with shadow maps and percentage-closer soft shadows
//!
//! wgpu render pipelines on offscreen targets, on the [`gpgpu_core::Gpu`] a simulation runs on:
//! a mesh whose positions a kernel wrote is drawn from that buffer ([`Drawable::from_gpu_positions`]),
//! never copied through the CPU.
//!
//! - **Scene** ([`Scene`], [`Drawable`], [`Material`]): triangle meshes (`vec4<f32>` positions,
//!   smooth normals for CPU meshes, face normals otherwise), two-sided, a floor
//!   ([`Drawable::ground`]); a pinhole [`Camera`] (look-at or [`Camera::framing`] of a box).
//! - **Light** ([`Light`]): a square or disc area light of a given size facing its target; one
//!   perspective shadow map from its centre (forward depths as f32 bits, both faces), its frustum
//!   fitted to the casters and where their shadows fall on the [`Scene::receiver_plane`].
//! - **Shading**: Lambert with ambient and a little Blinn-Phong specular, 4x MSAA where the
//!   adapter can ([`Renderer::msaa`]; otherwise one sample, said in [`Renderer::notes`]),
//!   RGBA8 sRGB out ([`Image`]).
//! - **Shadows** ([`Technique`]): `none`; `hard` (one tap); `pcf` (a fixed kernel of
//!   [`ShadowOptions::pcf_radius`] texels); `pcss` (Fernando 2005: a blocker search over the
//!   region the light's extent sees from the receiver, `half * (1/near - 1/z_r)` in tangent
//!   units, the blockers' mean depth `d_b`, penumbra `w = (z_r - d_b) * w_light / d_b`, then PCF
//!   over it; the taps an R2 sequence shifted per pixel for a square light, a Vogel spiral
//!   turned per pixel for a disc); and `reference`, the mean of `grid` x `grid` point-light
//!   shadow maps spread over the light's area (up to 32 x 32). Every tap compares the map with
//!   the receiver's depth on the tap's own ray, from the receiver's plane (receiver-plane depth
//!   bias), so the constant bias left is a small share of the depth.
//! - **Visibility and error** ([`Renderer::visibility`], [`metrics::compare`]): per pixel the
//!   light's visibility from a G-buffer (one sample at each pixel's centre), by the visibility
//!   kernel (`raster/visibility.wgsl`, with its CPU twin in [`shadow::twin`]); the reference
//!   adds each map's hard test in. A technique's mean absolute error, RMSE and the share of
//!   pixels off by more than 0.1 against the reference.
//!
//! Every pass is a named timing scope of one submit (`shadow`, `gbuffer`, `reference`,
//! `visibility`, `shade`): GPU timestamps where the adapter has them.

mod frame;
pub mod metrics;
mod renderer;
mod scene;
pub mod shaders;
pub mod shadow;

pub use renderer::{Buffers, Image, MSAA, Renderer, Visibility, for_each_spec};
pub use scene::{Camera, Drawable, Light, LightShape, Material, Scene, vertex_normals};
pub use shaders::SHADERS;
pub use shadow::{LightFrustum, ShadowOptions, Technique, View};
