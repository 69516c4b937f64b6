//! The density pass (`shaders/density.wgsl`): fills a batch of chunks' samples on the GPU; and
//! the patch pass (`shaders/density_patch.wgsl`) that writes edited samples over them.

use super::params::DensityParams;
use crate::gpu::runs::{ChunkRuns, SeamPipelines};
use crate::gpu::shaders::{Prelude, Shader, shader_file};
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, bind_buffers, compute_pipeline, job};
use strata_core::edit::brush::BRUSH_WORKGROUP;
use strata_core::world::chunk::CHUNK_SAMPLES;
use wgpu::util::DeviceExt;

/// Columns of samples per workgroup, one invocation each (`@workgroup_size` in density.wgsl).
pub const DENSITY_WORKGROUP: u32 = 32;

pub const DENSITY: Shader = Shader {
    name: "density",
    files: &[shader_file!("noise.wgsl"), shader_file!("chunk_job.wgsl"), shader_file!("material.wgsl"), shader_file!("density.wgsl")],
    constants: &[job::constants, constants],
};
pub const DENSITY_PATCH: Shader = Shader { name: "density_patch", files: &[shader_file!("density_patch.wgsl")], constants: &[] };

fn constants(p: &mut Prelude) {
    p.u32("DENSITY_WORKGROUP", DENSITY_WORKGROUP);
}

/// Where a density pass writes: `SAMPLES_PER_CHUNK` samples per density slot, and for a pass
/// with solid masks `COLUMNS_PER_CHUNK` masks per slot.
#[derive(Clone, Copy)]
pub struct DensityTarget<'a> {
    pub samples: &'a wgpu::Buffer,
    pub masks: Option<&'a wgpu::Buffer>,
}

pub struct DensityPass {
    pipelines: SeamPipelines,
    params: wgpu::Buffer,
    with_masks: bool,
}

impl DensityPass {
    /// A pass that writes samples only, of chunks without seams (the editor's level-0 chunks).
    pub fn new(gpu: &Gpu) -> Self {
        Self::build(gpu, false)
    }

    /// A pass that also writes each Marching Cubes column's solid mask (`main_with_masks` in
    /// density.wgsl), which `mc_count` reads instead of the samples: see [`record`](Self::record).
    pub fn with_solid_masks(gpu: &Gpu) -> Self {
        Self::build(gpu, true)
    }

    fn build(gpu: &Gpu, with_masks: bool) -> Self {
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("density params"),
            size: std::mem::size_of::<DensityParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let entry = if with_masks { "main_with_masks" } else { "main" };
        let pipelines = if with_masks {
            SeamPipelines::new(&gpu.device, &DENSITY, entry)
        } else {
            SeamPipelines::without_seams(&gpu.device, &DENSITY, entry)
        };
        Self { pipelines, params, with_masks }
    }

    pub fn set_params(&self, gpu: &Gpu, params: &DensityParams) {
        gpu.queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
    }

    /// Records the pass for the jobs of `runs`, writing their samples and, for a pass
    /// [`with_solid_masks`](Self::with_solid_masks), their columns' solid masks.
    pub fn record(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        jobs: &wgpu::Buffer,
        target: DensityTarget,
        runs: &ChunkRuns,
        timer: Option<&PassTimer>,
    ) {
        assert_eq!(target.masks.is_some(), self.with_masks, "a pass with solid masks writes them, one without has none to write");
        let buffers: Vec<&wgpu::Buffer> = [&self.params, jobs, target.samples].into_iter().chain(target.masks).collect();
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("density"),
            timestamp_writes: timer.and_then(|t| t.writes("density")),
        });
        let columns = (CHUNK_SAMPLES * CHUNK_SAMPLES).div_ceil(DENSITY_WORKGROUP);
        self.pipelines.dispatch(&gpu.device, &mut pass, &buffers, runs, |chunks| [columns, chunks, 1]);
    }
}

/// Writes samples over generated density: entries of (index into the buffer, f32 bits).
pub struct PatchPass {
    pipeline: wgpu::ComputePipeline,
}

impl PatchPass {
    pub fn new(gpu: &Gpu) -> Self {
        Self { pipeline: compute_pipeline(&gpu.device, &DENSITY_PATCH) }
    }

    /// Records the pass (nothing for no entries).
    pub fn record(&self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, entries: &[[u32; 2]], density: &wgpu::Buffer) {
        if entries.is_empty() {
            return;
        }
        let list = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("density patch"),
            contents: bytemuck::cast_slice(entries),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let bind = bind_buffers(&gpu.device, "density patch", &self.pipeline.get_bind_group_layout(0), &[&list, density]);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("density patch"), timestamp_writes: None });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((entries.len() as u32).div_ceil(BRUSH_WORKGROUP), 1, 1);
    }
}
