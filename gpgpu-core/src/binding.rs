//! What is bound at a binding slot, with what the layer needs to check it against the shader:
//! a buffer's element type, size and label, a texture's dimension and format.

use crate::spec::Value;
use crate::types::HostType;

/// A resource to bind at one binding slot.
#[derive(Debug, Clone)]
pub enum Binding<'a> {
    /// A storage or uniform buffer (or a range of one).
    Buffer(BufferBinding<'a>),
    /// A sampled or storage texture view.
    Texture(TextureBinding<'a>),
    /// A sampler.
    Sampler(&'a wgpu::Sampler),
    /// Scalar arguments, by the member names of the WGSL struct the binding holds: the layer
    /// packs them into a uniform buffer of that struct's layout.
    Args(&'a [(&'a str, Value)]),
}

/// A buffer range to bind, with its element type where it has one.
#[derive(Debug, Clone)]
pub struct BufferBinding<'a> {
    /// The range.
    pub raw: wgpu::BufferBinding<'a>,
    /// The element type; `None` binds raw bytes (checked for size only).
    pub elem: Option<&'static HostType>,
    /// The buffer's label, for errors.
    pub label: Option<&'a str>,
    /// Bytes of the range.
    pub size: u64,
}

/// A texture view to bind, with the texture's shape where it is known.
#[derive(Debug, Clone)]
pub struct TextureBinding<'a> {
    /// The view.
    pub view: &'a wgpu::TextureView,
    /// Dimension and format, when the texture is the layer's.
    pub info: Option<(wgpu::TextureViewDimension, wgpu::TextureFormat)>,
}

impl<'a> Binding<'a> {
    /// The same buffer binding with its element type forgotten: the kernel reads the bytes as
    /// another type (`f32` values as their `u32` bits, say), and only the size is checked.
    pub fn untyped(self) -> Self {
        match self {
            Binding::Buffer(b) => Binding::Buffer(BufferBinding { elem: None, ..b }),
            other => other,
        }
    }

    /// A raw wgpu texture view, unchecked beyond its kind.
    pub fn texture_view(view: &'a wgpu::TextureView) -> Self {
        Binding::Texture(TextureBinding { view, info: None })
    }

    /// What this is, in words (for errors).
    pub(crate) fn describe(&self) -> String {
        match self {
            Binding::Buffer(b) => {
                let what = match b.elem {
                    Some(t) => format!("a buffer of {}", t.rust_name()),
                    None => "an untyped buffer".to_string(),
                };
                match b.label {
                    Some(l) => format!("{what} `{l}` ({} bytes)", b.size),
                    None => format!("{what} ({} bytes)", b.size),
                }
            }
            Binding::Texture(_) => "a texture".into(),
            Binding::Sampler(_) => "a sampler".into(),
            Binding::Args(_) => "scalar arguments".into(),
        }
    }
}
