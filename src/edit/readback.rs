//! Density on its way back from the GPU: chunk samples copied out of cache slots (and, for the
//! store, their generated reference) into staging buffers, mapped asynchronously and picked up
//! in the order they started, so no frame waits. What each readback is for is the
//! [`Editor`](super::Editor)'s business; this room keeps the queue, and knows when every
//! readback started before a flush has landed.

use super::CHUNK_BYTES;
use crate::gpu::{Gpu, GpuError, PendingMap};
use std::collections::VecDeque;
use strata_core::world::chunk::ChunkCoord;

#[derive(Debug)]
pub(super) enum Purpose {
    /// Edited chunks leaving the cache: `(slot, eviction id)` each, into the store.
    Save(Vec<(u32, u64)>),
    /// Edited chunks copied into the store while they stay resident: `(slot, writes)` each.
    Flush(Vec<(u32, u64)>),
    /// Prior density for the stroke with this id.
    Snapshot(u64),
    /// The generated reference of these priors of the stroke with this id.
    Reference(u64, Vec<Vec<f32>>),
}

impl Purpose {
    /// Whether it carries edits to the store (a failure leaves them on the GPU, unsaved).
    fn saves(&self) -> bool {
        matches!(self, Self::Save(_) | Self::Flush(_))
    }
}

/// Chunk samples copied out of cache slots and/or generated for reference, mapping.
#[derive(Debug)]
pub(super) struct Readback {
    /// Its place in the order readbacks started (and land).
    seq: u64,
    pub coords: Vec<ChunkCoord>,
    staging: wgpu::Buffer,
    mapped: PendingMap,
    pub purpose: Purpose,
}

impl Readback {
    /// Its place in the order readbacks started.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// The mapped samples, one vector per chunk copied; the staging buffer is unmapped.
    pub fn chunks(&self) -> Result<Vec<Vec<f32>>, GpuError> {
        let chunks = self
            .staging
            .get_mapped_range(..)
            .map(|view| view.chunks_exact(CHUNK_BYTES as usize).map(bytemuck::pod_collect_to_vec::<u8, f32>).collect());
        self.staging.unmap();
        chunks.map_err(|e| GpuError::Readback(e.to_string()))
    }
}

/// A flush on its way: done once every readback started before it has landed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FlushTicket {
    upto: u64,
    failures: u64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("some edits could not be read back from the GPU; they are kept on it, so try saving again")]
pub struct FlushFailed;

/// Readbacks in the order they started.
#[derive(Debug, Default)]
pub(super) struct Readbacks {
    queue: VecDeque<Readback>,
    started: u64,
    /// Readbacks carrying edits to the store that failed so far.
    failed_saves: u64,
}

impl Readbacks {
    /// A staging buffer for `chunks` chunks of samples.
    pub fn staging(gpu: &Gpu, chunks: u64) -> wgpu::Buffer {
        gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("density readback"),
            size: chunks * CHUNK_BYTES,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        })
    }

    /// Maps a staging buffer whose copies have been submitted.
    pub fn start(&mut self, coords: Vec<ChunkCoord>, staging: wgpu::Buffer, purpose: Purpose) {
        let mapped = PendingMap::read(&staging, staging.size());
        self.started += 1;
        self.queue.push_back(Readback { seq: self.started, coords, staging, mapped, purpose });
    }

    /// The oldest readback once it has landed, with its outcome; a failed save is counted.
    pub fn next_landed(&mut self) -> Option<(Readback, Result<(), GpuError>)> {
        let outcome = self.queue.front()?.mapped.take()?;
        let r = self.queue.pop_front()?;
        if outcome.is_err() && r.purpose.saves() {
            self.failed_saves += 1;
        }
        Some((r, outcome))
    }

    /// A ticket for every readback started so far.
    pub fn ticket(&self) -> FlushTicket {
        FlushTicket { upto: self.started, failures: self.failed_saves }
    }

    /// Whether every readback of the ticket has landed; a save among those failing fails it.
    pub fn landed(&self, ticket: FlushTicket) -> Result<bool, FlushFailed> {
        if self.failed_saves != ticket.failures {
            return Err(FlushFailed);
        }
        Ok(self.queue.front().is_none_or(|r| r.seq > ticket.upto))
    }

    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Readbacks started so far (the last one's `seq`).
    pub fn started(&self) -> u64 {
        self.started
    }

    /// The `seq` of the oldest readback still on its way, if any.
    pub fn oldest(&self) -> Option<u64> {
        self.queue.front().map(|r| r.seq)
    }

    /// Forgets every readback on its way (a new world).
    pub fn clear(&mut self) {
        self.queue.clear();
    }
}
