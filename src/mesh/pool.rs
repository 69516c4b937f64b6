//! The mesh pool: one vertex buffer, one index buffer and one indirect-arguments buffer that every
//! chunk's mesh lives in, with CPU-side range allocation sized from the GPU's exact counts.
//!
//! Chunks are placed from the counts pass, so a mesh always fits: no triangle is ever dropped.
//! When the pool is full it grows (copying on the GPU) up to the device's binding limit, or
//! [`MAX_POOL_BUFFER`].

use super::Vertex;
use crate::gpu::storage_buffer;
use std::ops::Range;

/// The most one of the pool's buffers grows to, whatever the device allows: twice the fine
/// view's indices (see [`crate::world::Quality`]), and no growth into gigabytes, where running
/// out of memory would come as an invalid buffer instead of a full pool the panel can explain.
pub const MAX_POOL_BUFFER: u64 = 512 << 20;

/// `DrawIndexedIndirectArgs` is five u32 words.
pub const DRAW_ARGS_SIZE: u64 = 20;

/// Why a mesh could not be placed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PoolError {
    #[error("the mesh pool is full: {what} needs {needed} bytes but a GPU buffer is limited to {limit} bytes")]
    Full { what: &'static str, needed: u64, limit: u64 },
}

/// First-fit allocator of ranges in `0..capacity`, keeping free ranges sorted and coalesced.
#[derive(Clone, Debug, Default)]
pub struct RangeAllocator {
    capacity: u32,
    free: Vec<Range<u32>>,
}

impl RangeAllocator {
    pub fn new(capacity: u32) -> Self {
        Self { capacity, free: std::iter::once(0..capacity).filter(|r| !r.is_empty()).collect() }
    }

    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    pub fn allocate(&mut self, len: u32) -> Option<Range<u32>> {
        let i = self.free.iter().position(|r| r.len() as u32 >= len)?;
        let start = self.free[i].start;
        self.free[i].start += len;
        if self.free[i].is_empty() {
            self.free.remove(i);
        }
        Some(start..start + len)
    }

    pub fn release(&mut self, range: Range<u32>) {
        if range.is_empty() {
            return;
        }
        let i = self.free.partition_point(|r| r.start < range.start);
        self.free.insert(i, range);
        if i + 1 < self.free.len() && self.free[i].end == self.free[i + 1].start {
            self.free[i].end = self.free.remove(i + 1).end;
        }
        if i > 0 && self.free[i - 1].end == self.free[i].start {
            self.free[i - 1].end = self.free.remove(i).end;
        }
    }

    /// Extends the capacity; the new space is free.
    pub fn grow(&mut self, capacity: u32) {
        let old = std::mem::replace(&mut self.capacity, capacity);
        self.release(old..capacity);
    }

    pub fn used(&self) -> u32 {
        self.capacity - self.free.iter().map(|r| r.len() as u32).sum::<u32>()
    }
}

/// Where one chunk's mesh lives in the pool.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshAllocation {
    pub vertices: Range<u32>,
    pub indices: Range<u32>,
    pub draw_slot: u32,
}

struct Pooled {
    buffer: wgpu::Buffer,
    alloc: RangeAllocator,
    stride: u64,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl Pooled {
    fn new(device: &wgpu::Device, label: &'static str, stride: u64, capacity: u32, usage: wgpu::BufferUsages) -> Self {
        let buffer = storage_buffer(device, label, u64::from(capacity) * stride, usage);
        Self { buffer, alloc: RangeAllocator::new(capacity), stride, usage, label }
    }

    /// Allocates `len` elements, growing the buffer (and copying it in `encoder`) when full.
    fn allocate(&mut self, device: &wgpu::Device, encoder: &mut wgpu::CommandEncoder, len: u32) -> Result<Range<u32>, PoolError> {
        if let Some(r) = self.alloc.allocate(len) {
            return Ok(r);
        }
        let limit = crate::gpu::binding_room(&device.limits()).min(MAX_POOL_BUFFER);
        let needed = u64::from(self.alloc.capacity()) + u64::from(len);
        let grown = (u64::from(self.alloc.capacity()) * 2).max(needed).min(limit / self.stride);
        if grown < needed {
            return Err(PoolError::Full { what: self.label, needed: needed * self.stride, limit });
        }
        let buffer = storage_buffer(device, self.label, grown * self.stride, self.usage);
        encoder.copy_buffer_to_buffer(&self.buffer, 0, &buffer, 0, u64::from(self.alloc.capacity()) * self.stride);
        self.buffer = buffer;
        self.alloc.grow(grown as u32);
        Ok(self.alloc.allocate(len).expect("the pool just grew to fit"))
    }
}

/// The shared vertex, index and draw-argument buffers.
pub struct MeshPool {
    vertices: Pooled,
    indices: Pooled,
    draws: Pooled,
}

impl MeshPool {
    pub fn new(device: &wgpu::Device, vertex_capacity: u32, index_capacity: u32, draw_capacity: u32) -> Self {
        use wgpu::BufferUsages as U;
        let copy = U::COPY_SRC | U::COPY_DST;
        Self {
            vertices: Pooled::new(device, "mesh vertices", Vertex::SIZE, vertex_capacity, U::VERTEX | copy),
            indices: Pooled::new(device, "mesh indices", 4, index_capacity, U::INDEX | copy),
            draws: Pooled::new(device, "mesh draw args", DRAW_ARGS_SIZE, draw_capacity, U::INDIRECT | copy),
        }
    }

    /// Places a mesh of the given size; the copies that growth needs are recorded in `encoder`.
    pub fn allocate(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        vertices: u32,
        indices: u32,
    ) -> Result<MeshAllocation, PoolError> {
        let v = self.vertices.allocate(device, encoder, vertices)?;
        let i = self.indices.allocate(device, encoder, indices).inspect_err(|_| self.vertices.alloc.release(v.clone()))?;
        let d = self.draws.allocate(device, encoder, 1).inspect_err(|_| {
            self.vertices.alloc.release(v.clone());
            self.indices.alloc.release(i.clone());
        })?;
        Ok(MeshAllocation { vertices: v, indices: i, draw_slot: d.start })
    }

    pub fn release(&mut self, a: MeshAllocation) {
        self.vertices.alloc.release(a.vertices);
        self.indices.alloc.release(a.indices);
        self.draws.alloc.release(a.draw_slot..a.draw_slot + 1);
    }

    pub fn vertex_buffer(&self) -> &wgpu::Buffer {
        &self.vertices.buffer
    }

    pub fn index_buffer(&self) -> &wgpu::Buffer {
        &self.indices.buffer
    }

    pub fn draw_buffer(&self) -> &wgpu::Buffer {
        &self.draws.buffer
    }

    /// Bytes in use: (vertices, indices, draw arguments).
    pub fn bytes_used(&self) -> (u64, u64, u64) {
        let used = |p: &Pooled| u64::from(p.alloc.used()) * p.stride;
        (used(&self.vertices), used(&self.indices), used(&self.draws))
    }

    /// Bytes allocated on the GPU by the pool's buffers.
    pub fn bytes_reserved(&self) -> u64 {
        [&self.vertices, &self.indices, &self.draws].iter().map(|p| p.buffer.size()).sum()
    }

    /// Frees the pool's buffers on the GPU now, for an app that is going away (a browser would
    /// otherwise wait for its garbage collector); the pool must not be drawn from after.
    pub fn destroy(&self) {
        [&self.vertices, &self.indices, &self.draws].iter().for_each(|p| p.buffer.destroy());
    }

    /// Reads one chunk's mesh back (tests, exports).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_mesh(&self, gpu: &crate::gpu::Gpu, a: &MeshAllocation) -> Result<super::Mesh, crate::gpu::GpuError> {
        use crate::gpu::readback::read_pod;
        let vertices = read_pod(gpu, &self.vertices.buffer, a.vertices.start.into(), a.vertices.len() as u64)?;
        let indices = read_pod(gpu, &self.indices.buffer, a.indices.start.into(), a.indices.len() as u64)?;
        Ok(super::Mesh { vertices, indices })
    }

    /// Reads one chunk's indirect draw arguments back.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_draw_args(&self, gpu: &crate::gpu::Gpu, a: &MeshAllocation) -> Result<[u32; 5], crate::gpu::GpuError> {
        let words: Vec<u32> = crate::gpu::readback::read_pod(gpu, &self.draws.buffer, u64::from(a.draw_slot) * 5, 5)?;
        Ok([words[0], words[1], words[2], words[3], words[4]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_reused_and_coalesced() {
        let mut a = RangeAllocator::new(100);
        let x = a.allocate(30).unwrap();
        let y = a.allocate(30).unwrap();
        let z = a.allocate(40).unwrap();
        assert_eq!((x.clone(), y.clone(), z.clone()), (0..30, 30..60, 60..100));
        assert!(a.allocate(1).is_none());
        a.release(y);
        a.release(x);
        assert_eq!(a.allocate(60), Some(0..60));
        a.release(0..60);
        a.release(z);
        assert_eq!(a.used(), 0);
        assert_eq!(a.allocate(100), Some(0..100));
    }

    #[test]
    fn growth_frees_the_new_space() {
        let mut a = RangeAllocator::new(10);
        let _ = a.allocate(10).unwrap();
        a.grow(25);
        assert_eq!(a.allocate(15), Some(10..25));
    }
}
