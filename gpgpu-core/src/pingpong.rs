//! Two buffers that trade places each step, with bind groups for both parities built once.

use std::sync::atomic::{AtomicU64, Ordering};

use bytemuck::Pod;

use crate::binding::Binding;
use crate::buffer::Buffer;
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::recorder::Recorder;

static NEXT_PAIR: AtomicU64 = AtomicU64::new(0);

/// A pair of equal-length buffers: a step reads the front and writes the back, then the two
/// trade places. [`PingPong::step`] does both, so that a step cannot read what it writes or
/// forget to swap.
pub struct PingPong<T: Pod> {
    bufs: [Buffer<T>; 2],
    front: usize,
    id: u64,
}

/// One kernel's bind groups for both parities of one [`PingPong`]; they know their pair and
/// their kernel, and refuse any other.
pub struct PingPongBindings {
    groups: [wgpu::BindGroup; 2],
    pair: u64,
    kernel: Kernel,
}

impl<T: Pod> PingPong<T> {
    /// Pairs `front` (holding the current state) with `back` (scratch).
    pub fn new(front: Buffer<T>, back: Buffer<T>) -> Result<Self> {
        if front.len() != back.len() {
            return Err(Error::invalid(format!(
                "ping-pong buffers differ in length: {} and {}",
                front.len(),
                back.len()
            )));
        }
        Ok(Self {
            bufs: [front, back],
            front: 0,
            id: NEXT_PAIR.fetch_add(1, Ordering::Relaxed),
        })
    }

    /// Builds `kernel`'s bind group 0 for both parities; `make(read, write)` lists the bindings
    /// (by name, as [`Kernel::bind_named`] takes them).
    pub fn bind<'a>(
        &'a self,
        kernel: &Kernel,
        make: impl Fn(&'a Buffer<T>, &'a Buffer<T>) -> Vec<(&'a str, Binding<'a>)>,
    ) -> Result<PingPongBindings> {
        let g0 = kernel.bind_named(&make(&self.bufs[0], &self.bufs[1]))?;
        let g1 = kernel.bind_named(&make(&self.bufs[1], &self.bufs[0]))?;
        Ok(PingPongBindings {
            groups: [g0, g1],
            pair: self.id,
            kernel: kernel.clone(),
        })
    }

    /// Records one step: `b`'s kernel over `groups` workgroups, reading the front and writing
    /// the back, then swaps. `extra` are the kernel's other bind groups (1, 2, ...).
    pub fn step(
        &mut self,
        rec: &mut Recorder,
        b: &PingPongBindings,
        extra: &[&wgpu::BindGroup],
        groups: [u32; 3],
    ) -> Result<()> {
        let g = b.current(self)?;
        let mut all = Vec::with_capacity(1 + extra.len());
        all.push(g);
        all.extend_from_slice(extra);
        rec.dispatch(&b.kernel, &all, groups)?;
        self.swap();
        Ok(())
    }

    /// [`PingPong::step`] over enough workgroups to cover a `size` grid of invocations.
    pub fn step_grid(
        &mut self,
        rec: &mut Recorder,
        b: &PingPongBindings,
        extra: &[&wgpu::BindGroup],
        size: [u32; 3],
    ) -> Result<()> {
        let wg = b.kernel.workgroup_size();
        let groups = [
            size[0].div_ceil(wg[0]),
            size[1].div_ceil(wg[1]),
            size[2].div_ceil(wg[2]),
        ];
        self.step(rec, b, extra, groups)
    }

    /// The buffer holding the latest state.
    pub fn front(&self) -> &Buffer<T> {
        &self.bufs[self.front]
    }
    /// The buffer the next step writes.
    pub fn back(&self) -> &Buffer<T> {
        &self.bufs[1 - self.front]
    }
    /// Makes the back buffer the front (for steps recorded by hand with
    /// [`PingPongBindings::current`]).
    pub fn swap(&mut self) {
        self.front = 1 - self.front;
    }
    /// 0 or 1: which buffer is the front.
    pub fn parity(&self) -> usize {
        self.front
    }
    /// Both buffers, by index.
    pub fn buffers(&self) -> &[Buffer<T>; 2] {
        &self.bufs
    }
    /// Gives the pair back as (front, back).
    pub fn into_inner(self) -> (Buffer<T>, Buffer<T>) {
        let [a, b] = self.bufs;
        if self.front == 0 { (a, b) } else { (b, a) }
    }
}

impl PingPongBindings {
    /// The bind group that reads `pp`'s front and writes its back; an error for another pair.
    pub fn current<T: Pod>(&self, pp: &PingPong<T>) -> Result<&wgpu::BindGroup> {
        if pp.id != self.pair {
            return Err(Error::invalid(format!(
                "{}: these ping-pong bind groups were made for another pair of buffers",
                self.kernel.label()
            )));
        }
        Ok(&self.groups[pp.parity()])
    }

    /// The kernel they bind.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }
}
