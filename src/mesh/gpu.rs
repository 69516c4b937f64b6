//! The Marching Cubes passes on the GPU: `mc_count` (per chunk: column masks, counts, their scan
//! and the chunk's totals) and `mc_emit` (per column: vertices, indices and the indirect draw
//! arguments, written straight into the [`MeshPool`](super::pool::MeshPool)).

use crate::gpu::runs::{ChunkRuns, SeamPipelines};
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, shaders};
use crate::world::chunk::CHUNK_POINTS;

/// Columns of grid points (x, all y, z) in a chunk: the unit both passes work in.
pub const COLUMNS_PER_CHUNK: u32 = CHUNK_POINTS * CHUNK_POINTS;
/// Threads in an `mc_count` workgroup, which classifies one whole chunk.
pub const COUNT_THREADS: u32 = 64;
/// Columns per `mc_emit` workgroup, one invocation each.
pub const EMIT_THREADS: u32 = 32;
/// Bytes of one column's record (`Column` in `shaders/mc_common.wgsl`): four 33-bit masks as
/// word pairs, the cell mask, the first vertex and index, and a word of padding.
pub const COLUMN_BYTES: u64 = 48;

/// The buffers one batch of chunks is meshed through.
pub struct MeshScratch<'a> {
    pub density: &'a wgpu::Buffer,
    /// The density pass's solid masks, read by `mc_count` for `JOB_MASKED` chunks.
    pub solid_masks: &'a wgpu::Buffer,
    pub columns: &'a wgpu::Buffer,
    pub totals: &'a wgpu::Buffer,
    pub jobs: &'a wgpu::Buffer,
}

/// Where the emitted mesh goes.
pub struct MeshTarget<'a> {
    pub vertices: &'a wgpu::Buffer,
    pub indices: &'a wgpu::Buffer,
    pub draws: &'a wgpu::Buffer,
}

pub struct MeshPasses {
    count: SeamPipelines,
    emit: SeamPipelines,
}

impl MeshPasses {
    pub fn new(gpu: &Gpu) -> Self {
        Self {
            // The scan in subgroup operations where the device has them.
            count: SeamPipelines::new(
                &gpu.device,
                if gpu.has_subgroups() { &shaders::MC_COUNT_SUBGROUPS } else { &shaders::MC_COUNT },
                "main",
            ),
            emit: SeamPipelines::new(&gpu.device, &shaders::MC_EMIT, "main"),
        }
    }

    /// Records the counting pass; afterwards `totals` holds each chunk's (vertices, indices).
    pub fn record_count(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        s: &MeshScratch,
        runs: &ChunkRuns,
        timer: Option<&PassTimer>,
    ) {
        let buffers = [s.density, s.columns, s.totals, s.jobs, s.solid_masks];
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc count"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_count")),
        });
        self.count.dispatch(&gpu.device, &mut pass, &buffers, runs, |chunks| [chunks, 1, 1]);
    }

    /// Records the emit pass; the jobs must already hold each chunk's placement in the pool.
    pub fn record_emit(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        s: &MeshScratch,
        t: &MeshTarget,
        runs: &ChunkRuns,
        timer: Option<&PassTimer>,
    ) {
        let buffers = [s.density, s.columns, s.totals, s.jobs, t.vertices, t.indices, t.draws];
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc emit"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_emit")),
        });
        self.emit.dispatch(&gpu.device, &mut pass, &buffers, runs, |chunks| [COLUMNS_PER_CHUNK.div_ceil(EMIT_THREADS), chunks, 1]);
    }
}
