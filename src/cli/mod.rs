//! The commands, one module each, laid out as the command tree (`gpgpu cloth sweep` is
//! `cloth/sweep.rs`), beside the helpers they share. Dependencies point one way: `main.rs` picks a
//! command, a command's `mod.rs` picks its subcommand, and commands use the shared helpers; no
//! module uses items of the module that declares it.

pub mod bench;
pub mod cloth;
pub mod distmap;
pub mod edt;
pub mod histogram;
pub mod info;
pub mod reduce;
pub mod render;
pub mod scan;
pub mod sdf;
pub mod sort;
pub mod stencil;

pub mod error;
pub mod files;
#[cfg(test)]
pub mod fuzz;
pub mod npy;
pub mod progress;
pub mod range;
