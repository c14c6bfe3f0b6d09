//! The element types the kernels handle: 32-bit floats and integers.

use bytemuck::Pod;

/// Which 32-bit type a buffer holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ElemKind {
    /// `f32`.
    F32,
    /// `i32`.
    I32,
    /// `u32`.
    U32,
}

impl ElemKind {
    /// The WGSL scalar type.
    pub fn wgsl(self) -> &'static str {
        match self {
            ElemKind::F32 => "f32",
            ElemKind::I32 => "i32",
            ElemKind::U32 => "u32",
        }
    }
    /// The numeric code the shaders branch on (`ELEM`).
    pub(crate) fn code(self) -> u32 {
        match self {
            ElemKind::F32 => 0,
            ElemKind::I32 => 1,
            ElemKind::U32 => 2,
        }
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for i32 {}
    impl Sealed for u32 {}
}

/// An element type the kernels accept: `f32`, `i32` or `u32`.
pub trait Element:
    Pod + gpgpu_core::GpuType + Send + Sync + PartialEq + std::fmt::Debug + sealed::Sealed
{
    /// Which one it is.
    const KIND: ElemKind;
    /// The additive identity.
    const ZERO: Self;
    /// The bits as the shaders see them.
    fn to_bits(self) -> u32;
    /// The inverse of [`Element::to_bits`].
    fn from_bits(bits: u32) -> Self;
    /// Addition as the GPU does it: wrapping for integers, IEEE for floats.
    fn gpu_add(self, other: Self) -> Self;
    /// The value as f64 (exact for all three types).
    fn to_f64(self) -> f64;
}

impl Element for f32 {
    const KIND: ElemKind = ElemKind::F32;
    const ZERO: Self = 0.0;
    fn to_bits(self) -> u32 {
        f32::to_bits(self)
    }
    fn from_bits(bits: u32) -> Self {
        f32::from_bits(bits)
    }
    fn gpu_add(self, other: Self) -> Self {
        self + other
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Element for i32 {
    const KIND: ElemKind = ElemKind::I32;
    const ZERO: Self = 0;
    fn to_bits(self) -> u32 {
        self as u32
    }
    fn from_bits(bits: u32) -> Self {
        bits as i32
    }
    fn gpu_add(self, other: Self) -> Self {
        self.wrapping_add(other)
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Element for u32 {
    const KIND: ElemKind = ElemKind::U32;
    const ZERO: Self = 0;
    fn to_bits(self) -> u32 {
        self
    }
    fn from_bits(bits: u32) -> Self {
        bits
    }
    fn gpu_add(self, other: Self) -> Self {
        self.wrapping_add(other)
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}
