//! The Marching Cubes passes on the GPU: `mc_count` (per chunk: column masks, counts, their scan
//! and the chunk's totals) and `mc_emit` (per column: vertices, indices and the indirect draw
//! arguments, written straight into the [`MeshPool`](super::pool::MeshPool)).

use crate::gpu::runs::{ChunkRuns, SeamPipelines};
use crate::gpu::shaders::{Prelude, Shader, shader_file};
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, job};
use strata_core::mesh::tables::packed_triangle_table;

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

/// The passes' workgroup sizes and the Marching Cubes case table.
fn constants(p: &mut Prelude) {
    p.u32("COUNT_THREADS", COUNT_THREADS);
    p.u32("EMIT_THREADS", EMIT_THREADS);
    // Per Marching Cubes case two words of nibbles: its triangles' edges, then the triangle count
    // in the last nibble. A private array with a constant initializer, not a storage buffer or a
    // `const`: lavapipe reads a storage buffer lane by lane behind two branches each, and naga
    // copies a dynamically indexed `const` into every invocation; this one Mesa keeps as
    // constant data, read by a plain gather.
    let words: Vec<String> = packed_triangle_table().iter().flatten().map(|w| format!("{w}u")).collect();
    p.wgsl(&format!("var<private> CASE_TABLE: array<u32, {}> = array<u32, {}>({});", words.len(), words.len(), words.join(", ")));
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
}

impl MeshPasses {
    pub fn new(gpu: &Gpu) -> Self {
        Self {
            // The scan in subgroup operations where the device has them.
            count: SeamPipelines::new(&gpu.device, if gpu.has_subgroups() { &MC_COUNT_SUBGROUPS } else { &MC_COUNT }, "main"),
            emit: SeamPipelines::new(&gpu.device, &MC_EMIT, "main"),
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
