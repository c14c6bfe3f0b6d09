//! Measurement code shared by `gpgpu bench` and the criterion benches.

pub mod overhead;
pub mod report;
pub mod stats;

pub use report::{Context, Report, Row};
pub use stats::Stats;
