//! Two buffers that trade places each step, with bind groups for both parities built once.

use bytemuck::Pod;

use crate::buffer::Buffer;
use crate::error::{Error, Result};
use crate::kernel::{Binding, Kernel};

/// A pair of equal-length buffers: kernels read the front and write the back, then [`PingPong::swap`].
pub struct PingPong<T: Pod> {
    bufs: [Buffer<T>; 2],
    front: usize,
}

/// Bind groups of one kernel for both parities of a [`PingPong`].
pub struct PingPongBindings {
    groups: [wgpu::BindGroup; 2],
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
        })
    }

    /// Builds `kernel`'s bind group 0 for both parities; `make(read, write)` lists the bindings.
    pub fn bind<'a>(
        &'a self,
        kernel: &Kernel,
        make: impl Fn(&'a Buffer<T>, &'a Buffer<T>) -> Vec<Binding<'a>>,
    ) -> Result<PingPongBindings> {
        let g0 = kernel.bind(&make(&self.bufs[0], &self.bufs[1]))?;
        let g1 = kernel.bind(&make(&self.bufs[1], &self.bufs[0]))?;
        Ok(PingPongBindings { groups: [g0, g1] })
    }

    /// The buffer holding the latest state.
    pub fn front(&self) -> &Buffer<T> {
        &self.bufs[self.front]
    }
    /// The buffer the next step writes.
    pub fn back(&self) -> &Buffer<T> {
        &self.bufs[1 - self.front]
    }
    /// Makes the back buffer the front.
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
    /// The bind group that reads `pp`'s front and writes its back.
    pub fn current<T: Pod>(&self, pp: &PingPong<T>) -> &wgpu::BindGroup {
        &self.groups[pp.parity()]
    }
}
