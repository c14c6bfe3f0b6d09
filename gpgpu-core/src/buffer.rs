//! Typed storage buffers and GPU-to-host readback.

use std::future::Future;
use std::marker::PhantomData;
use std::pin::Pin;
use std::sync::mpsc;
use std::task::{Context, Poll};

use bytemuck::Pod;
use ndarray::{ArrayBase, ArrayD, Data, Dimension, IxDyn};

use crate::binding::{Binding, BufferBinding};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::types::GpuType;

/// Every layer buffer can be bound as storage or uniform, copied both ways and used for indirect dispatch.
const USAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::UNIFORM)
    .union(wgpu::BufferUsages::COPY_SRC)
    .union(wgpu::BufferUsages::COPY_DST)
    .union(wgpu::BufferUsages::INDIRECT);

/// A typed GPU storage buffer of `len` elements of `T`.
///
/// The allocation is rounded up to 4 bytes (copies need it), and a zero-length buffer still owns
/// 4 bytes so that it can be bound.
pub struct Buffer<T: Pod> {
    raw: wgpu::Buffer,
    len: usize,
    label: Option<String>,
    gpu: Gpu,
    _t: PhantomData<T>,
}

impl<T: Pod> std::fmt::Debug for Buffer<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Buffer")
            .field("label", &self.label)
            .field("type", &std::any::type_name::<T>())
            .field("len", &self.len)
            .finish()
    }
}

fn padded_bytes(bytes: u64) -> u64 {
    bytes.max(4).div_ceil(4) * 4
}

impl<T: Pod> Buffer<T> {
    /// Largest element count one buffer of `T` may hold on this Gpu (one storage binding).
    pub fn max_len(gpu: &Gpu) -> usize {
        let l = gpu.limits();
        let bytes = l.max_buffer_size.min(l.max_storage_buffer_binding_size);
        (bytes / size_of::<T>().max(1) as u64) as usize
    }

    fn alloc(gpu: &Gpu, label: Option<&str>, len: usize, mapped: bool) -> Result<Self> {
        let bytes = (len as u64)
            .checked_mul(size_of::<T>() as u64)
            .ok_or_else(|| {
                Error::invalid(format!("buffer of {len} elements overflows u64 bytes"))
            })?;
        let what = match label {
            Some(l) => format!("buffer `{l}` of {len} x {}", std::any::type_name::<T>()),
            None => format!("buffer of {len} x {}", std::any::type_name::<T>()),
        };
        let l = gpu.limits();
        gpu.check_limit("max_buffer_size", &what, bytes, l.max_buffer_size)?;
        gpu.check_limit(
            "max_storage_buffer_binding_size",
            &what,
            bytes,
            l.max_storage_buffer_binding_size,
        )?;
        let raw = gpu.scoped(|| {
            gpu.device().create_buffer(&wgpu::BufferDescriptor {
                label,
                size: padded_bytes(bytes),
                usage: USAGE,
                mapped_at_creation: mapped,
            })
        })?;
        Ok(Self {
            raw,
            len,
            label: label.map(str::to_string),
            gpu: gpu.clone(),
            _t: PhantomData,
        })
    }

    /// A buffer of `len` zeroed elements.
    pub fn zeroed(gpu: &Gpu, len: usize) -> Result<Self> {
        Self::alloc(gpu, None, len, false)
    }

    /// A buffer of `len` zeroed elements, labelled for errors and debuggers.
    pub fn zeroed_labelled(gpu: &Gpu, label: &str, len: usize) -> Result<Self> {
        Self::alloc(gpu, Some(label), len, false)
    }

    /// A buffer holding a copy of `data`.
    pub fn from_slice(gpu: &Gpu, data: &[T]) -> Result<Self> {
        Self::upload(gpu, None, data)
    }

    /// A buffer holding a copy of `data`, labelled for errors and debuggers.
    pub fn from_slice_labelled(gpu: &Gpu, label: &str, data: &[T]) -> Result<Self> {
        Self::upload(gpu, Some(label), data)
    }

    fn upload(gpu: &Gpu, label: Option<&str>, data: &[T]) -> Result<Self> {
        let b = Self::alloc(gpu, label, data.len(), true)?;
        {
            let bytes: &[u8] = bytemuck::cast_slice(data);
            let len = bytes.len() as u64;
            let mut view = b
                .raw
                .slice(..)
                .get_mapped_range_mut()
                .map_err(|e| Error::Map(e.to_string()))?;
            if len == b.raw.size() {
                view.copy_from_slice(bytes);
            } else {
                // The allocation is padded to 4 bytes: write the data and zero the rest.
                let mut padded = bytes.to_vec();
                padded.resize(view.len(), 0);
                view.copy_from_slice(&padded);
            }
        }
        b.raw.unmap();
        Ok(b)
    }

    /// A buffer holding an ndarray's elements in logical (row-major) order, whatever its strides.
    pub fn from_array<S: Data<Elem = T>, D: Dimension>(
        gpu: &Gpu,
        a: &ArrayBase<S, D>,
    ) -> Result<Self> {
        match a.as_slice() {
            Some(s) => Self::from_slice(gpu, s),
            None => Self::from_slice(gpu, &a.iter().copied().collect::<Vec<_>>()),
        }
    }

    /// Element count.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the buffer holds no elements.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Size of the elements in bytes (without padding).
    pub fn size_bytes(&self) -> u64 {
        (self.len * size_of::<T>()) as u64
    }
    /// The raw wgpu buffer.
    pub fn raw(&self) -> &wgpu::Buffer {
        &self.raw
    }
    /// The Gpu this buffer lives on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }
    /// The label given at creation.
    pub fn label(&self) -> Option<&str> {
        self.label.as_deref()
    }

    fn bound<'a>(
        &'a self,
        raw: wgpu::BufferBinding<'a>,
        elem: Option<&'static crate::HostType>,
    ) -> Binding<'a> {
        let size = raw.size.map_or(self.raw.size() - raw.offset, |s| s.get());
        Binding::Buffer(BufferBinding {
            raw,
            elem,
            label: self.label.as_deref(),
            size,
        })
    }

    /// Binds the whole buffer as raw bytes: the kernel reads them as a type of its own (an f32
    /// input as its u32 bits, say), and only the size is checked.
    pub fn bytes_binding(&self) -> Binding<'_> {
        self.bound(self.raw.as_entire_buffer_binding(), None)
    }

    /// Binds a window of `size` bytes at byte `offset` as raw bytes ([`Buffer::bytes_binding`]).
    pub fn bytes_binding_window(&self, offset: u64, size: u64) -> Result<Binding<'_>> {
        if size == 0 || offset.checked_add(size).is_none_or(|e| e > self.raw.size()) {
            return Err(Error::invalid(format!(
                "binding window {offset}+{size} bytes outside a buffer of {} bytes",
                self.raw.size()
            )));
        }
        Ok(self.bound(
            wgpu::BufferBinding {
                buffer: &self.raw,
                offset,
                size: wgpu::BufferSize::new(size),
            },
            None,
        ))
    }
}

impl<T: GpuType> Buffer<T> {
    /// Binds the whole buffer; binding checks its element type against the shader's.
    pub fn binding(&self) -> Binding<'_> {
        self.bound(self.raw.as_entire_buffer_binding(), Some(T::TYPE))
    }

    /// Binds elements `start..end`; `start` in bytes must meet `min_storage_buffer_offset_alignment`.
    pub fn binding_range(&self, start: usize, end: usize) -> Result<Binding<'_>> {
        if start > end || end > self.len {
            return Err(Error::invalid(format!(
                "binding range {start}..{end} outside buffer of {}",
                self.len
            )));
        }
        let offset = (start * size_of::<T>()) as u64;
        let align = self.gpu.limits().min_storage_buffer_offset_alignment as u64;
        if offset % align != 0 {
            return Err(Error::invalid(format!(
                "binding offset {offset} bytes is not a multiple of min_storage_buffer_offset_alignment ({align})"
            )));
        }
        let size = padded_bytes(((end - start) * size_of::<T>()) as u64);
        Ok(self.bound(
            wgpu::BufferBinding {
                buffer: &self.raw,
                offset,
                size: wgpu::BufferSize::new(size),
            },
            Some(T::TYPE),
        ))
    }

    /// Binds a window of `size` bytes at byte `offset`, for dynamic-offset bindings (where each
    /// dispatch adds its own offset) and byte-addressed slots.
    pub fn binding_bytes(&self, offset: u64, size: u64) -> Result<Binding<'_>> {
        match self.bytes_binding_window(offset, size)? {
            Binding::Buffer(b) => Ok(Binding::Buffer(BufferBinding {
                elem: Some(T::TYPE),
                ..b
            })),
            other => Ok(other),
        }
    }
}

impl<T: Pod> Buffer<T> {
    /// Overwrites elements starting at `offset` with `data` (queued before the next submit).
    pub fn write(&self, offset: usize, data: &[T]) -> Result<()> {
        if offset.checked_add(data.len()).is_none_or(|e| e > self.len) {
            return Err(Error::invalid(format!(
                "write of {} elements at {offset} past the end of a buffer of {}",
                data.len(),
                self.len
            )));
        }
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let off = (offset * size_of::<T>()) as u64;
        if off % 4 != 0 || bytes.len() % 4 != 0 {
            return Err(Error::invalid(format!(
                "write at byte {off} of {} bytes: both must be multiples of 4",
                bytes.len()
            )));
        }
        self.gpu
            .scoped(|| self.gpu.queue().write_buffer(&self.raw, off, bytes))
    }

    /// Reads the buffer back; the future resolves once the copy has landed.
    pub fn read(&self) -> ReadFuture<T> {
        ReadFuture::start(&self.gpu, &self.raw, 0, self.len)
    }

    /// Reads the buffer back, blocking.
    pub fn read_blocking(&self) -> Result<Vec<T>> {
        let f = self.read();
        // Sleep in the driver rather than spin the future: on a software GPU the spinning would
        // steal the very cores the GPU runs on.
        self.gpu
            .device()
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Poll(e.to_string()))?;
        futures::executor::block_on(f)
    }

    /// Reads the buffer back into an array of `shape` (whose element count must equal `len`).
    pub fn read_array(&self, shape: &[usize]) -> Result<ArrayD<T>> {
        let n: usize = shape.iter().product();
        if n != self.len {
            return Err(Error::invalid(format!(
                "shape {shape:?} holds {n} elements, the buffer {}",
                self.len
            )));
        }
        let v = self.read_blocking()?;
        ArrayD::from_shape_vec(IxDyn(shape), v).map_err(|e| Error::invalid(e.to_string()))
    }
}

/// A readback in flight: resolves to the buffer's contents.
///
/// Polling it drives the device without blocking, so it works on any executor.
pub struct ReadFuture<T: Pod> {
    state: ReadState,
    len: usize,
    _t: PhantomData<fn() -> T>,
}

enum ReadState {
    Failed(Option<Error>),
    Pending {
        gpu: Gpu,
        staging: wgpu::Buffer,
        rx: mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>,
    },
    Done,
}

impl<T: Pod> ReadFuture<T> {
    fn start(gpu: &Gpu, src: &wgpu::Buffer, offset: u64, len: usize) -> Self {
        let bytes = padded_bytes((len * size_of::<T>()) as u64);
        let r = gpu.scoped(|| {
            let staging = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpgpu readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut enc = gpu.device().create_command_encoder(&Default::default());
            enc.copy_buffer_to_buffer(src, offset, &staging, 0, bytes);
            gpu.queue().submit([enc.finish()]);
            let (tx, rx) = mpsc::channel();
            staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            (staging, rx)
        });
        let state = match r {
            Ok((staging, rx)) => ReadState::Pending {
                gpu: gpu.clone(),
                staging,
                rx,
            },
            Err(e) => ReadState::Failed(Some(e)),
        };
        Self {
            state,
            len,
            _t: PhantomData,
        }
    }
}

impl<T: Pod> Future for ReadFuture<T> {
    type Output = Result<Vec<T>>;

    fn poll(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let len = self.len;
        match &mut self.state {
            ReadState::Failed(e) => {
                let e = e
                    .take()
                    .unwrap_or_else(|| Error::Map("readback polled after failure".into()));
                self.state = ReadState::Done;
                Poll::Ready(Err(e))
            }
            ReadState::Done => {
                Poll::Ready(Err(Error::Map("readback polled after completion".into())))
            }
            ReadState::Pending { gpu, staging, rx } => {
                if let Err(e) = gpu.device().poll(wgpu::PollType::Poll) {
                    return Poll::Ready(Err(Error::Poll(e.to_string())));
                }
                match rx.try_recv() {
                    Ok(Ok(())) => {
                        let out = match staging.slice(..).get_mapped_range() {
                            Ok(view) => {
                                bytemuck::pod_collect_to_vec::<u8, T>(&view[..len * size_of::<T>()])
                            }
                            Err(e) => return Poll::Ready(Err(Error::Map(e.to_string()))),
                        };
                        staging.unmap();
                        let check = gpu.check();
                        self.state = ReadState::Done;
                        Poll::Ready(check.map(|_| out))
                    }
                    Ok(Err(e)) => {
                        let e = gpu.check().err().unwrap_or(Error::Map(e.to_string()));
                        self.state = ReadState::Done;
                        Poll::Ready(Err(e))
                    }
                    Err(mpsc::TryRecvError::Disconnected) => {
                        let e = gpu
                            .check()
                            .err()
                            .unwrap_or(Error::Map("map callback dropped".into()));
                        self.state = ReadState::Done;
                        Poll::Ready(Err(e))
                    }
                    Err(mpsc::TryRecvError::Empty) => {
                        if let Err(e) = gpu.check() {
                            self.state = ReadState::Done;
                            return Poll::Ready(Err(e));
                        }
                        cx.waker().wake_by_ref();
                        Poll::Pending
                    }
                }
            }
        }
    }
}
