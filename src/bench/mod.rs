//! Measurement code shared by `gpgpu bench` and the criterion benches.

pub mod cloth;
pub mod edt;
pub mod kernels;
pub mod overhead;
pub mod report;
pub mod stats;

pub use report::{Context, Report, Row};
pub use stats::Stats;
