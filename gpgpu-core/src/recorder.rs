//! Batched recording: many dispatches and copies into one encoder and one submit, with named
//! timing scopes from GPU timestamps where the adapter has them and wall time otherwise.

use std::time::{Duration, Instant};

use bytemuck::Pod;

use crate::buffer::Buffer;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::kernel::Kernel;

/// Where a scope's time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum TimingSource {
    /// GPU timestamp queries around the scope's passes.
    GpuTimestamps,
    /// Host wall time; each scope was submitted and awaited on its own.
    Wall,
}

impl std::fmt::Display for TimingSource {
    /// In words: "GPU timestamps" or "wall time".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TimingSource::GpuTimestamps => "GPU timestamps",
            TimingSource::Wall => "wall time",
        })
    }
}

/// Time of one named scope.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ScopeTime {
    /// The scope's name.
    pub name: String,
    /// When it began, from the submission's first scope.
    pub start: Duration,
    /// Its duration.
    pub duration: Duration,
}

/// What a submission's scopes took.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Timings {
    /// GPU timestamps or wall time.
    pub source: TimingSource,
    /// Scopes in the order they were recorded.
    pub scopes: Vec<ScopeTime>,
    /// Host wall time from submit until the GPU was done.
    pub wall: Duration,
}

impl Timings {
    /// The first scope called `name`.
    pub fn get(&self, name: &str) -> Option<Duration> {
        self.scopes
            .iter()
            .find(|s| s.name == name)
            .map(|s| s.duration)
    }
    /// Sum of all scopes.
    pub fn total(&self) -> Duration {
        self.scopes.iter().map(|s| s.duration).sum()
    }
}

/// Timestamps per query set; a recorder grows sets as scopes need them.
const QUERIES_PER_SET: u32 = 256;

/// The largest 1D dispatch grid, folded into 2D/3D when the group count passes the per-dimension limit.
pub fn fold_groups(groups: u64, max_per_dim: u32) -> Option<[u32; 3]> {
    let m = max_per_dim as u64;
    if groups == 0 {
        return Some([0, 1, 1]);
    }
    if groups <= m {
        return Some([groups as u32, 1, 1]);
    }
    let y = groups.div_ceil(m);
    if y <= m {
        let x = groups.div_ceil(y);
        return Some([x as u32, y as u32, 1]);
    }
    let z = groups.div_ceil(m * m);
    if z > m {
        return None;
    }
    let per_z = groups.div_ceil(z);
    let y = per_z.div_ceil(m);
    let x = per_z.div_ceil(y);
    Some([x as u32, y as u32, z as u32])
}

struct Scope {
    name: String,
    begin: u32,
    end: Option<u32>,
    wall: Option<(Duration, Duration)>,
}

/// Records GPU work for one submit. Nothing runs until [`Recorder::submit`].
pub struct Recorder {
    gpu: Gpu,
    encoder: Option<wgpu::CommandEncoder>,
    pass: Option<wgpu::ComputePass<'static>>,
    timestamps: bool,
    sets: Vec<wgpu::QuerySet>,
    next_query: u32,
    scopes: Vec<Scope>,
    open: Option<usize>,
    pending_begin: Option<u32>,
    wall_start: Option<Instant>,
    wall_origin: Option<Instant>,
    dispatches: u64,
}

impl Gpu {
    /// A new recorder on this Gpu.
    pub fn recorder(&self) -> Recorder {
        Recorder::new(self)
    }
}

impl Recorder {
    /// A recorder on `gpu`, timing with GPU timestamps if the adapter has them.
    pub fn new(gpu: &Gpu) -> Self {
        Self {
            gpu: gpu.clone(),
            encoder: Some(gpu.device().create_command_encoder(&Default::default())),
            pass: None,
            timestamps: gpu.info().has_timestamps(),
            sets: Vec::new(),
            next_query: 0,
            scopes: Vec::new(),
            open: None,
            pending_begin: None,
            wall_start: None,
            wall_origin: None,
            dispatches: 0,
        }
    }

    /// Forces wall-time scopes even where timestamps exist (to compare the two).
    pub fn with_wall_time(mut self) -> Self {
        self.timestamps = false;
        self
    }

    /// Which clock the scopes use.
    pub fn timing_source(&self) -> TimingSource {
        if self.timestamps {
            TimingSource::GpuTimestamps
        } else {
            TimingSource::Wall
        }
    }

    /// Dispatches recorded so far.
    pub fn dispatch_count(&self) -> u64 {
        self.dispatches
    }

    fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        self.end_pass();
        // A scope's begin stamp waits for its first compute pass; commands recorded on the
        // encoder itself (copies, clears) come before that pass, so stamp now or they go untimed.
        if let Some(b) = self.pending_begin.take() {
            self.stamp(b);
        }
        self.encoder.get_or_insert_with(|| {
            self.gpu
                .device()
                .create_command_encoder(&Default::default())
        })
    }

    fn end_pass(&mut self) {
        self.pass = None;
    }

    fn query(&mut self) -> u32 {
        let q = self.next_query;
        if q / QUERIES_PER_SET >= self.sets.len() as u32 {
            self.sets.push(
                self.gpu
                    .device()
                    .create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some("gpgpu timestamps"),
                        ty: wgpu::QueryType::Timestamp,
                        count: QUERIES_PER_SET,
                    }),
            );
        }
        self.next_query += 1;
        q
    }

    fn pass(&mut self) -> &mut wgpu::ComputePass<'static> {
        if self.pass.is_none() {
            let begin = self.pending_begin.take();
            let enc = self.encoder.get_or_insert_with(|| {
                self.gpu
                    .device()
                    .create_command_encoder(&Default::default())
            });
            let tw = begin.map(|q| wgpu::ComputePassTimestampWrites {
                query_set: &self.sets[(q / QUERIES_PER_SET) as usize],
                beginning_of_pass_write_index: Some(q % QUERIES_PER_SET),
                end_of_pass_write_index: None,
            });
            // The open scope names the pass, so that wgpu's errors at submit name it too.
            let label = self.open.map(|i| self.scopes[i].name.as_str());
            let p = enc
                .begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label,
                    timestamp_writes: tw,
                })
                .forget_lifetime();
            self.pass = Some(p);
        }
        // Just set above when it was empty.
        self.pass.as_mut().expect("compute pass present")
    }

    /// Writes a timestamp at query `q` through an empty pass (needs only TIMESTAMP_QUERY).
    fn stamp(&mut self, q: u32) {
        self.end_pass();
        self.pending_begin = Some(q);
        let _ = self.pass();
        self.end_pass();
    }

    fn wall_flush(&mut self) -> Result<()> {
        self.end_pass();
        if let Some(enc) = self.encoder.take() {
            let gpu = self.gpu.clone();
            gpu.scoped(|| gpu.queue().submit([enc.finish()]))?;
        }
        self.gpu.wait_idle()
    }

    /// Opens a named timing scope; scopes follow each other and do not nest.
    pub fn begin_scope(&mut self, name: &str) -> Result<()> {
        if let Some(i) = self.open {
            return Err(Error::invalid(format!(
                "timing scope {name:?} opened inside {:?}: scopes do not nest",
                self.scopes[i].name
            )));
        }
        if self.timestamps {
            let q = self.query();
            self.end_pass();
            self.pending_begin = Some(q);
            self.scopes.push(Scope {
                name: name.into(),
                begin: q,
                end: None,
                wall: None,
            });
        } else {
            self.wall_flush()?;
            let now = Instant::now();
            self.wall_origin.get_or_insert(now);
            self.wall_start = Some(now);
            self.scopes.push(Scope {
                name: name.into(),
                begin: 0,
                end: None,
                wall: None,
            });
        }
        self.open = Some(self.scopes.len() - 1);
        Ok(())
    }

    /// Closes the open timing scope.
    pub fn end_scope(&mut self) -> Result<()> {
        let Some(i) = self.open.take() else {
            return Err(Error::invalid("end_scope without an open scope"));
        };
        if self.timestamps {
            // A scope with no work still needs its begin stamp.
            if let Some(b) = self.pending_begin.take() {
                self.stamp(b);
            }
            let q = self.query();
            self.stamp(q);
            self.scopes[i].end = Some(q);
        } else {
            self.wall_flush()?;
            let origin = self.wall_origin.unwrap_or_else(Instant::now);
            self.scopes[i].wall = self.wall_start.take().map(|t| (t - origin, t.elapsed()));
        }
        Ok(())
    }

    /// Records `f` inside a timing scope called `name`.
    pub fn scope<R>(&mut self, name: &str, f: impl FnOnce(&mut Self) -> Result<R>) -> Result<R> {
        self.begin_scope(name)?;
        let r = f(self);
        self.end_scope()?;
        r
    }

    /// Dispatches `groups` workgroups.
    pub fn dispatch(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        groups: [u32; 3],
    ) -> Result<()> {
        self.dispatch_with_offsets(kernel, bind_groups, &[], groups)
    }

    /// Checks and sets the pipeline and bind groups, handing `offsets` to the groups' dynamic
    /// bindings in order.
    fn bind(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        offsets: &[u32],
    ) -> Result<()> {
        if bind_groups.len() != kernel.group_count() {
            return Err(Error::invalid(format!(
                "{}: the shader declares {} bind groups, {} given",
                kernel.label(),
                kernel.group_count(),
                bind_groups.len()
            )));
        }
        let per_group = kernel.dynamic_offsets_per_group();
        let want: usize = per_group.iter().sum();
        if offsets.len() != want {
            return Err(Error::invalid(format!(
                "{}: the shader has {want} dynamic-offset bindings, {} offsets given",
                kernel.label(),
                offsets.len()
            )));
        }
        let p = self.pass();
        p.set_pipeline(kernel.pipeline());
        let mut at = 0;
        for (i, bg) in bind_groups.iter().enumerate() {
            let n = per_group[i];
            p.set_bind_group(i as u32, Some(*bg), &offsets[at..at + n]);
            at += n;
        }
        Ok(())
    }

    /// Dispatches `groups` workgroups with dynamic offsets (bytes) for the kernel's dynamic
    /// bindings, group by group in binding order (named in [`crate::KernelOptions::dynamic`]).
    pub fn dispatch_with_offsets(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        offsets: &[u32],
        groups: [u32; 3],
    ) -> Result<()> {
        let max = self.gpu.limits().max_compute_workgroups_per_dimension;
        for (d, g) in groups.iter().enumerate() {
            if *g > max {
                return Err(Error::LimitExceeded {
                    limit: "max_compute_workgroups_per_dimension",
                    what: format!("{} dispatch, dimension {d}", kernel.label()),
                    requested: *g as u64,
                    max: max as u64,
                });
            }
        }
        if groups.contains(&0) {
            return Ok(());
        }
        self.bind(kernel, bind_groups, offsets)?;
        if let Some(p) = self.pass.as_mut() {
            p.dispatch_workgroups(groups[0], groups[1], groups[2]);
        }
        self.dispatches += 1;
        Ok(())
    }

    /// Dispatches enough workgroups to cover `invocations` threads of a 1D kernel; past the
    /// per-dimension limit the grid is folded into 2D/3D, and the kernel recovers its linear index
    /// with `gpgpu_linear_index` from `#include "gpgpu/index.wgsl"` (and must bounds-check it).
    pub fn dispatch_1d(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        invocations: u64,
    ) -> Result<()> {
        let groups = invocations.div_ceil(kernel.workgroup_len() as u64);
        let max = self.gpu.limits().max_compute_workgroups_per_dimension;
        let grid = fold_groups(groups, max).ok_or_else(|| Error::LimitExceeded {
            limit: "max_compute_workgroups_per_dimension",
            what: format!(
                "{} dispatch of {invocations} invocations (cubed)",
                kernel.label()
            ),
            requested: groups,
            max: (max as u64).pow(3),
        })?;
        self.dispatch(kernel, bind_groups, grid)
    }

    /// Dispatches enough workgroups to cover a `w` x `h` (x `d`) grid of threads.
    pub fn dispatch_grid(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        size: [u32; 3],
    ) -> Result<()> {
        let wg = kernel.workgroup_size();
        let g = [
            size[0].div_ceil(wg[0]),
            size[1].div_ceil(wg[1]),
            size[2].div_ceil(wg[2]),
        ];
        self.dispatch(kernel, bind_groups, g)
    }

    /// Dispatches with workgroup counts read on the GPU from `args[offset..offset + 3]`.
    pub fn dispatch_indirect(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        args: &Buffer<u32>,
        offset: usize,
    ) -> Result<()> {
        self.dispatch_indirect_with_offsets(kernel, bind_groups, &[], args, offset)
    }

    /// [`Recorder::dispatch_indirect`] with dynamic offsets, as in [`Recorder::dispatch_with_offsets`].
    pub fn dispatch_indirect_with_offsets(
        &mut self,
        kernel: &Kernel,
        bind_groups: &[&wgpu::BindGroup],
        offsets: &[u32],
        args: &Buffer<u32>,
        offset: usize,
    ) -> Result<()> {
        if offset.checked_add(3).is_none_or(|e| e > args.len()) {
            return Err(Error::invalid(format!(
                "indirect args at {offset}..{offset}+3 past a buffer of {}",
                args.len()
            )));
        }
        self.bind(kernel, bind_groups, offsets)?;
        if let Some(p) = self.pass.as_mut() {
            p.dispatch_workgroups_indirect(args.raw(), (offset * 4) as u64);
        }
        self.dispatches += 1;
        Ok(())
    }

    /// Copies all of `src` into the start of `dst`.
    pub fn copy<T: Pod>(&mut self, src: &Buffer<T>, dst: &Buffer<T>) -> Result<()> {
        self.copy_range(src, 0, dst, 0, src.len())
    }

    /// Copies `len` elements from `src[src_at..]` to `dst[dst_at..]`.
    pub fn copy_range<T: Pod>(
        &mut self,
        src: &Buffer<T>,
        src_at: usize,
        dst: &Buffer<T>,
        dst_at: usize,
        len: usize,
    ) -> Result<()> {
        let past = |at: usize, of: usize| at.checked_add(len).is_none_or(|e| e > of);
        if past(src_at, src.len()) || past(dst_at, dst.len()) {
            return Err(Error::invalid(format!(
                "copy of {len} elements from {src_at} (of {}) to {dst_at} (of {}) is out of range",
                src.len(),
                dst.len()
            )));
        }
        let s = size_of::<T>();
        let (so, d0, n) = ((src_at * s) as u64, (dst_at * s) as u64, (len * s) as u64);
        if so % 4 != 0 || d0 % 4 != 0 || n % 4 != 0 {
            return Err(Error::invalid(
                "copy offsets and sizes must be multiples of 4 bytes",
            ));
        }
        if n > 0 {
            self.encoder()
                .copy_buffer_to_buffer(src.raw(), so, dst.raw(), d0, n);
        }
        Ok(())
    }

    /// Zeroes a buffer.
    pub fn clear<T: Pod>(&mut self, buf: &Buffer<T>) {
        self.encoder().clear_buffer(buf.raw(), 0, None);
    }

    /// The command encoder, for raw wgpu commands between layer ones (the open pass is closed).
    pub fn raw_encoder(&mut self) -> &mut wgpu::CommandEncoder {
        self.encoder()
    }

    /// Submits everything recorded; the returned handle waits and reports timings.
    pub fn submit(mut self) -> Result<Submission> {
        if let Some(i) = self.open {
            return Err(Error::invalid(format!(
                "timing scope {:?} was never closed",
                self.scopes[i].name
            )));
        }
        self.end_pass();
        let gpu = self.gpu.clone();
        let mut resolve = None;
        if self.timestamps && self.next_query > 0 {
            let n = self.next_query;
            let bytes = (n as u64) * 8;
            let (qbuf, rbuf) = gpu.scoped(|| {
                let q = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gpgpu timestamps"),
                    size: bytes,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                let r = gpu.device().create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gpgpu timestamps readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                (q, r)
            })?;
            let sets = std::mem::take(&mut self.sets);
            let enc = self.encoder();
            for (i, set) in sets.iter().enumerate() {
                let first = i as u32 * QUERIES_PER_SET;
                let count = (n - first).min(QUERIES_PER_SET);
                enc.resolve_query_set(set, 0..count, &qbuf, first as u64 * 8);
            }
            enc.copy_buffer_to_buffer(&qbuf, 0, &rbuf, 0, bytes);
            resolve = Some(rbuf);
        }
        let start = Instant::now();
        let index = match self.encoder.take() {
            Some(enc) => Some(gpu.scoped(|| gpu.queue().submit([enc.finish()]))?),
            None => None,
        };
        Ok(Submission {
            gpu,
            index,
            start,
            resolve,
            scopes: std::mem::take(&mut self.scopes),
            source: self.timing_source(),
        })
    }

    /// Submits and waits for the result.
    pub fn run(self) -> Result<Timings> {
        self.submit()?.wait()
    }
}

/// Work submitted to the GPU.
pub struct Submission {
    gpu: Gpu,
    index: Option<wgpu::SubmissionIndex>,
    start: Instant,
    resolve: Option<wgpu::Buffer>,
    scopes: Vec<Scope>,
    source: TimingSource,
}

impl Submission {
    /// Blocks until the GPU has finished the submission; returns the scopes' times.
    pub fn wait(self) -> Result<Timings> {
        if let Some(i) = &self.index {
            self.gpu
                .device()
                .poll(wgpu::PollType::Wait {
                    submission_index: Some(i.clone()),
                    timeout: None,
                })
                .map_err(|e| Error::Poll(e.to_string()))?;
        }
        let wall = self.start.elapsed();
        self.gpu.check()?;
        let mut out = Vec::with_capacity(self.scopes.len());
        match &self.resolve {
            Some(rbuf) => {
                let (tx, rx) = std::sync::mpsc::channel();
                rbuf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                    let _ = tx.send(r);
                });
                self.gpu
                    .device()
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| Error::Poll(e.to_string()))?;
                rx.recv()
                    .map_err(|e| Error::Map(e.to_string()))?
                    .map_err(|e| Error::Map(e.to_string()))?;
                let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(
                    &rbuf
                        .slice(..)
                        .get_mapped_range()
                        .map_err(|e| Error::Map(e.to_string()))?,
                );
                rbuf.unmap();
                let period = self.gpu.info().timestamp_period_ns as f64;
                let to_dur = |t: u64| Duration::from_nanos((t as f64 * period).round() as u64);
                let origin = self
                    .scopes
                    .first()
                    .map(|s| ticks[s.begin as usize])
                    .unwrap_or(0);
                for s in &self.scopes {
                    let (b, e) = (
                        ticks[s.begin as usize],
                        ticks[s.end.unwrap_or(s.begin) as usize],
                    );
                    out.push(ScopeTime {
                        name: s.name.clone(),
                        start: to_dur(b.saturating_sub(origin)),
                        duration: to_dur(e.saturating_sub(b)),
                    });
                }
            }
            None => {
                for s in &self.scopes {
                    let (start, duration) = s.wall.unwrap_or_default();
                    out.push(ScopeTime {
                        name: s.name.clone(),
                        start,
                        duration,
                    });
                }
            }
        }
        Ok(Timings {
            source: self.source,
            scopes: out,
            wall,
        })
    }

    /// Resolves once the GPU has finished, driving the device without blocking the thread.
    pub async fn finished(self) -> Result<Timings> {
        let (tx, rx) = std::sync::mpsc::channel();
        self.gpu.queue().on_submitted_work_done(move || {
            let _ = tx.send(());
        });
        DeviceDone {
            gpu: self.gpu.clone(),
            rx,
        }
        .await?;
        self.wait()
    }
}

/// Polls the device until a callback fires.
struct DeviceDone {
    gpu: Gpu,
    rx: std::sync::mpsc::Receiver<()>,
}

impl std::future::Future for DeviceDone {
    type Output = Result<()>;
    fn poll(
        self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Result<()>> {
        if let Err(e) = self.gpu.device().poll(wgpu::PollType::Poll) {
            return std::task::Poll::Ready(Err(Error::Poll(e.to_string())));
        }
        match self.rx.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => {
                cx.waker().wake_by_ref();
                std::task::Poll::Pending
            }
            _ => std::task::Poll::Ready(self.gpu.check()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fold_groups;

    #[test]
    fn folding_covers_every_group_within_limits() {
        for &(g, m) in &[
            (1u64, 65535u32),
            (65535, 65535),
            (65536, 65535),
            (10_000_000, 65535),
            (200, 7),
            (300, 7),
            (343, 7),
        ] {
            let [x, y, z] = fold_groups(g, m).unwrap();
            assert!(x <= m && y <= m && z <= m, "{g} {m}: {x} {y} {z}");
            let cover = x as u64 * y as u64 * z as u64;
            assert!(cover >= g && cover <= 2 * g, "{g} {m}: {x} {y} {z}");
        }
        assert!(fold_groups(8 * 8 * 8 + 1, 8).is_none());
        assert!(fold_groups(1000, 7).is_none());
    }
}
