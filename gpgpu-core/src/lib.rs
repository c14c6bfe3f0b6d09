//! # gpgpu-core: a small stream-computing layer on wgpu compute
//!
//! Five nouns do the plumbing so that kernels stay short:
//!
//! - [`Gpu`]: the headless device, chosen by a fixed rule (discrete > integrated > virtual > CPU,
//!   Vulkan first; `GPGPU_ADAPTER` and `WGPU_BACKEND` override it), opened with the adapter's own
//!   limits and every optional feature it has that the layer can use.
//! - [`Buffer<T>`]: a typed storage buffer; upload from slices or ndarrays, read back blocking or as
//!   a future. Sizes past the adapter's limits are refused with an error naming the limit.
//! - [`Kernel`]: a WGSL compute entry point compiled once per (source, entry, constants), with a
//!   bind-group layout reflected from every binding the module declares, `override` constants, and
//!   `#include "name"` for shared helpers.
//! - [`PingPong<T>`]: two buffers and both parities' bind groups, built once.
//! - [`Recorder`]: many dispatches and copies in one submit, named timing scopes from GPU
//!   timestamps (or wall time where the adapter has none, and it says so), and 1D dispatches
//!   folded into 2D/3D grids past the per-dimension limit.
//!
//! Errors are values ([`Error`]): validation and out-of-memory errors are caught with wgpu error
//! scopes, and wgpu's panicking default handler is replaced.

mod binding;
mod buffer;
mod cache;
mod elementwise;
mod error;
pub mod fsutil;
mod gpu;
mod kernel;
mod pingpong;
mod recorder;
mod reflect;
pub mod shader;
mod spec;
pub mod stats;
#[cfg(feature = "testing")]
pub mod testing;
mod texture;
pub mod tuning;
mod types;
pub mod validate;
mod warmup;

pub use binding::{Binding, BufferBinding, TextureBinding};
pub use buffer::{Buffer, ReadFuture};
pub use elementwise::{Elementwise, ElementwiseArgs};
pub use error::{Error, Result, SourceLocation};
pub use gpu::{AdapterSummary, Gpu, GpuInfo, GpuOptions, parse_backends};
pub use kernel::Kernel;
pub use pingpong::{PingPong, PingPongBindings};
pub use recorder::{Recorder, ScopeTime, Submission, TimingSource, Timings, fold_groups};
pub use shader::{SHADERS, ShaderLib};
pub use spec::{BindingKind, BindingSpec, KernelOptions, KernelSpec, Value};
pub use texture::{SamplerDesc, TexFormat, Texture};
pub use types::{GpuType, HostField, HostType, ScalarKind};
pub use warmup::{WARMUP_MAX, WARMUP_TIME, warm_up};

pub use bytemuck;
pub use wgpu;
