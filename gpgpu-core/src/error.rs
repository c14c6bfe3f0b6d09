//! One error type for the whole layer: everything that can go wrong on a GPU is a value.

use std::fmt;

/// Result alias used across the stream layer.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Where in a WGSL source a compile error points.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceLocation {
    /// The file the line belongs to after `#include` expansion (the kernel's label for its own source).
    pub file: String,
    /// 1-based line number in that file.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// The offending line's text.
    pub text: String,
}

impl fmt::Display for SourceLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: `{}`",
            self.file,
            self.line,
            self.column,
            self.text.trim()
        )
    }
}

/// Everything the stream layer can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No adapter at all on any enabled backend.
    #[error(
        "no GPU adapter found on backends {backends}. Install a Vulkan driver \
         (on Debian/Ubuntu: `apt-get install mesa-vulkan-drivers libvulkan1` gives the lavapipe software GPU), \
         or set WGPU_BACKEND=gl to use OpenGL (llvmpipe)"
    )]
    NoAdapter {
        /// The backends that were searched.
        backends: String,
    },
    /// `GPGPU_ADAPTER` (or an explicit name) matched none of the adapters present.
    #[error("no adapter name contains {wanted:?}; adapters present: {available}")]
    AdapterNotFound {
        /// The substring asked for.
        wanted: String,
        /// Every adapter seen, comma separated.
        available: String,
    },
    /// `WGPU_BACKEND` named no backend that exists.
    #[error("WGPU_BACKEND={0:?} names no backend (use vulkan, gl, metal, dx12, or a comma list)")]
    BadBackend(String),
    /// The adapter refused to create a device.
    #[error("could not open a device on {adapter}: {message}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// A request past one of the adapter's limits, refused before wgpu sees it.
    #[error("{what}: {requested} is past the adapter's {limit} (maximum {max})")]
    LimitExceeded {
        /// The wgpu limit's name.
        limit: &'static str,
        /// What was being created.
        what: String,
        /// The value asked for.
        requested: u64,
        /// The adapter's maximum.
        max: u64,
    },
    /// A WGSL shader did not compile.
    #[error("WGSL error in {label} at {location}: {message}")]
    ShaderCompile {
        /// The kernel's label.
        label: String,
        /// Where it points.
        location: SourceLocation,
        /// The compiler's message.
        message: String,
    },
    /// A WGSL shader did not compile and the compiler gave no position.
    #[error("WGSL error in {label}: {message}")]
    ShaderInvalid {
        /// The kernel's label.
        label: String,
        /// The compiler's message.
        message: String,
    },
    /// An `#include` could not be resolved.
    #[error("{file}:{line}: {message}")]
    Include {
        /// File that holds the directive.
        file: String,
        /// 1-based line of the directive.
        line: u32,
        /// What went wrong.
        message: String,
    },
    /// The kernel has no entry point of that name.
    #[error("{label} has no compute entry point {entry:?} (entry points: {available})")]
    NoEntryPoint {
        /// The kernel's label.
        label: String,
        /// The entry point asked for.
        entry: String,
        /// Compute entry points present.
        available: String,
    },
    /// wgpu reported a validation error (caught through an error scope).
    #[error("GPU validation error: {0}")]
    Validation(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// An internal driver or wgpu error.
    #[error("GPU internal error: {0}")]
    Internal(String),
    /// The device was lost (driver reset, GPU removed, timeout).
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// Mapping a buffer for readback failed.
    #[error("buffer readback failed: {0}")]
    Map(String),
    /// Waiting on the GPU failed or timed out.
    #[error("waiting for the GPU failed: {0}")]
    Poll(String),
    /// The caller asked for something inconsistent (wrong length, shape, binding...).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// Shorthand for [`Error::Invalid`].
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::Invalid(msg.into())
    }

    pub(crate) fn from_wgpu(e: wgpu::Error) -> Self {
        match e {
            wgpu::Error::OutOfMemory { .. } => Error::OutOfMemory(e.to_string()),
            wgpu::Error::Validation { description, .. } => Error::Validation(description),
            wgpu::Error::Internal { .. } => Error::Internal(e.to_string()),
        }
    }
}
