//! The kernels' knobs from the environment (`GPGPU_EDT_TUNING`, `GPGPU_REDUCE_TUNING`,
//! `GPGPU_SCAN_TUNING`), on [`gpgpu_core::tuning`].

use std::ops::RangeInclusive;

pub(crate) use gpgpu_core::tuning::{Knobs, from_env, parse};

/// The `items=N` the reduction and the scan accept: elements (or vec4 loads) an invocation
/// handles per tile.
pub(crate) const ITEMS: RangeInclusive<u32> = 1..=32;
