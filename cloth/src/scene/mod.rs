//! Scenes: everything a run needs, read from TOML.
//!
//! A scene is data only; [`crate::Cloth::build`] turns it into buffers. Every table but `[cloth]`
//! is optional and every key has a default, so a minimal scene is
//!
//! ```toml
//! [cloth]
//! width = 32
//! height = 32
//! ```
//!
//! Mistakes are reported with the line: unknown keys and wrong types come from the TOML
//! deserializer (whose spans we map back to the key path), out-of-range values from
//! [`Scene::validate`], which names the key and the allowed range.
//!
//! Conventions (shared with the GPU solver):
//! - grid coordinates `(x, y)`, `x` in `0..width`, `y` in `0..height`; row `y = 0` is the *top*
//!   row (for `plane = "vertical"` it is highest; for `"horizontal"` it is the `-z` edge);
//! - `cloth.origin` is the world position (f64) of the cloth's centre at rest. The solver keeps
//!   positions in f32 *relative to it*, so a cloth at 1e4 m has the same precision as at 0;
//! - every time is in seconds from the start of the run; paths are keyframes of an `offset` from
//!   the object's rest placement, linearly interpolated and held constant outside their range.
//!
//! The format is in `schema.rs`, its checks in `validate.rs`, the mapping of TOML spans to lines and
//! key paths in `toml_span.rs`, and reading and writing scenes in `load.rs`.

mod load;
mod schema;
mod toml_span;
mod validate;

pub use schema::*;
pub(crate) use validate::{check_colliders, check_pin_path};

#[cfg(test)]
mod tests;
