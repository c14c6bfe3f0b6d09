//! How a kernel is declared: once, as a [`KernelSpec`] naming its source, library, entry point,
//! includes, constants and bindings. The built-in kernels and a user's are declared the same way.

use crate::shader::{SHADERS, ShaderLib};
use crate::types::{GpuType, HostType};

/// A typed value: an `override` constant, a `const` define, or a scalar argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// `bool` (overrides and defines only: WGSL cannot put a bool in a buffer).
    Bool(bool),
    /// `u32`
    U32(u32),
    /// `i32`
    I32(i32),
    /// `f32`
    F32(f32),
}

impl Value {
    /// The WGSL type name.
    pub fn wgsl_type(self) -> &'static str {
        match self {
            Value::Bool(_) => "bool",
            Value::U32(_) => "u32",
            Value::I32(_) => "i32",
            Value::F32(_) => "f32",
        }
    }

    /// The value as a WGSL literal of its type.
    pub fn wgsl_literal(self) -> String {
        match self {
            Value::Bool(b) => b.to_string(),
            Value::U32(v) => format!("{v}u"),
            Value::I32(v) if v == i32::MIN => "i32(-2147483648)".into(),
            Value::I32(v) => format!("{v}i"),
            Value::F32(v) if v.is_finite() => format!("{v:?}f"),
            Value::F32(v) => format!("bitcast<f32>({}u)", v.to_bits()),
        }
    }

    /// The value as wgpu passes pipeline constants.
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Bool(b) => b as u32 as f64,
            Value::U32(v) => v as f64,
            Value::I32(v) => v as f64,
            Value::F32(v) => v as f64,
        }
    }

    /// The four bytes a uniform holds, where the value has them.
    pub(crate) fn bytes(self) -> Option<[u8; 4]> {
        match self {
            Value::Bool(_) => None,
            Value::U32(v) => Some(v.to_le_bytes()),
            Value::I32(v) => Some(v.to_le_bytes()),
            Value::F32(v) => Some(v.to_le_bytes()),
        }
    }

    /// A key that tells values apart bit for bit (`-0.0` from `0.0`).
    pub(crate) fn key(self) -> (u8, u32) {
        match self {
            Value::Bool(b) => (0, b as u32),
            Value::U32(v) => (1, v),
            Value::I32(v) => (2, v as u32),
            Value::F32(v) => (3, v.to_bits()),
        }
    }
}

impl From<bool> for Value {
    fn from(v: bool) -> Self {
        Value::Bool(v)
    }
}
impl From<u32> for Value {
    fn from(v: u32) -> Self {
        Value::U32(v)
    }
}
impl From<i32> for Value {
    fn from(v: i32) -> Self {
        Value::I32(v)
    }
}
impl From<f32> for Value {
    fn from(v: f32) -> Self {
        Value::F32(v)
    }
}

/// What a binding is, as a kernel declares it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BindingKind {
    /// A storage buffer of `elem`s (`None`: any type, checked for size only).
    Storage {
        /// The element type a `Buffer<T>` bound here holds.
        elem: Option<&'static HostType>,
        /// `var<storage, read>` rather than `read_write`.
        read_only: bool,
    },
    /// A uniform buffer holding one `ty` (`None`: scalar arguments the layer packs, or any type).
    Uniform(Option<&'static HostType>),
    /// A sampled texture.
    Texture,
    /// A storage texture.
    StorageTexture,
    /// A sampler.
    Sampler,
}

/// One binding of a kernel, by the name the WGSL gives its variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BindingSpec<'a> {
    /// The WGSL variable's name.
    pub name: &'a str,
    /// What it is.
    pub kind: BindingKind,
}

impl<'a> BindingSpec<'a> {
    /// `var<storage, read> name: array<T>` (or a `T`).
    pub const fn read<T: GpuType>(name: &'a str) -> Self {
        Self::storage(name, Some(T::TYPE), true)
    }
    /// `var<storage, read_write> name: array<T>` (or a `T`).
    pub const fn read_write<T: GpuType>(name: &'a str) -> Self {
        Self::storage(name, Some(T::TYPE), false)
    }
    /// A storage buffer whose elements the kernel reinterprets (raw bits): only its size and
    /// access are checked.
    pub const fn storage(name: &'a str, elem: Option<&'static HostType>, read_only: bool) -> Self {
        Self {
            name,
            kind: BindingKind::Storage { elem, read_only },
        }
    }
    /// `var<uniform> name: T`.
    pub const fn uniform<T: GpuType>(name: &'a str) -> Self {
        Self {
            name,
            kind: BindingKind::Uniform(Some(T::TYPE)),
        }
    }
    /// `var<uniform> name: S` filled from scalar arguments ([`crate::Binding::Args`]).
    pub const fn args(name: &'a str) -> Self {
        Self {
            name,
            kind: BindingKind::Uniform(None),
        }
    }
    /// A sampled texture.
    pub const fn texture(name: &'a str) -> Self {
        Self {
            name,
            kind: BindingKind::Texture,
        }
    }
    /// A storage texture.
    pub const fn storage_texture(name: &'a str) -> Self {
        Self {
            name,
            kind: BindingKind::StorageTexture,
        }
    }
    /// A sampler.
    pub const fn sampler(name: &'a str) -> Self {
        Self {
            name,
            kind: BindingKind::Sampler,
        }
    }
}

/// How a kernel is compiled beyond its source. The default: no dynamic offsets, workgroup
/// memory zeroed, wgpu's runtime checks in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KernelOptions<'a> {
    /// Buffer bindings, by name, that take a dynamic offset at each dispatch
    /// ([`crate::Recorder::dispatch_with_offsets`]): one bind group then serves many slots of a
    /// buffer (per-substep parameters, say).
    pub dynamic: &'a [&'a str],
    /// Zero workgroup memory when each workgroup starts, as WGSL promises. Kernels that write
    /// every workgroup value before they read it can skip the zeroing: a store per element and a
    /// barrier for every workgroup (and, on the GL backend, one literal per element in the
    /// source, minutes of driver compile time for arrays of thousands).
    pub zero_workgroup_memory: bool,
    pub(crate) checks: bool,
}

impl Default for KernelOptions<'_> {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl<'a> KernelOptions<'a> {
    /// No dynamic offsets, workgroup memory zeroed, wgpu's runtime checks in.
    pub const DEFAULT: KernelOptions<'static> = KernelOptions {
        dynamic: &[],
        zero_workgroup_memory: true,
        checks: true,
    };

    /// These options with the bindings named in `dynamic` taking dynamic offsets.
    pub const fn dynamic(self, dynamic: &'a [&'a str]) -> Self {
        Self { dynamic, ..self }
    }

    /// These options without zeroing workgroup memory ([`KernelOptions::zero_workgroup_memory`]).
    pub const fn uninit_workgroup_memory(self) -> Self {
        Self {
            zero_workgroup_memory: false,
            ..self
        }
    }

    /// These options without the checks wgpu adds to a shader: every index into a fixed-size
    /// array clamped to its length, and every loop bounded by an extra counter. They cost
    /// instructions in every access and every iteration, where a kernel is bound by the
    /// instructions it issues. Storage buffers stay bounds-checked where the driver does that
    /// itself (Vulkan's robust buffer access). `GPGPU_RUNTIME_CHECKS=1` turns the checks back on
    /// for every kernel, to tell a kernel's out-of-bounds access from anything else.
    ///
    /// # Safety
    ///
    /// Every index the kernel computes into a workgroup, private or function array must be in
    /// bounds, and every loop must end: otherwise the shader's behaviour is undefined (garbage
    /// values, a device loss, or a driver that assumes the loop unreachable).
    pub const unsafe fn unchecked(self) -> Self {
        Self {
            checks: false,
            ..self
        }
    }

    /// Whether wgpu's runtime checks stay in.
    pub fn runtime_checks(&self) -> bool {
        self.checks
    }
}

/// A kernel, declared once: its WGSL source and the library its includes resolve in, the entry
/// point, the files it includes, its constants and its bindings. [`crate::Gpu::kernel`] turns
/// it into a pipeline, compiled once per Gpu for each distinct spec.
///
/// ```
/// use gpgpu_core::{BindingSpec, KernelSpec, Value};
/// gpgpu_core::host_struct! {
///     /// The scalars of `y = a * x + y`.
///     pub struct Params { pub a: f32, pub n: u32 }
/// }
/// const SAXPY: KernelSpec = KernelSpec::new("saxpy", "/* WGSL */", "saxpy")
///     .includes(&["gpgpu/index.wgsl"])
///     .constants(&[("WG", Value::U32(256))])
///     .bindings(&[
///         BindingSpec::read::<f32>("x"),
///         BindingSpec::read_write::<f32>("y"),
///         BindingSpec::uniform::<Params>("params"),
///     ]);
/// // The same kernel with a smaller workgroup:
/// let small = SAXPY.constants(&[("WG", Value::U32(64))]);
/// # let _ = small;
/// ```
#[derive(Debug, Clone, Copy)]
pub struct KernelSpec<'a> {
    /// Name used in errors and debuggers (say, the `.wgsl` file's name).
    pub label: &'a str,
    /// The library its `#include`s resolve in (with that library's dependencies).
    pub lib: &'static ShaderLib,
    /// The WGSL source of the entry point's module.
    pub source: &'a str,
    /// The `@compute` entry point.
    pub entry: &'a str,
    /// Files included before the source, by full name (`kernels/reduce/acc_fsum.wgsl`).
    pub includes: &'a [&'a str],
    /// `const` declarations placed before the source, for what WGSL needs as a constant
    /// expression and an `override` cannot give: the length of a function or private array.
    pub defines: &'a [(&'a str, Value)],
    /// Values of the module's `override` declarations, by name (workgroup sizes, switches).
    pub constants: &'a [(&'a str, Value)],
    /// Every binding of the module, by name, checked against the shader when the kernel is
    /// created (empty: bindings are checked when bound, against the shader alone).
    pub bindings: &'a [BindingSpec<'a>],
    /// Dynamic offsets, workgroup memory, runtime checks.
    pub options: KernelOptions<'a>,
}

impl<'a> KernelSpec<'a> {
    /// Entry point `entry` of `source`, including from the layer's own library, with no
    /// constants and default options.
    pub const fn new(label: &'a str, source: &'a str, entry: &'a str) -> Self {
        Self {
            label,
            lib: &SHADERS,
            source,
            entry,
            includes: &[],
            defines: &[],
            constants: &[],
            bindings: &[],
            options: KernelOptions::DEFAULT,
        }
    }
    /// The spec with includes resolved in `lib`.
    pub const fn lib(self, lib: &'static ShaderLib) -> Self {
        Self { lib, ..self }
    }
    /// The spec of another entry point of the same module.
    pub const fn entry(self, entry: &'a str) -> Self {
        Self { entry, ..self }
    }
    /// The spec with these includes.
    pub const fn includes(self, includes: &'a [&'a str]) -> Self {
        Self { includes, ..self }
    }
    /// The spec with these `const` defines.
    pub const fn defines(self, defines: &'a [(&'a str, Value)]) -> Self {
        Self { defines, ..self }
    }
    /// The spec with these override values.
    pub const fn constants(self, constants: &'a [(&'a str, Value)]) -> Self {
        Self { constants, ..self }
    }
    /// The spec with these bindings.
    pub const fn bindings(self, bindings: &'a [BindingSpec<'a>]) -> Self {
        Self { bindings, ..self }
    }
    /// The spec with these options.
    pub const fn options(self, options: KernelOptions<'a>) -> Self {
        Self { options, ..self }
    }
}
