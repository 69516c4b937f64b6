//! A batch's chunks split in two runs, those without seams and those with, each dispatched
//! through its own variant of a pass's pipeline (`SEAMS` in `shaders/chunk_job.wgsl`).
//!
//! Most chunks have no seams. Their variant is compiled with `SEAMS` false, so the driver folds
//! every seam fold of a sample read away: a software GPU runs each branch's both sides, and there
//! the folds were about a quarter of `mc_emit`. A run is a list of job indices (`run_jobs` in
//! chunk_job.wgsl, workgroup row i builds chunk `run_jobs[i]`), so the jobs and their buffers keep
//! the batch's order.

use std::sync::OnceLock;

use super::shaders::Shader;
use super::{bind_buffers, compute_pipeline_in, storage_buffer};

/// A pass's pipeline in its variants: for chunks without seams, and (unless the pass never
/// builds any) with. The variant with seams is made at the first run that needs it: a software
/// GPU compiles each pipeline as it is made, in the page's command order, and a fresh view's
/// first batches (its coarsest level, which borders nothing coarser) have no seams, so their
/// terrain does not wait for that compile.
pub struct SeamPipelines {
    name: &'static str,
    entry: &'static str,
    module: wgpu::ShaderModule,
    without: wgpu::ComputePipeline,
    with: Option<OnceLock<wgpu::ComputePipeline>>,
}

impl SeamPipelines {
    /// Both variants.
    pub fn new(device: &wgpu::Device, shader: &Shader, entry: &'static str) -> Self {
        Self::build(device, shader, entry, true)
    }

    /// The variant without seams only, for passes whose chunks never have any (the editor's
    /// level-0 chunks): its runs come from [`RunLists::split`] with no seams.
    pub fn without_seams(device: &wgpu::Device, shader: &Shader, entry: &'static str) -> Self {
        Self::build(device, shader, entry, false)
    }

    fn build(device: &wgpu::Device, shader: &Shader, entry: &'static str, with_seams: bool) -> Self {
        let module = shader.module(device);
        let without = compute_pipeline_in(device, &module, shader.name, entry, &[("SEAMS", 0.0)]);
        Self { name: shader.name, entry, module, without, with: with_seams.then(OnceLock::new) }
    }

    /// The variant for chunks with seams, made now if it was not yet.
    fn with_seams(&self, device: &wgpu::Device) -> &wgpu::ComputePipeline {
        let with = self.with.as_ref().expect("chunks with seams are only given to passes built with that variant");
        with.get_or_init(|| compute_pipeline_in(device, &self.module, &format!("{} (seams)", self.name), self.entry, &[("SEAMS", 1.0)]))
    }

    /// Dispatches each run of `runs` in `pass` through its variant: bind group 0 holds
    /// `buffers` (bindings 0, 1, ...), group 1 the run's list, and the grid is `grid(chunks)`.
    pub fn dispatch(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::ComputePass,
        buffers: &[&wgpu::Buffer],
        runs: &ChunkRuns,
        grid: impl Fn(u32) -> [u32; 3],
    ) {
        for run in runs.each() {
            let pipeline = if run.seams { self.with_seams(device) } else { &self.without };
            let list = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("chunk run"),
                layout: &pipeline.get_bind_group_layout(1),
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::Buffer(run.list) }],
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind_buffers(device, self.name, &pipeline.get_bind_group_layout(0), buffers), &[]);
            pass.set_bind_group(1, &list, &[]);
            let [x, y, z] = grid(run.chunks);
            pass.dispatch_workgroups(x, y, z);
        }
    }
}

/// One run: whether its chunks have seams, how many there are, and its list of job indices.
struct ChunkRun<'a> {
    seams: bool,
    chunks: u32,
    list: wgpu::BufferBinding<'a>,
}

/// The lists of a batch's two runs, written per batch: both live in one buffer, the second at
/// an offset a storage binding may start at.
pub struct RunLists {
    buffer: wgpu::Buffer,
    stride: u64,
}

impl RunLists {
    /// Room for batches of up to `capacity` chunks.
    pub fn new(device: &wgpu::Device, capacity: usize) -> Self {
        let alignment = u64::from(device.limits().min_storage_buffer_offset_alignment);
        let stride = (capacity.max(1) as u64 * 4).next_multiple_of(alignment);
        Self { buffer: storage_buffer(device, "chunk runs", 2 * stride, wgpu::BufferUsages::COPY_DST), stride }
    }

    /// Writes the runs of a batch (at most the capacity) whose chunk i has seams where
    /// `seams[i]`, for the passes recorded before the next split.
    pub fn split(&self, queue: &wgpu::Queue, seams: &[bool]) -> ChunkRuns {
        assert!(seams.len() as u64 * 4 <= self.stride, "a batch is at most as large as the lists' capacity");
        let mut counts = [0; 2];
        for (run, with) in [false, true].into_iter().enumerate() {
            let list: Vec<u32> = (0..).zip(seams).filter(|&(_, &s)| s == with).map(|(i, _)| i).collect();
            if !list.is_empty() {
                queue.write_buffer(&self.buffer, run as u64 * self.stride, bytemuck::cast_slice(&list));
            }
            counts[run] = list.len() as u32;
        }
        ChunkRuns { buffer: self.buffer.clone(), stride: self.stride, counts }
    }

    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }
}

/// A batch split in runs by [`RunLists::split`], valid until the next split: kept by a batch
/// in flight for its emit pass.
#[derive(Clone, Debug)]
pub struct ChunkRuns {
    buffer: wgpu::Buffer,
    stride: u64,
    counts: [u32; 2],
}

impl ChunkRuns {
    /// The runs that hold chunks, those without seams first.
    fn each(&self) -> impl Iterator<Item = ChunkRun<'_>> {
        (0..2).filter(|&run| self.counts[run] > 0).map(|run| ChunkRun {
            seams: run == 1,
            chunks: self.counts[run],
            list: wgpu::BufferBinding {
                buffer: &self.buffer,
                offset: run as u64 * self.stride,
                size: wgpu::BufferSize::new(u64::from(self.counts[run]) * 4),
            },
        })
    }
}
