//! The Marching Cubes passes on the GPU: `mc_count` (per chunk: column masks, counts, their scan
//! and the chunk's totals) and `mc_emit` (per column: vertices, indices and the indirect draw
//! arguments, written straight into the [`MeshPool`](super::pool::MeshPool)).

use crate::gpu::runs::{ChunkRuns, SeamPipelines};
use crate::gpu::shaders::{Prelude, Shader, shader_file};
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, job};
use strata_core::mesh::tables::packed_triangle_table;
use wgpu::util::DeviceExt;

pub use strata_core::world::chunk::COLUMNS_PER_CHUNK;
/// Threads in an `mc_count` workgroup, which classifies one whole chunk.
pub const COUNT_THREADS: u32 = 64;
/// Columns per `mc_emit` workgroup, one invocation each.
pub const EMIT_THREADS: u32 = 32;
/// Bytes of one column's record (`Column` in `shaders/mc_common.wgsl`): four 33-bit masks as
/// word pairs, the cell mask, the first vertex and index, and its counts.
pub const COLUMN_BYTES: u64 = 48;

pub const MC_COUNT: Shader = Shader {
    name: "mc_count",
    files: &[
        shader_file!("mc_common.wgsl"),
        shader_file!("chunk_job.wgsl"),
        shader_file!("mc_count.wgsl"),
        shader_file!("mc_scan_workgroup.wgsl"),
    ],
    constants: &[job::constants, constants],
};
/// `mc_count` with its scan in subgroup operations, for devices that have them.
pub const MC_COUNT_SUBGROUPS: Shader = Shader {
    name: "mc_count_subgroups",
    files: &[
        shader_file!("mc_common.wgsl"),
        shader_file!("chunk_job.wgsl"),
        shader_file!("mc_count.wgsl"),
        shader_file!("mc_scan_subgroup.wgsl"),
    ],
    constants: &[job::constants, constants],
};
pub const MC_EMIT: Shader = Shader {
    name: "mc_emit",
    files: &[shader_file!("mc_common.wgsl"), shader_file!("chunk_job.wgsl"), shader_file!("material.wgsl"), shader_file!("mc_emit.wgsl")],
    constants: &[job::constants, constants],
};

/// The passes' workgroup sizes and the size of the Marching Cubes case table.
fn constants(p: &mut Prelude) {
    p.u32("COUNT_THREADS", COUNT_THREADS);
    p.u32("EMIT_THREADS", EMIT_THREADS);
    p.u32("CASE_VECTORS", CASE_VECTORS);
}

/// The case table's size in `vec4<u32>`s (a uniform array's elements are 16 bytes).
const CASE_VECTORS: u32 = 256 * 2 / 4;

/// The Marching Cubes case table as the passes read it (`CASE_TABLE` in mc_common.wgsl): per
/// case two words of nibbles, its triangles' edges, then the triangle count in the last nibble.
/// A uniform buffer: as a private array with a constant initializer, which lavapipe keeps as
/// constant data, SwiftShader stores all 512 words into every invocation before it starts,
/// and compiles each of those stores (50 ms a pipeline).
fn case_table(device: &wgpu::Device) -> wgpu::Buffer {
    let table = packed_triangle_table();
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("mc case table"),
        contents: bytemuck::cast_slice(&table),
        usage: wgpu::BufferUsages::UNIFORM,
    })
}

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
    case_table: wgpu::Buffer,
}

impl MeshPasses {
    pub fn new(gpu: &Gpu) -> Self {
        Self {
            // The scan in subgroup operations where the device has them.
            count: SeamPipelines::new(&gpu.device, if gpu.has_subgroups() { &MC_COUNT_SUBGROUPS } else { &MC_COUNT }, "main"),
            emit: SeamPipelines::new(&gpu.device, &MC_EMIT, "main"),
            case_table: case_table(&gpu.device),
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
        let buffers = [s.density, s.columns, s.totals, s.jobs, s.solid_masks, &self.case_table];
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
        let buffers = [s.density, s.columns, s.totals, s.jobs, t.vertices, t.indices, t.draws, &self.case_table];
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mc emit"),
            timestamp_writes: timer.and_then(|t| t.writes("mc_emit")),
        });
        self.emit.dispatch(&gpu.device, &mut pass, &buffers, runs, |chunks| [COLUMNS_PER_CHUNK.div_ceil(EMIT_THREADS), chunks, 1]);
    }
}
