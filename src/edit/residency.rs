//! Which chunks the density cache holds: the slots a dab needs, generated on the GPU and
//! patched with what the store keeps for them; edited density copied out with its generated
//! reference (asynchronously) when a chunk leaves or a save flushes it.

use super::readback::{Purpose, Readbacks};
use super::{CHUNK_BYTES, EditError, Editor, MAX_DAB_CHUNKS};
use crate::density::gpu::DensityTarget;
use crate::gpu::Gpu;
use crate::gpu::job::ChunkJob;
use strata_core::edit::cache::{CacheFull, Eviction};
use strata_core::world::chunk::{ChunkCoord, SAMPLES_PER_CHUNK};

/// Chunks to generate into cache slots in one operation, and the samples to patch in after.
#[derive(Debug, Default)]
pub(super) struct Generation {
    pub(super) jobs: Vec<ChunkJob>,
    pub(super) patches: Vec<[u32; 2]>,
}

impl Generation {
    pub(super) fn add(&mut self, coord: ChunkCoord, slot: u32, patch: &[(u32, u32)]) {
        self.jobs.push(ChunkJob::at(coord, slot));
        self.patches.extend(patch.iter().map(|&(i, bits)| [slot * SAMPLES_PER_CHUNK + i, bits]));
    }
}

impl Editor {
    /// The cache slots of at most `MAX_DAB_CHUNKS` chunks (one operation: none of them is
    /// recycled for another). Chunks not resident are generated, with their stored patch
    /// applied. Nothing is claimed unless all of them fit.
    pub(super) fn resident(&mut self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, coords: &[ChunkCoord]) -> Result<Vec<u32>, EditError> {
        let mut slots: Vec<Option<u32>> = coords.iter().map(|&c| self.slots.get(c)).collect();
        let mut missing = Vec::new();
        for (i, &c) in coords.iter().enumerate().filter(|(i, _)| slots[*i].is_none()) {
            let patch = self.store.get(c).map(|p| p.entries().map_err(|source| EditError::Store { coord: c, source })).transpose()?;
            missing.push((i, c, patch.unwrap_or_default()));
        }
        if !self.slots.can_claim(missing.len()) {
            return Err(CacheFull.into());
        }
        let mut generation = Generation::default();
        for (i, c, patch) in missing {
            let s = self.slots.claim(c)?;
            generation.add(c, s, &patch);
            slots[i] = Some(s);
        }
        self.record_generation(gpu, encoder, generation);
        Ok(slots.into_iter().flatten().collect())
    }
    /// Records the density pass into cache slots, then the patch pass. One per submit: the
    /// jobs buffer is written once.
    pub(super) fn record_generation(&self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, g: Generation) {
        if g.jobs.is_empty() {
            return;
        }
        gpu.queue.write_buffer(&self.jobs, 0, bytemuck::cast_slice(&g.jobs));
        let runs = self.runs.split(&gpu.queue, &vec![false; g.jobs.len()]);
        let passes = self.passes(gpu);
        passes.density.record(gpu, encoder, &self.jobs, DensityTarget { samples: &self.cache, masks: None }, &runs, None);
        passes.patch.record(gpu, encoder, &g.patches, &self.cache);
    }
    /// The cache slots of chunks about to be meshed from them (generated where not resident).
    pub fn slots_for(&mut self, gpu: &Gpu, coords: &[ChunkCoord]) -> Result<Vec<u32>, EditError> {
        self.slots.next_tick();
        let mut slots = Vec::with_capacity(coords.len());
        for part in coords.chunks(MAX_DAB_CHUNKS) {
            let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("edit restore") });
            slots.extend(self.resident(gpu, &mut encoder, part)?);
            gpu.queue.submit([encoder.finish()]);
        }
        Ok(slots)
    }
    /// Records copies of at most `MAX_DAB_CHUNKS` cache slots into a new staging buffer, then,
    /// with `reference`, the same chunks' generated density (what patches are taken against).
    pub(super) fn copy_out(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        chunks: &[(ChunkCoord, u32)],
        reference: bool,
    ) -> wgpu::Buffer {
        let n = chunks.len() as u64;
        let staging = Readbacks::staging(gpu, if reference { 2 * n } else { n });
        for (i, (_, slot)) in (0..).zip(chunks) {
            encoder.copy_buffer_to_buffer(&self.cache, u64::from(*slot) * CHUNK_BYTES, &staging, i * CHUNK_BYTES, CHUNK_BYTES);
        }
        if reference {
            let coords: Vec<ChunkCoord> = chunks.iter().map(|&(c, _)| c).collect();
            self.copy_reference(gpu, encoder, &coords, &staging, n * CHUNK_BYTES);
        }
        staging
    }
    /// Records the generated density of at most `MAX_DAB_CHUNKS` chunks, copied into `staging`
    /// at `offset`.
    pub(super) fn copy_reference(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        coords: &[ChunkCoord],
        staging: &wgpu::Buffer,
        offset: u64,
    ) {
        let jobs: Vec<ChunkJob> = coords.iter().zip(0..).map(|(&c, i)| ChunkJob::at(c, i)).collect();
        gpu.queue.write_buffer(&self.reference_jobs, 0, bytemuck::cast_slice(&jobs));
        self.passes(gpu).density.record(
            gpu,
            encoder,
            &self.reference_jobs,
            DensityTarget { samples: &self.reference, masks: None },
            &self.reference_runs.split(&gpu.queue, &vec![false; jobs.len()]),
            None,
        );
        encoder.copy_buffer_to_buffer(&self.reference, 0, staging, offset, jobs.len() as u64 * CHUNK_BYTES);
    }
    /// Turns read-back priors into patches, at most `MAX_DAB_CHUNKS` of one stroke per submit:
    /// those of finished strokes when `quiet`, and of the stroke being drawn once a batch is full.
    pub(super) fn request_references(&mut self, gpu: &Gpu, quiet: bool) {
        let full = self.stroke.iter_mut().filter(|s| s.priors.len() >= MAX_DAB_CHUNKS);
        let strokes = full.chain(self.closing.iter_mut().filter(|_| quiet));
        let mut requests = Vec::new();
        for s in strokes {
            while !s.priors.is_empty() {
                let part: Vec<(ChunkCoord, Vec<f32>)> = s.priors.drain(..s.priors.len().min(MAX_DAB_CHUNKS)).collect();
                s.waiting += 1;
                requests.push((s.id, part));
            }
        }
        for (id, part) in requests {
            let (coords, priors): (Vec<ChunkCoord>, Vec<Vec<f32>>) = part.into_iter().unzip();
            let staging = Readbacks::staging(gpu, coords.len() as u64);
            let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("undo reference") });
            self.copy_reference(gpu, &mut encoder, &coords, &staging, 0);
            gpu.queue.submit([encoder.finish()]);
            self.readbacks.start(coords, staging, Purpose::Reference(id, priors));
        }
    }
    /// Chunks that left the world: clean ones leave the cache now, edited ones once their
    /// density has been read back into the store.
    pub fn release(&mut self, gpu: &Gpu, coords: &[ChunkCoord]) {
        let saves: Vec<(ChunkCoord, u32, u64)> = coords
            .iter()
            .filter_map(|&c| match self.slots.evict(c) {
                Some(Eviction::Save { slot, id }) => Some((c, slot, id)),
                _ => None,
            })
            .collect();
        self.read_out(gpu, saves, Purpose::Save);
    }
    /// Reads `(chunk, slot, tag)` back with the generated reference, `MAX_DAB_CHUNKS` per
    /// readback, for the store.
    pub(super) fn read_out(&mut self, gpu: &Gpu, items: Vec<(ChunkCoord, u32, u64)>, purpose: fn(Vec<(u32, u64)>) -> Purpose) {
        for part in items.chunks(MAX_DAB_CHUNKS) {
            let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("edit save") });
            let chunks: Vec<(ChunkCoord, u32)> = part.iter().map(|&(c, s, _)| (c, s)).collect();
            let staging = self.copy_out(gpu, &mut encoder, &chunks, true);
            gpu.queue.submit([encoder.finish()]);
            let tags = part.iter().map(|&(_, s, tag)| (s, tag)).collect();
            self.readbacks.start(part.iter().map(|&(c, _, _)| c).collect(), staging, purpose(tags));
        }
    }
    /// A chunk's current density, waiting for the GPU (native: tests and tools).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn density(&mut self, gpu: &Gpu, coord: ChunkCoord) -> Result<Vec<f32>, EditError> {
        let slot = self.slots_for(gpu, &[coord])?[0];
        Ok(crate::gpu::readback::read_pod(gpu, &self.cache, u64::from(slot) * u64::from(SAMPLES_PER_CHUNK), u64::from(SAMPLES_PER_CHUNK))?)
    }
}
