//! Host types a shader reads: what a `Buffer<T>`'s elements and a uniform's Rust struct look like
//! in memory, so that binding them to a WGSL variable can be checked against the shader.
//!
//! Scalars, arrays and [`host_struct!`](crate::host_struct) structs describe themselves through [`GpuType`]. A kernel
//! compares the description with the type the shader declares (element kind, size, every field's
//! offset) when it is created from a [`crate::KernelSpec`] that names the type, and again when a
//! buffer is bound.

/// The kind of a 32-bit scalar as WGSL sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalarKind {
    /// `f32`
    F32,
    /// `u32`
    U32,
    /// `i32`
    I32,
}

impl ScalarKind {
    /// The WGSL spelling.
    pub const fn wgsl(self) -> &'static str {
        match self {
            ScalarKind::F32 => "f32",
            ScalarKind::U32 => "u32",
            ScalarKind::I32 => "i32",
        }
    }
}

/// How a host type lies in memory.
#[derive(Debug, PartialEq, Eq)]
pub enum HostType {
    /// A 4-byte scalar.
    Scalar(ScalarKind),
    /// `[elem; len]`: `len` elements, tightly packed (Rust arrays have no padding).
    Array {
        /// The element type.
        elem: &'static HostType,
        /// The element count.
        len: usize,
    },
    /// A `#[repr(C)]` struct without padding ([`host_struct!`](crate::host_struct)).
    Struct {
        /// The Rust name.
        name: &'static str,
        /// `size_of` the struct.
        size: usize,
        /// Its fields in declaration order.
        fields: &'static [HostField],
    },
}

/// One field of a [`HostType::Struct`].
#[derive(Debug, PartialEq, Eq)]
pub struct HostField {
    /// The Rust field name.
    pub name: &'static str,
    /// Byte offset in the struct.
    pub offset: usize,
    /// The field's type.
    pub ty: &'static HostType,
}

impl HostType {
    /// Size in bytes.
    pub const fn size(&self) -> usize {
        match self {
            HostType::Scalar(_) => 4,
            HostType::Array { elem, len } => elem.size() * *len,
            HostType::Struct { size, .. } => *size,
        }
    }

    /// The scalar kind every 4 bytes of the type hold, when they all hold the same one (a
    /// scalar, an array of them, or a struct of nothing else): such a buffer can be viewed as
    /// any other type made of that scalar (`array<u32>` as `array<vec4<u32>>`, say).
    pub fn uniform_kind(&self) -> Option<ScalarKind> {
        match self {
            HostType::Scalar(k) => Some(*k),
            HostType::Array { elem, .. } => elem.uniform_kind(),
            HostType::Struct { fields, .. } => {
                let mut kind = None;
                for f in *fields {
                    let k = f.ty.uniform_kind()?;
                    if kind.is_some_and(|x| x != k) {
                        return None;
                    }
                    kind = Some(k);
                }
                kind
            }
        }
    }

    /// The type in Rust's words (`f32`, `[u32; 4]`, `Params`).
    pub fn rust_name(&self) -> String {
        match self {
            HostType::Scalar(k) => k.wgsl().to_string(),
            HostType::Array { elem, len } => format!("[{}; {len}]", elem.rust_name()),
            HostType::Struct { name, .. } => (*name).to_string(),
        }
    }
}

/// A plain-data type whose layout the layer can check against a shader's: 32-bit scalars,
/// arrays of them, and structs declared with [`host_struct!`](crate::host_struct).
///
/// # Safety
///
/// [`GpuType::TYPE`] must describe the type's memory exactly: its size and, for structs, every
/// field's offset and type.
pub unsafe trait GpuType: bytemuck::Pod {
    /// The layout.
    const TYPE: &'static HostType;
}

// SAFETY: 4-byte scalars of the named kind.
unsafe impl GpuType for f32 {
    const TYPE: &'static HostType = &HostType::Scalar(ScalarKind::F32);
}
// SAFETY: as above.
unsafe impl GpuType for u32 {
    const TYPE: &'static HostType = &HostType::Scalar(ScalarKind::U32);
}
// SAFETY: as above.
unsafe impl GpuType for i32 {
    const TYPE: &'static HostType = &HostType::Scalar(ScalarKind::I32);
}
// SAFETY: Rust arrays are `N` tightly packed elements.
unsafe impl<T: GpuType, const N: usize> GpuType for [T; N]
where
    [T; N]: bytemuck::Pod,
{
    const TYPE: &'static HostType = &HostType::Array {
        elem: T::TYPE,
        len: N,
    };
}

/// Declares a `#[repr(C)]` plain-data struct that a shader reads (a uniform's parameters, the
/// element of a storage array) and describes its layout ([`GpuType`]), so that a kernel checks
/// it against the WGSL struct field by field. Fields must be [`GpuType`]s (`f32`, `u32`, `i32`,
/// arrays of them, other such structs); padding must be spelled out as fields (a struct with
/// implicit padding does not compile), which is what makes the struct [`bytemuck::Pod`].
///
/// ```
/// gpgpu_core::host_struct! {
///     /// y = a * x + y over n elements.
///     #[derive(Debug, Default)]
///     pub struct Params { pub a: f32, pub n: u32 }
/// }
/// let p = Params { a: 2.0, n: 3 };
/// assert_eq!(gpgpu_core::bytemuck::bytes_of(&p).len(), 8);
/// ```
#[macro_export]
macro_rules! host_struct {
    ($(#[$m:meta])* $vis:vis struct $name:ident {
        $($(#[$fm:meta])* $fvis:vis $field:ident : $ty:ty),* $(,)?
    }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy)]
        $vis struct $name { $($(#[$fm])* $fvis $field: $ty),* }

        const _: () = {
            assert!(
                0 $(+ ::core::mem::size_of::<$ty>())* == ::core::mem::size_of::<$name>(),
                concat!(stringify!($name), " has implicit padding: spell it out as fields"),
            );
            // Every field Pod: a where-clause that does not hold does not compile.
            fn fields_are_pod() where $($ty: $crate::bytemuck::Pod),* {}
            let _ = fields_are_pod;
        };
        // SAFETY: repr(C), every field Pod (checked above) and no padding (asserted above).
        unsafe impl $crate::bytemuck::Zeroable for $name {}
        // SAFETY: as above.
        unsafe impl $crate::bytemuck::Pod for $name {}
        // SAFETY: offsets and sizes come from the compiler.
        unsafe impl $crate::GpuType for $name {
            const TYPE: &'static $crate::HostType = &$crate::HostType::Struct {
                name: stringify!($name),
                size: ::core::mem::size_of::<$name>(),
                fields: &[$($crate::HostField {
                    name: stringify!($field),
                    offset: ::core::mem::offset_of!($name, $field),
                    ty: <$ty as $crate::GpuType>::TYPE,
                }),*],
            };
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    crate::host_struct! {
        #[derive(Debug)]
        struct Inner { a: [f32; 3], b: u32 }
    }
    crate::host_struct! {
        #[derive(Debug)]
        struct Outer { x: u32, inner: Inner, ys: [Inner; 2] }
    }

    #[test]
    fn structs_describe_their_fields() {
        let HostType::Struct { size, fields, .. } = Outer::TYPE else {
            panic!("not a struct")
        };
        assert_eq!(*size, 4 + 16 + 32);
        let offsets: Vec<_> = fields.iter().map(|f| (f.name, f.offset)).collect();
        assert_eq!(offsets, [("x", 0), ("inner", 4), ("ys", 20)]);
        assert_eq!(Inner::TYPE.uniform_kind(), None);
        assert_eq!(<[u32; 4]>::TYPE.uniform_kind(), Some(ScalarKind::U32));
        assert_eq!(<[[f32; 2]; 3]>::TYPE.rust_name(), "[[f32; 2]; 3]");
    }
}
