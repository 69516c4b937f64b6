//! The Marching Cubes passes on the GPU: `mc_count` (per-point counts, scanned per block),
//! `mc_blocks` (per-chunk block offsets and totals) and `mc_emit` (vertices, indices and the
//! indirect draw arguments, written straight into the [`MeshPool`](super::pool::MeshPool)).

use super::tables::packed_triangle_table;
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, bind_buffers, compute_pipeline, shaders};
use crate::world::chunk::POINTS_PER_CHUNK;
use wgpu::util::DeviceExt;

/// Grid points one `mc_count` workgroup scans.
pub const SCAN_BLOCK: u32 = 1024;
/// Threads in an `mc_count` workgroup (each scans `SCAN_BLOCK / SCAN_THREADS` points).
pub const SCAN_THREADS: u32 = 32;
/// Scan blocks per chunk.
pub const BLOCKS_PER_CHUNK: u32 = POINTS_PER_CHUNK.div_ceil(SCAN_BLOCK);

/// The buffers one batch of chunks is meshed through.
pub struct MeshScratch<'a> {
    pub density: &'a wgpu::Buffer,
    pub point_info: &'a wgpu::Buffer,
    pub block_sums: &'a wgpu::Buffer,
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
    count: wgpu::ComputePipeline,
    blocks: wgpu::ComputePipeline,
    emit: wgpu::ComputePipeline,
    table: wgpu::Buffer,
}

impl MeshPasses {
    pub fn new(gpu: &Gpu) -> Self {
        let table = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mc case table"),
            contents: bytemuck::cast_slice(&packed_triangle_table()),
            usage: wgpu::BufferUsages::STORAGE,
        });
        Self {
            count: compute_pipeline(&gpu.device, &shaders::MC_COUNT),
            blocks: compute_pipeline(&gpu.device, &shaders::MC_BLOCKS),
            emit: compute_pipeline(&gpu.device, &shaders::MC_EMIT),
            table,
        }
    }

    /// Records the counting passes; afterwards `totals` holds each chunk's (vertices, indices).
    pub fn record_count(&self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, s: &MeshScratch, chunks: u32, timer: Option<&PassTimer>) {
        let d = &gpu.device;
        let count = bind_buffers(
            d,
            "mc_count",
            &self.count.get_bind_group_layout(0),
            &[&self.table, s.density, s.point_info, s.block_sums, s.jobs],
        );
        let blocks = bind_buffers(d, "mc_blocks", &self.blocks.get_bind_group_layout(0), &[s.block_sums, s.totals]);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc count"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_count")),
        });
        pass.set_pipeline(&self.count);
        pass.set_bind_group(0, &count, &[]);
        pass.dispatch_workgroups(BLOCKS_PER_CHUNK, chunks, 1);
        drop(pass);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc blocks"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_blocks")),
        });
        pass.set_pipeline(&self.blocks);
        pass.set_bind_group(0, &blocks, &[]);
        pass.dispatch_workgroups(chunks.div_ceil(64), 1, 1);
    }

    /// Records the emit pass; the jobs must already hold each chunk's placement in the pool.
    pub fn record_emit(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        s: &MeshScratch,
        t: &MeshTarget,
        chunks: u32,
        timer: Option<&PassTimer>,
    ) {
        let layout = self.emit.get_bind_group_layout(0);
        let bind = bind_buffers(
            &gpu.device,
            "mc_emit",
            &layout,
            &[&self.table, s.density, s.point_info, s.block_sums, s.jobs, t.vertices, t.indices, t.draws],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc emit"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_emit")),
        });
        pass.set_pipeline(&self.emit);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(BLOCKS_PER_CHUNK, chunks, 1);
    }
}
