//! What a compiled module declares, in the layer's terms: every binding's name, kind, type (in
//! WGSL's words) and minimum size, and every `override`'s type. Read from naga's IR after the
//! overrides are applied, so that override-sized arrays have their sizes.

use wgpu::naga;

use crate::types::{HostType, ScalarKind};

/// A WGSL type as far as memory layout goes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    Scalar(ScalarKind),
    /// A scalar the host cannot share (bool, f16, 64-bit), by its WGSL name.
    Other(String),
    Atomic(ScalarKind),
    Vector {
        kind: ScalarKind,
        n: u32,
    },
    Matrix {
        kind: ScalarKind,
        columns: u32,
        rows: u32,
    },
    Array {
        elem: Box<Shape>,
        /// `None` for a runtime-sized array.
        len: Option<u32>,
        stride: u32,
    },
    Struct {
        name: String,
        span: u32,
        members: Vec<Member>,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Member {
    pub name: String,
    pub offset: u32,
    pub shape: Shape,
}

fn scalar_kind(s: naga::Scalar) -> Option<ScalarKind> {
    match (s.kind, s.width) {
        (naga::ScalarKind::Float, 4) => Some(ScalarKind::F32),
        (naga::ScalarKind::Uint, 4) => Some(ScalarKind::U32),
        (naga::ScalarKind::Sint, 4) => Some(ScalarKind::I32),
        _ => None,
    }
}

fn scalar_name(s: naga::Scalar) -> String {
    match (s.kind, s.width) {
        (naga::ScalarKind::Bool, _) => "bool".into(),
        (naga::ScalarKind::Float, w) => format!("f{}", w * 8),
        (naga::ScalarKind::Uint, w) => format!("u{}", w * 8),
        (naga::ScalarKind::Sint, w) => format!("i{}", w * 8),
        (k, w) => format!("{k:?}{}", w * 8),
    }
}

impl Shape {
    pub fn of(module: &naga::Module, ty: naga::Handle<naga::Type>) -> Shape {
        let t = &module.types[ty];
        match &t.inner {
            naga::TypeInner::Scalar(s) => {
                scalar_kind(*s).map_or_else(|| Shape::Other(scalar_name(*s)), Shape::Scalar)
            }
            naga::TypeInner::Atomic(s) => scalar_kind(*s).map_or_else(
                || Shape::Other(format!("atomic<{}>", scalar_name(*s))),
                Shape::Atomic,
            ),
            naga::TypeInner::Vector { size, scalar } => match scalar_kind(*scalar) {
                Some(kind) => Shape::Vector {
                    kind,
                    n: *size as u32,
                },
                None => Shape::Other(format!("vec{}<{}>", *size as u32, scalar_name(*scalar))),
            },
            naga::TypeInner::Matrix {
                columns,
                rows,
                scalar,
            } => match scalar_kind(*scalar) {
                Some(kind) => Shape::Matrix {
                    kind,
                    columns: *columns as u32,
                    rows: *rows as u32,
                },
                None => Shape::Other(format!(
                    "mat{}x{}<{}>",
                    *columns as u32,
                    *rows as u32,
                    scalar_name(*scalar)
                )),
            },
            naga::TypeInner::Array { base, size, stride } => Shape::Array {
                elem: Box::new(Shape::of(module, *base)),
                len: match size {
                    naga::ArraySize::Constant(n) => Some(n.get()),
                    // Overrides are applied before reflection; a pending size cannot remain.
                    naga::ArraySize::Pending(_) | naga::ArraySize::Dynamic => None,
                },
                stride: *stride,
            },
            naga::TypeInner::Struct { members, span } => Shape::Struct {
                name: t.name.clone().unwrap_or_else(|| "struct".into()),
                span: *span,
                members: members
                    .iter()
                    .map(|m| Member {
                        name: m.name.clone().unwrap_or_default(),
                        offset: m.offset,
                        shape: Shape::of(module, m.ty),
                    })
                    .collect(),
            },
            other => Shape::Other(format!("{other:?}")),
        }
    }

    /// The type in WGSL's words.
    pub fn wgsl(&self) -> String {
        match self {
            Shape::Scalar(k) => k.wgsl().into(),
            Shape::Other(s) => s.clone(),
            Shape::Atomic(k) => format!("atomic<{}>", k.wgsl()),
            Shape::Vector { kind, n } => format!("vec{n}<{}>", kind.wgsl()),
            Shape::Matrix {
                kind,
                columns,
                rows,
            } => format!("mat{columns}x{rows}<{}>", kind.wgsl()),
            Shape::Array {
                elem, len: Some(n), ..
            } => format!("array<{}, {n}>", elem.wgsl()),
            Shape::Array {
                elem, len: None, ..
            } => format!("array<{}>", elem.wgsl()),
            Shape::Struct { name, .. } => name.clone(),
        }
    }

    /// Bytes of the type; a runtime-sized array counts one element (the least a binding holds).
    pub fn min_size(&self) -> u64 {
        match self {
            Shape::Scalar(_) | Shape::Atomic(_) | Shape::Other(_) => 4,
            Shape::Vector { n, .. } => 4 * *n as u64,
            Shape::Matrix { columns, rows, .. } => {
                *columns as u64 * if *rows == 3 { 16 } else { 4 * *rows as u64 }
            }
            Shape::Array { len, stride, .. } => *stride as u64 * len.unwrap_or(1) as u64,
            Shape::Struct { span, members, .. } => match members.last() {
                // A struct ending in a runtime-sized array: its fixed part and one element.
                Some(m) if matches!(m.shape, Shape::Array { len: None, .. }) => {
                    (m.offset as u64 + m.shape.min_size()).max(*span as u64)
                }
                _ => *span as u64,
            },
        }
    }

    /// The scalar kind of every 4 bytes, where the type has no padding and one kind throughout.
    fn uniform_kind(&self) -> Option<ScalarKind> {
        match self {
            Shape::Scalar(k) | Shape::Atomic(k) => Some(*k),
            Shape::Vector { kind, n } => (*n != 3).then_some(*kind),
            Shape::Matrix { kind, rows, .. } => (*rows != 3).then_some(*kind),
            Shape::Array {
                elem, len, stride, ..
            } => {
                let k = elem.uniform_kind()?;
                (len.is_some() && elem.min_size() == *stride as u64).then_some(k)
            }
            Shape::Struct { span, members, .. } => {
                let mut at = 0u64;
                let mut kind = None;
                for m in members {
                    let k = m.shape.uniform_kind()?;
                    if m.offset as u64 != at || kind.is_some_and(|x| x != k) {
                        return None;
                    }
                    kind = Some(k);
                    at += m.shape.min_size();
                }
                (at == *span as u64).then_some(kind?)
            }
            Shape::Other(_) => None,
        }
    }

    /// The element of an array (fixed or runtime-sized), which is what a `Buffer<T>`'s `T` is
    /// compared with.
    pub fn array_elem(&self) -> Option<(&Shape, u32)> {
        match self {
            Shape::Array { elem, stride, .. } => Some((elem, *stride)),
            _ => None,
        }
    }

    /// Whether memory holding `host` values reads as this type: the same layout, or (a view)
    /// scalars or arrays of the one scalar kind this type is made of, without padding
    /// (`array<u32>` bound as `array<vec4<u32>>`).
    pub fn accepts(&self, host: &HostType) -> Result<(), String> {
        if let Some((elem, stride)) = self.array_elem() {
            let exact = elem.matches(host, "").and_then(|()| {
                if host.size() as u64 == stride as u64 {
                    Ok(())
                } else {
                    Err(format!(
                        "the elements are {stride} bytes apart in WGSL, {} bytes in Rust",
                        host.size()
                    ))
                }
            });
            return match exact {
                Ok(()) => Ok(()),
                Err(_) if self.is_view_of(host) => Ok(()),
                Err(e) => self.matches(host, "").map_err(|_| e),
            };
        }
        match self.matches(host, "") {
            Ok(()) => Ok(()),
            Err(_) if self.is_view_of(host) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// A host struct never views: its fields are meant to match one by one.
    fn is_view_of(&self, host: &HostType) -> bool {
        if matches!(host, HostType::Struct { .. }) {
            return false;
        }
        let mine = match self {
            Shape::Array { elem, stride, .. } => elem
                .uniform_kind()
                .filter(|_| elem.min_size() == *stride as u64),
            _ => self.uniform_kind(),
        };
        mine.is_some() && mine == host.uniform_kind()
    }

    /// Whether `host` has exactly this layout; the error says where they part, `path` naming
    /// the field being compared.
    fn matches(&self, host: &HostType, path: &str) -> Result<(), String> {
        let at = |what: String| {
            if path.is_empty() {
                what
            } else {
                format!("field `{path}`: {what}")
            }
        };
        let mismatch = || {
            Err(at(format!(
                "WGSL has `{}`, Rust `{}`",
                self.wgsl(),
                host.rust_name()
            )))
        };
        match (self, host) {
            (Shape::Scalar(k) | Shape::Atomic(k), HostType::Scalar(h)) if k == h => Ok(()),
            (Shape::Vector { kind, n }, HostType::Array { elem, len })
                if *len == *n as usize && **elem == HostType::Scalar(*kind) =>
            {
                Ok(())
            }
            (Shape::Matrix { kind, .. }, h)
                if h.size() as u64 == self.min_size() && h.uniform_kind() == Some(*kind) =>
            {
                Ok(())
            }
            (
                Shape::Array {
                    elem,
                    len: Some(n),
                    stride,
                },
                HostType::Array { elem: he, len },
            ) if *len == *n as usize => {
                if he.size() as u64 != *stride as u64 {
                    return Err(at(format!(
                        "the elements of `{}` are {stride} bytes apart in WGSL, {} bytes in Rust",
                        self.wgsl(),
                        he.size()
                    )));
                }
                elem.matches(he, path)
            }
            (
                Shape::Struct {
                    name,
                    span,
                    members,
                },
                HostType::Struct {
                    name: hname,
                    size,
                    fields,
                },
            ) => {
                if *size as u64 != *span as u64 {
                    return Err(at(format!(
                        "WGSL struct `{name}` is {span} bytes, Rust struct `{hname}` {size} bytes"
                    )));
                }
                let mut i = 0;
                while i < members.len() {
                    let m = &members[i];
                    i += 1;
                    let sub = if path.is_empty() {
                        m.name.clone()
                    } else {
                        format!("{path}.{}", m.name)
                    };
                    let Some(f) = fields.iter().find(|f| f.offset as u64 == m.offset as u64) else {
                        let have: Vec<_> = fields
                            .iter()
                            .map(|f| format!("{} at {}", f.name, f.offset))
                            .collect();
                        return Err(format!(
                            "field `{sub}` ({}) is at byte {} of WGSL struct `{name}`, where Rust struct `{hname}` starts no field (its fields: {})",
                            m.shape.wgsl(),
                            m.offset,
                            have.join(", ")
                        ));
                    };
                    // A Rust `[u32; n]` may stand for n consecutive WGSL scalars of its kind
                    // (padding spelled `pad: [u32; 3]` against `pad0, pad1, pad2: u32`).
                    if let (
                        Shape::Scalar(k),
                        HostType::Array {
                            elem: HostType::Scalar(hk),
                            len,
                        },
                    ) = (&m.shape, f.ty)
                        && k == hk
                        && *len > 1
                    {
                        let run = members[i - 1..]
                            .iter()
                            .take(*len)
                            .enumerate()
                            .take_while(|(j, x)| {
                                x.shape == Shape::Scalar(*k) && x.offset == m.offset + 4 * *j as u32
                            })
                            .count();
                        if run == *len {
                            i += len - 1;
                            continue;
                        }
                    }
                    m.shape.matches(f.ty, &sub)?;
                }
                // Rust fields between WGSL's are padding; they must not overlap a member.
                for f in *fields {
                    let (lo, hi) = (f.offset as u64, (f.offset + f.ty.size()) as u64);
                    let starts_member = members.iter().any(|m| m.offset as u64 == lo);
                    let overlaps = members.iter().any(|m| {
                        let (a, b) = (m.offset as u64, m.offset as u64 + m.shape.min_size());
                        lo < b && a < hi
                    });
                    if !starts_member && overlaps {
                        return Err(at(format!(
                            "Rust field `{}` (bytes {lo}..{hi}) overlaps a field of WGSL struct `{name}` without starting where it does",
                            f.name
                        )));
                    }
                }
                Ok(())
            }
            _ => mismatch(),
        }
    }
}

/// The type of an `override`, if it is one the layer can set.
pub(crate) fn override_kind(module: &naga::Module, o: &naga::Override) -> Option<OverrideKind> {
    match module.types[o.ty].inner {
        naga::TypeInner::Scalar(s) => match (s.kind, s.width) {
            (naga::ScalarKind::Bool, _) => Some(OverrideKind::Bool),
            _ => scalar_kind(s).map(OverrideKind::Scalar),
        },
        _ => None,
    }
}

/// An override's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum OverrideKind {
    Bool,
    Scalar(ScalarKind),
}

impl OverrideKind {
    pub fn wgsl(self) -> &'static str {
        match self {
            OverrideKind::Bool => "bool",
            OverrideKind::Scalar(k) => k.wgsl(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GpuType;

    fn shape_of(src: &str) -> Shape {
        let m = naga::front::wgsl::parse_str(src).unwrap();
        let (_, v) = m.global_variables.iter().next().unwrap();
        Shape::of(&m, v.ty)
    }

    crate::host_struct! {
        struct Good { a: [f32; 3], n: u32, b: [f32; 2], pad: [u32; 2] }
    }
    crate::host_struct! {
        struct Short { a: [f32; 3], n: u32, b: [f32; 2] }
    }
    crate::host_struct! {
        struct Shifted { n: u32, a: [f32; 3], b: [f32; 2], pad: [u32; 2] }
    }

    const S: &str = "struct P { a: vec3<f32>, n: u32, b: vec2<f32> }
        @group(0) @binding(0) var<uniform> p: P;";

    #[test]
    fn structs_match_field_by_field() {
        let s = shape_of(S);
        assert_eq!(s.wgsl(), "P");
        assert_eq!(s.min_size(), 32);
        s.accepts(Good::TYPE).unwrap();
        let e = s.accepts(Short::TYPE).unwrap_err();
        assert!(e.contains("32 bytes") && e.contains("24 bytes"), "{e}");
        let e = s.accepts(Shifted::TYPE).unwrap_err();
        assert!(e.contains("field `a`") || e.contains("field `n`"), "{e}");
    }

    #[test]
    fn arrays_check_their_elements_and_allow_scalar_views() {
        let a = shape_of("@group(0) @binding(0) var<storage> x: array<vec4<u32>>;");
        assert_eq!(a.wgsl(), "array<vec4<u32>>");
        a.accepts(u32::TYPE).unwrap();
        a.accepts(<[u32; 4]>::TYPE).unwrap();
        assert!(a.accepts(f32::TYPE).is_err());
        let h =
            shape_of("@group(0) @binding(0) var<storage, read_write> h: array<atomic<u32>, 256>;");
        assert_eq!(h.min_size(), 1024);
        h.accepts(u32::TYPE).unwrap();
        let e = h.accepts(f32::TYPE).unwrap_err();
        assert!(e.contains("atomic<u32>") && e.contains("f32"), "{e}");
        let v3 = shape_of("@group(0) @binding(0) var<storage> x: array<vec3<f32>>;");
        assert!(
            v3.accepts(<[f32; 3]>::TYPE).is_err(),
            "vec3 elements are 16 bytes apart"
        );
        v3.accepts(<[f32; 4]>::TYPE).unwrap_err();
    }
}
