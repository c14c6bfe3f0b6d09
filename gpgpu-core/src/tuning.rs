//! Knobs read from the environment (`GPGPU_EDT_TUNING`, `GPGPU_REDUCE_TUNING`,
//! `GPGPU_SCAN_TUNING`, `GPGPU_CLOTH_TUNING`): comma lists of `key=N`, so a sweep on real
//! hardware needs no rebuild.

use crate::{Error, Result};

/// A set of knobs with defaults, named keys and their ranges.
pub trait Knobs: Default {
    /// The environment variable.
    const VAR: &'static str;
    /// What the errors call it.
    const WHAT: &'static str;
    /// The forms it accepts, for the errors.
    const EXPECTED: &'static str;
    /// Sets `key` to `v`; false for a key it does not know or a value out of range.
    fn set(&mut self, key: &str, v: u32) -> bool;
}

/// The defaults, overridden by [`Knobs::VAR`] where it is set.
pub fn from_env<T: Knobs>() -> Result<T> {
    match std::env::var(T::VAR) {
        Ok(spec) => parse(&spec),
        Err(_) => Ok(T::default()),
    }
}

/// The defaults, overridden by each `key=N` of `spec`.
pub fn parse<T: Knobs>(spec: &str) -> Result<T> {
    let mut t = T::default();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let applied = item.split_once('=').is_some_and(|(key, value)| {
            value
                .trim()
                .parse::<u32>()
                .is_ok_and(|v| t.set(key.trim(), v))
        });
        if !applied {
            return Err(Error::invalid(format!(
                "{} {item:?} is not {}",
                T::WHAT,
                T::EXPECTED
            )));
        }
    }
    Ok(t)
}
