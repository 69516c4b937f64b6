//! Building chunk meshes in batches: density (generated on the GPU, or uploaded), then the
//! Marching Cubes counts, then — once the small totals buffer has come back — exact placement in
//! the mesh pool and the emit pass. Nothing blocks: [`ChunkBuilder::poll`] finishes a batch when
//! its totals are mapped, so the window and the browser keep drawing meanwhile.

pub use super::chunk::ChunkBuild;
use super::chunk::{ChunkKey, SAMPLES_PER_CHUNK};
use crate::density::gpu::{DensityPass, DensityTarget, PatchPass};
use crate::gpu::job::{ChunkJob, JOB_MASKED, JOB_PLACED};
use crate::gpu::runs::{ChunkRuns, RunLists};
use crate::gpu::timer::PassTimer;
use crate::gpu::{Gpu, GpuError, PendingMap, storage_buffer};
use crate::mesh::gpu::{COLUMN_BYTES, COLUMNS_PER_CHUNK, MeshPasses, MeshScratch, MeshTarget};
use crate::mesh::pool::{MeshAllocation, MeshPool, PoolError};
use strata_core::density::params::DensityParams;

/// The passes of a batch, in order, as the pass timer names them.
pub const PASS_NAMES: [&str; 3] = ["density", "mc_count", "mc_emit"];

/// A built chunk: which, its seams, and where its mesh lives (`None`: no triangles, no memory).
#[derive(Clone, Debug, PartialEq)]
pub struct ChunkMesh {
    pub key: ChunkKey,
    pub seams: u32,
    pub mesh: Option<MeshAllocation>,
}

impl ChunkMesh {
    pub fn triangles(&self) -> u32 {
        self.mesh.as_ref().map_or(0, |m| m.indices.len() as u32 / 3)
    }
}

/// What a finished batch produced.
#[derive(Debug, Default)]
pub struct Batch {
    /// The chunks placed in the pool, and those with no triangles.
    pub built: Vec<ChunkMesh>,
    /// Chunks with triangles that did not fit in the pool.
    pub unplaced: Vec<ChunkKey>,
    /// Why they did not fit.
    pub full: Option<PoolError>,
}

/// Where a batch's density comes from.
#[derive(Clone, Copy)]
pub enum DensitySource<'a> {
    Generate(&'a DensityParams),
    /// Generated, then these samples written over it: (index into the batch's samples, f32
    /// bits), the edits under coarse chunks.
    Patched {
        params: &'a DensityParams,
        patches: &'a [[u32; 2]],
    },
    /// `SAMPLES_PER_CHUNK` samples per chunk, in batch order (tests).
    Samples(&'a [f32]),
    /// Each chunk's samples copied from a slot of a density buffer (edited chunks).
    Slots {
        buffer: &'a wgpu::Buffer,
        slots: &'a [u32],
    },
}

#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Pool(#[from] PoolError),
    #[error("a batch holds at most {max} chunks, {asked} were given")]
    TooMany { asked: usize, max: usize },
    #[error("{given} density slots were given for {chunks} chunks")]
    WrongSlotCount { given: usize, chunks: usize },
    #[error("{given} density samples were given for {chunks} chunks, which need {needed}")]
    WrongSampleCount { given: usize, chunks: usize, needed: usize },
}

/// Bytes of the totals staging buffer mapped for a batch (never zero: an empty map is invalid).
fn mapped_bytes(chunks: usize) -> u64 {
    chunks.max(1) as u64 * 8
}

/// A batch whose counts are on their way back.
struct InFlight {
    chunks: Vec<ChunkBuild>,
    /// Its runs, which the emit pass takes too.
    runs: ChunkRuns,
    mapped: PendingMap,
}

pub struct ChunkBuilder {
    density_pass: DensityPass,
    patch_pass: PatchPass,
    passes: MeshPasses,
    capacity: usize,
    jobs: wgpu::Buffer,
    runs: RunLists,
    density: wgpu::Buffer,
    solid_masks: wgpu::Buffer,
    columns: wgpu::Buffer,
    totals: wgpu::Buffer,
    totals_staging: wgpu::Buffer,
    in_flight: Option<InFlight>,
    timer: Option<PassTimer>,
}

impl ChunkBuilder {
    /// A builder for batches of up to `capacity` chunks.
    pub fn new(gpu: &Gpu, capacity: usize) -> Self {
        use wgpu::BufferUsages as U;
        let d = &gpu.device;
        let n = capacity as u64;
        Self {
            density_pass: DensityPass::with_solid_masks(gpu),
            patch_pass: PatchPass::new(gpu),
            passes: MeshPasses::new(gpu),
            capacity,
            jobs: storage_buffer(d, "chunk jobs", n * std::mem::size_of::<ChunkJob>() as u64, U::COPY_DST),
            runs: RunLists::new(d, capacity),
            density: storage_buffer(d, "batch density", n * u64::from(SAMPLES_PER_CHUNK) * 4, U::COPY_DST | U::COPY_SRC),
            solid_masks: storage_buffer(d, "solid masks", n * u64::from(COLUMNS_PER_CHUNK) * 8, U::empty()),
            columns: storage_buffer(d, "mc columns", n * u64::from(COLUMNS_PER_CHUNK) * COLUMN_BYTES, U::empty()),
            totals: storage_buffer(d, "mc totals", n * 8, U::COPY_SRC),
            totals_staging: d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("mc totals staging"),
                size: n * 8,
                usage: U::COPY_DST | U::MAP_READ,
                mapped_at_creation: false,
            }),
            in_flight: None,
            timer: None,
        }
    }

    /// Times each pass of every batch from now on, where the adapter has timestamp queries.
    pub fn enable_pass_timing(&mut self, gpu: &Gpu) -> bool {
        self.timer = PassTimer::new(gpu, &PASS_NAMES);
        self.timer.is_some()
    }

    /// The last batch's pass times in milliseconds (after [`enable_pass_timing`](Self::enable_pass_timing)).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn pass_times(&self, gpu: &Gpu) -> Option<Result<Vec<(&'static str, f64)>, GpuError>> {
        self.timer.as_ref().map(|t| t.read_ms(gpu))
    }

    /// GPU memory held by the batch buffers.
    pub fn scratch_bytes(&self) -> u64 {
        self.scratch_buffers().iter().map(|b| b.size()).sum()
    }

    /// Frees the scratch buffers on the GPU now (see [`crate::mesh::pool::MeshPool::destroy`]).
    pub fn destroy(&self) {
        self.scratch_buffers().iter().for_each(|b| b.destroy());
    }

    fn scratch_buffers(&self) -> [&wgpu::Buffer; 7] {
        [&self.jobs, self.runs.buffer(), &self.density, &self.solid_masks, &self.columns, &self.totals, &self.totals_staging]
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn is_busy(&self) -> bool {
        self.in_flight.is_some()
    }

    /// The batch's density samples buffer (chunk-major, `SAMPLES_PER_CHUNK` each).
    pub fn density_buffer(&self) -> &wgpu::Buffer {
        &self.density
    }

    /// Starts a batch: density and counts are submitted, the totals start mapping.
    pub fn submit(&mut self, gpu: &Gpu, coords: &[ChunkBuild], source: DensitySource) -> Result<(), BuildError> {
        assert!(self.in_flight.is_none(), "one batch at a time: poll the last one to completion first");
        if coords.len() > self.capacity {
            return Err(BuildError::TooMany { asked: coords.len(), max: self.capacity });
        }
        let n = coords.len() as u32;
        // Generated samples come with their solid masks, unless a seam folds them.
        let masked = matches!(source, DensitySource::Generate(_));
        let jobs: Vec<ChunkJob> = coords
            .iter()
            .zip(0..)
            .map(|(&c, i)| {
                let job = ChunkJob::at(c, i);
                if masked && c.seams == 0 { ChunkJob { flags: job.flags | JOB_MASKED, ..job } } else { job }
            })
            .collect();
        gpu.queue.write_buffer(&self.jobs, 0, bytemuck::cast_slice(&jobs));
        // Chunks with seams and those without go through their own pipeline variants.
        let runs = self.runs.split(&gpu.queue, &coords.iter().map(|c| c.seams != 0).collect::<Vec<_>>());
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("chunk batch: count") });
        match source {
            DensitySource::Generate(params) => {
                self.density_pass.set_params(gpu, params);
                self.density_pass.record(gpu, &mut encoder, &self.jobs, self.density_target(), &runs, self.timer.as_ref());
            }
            DensitySource::Patched { params, patches } => {
                self.density_pass.set_params(gpu, params);
                self.density_pass.record(gpu, &mut encoder, &self.jobs, self.density_target(), &runs, self.timer.as_ref());
                self.patch_pass.record(gpu, &mut encoder, patches, &self.density);
            }
            DensitySource::Samples(samples) => {
                let needed = coords.len() * SAMPLES_PER_CHUNK as usize;
                if samples.len() != needed {
                    return Err(BuildError::WrongSampleCount { given: samples.len(), chunks: coords.len(), needed });
                }
                gpu.queue.write_buffer(&self.density, 0, bytemuck::cast_slice(samples));
            }
            DensitySource::Slots { buffer, slots } => {
                if slots.len() != coords.len() {
                    return Err(BuildError::WrongSlotCount { given: slots.len(), chunks: coords.len() });
                }
                let bytes = u64::from(SAMPLES_PER_CHUNK) * 4;
                for (i, &slot) in (0..).zip(slots) {
                    encoder.copy_buffer_to_buffer(buffer, u64::from(slot) * bytes, &self.density, i * bytes, bytes);
                }
            }
        }
        self.passes.record_count(gpu, &mut encoder, &self.scratch(), &runs, self.timer.as_ref());
        encoder.copy_buffer_to_buffer(&self.totals, 0, &self.totals_staging, 0, u64::from(n) * 8);
        gpu.queue.submit([encoder.finish()]);
        let mapped = PendingMap::read(&self.totals_staging, mapped_bytes(coords.len()));
        self.in_flight = Some(InFlight { chunks: coords.to_vec(), runs, mapped });
        Ok(())
    }

    fn density_target(&self) -> DensityTarget<'_> {
        DensityTarget { samples: &self.density, masks: Some(&self.solid_masks) }
    }

    fn scratch(&self) -> MeshScratch<'_> {
        MeshScratch {
            density: &self.density,
            solid_masks: &self.solid_masks,
            columns: &self.columns,
            totals: &self.totals,
            jobs: &self.jobs,
        }
    }

    /// Finishes the batch in flight if its counts have arrived: places every chunk's mesh in the
    /// pool and submits the emit pass. Returns `None` while still waiting.
    pub fn poll(&mut self, gpu: &Gpu, pool: &mut MeshPool) -> Option<Result<Batch, BuildError>> {
        let ready = self.in_flight.as_ref()?.mapped.take()?;
        let batch = self.in_flight.take()?;
        Some(self.finish(gpu, pool, batch, ready))
    }

    /// Forgets the batch in flight (after the device failed while waiting for it).
    pub fn abandon(&mut self) {
        if self.in_flight.take().is_some() {
            self.totals_staging.unmap();
        }
    }

    fn finish(
        &mut self,
        gpu: &Gpu,
        pool: &mut MeshPool,
        InFlight { chunks: coords, runs, .. }: InFlight,
        mapped: Result<(), GpuError>,
    ) -> Result<Batch, BuildError> {
        mapped?;
        let totals = self
            .totals_staging
            .get_mapped_range(..mapped_bytes(coords.len()))
            .map(|view| bytemuck::pod_collect_to_vec::<u8, [u32; 2]>(&view[..coords.len() * 8]));
        // Unmapped on every path, or the next batch could not copy its totals here.
        self.totals_staging.unmap();
        let totals = totals.map_err(|e| GpuError::Readback(e.to_string()))?;
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("chunk batch: emit") });
        let mut jobs = Vec::with_capacity(coords.len());
        let mut batch = Batch::default();
        for ((coord, [vertices, indices]), i) in coords.into_iter().zip(totals).zip(0..) {
            let mut job = ChunkJob::at(coord, i);
            let mesh = if indices == 0 {
                None
            } else if batch.full.is_some() {
                batch.unplaced.push(coord.key);
                None
            } else {
                match pool.allocate(&gpu.device, &mut encoder, vertices, indices) {
                    Ok(a) => {
                        job = ChunkJob {
                            vertex_base: a.vertices.start,
                            index_base: a.indices.start,
                            draw_slot: a.draw_slot,
                            flags: job.flags | JOB_PLACED,
                            ..job
                        };
                        Some(a)
                    }
                    Err(e) => {
                        // The chunks that fit are still emitted; the rest come back unplaced.
                        batch.full = Some(e);
                        batch.unplaced.push(coord.key);
                        None
                    }
                }
            };
            jobs.push(job);
            if job.flags & JOB_PLACED != 0 || indices == 0 {
                batch.built.push(ChunkMesh { key: coord.key, seams: coord.seams, mesh });
            }
        }
        gpu.queue.write_buffer(&self.jobs, 0, bytemuck::cast_slice(&jobs));
        let target = MeshTarget { vertices: pool.vertex_buffer(), indices: pool.index_buffer(), draws: pool.draw_buffer() };
        self.passes.record_emit(gpu, &mut encoder, &self.scratch(), &target, &runs, self.timer.as_ref());
        if let Some(timer) = &self.timer {
            timer.resolve(&mut encoder);
        }
        gpu.queue.submit([encoder.finish()]);
        Ok(batch)
    }

    /// Builds a batch and waits for it (native: tests, renders, exports, benchmarks).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn build_blocking(
        &mut self,
        gpu: &Gpu,
        pool: &mut MeshPool,
        coords: &[impl Copy + Into<ChunkBuild>],
        source: DensitySource,
    ) -> Result<Vec<ChunkMesh>, BuildError> {
        let coords: Vec<ChunkBuild> = coords.iter().map(|&c| c.into()).collect();
        let per_chunk = SAMPLES_PER_CHUNK as usize;
        if let DensitySource::Samples(s) = source
            && s.len() != coords.len() * per_chunk
        {
            return Err(BuildError::WrongSampleCount { given: s.len(), chunks: coords.len(), needed: coords.len() * per_chunk });
        }
        if let DensitySource::Slots { slots, .. } = source
            && slots.len() != coords.len()
        {
            return Err(BuildError::WrongSlotCount { given: slots.len(), chunks: coords.len() });
        }
        let mut built = Vec::with_capacity(coords.len());
        let result = self.build_each(gpu, pool, &coords, source, &mut built);
        if result.is_err() {
            self.abandon();
            built.into_iter().filter_map(|b: ChunkMesh| b.mesh).for_each(|a| pool.release(a));
            return result.map(|()| Vec::new());
        }
        Ok(built)
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn build_each(
        &mut self,
        gpu: &Gpu,
        pool: &mut MeshPool,
        coords: &[ChunkBuild],
        source: DensitySource,
        built: &mut Vec<ChunkMesh>,
    ) -> Result<(), BuildError> {
        let per_chunk = SAMPLES_PER_CHUNK as usize;
        for (i, batch) in coords.chunks(self.capacity.max(1)).enumerate() {
            let first = i * self.capacity;
            // This batch's patches, their indices made the batch's own.
            let range = (first * per_chunk) as u32..((first + batch.len()) * per_chunk) as u32;
            let own: Vec<[u32; 2]> = match source {
                DensitySource::Patched { patches, .. } => {
                    patches.iter().filter(|p| range.contains(&p[0])).map(|&[i, bits]| [i - range.start, bits]).collect()
                }
                _ => Vec::new(),
            };
            let source = match source {
                DensitySource::Generate(p) => DensitySource::Generate(p),
                DensitySource::Patched { params, .. } => DensitySource::Patched { params, patches: &own },
                DensitySource::Samples(s) => DensitySource::Samples(&s[first * per_chunk..(first + batch.len()) * per_chunk]),
                DensitySource::Slots { buffer, slots } => DensitySource::Slots { buffer, slots: &slots[first..first + batch.len()] },
            };
            self.submit(gpu, batch, source)?;
            let done = loop {
                gpu.wait()?;
                if let Some(result) = self.poll(gpu, pool) {
                    break result?;
                }
            };
            built.extend(done.built);
            if let Some(full) = done.full {
                return Err(full.into());
            }
        }
        Ok(gpu.finish()?)
    }
}
