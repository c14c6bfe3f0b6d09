//! Binding resources to a kernel, checked against what the shader declares.

use std::collections::HashMap;

use super::Kernel;
use super::layout::{BindInfo, dim_name};
use crate::binding::{Binding, BufferBinding};
use crate::error::{Error, Result};
use crate::reflect::Shape;
use crate::spec::Value;
use crate::types::ScalarKind;

impl Kernel {
    /// Checks `bindings` against group `group` of the shader, as [`Kernel::bind_group`] does,
    /// without creating the bind group.
    pub fn check(&self, group: usize, bindings: &[Binding<'_>]) -> Result<()> {
        let infos = self.group_infos(group)?;
        self.check_group(infos, bindings)
    }

    fn group_infos(&self, group: usize) -> Result<&[BindInfo]> {
        self.inner
            .bindings
            .get(group)
            .map(Vec::as_slice)
            .ok_or_else(|| self.err(format!("the shader declares no @group({group})")))
    }

    fn check_group(&self, infos: &[BindInfo], bindings: &[Binding<'_>]) -> Result<()> {
        if infos.len() != bindings.len() {
            return Err(self.err(format!(
                "@group({}) declares {} bindings ({}), {} given",
                infos.first().map_or(0, |b| b.group),
                infos.len(),
                infos
                    .iter()
                    .map(|b| format!("`{}`", b.name))
                    .collect::<Vec<_>>()
                    .join(", "),
                bindings.len()
            )));
        }
        for (info, b) in infos.iter().zip(bindings) {
            self.check_one(info, b)?;
        }
        // The same buffer bound twice where one binding writes and the other reads.
        for (i, (ia, a)) in infos.iter().zip(bindings).enumerate() {
            for (ib, b) in infos.iter().zip(bindings).skip(i + 1) {
                if let (Binding::Buffer(x), Binding::Buffer(y)) = (a, b)
                    && x.raw.buffer == y.raw.buffer
                    && ia.read_only() != ib.read_only()
                    && x.raw.offset < y.raw.offset + y.size
                    && y.raw.offset < x.raw.offset + x.size
                {
                    return Err(self.err(format!(
                        "{} and {} are bound to overlapping ranges of one buffer{}, and one of them writes while the other reads",
                        ia.describe(),
                        ib.describe(),
                        x.label.map(|l| format!(" `{l}`")).unwrap_or_default()
                    )));
                }
            }
        }
        Ok(())
    }

    fn check_one(&self, info: &BindInfo, b: &Binding<'_>) -> Result<()> {
        let wrong = || Err(self.err(format!("{} is given {}", info.describe(), b.describe())));
        match (&info.ty, b) {
            (wgpu::BindingType::Buffer { .. }, Binding::Buffer(bb)) => self.check_buffer(info, bb),
            (
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    ..
                },
                Binding::Args(args),
            ) => self.pack_args(info, args).map(|_| ()),
            (wgpu::BindingType::Texture { view_dimension, .. }, Binding::Texture(t))
            | (wgpu::BindingType::StorageTexture { view_dimension, .. }, Binding::Texture(t)) => {
                if let Some((dim, format)) = t.info {
                    if dim != *view_dimension {
                        return Err(self.err(format!(
                            "{} is given a {} texture",
                            info.describe(),
                            dim_name(dim)
                        )));
                    }
                    if let wgpu::BindingType::StorageTexture { format: want, .. } = info.ty
                        && want != format
                    {
                        return Err(self.err(format!(
                            "{} is given a texture of {format:?}",
                            info.describe()
                        )));
                    }
                }
                Ok(())
            }
            (wgpu::BindingType::Sampler(_), Binding::Sampler(_)) => Ok(()),
            _ => wrong(),
        }
    }

    fn check_buffer(&self, info: &BindInfo, b: &BufferBinding<'_>) -> Result<()> {
        let what = || b.label.map(|l| format!(" `{l}`")).unwrap_or_default();
        if b.size < info.min_size {
            return Err(self.err(format!(
                "{} needs at least {} bytes; the buffer{} holds {}{}",
                info.describe(),
                info.min_size,
                what(),
                b.size,
                b.elem
                    .filter(|e| e.size() > 0)
                    .map(|e| format!(" ({} x {})", b.size / e.size() as u64, e.rust_name()))
                    .unwrap_or_default()
            )));
        }
        if let (Some(elem), Some(shape)) = (b.elem, &info.shape)
            && let Err(why) = shape.accepts(elem)
        {
            return Err(self.err(format!(
                "{} is given a buffer of {}{}: {why}",
                info.describe(),
                elem.rust_name(),
                what()
            )));
        }
        Ok(())
    }

    /// The bytes of a uniform struct filled from named scalars.
    fn pack_args(&self, info: &BindInfo, args: &[(&str, Value)]) -> Result<Vec<u8>> {
        let Some(Shape::Struct {
            name: sname,
            span,
            members,
        }) = &info.shape
        else {
            return Err(self.err(format!(
                "{} takes scalar arguments only as a struct of scalars",
                info.describe()
            )));
        };
        let mut bytes = vec![0u8; *span as usize];
        for (k, _) in args {
            if !members.iter().any(|m| m.name == *k) {
                return Err(self.err(format!(
                    "{}: struct `{sname}` has no member `{k}` (members: {})",
                    info.describe(),
                    members
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        for m in members {
            let given: Vec<_> = args.iter().filter(|(k, _)| *k == m.name).collect();
            let padding = m.name.starts_with('_') || m.name.starts_with("pad");
            let v = match given.as_slice() {
                [] if padding => continue,
                [] => {
                    return Err(self.err(format!(
                        "{}: no value given for member `{}: {}` of struct `{sname}`",
                        info.describe(),
                        m.name,
                        m.shape.wgsl()
                    )));
                }
                [(_, v)] => *v,
                _ => {
                    return Err(self.err(format!(
                        "{}: member `{}` given more than once",
                        info.describe(),
                        m.name
                    )));
                }
            };
            let fits = matches!(
                (&m.shape, v),
                (Shape::Scalar(ScalarKind::U32), Value::U32(_))
                    | (Shape::Scalar(ScalarKind::I32), Value::I32(_))
                    | (Shape::Scalar(ScalarKind::F32), Value::F32(_))
            );
            let Some(b4) = v.bytes().filter(|_| fits) else {
                return Err(self.err(format!(
                    "{}: member `{}` of struct `{sname}` is `{}`, given {} {}",
                    info.describe(),
                    m.name,
                    m.shape.wgsl(),
                    v.wgsl_type(),
                    v.wgsl_literal()
                )));
            };
            let at = m.offset as usize;
            bytes[at..at + 4].copy_from_slice(&b4);
        }
        Ok(bytes)
    }

    /// Bind group 0 from `bindings`, in the shader's binding order, checked.
    pub fn bind(&self, bindings: &[Binding<'_>]) -> Result<wgpu::BindGroup> {
        self.bind_group(0, bindings)
    }

    /// The bind group of the bindings named (every binding of one group, each once), checked.
    pub fn bind_named(&self, named: &[(&str, Binding<'_>)]) -> Result<wgpu::BindGroup> {
        let all = || {
            self.inner
                .bindings
                .iter()
                .flatten()
                .map(|b| format!("`{}`", b.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let Some((first, _)) = named.first() else {
            return Err(self.err(format!("no bindings given (the shader has {})", all())));
        };
        let group = self
            .inner
            .bindings
            .iter()
            .position(|g| g.iter().any(|b| b.name == *first))
            .ok_or_else(|| {
                self.err(format!(
                    "the shader has no binding named `{first}` (it has {})",
                    all()
                ))
            })?;
        let infos = &self.inner.bindings[group];
        let mut ordered = Vec::with_capacity(infos.len());
        for info in infos {
            let given: Vec<_> = named.iter().filter(|(n, _)| *n == info.name).collect();
            match given.as_slice() {
                [(_, b)] => ordered.push(b.clone()),
                [] => {
                    return Err(self.err(format!("no binding given for {}", info.describe())));
                }
                _ => {
                    return Err(self.err(format!("{} is given more than once", info.describe())));
                }
            }
        }
        if let Some((n, _)) = named
            .iter()
            .find(|(n, _)| !infos.iter().any(|i| i.name == *n))
        {
            return Err(self.err(format!(
                "`{n}` is not a binding of @group({group}) (that group has {})",
                infos
                    .iter()
                    .map(|b| format!("`{}`", b.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        self.bind_group(group, &ordered)
    }

    /// Bind group `group` from `bindings`, in the shader's binding order, checked: each
    /// resource's kind, a buffer's size against the shader's minimum and its element type
    /// against the WGSL type, a texture's dimension and format, and no buffer range both read
    /// and written. Scalar arguments are packed into a uniform buffer the bind group keeps.
    pub fn bind_group(&self, group: usize, bindings: &[Binding<'_>]) -> Result<wgpu::BindGroup> {
        let infos = self.group_infos(group)?;
        self.check_group(infos, bindings)?;
        let d = &self.inner.device;
        let mut args = HashMap::new();
        for (info, b) in infos.iter().zip(bindings) {
            if let Binding::Args(a) = b {
                let bytes = self.pack_args(info, a)?;
                let buf = scoped(d, || {
                    use wgpu::util::DeviceExt;
                    d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(&info.name),
                        contents: &bytes,
                        usage: wgpu::BufferUsages::UNIFORM,
                    })
                })?;
                args.insert(info.binding, buf);
            }
        }
        let mut list = Vec::with_capacity(infos.len());
        for (info, b) in infos.iter().zip(bindings) {
            let resource = match b {
                Binding::Buffer(bb) => wgpu::BindingResource::Buffer(bb.raw.clone()),
                Binding::Texture(t) => wgpu::BindingResource::TextureView(t.view),
                Binding::Sampler(s) => wgpu::BindingResource::Sampler(s),
                Binding::Args(_) => args[&info.binding].as_entire_binding(),
            };
            list.push(wgpu::BindGroupEntry {
                binding: info.binding,
                resource,
            });
        }
        scoped(d, || {
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&self.inner.label),
                layout: &self.inner.groups[group],
                entries: &list,
            })
        })
    }
}

/// Runs `f` inside validation and out-of-memory error scopes and returns what they caught.
fn scoped<R>(d: &wgpu::Device, f: impl FnOnce() -> R) -> Result<R> {
    let oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let val = d.push_error_scope(wgpu::ErrorFilter::Validation);
    let r = f();
    let ev = futures::executor::block_on(val.pop());
    let eo = futures::executor::block_on(oom.pop());
    match eo.or(ev) {
        Some(e) => Err(Error::from_wgpu(e)),
        None => Ok(r),
    }
}
