//! Sculpting: a brush that edits density straight in GPU storage, an edit store that keeps every
//! edited chunk's density when it leaves the GPU, and per-stroke undo/redo.
//!
//! The [`Editor`] owns the density cache: one storage buffer of [`CACHE_SLOTS`] chunk slots
//! holding the density of every chunk a brush has touched near the camera. A dab generates the
//! chunks it touches into slots (patching in what the store holds for them), runs `brush.wgsl`
//! and `brush_store.wgsl`, and hands back the chunks to re-mesh; the world rebuilds them from
//! their slots. What leaves the GPU — prior density for undo, edited density on its way to the
//! store — is read back together with the chunk's generated density and kept as the exact
//! difference ([`ChunkPatch`]). Every readback is asynchronous and picked up by
//! [`Editor::poll`], so no frame waits for one.
//!
//! Density is one f32 channel; a material channel would be a second cache buffer with the same
//! slots, written by the same passes.

mod dab;
mod readback;
mod residency;
pub mod script;
mod stroke;
pub use strata_core::edit::{brush, cache, history, store};

use crate::density::gpu::{DensityPass, PatchPass};
use crate::gpu::job::ChunkJob;
use crate::gpu::runs::RunLists;
use crate::gpu::shaders::{Shader, shader_file};
use crate::gpu::{Gpu, GpuError, compute_pipeline, storage_buffer};
use brush::{Dab, DabUniform, RADIUS_RANGE};
use cache::{CACHE_SLOTS, CacheFull, SlotMap};
use glam::IVec3;
use history::{History, StrokeRecord};
pub use readback::{FlushFailed, FlushTicket};
use readback::{Purpose, Readback, Readbacks};
use std::collections::{HashMap, VecDeque};
use std::sync::OnceLock;
use store::{ChunkPatch, EditStore, StoreError};
use strata_core::density::params::DensityParams;
use strata_core::world::chunk::{CHUNK_SAMPLES, ChunkCoord, ChunkKey, SAMPLES_PER_CHUNK, sample_index, sample_point};
use stroke::{OpenStroke, Request};

/// The most chunks one dab touches: a box of at most 66 samples spans at most 4 chunks a side.
/// Every GPU operation of the editor handles at most this many chunks.
pub const MAX_DAB_CHUNKS: usize = 64;

/// The smallest density cache that works: the largest dab's chunks and a small re-mesh batch.
pub const MIN_CACHE_SLOTS: u32 = MAX_DAB_CHUNKS as u32 + 48;
/// Below this many claimable slots, the least recently used edited chunks are saved to the store.
const LOW_WATER: usize = 2 * MAX_DAB_CHUNKS + 16;
/// Bytes of one chunk's samples.
pub(crate) const CHUNK_BYTES: u64 = SAMPLES_PER_CHUNK as u64 * 4;

pub const BRUSH: Shader = Shader {
    name: "brush",
    files: &[shader_file!("brush_common.wgsl"), shader_file!("material.wgsl"), shader_file!("brush.wgsl")],
    constants: &[],
};
pub const BRUSH_STORE: Shader =
    Shader { name: "brush_store", files: &[shader_file!("brush_common.wgsl"), shader_file!("brush_store.wgsl")], constants: &[] };

#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    CacheFull(#[from] CacheFull),
    #[error("the edits of chunk {coord:?} could not be restored: {source}")]
    Store { coord: ChunkCoord, source: StoreError },
    #[error("a brush stroke needs {0}")]
    BadDab(String),
    #[error(transparent)]
    Flush(#[from] FlushFailed),
    /// Not an error a person sees: the brush waits a frame for an undo or redo to go first.
    #[error("an undo or redo is still being applied; the brush waits for it")]
    Undoing,
}

/// What the editor holds, for the panel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EditStats {
    pub resident_chunks: usize,
    pub stored_chunks: usize,
    pub stored_bytes: usize,
    pub undo_steps: usize,
    pub redo_steps: usize,
    pub undo_bytes: usize,
    pub undo_limit: usize,
    pub cache_bytes: u64,
}

pub struct Editor {
    slots: SlotMap,
    cache: wgpu::Buffer,
    store: EditStore,
    history: History,
    /// The generation parameters the density pass samples.
    params: DensityParams,
    /// Made at first need or by [`prepare`](Self::prepare).
    passes: OnceLock<EditPasses>,
    jobs: wgpu::Buffer,
    runs: RunLists,
    /// Generated density of chunks being read back, to diff against.
    reference: wgpu::Buffer,
    reference_jobs: wgpu::Buffer,
    reference_runs: RunLists,
    dab: wgpu::Buffer,
    table: wgpu::Buffer,
    box_out: wgpu::Buffer,
    readbacks: Readbacks,
    stroke: Option<OpenStroke>,
    closing: VecDeque<OpenStroke>,
    requests: VecDeque<Request>,
    /// The prior density of an undo still being written back (a long stroke may need several
    /// operations, waiting for cache slots in between).
    undoing: VecDeque<(ChunkCoord, ChunkPatch)>,
    /// A redo being replayed, and its dabs still to go (it too may wait for cache slots).
    redoing: Option<(OpenStroke, VecDeque<Dab>)>,
    /// Chunks whose density changed, for the next [`poll`](Self::poll) to hand out; kept across
    /// an error so that nothing goes unmeshed.
    changed: Vec<ChunkCoord>,
    /// Chunks whose stored patch changed, for the world's coarser levels.
    stored: Vec<ChunkCoord>,
    strokes: u64,
    /// Chunks whose density was adopted from a shared world, with the last readback started
    /// before: readbacks of them up to that one carry what was replaced, and are ignored.
    adopted: HashMap<ChunkCoord, u64>,
}

/// The editor's compute passes. A software GPU compiles a pipeline as it is made, in the order
/// of the page's commands, so these are made after the first terrain is drawn ([`Editor::prepare`])
/// or at their first use, whichever comes first, and the first terrain does not wait for them.
struct EditPasses {
    density: DensityPass,
    patch: PatchPass,
    brush: wgpu::ComputePipeline,
    brush_store: wgpu::ComputePipeline,
}

impl EditPasses {
    fn new(gpu: &Gpu, params: &DensityParams) -> Self {
        let density = DensityPass::new(gpu);
        density.set_params(gpu, params);
        let d = &gpu.device;
        Self { density, patch: PatchPass::new(gpu), brush: compute_pipeline(d, &BRUSH), brush_store: compute_pipeline(d, &BRUSH_STORE) }
    }
}

impl Editor {
    pub fn new(gpu: &Gpu, params: &DensityParams) -> Self {
        Self::with_cache(gpu, params, CACHE_SLOTS)
    }

    /// An editor whose density cache holds `slots` chunks (at least [`MIN_CACHE_SLOTS`]).
    pub fn with_cache(gpu: &Gpu, params: &DensityParams, slots: u32) -> Self {
        use wgpu::BufferUsages as U;
        let slots = slots.max(MIN_CACHE_SLOTS);
        let d = &gpu.device;
        let max_box = (2.0 * RADIUS_RANGE.end()) as u64 + 2;
        let jobs_bytes = (MAX_DAB_CHUNKS * std::mem::size_of::<ChunkJob>()) as u64;
        Self {
            slots: SlotMap::new(slots),
            cache: storage_buffer(d, "density cache", u64::from(slots) * CHUNK_BYTES, U::COPY_SRC | U::COPY_DST),
            store: EditStore::default(),
            history: History::default(),
            params: *params,
            passes: OnceLock::new(),
            jobs: storage_buffer(d, "edit jobs", jobs_bytes, U::COPY_DST),
            runs: RunLists::new(d, MAX_DAB_CHUNKS),
            reference: storage_buffer(d, "generated reference", MAX_DAB_CHUNKS as u64 * CHUNK_BYTES, U::COPY_SRC),
            reference_jobs: storage_buffer(d, "reference jobs", jobs_bytes, U::COPY_DST),
            reference_runs: RunLists::new(d, MAX_DAB_CHUNKS),
            dab: d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("dab"),
                size: std::mem::size_of::<DabUniform>() as u64,
                usage: U::UNIFORM | U::COPY_DST,
                mapped_at_creation: false,
            }),
            table: storage_buffer(d, "dab chunk table", MAX_DAB_CHUNKS as u64 * 4, U::COPY_DST),
            box_out: storage_buffer(d, "dab box", max_box.pow(3) * 4, U::empty()),
            readbacks: Readbacks::default(),
            stroke: None,
            closing: VecDeque::new(),
            requests: VecDeque::new(),
            undoing: VecDeque::new(),
            redoing: None,
            changed: Vec::new(),
            stored: Vec::new(),
            strokes: 0,
            adopted: HashMap::new(),
        }
    }

    /// Makes the editor's pipelines now, if no edit has made them yet.
    pub fn prepare(&self, gpu: &Gpu) {
        self.passes(gpu);
    }

    fn passes(&self, gpu: &Gpu) -> &EditPasses {
        self.passes.get_or_init(|| EditPasses::new(gpu, &self.params))
    }

    /// Starts again on new generation parameters with these edits (a world opened, or a new
    /// one): the cache, undo and every readback on its way are dropped.
    pub fn reset(&mut self, gpu: &Gpu, params: &DensityParams, store: EditStore) {
        self.params = *params;
        if let Some(passes) = self.passes.get() {
            passes.density.set_params(gpu, params);
        }
        self.slots = SlotMap::new(self.slots.capacity());
        self.store = store;
        self.history = History::default();
        self.readbacks.clear();
        self.stroke = None;
        self.closing.clear();
        self.requests.clear();
        self.undoing.clear();
        self.redoing = None;
        self.changed.clear();
        self.stored.clear();
        self.adopted.clear();
    }

    /// Takes a shared world's authoritative patches: each chunk's density becomes its generated
    /// density with the patch, whatever this editor held. Resident copies are dropped unsaved,
    /// readbacks of them already on their way are ignored when they land, and the local undo
    /// history, which could not be replayed over them, is cleared (a shared world's undo is the
    /// server's). The chunks are re-meshed like any edit.
    pub fn adopt(&mut self, chunks: Vec<(ChunkCoord, ChunkPatch)>) {
        if chunks.is_empty() {
            return;
        }
        let seq = self.readbacks.started();
        for (coord, patch) in chunks {
            self.slots.forget(coord);
            self.adopted.insert(coord, seq);
            self.store.insert(coord, patch);
            self.stored.push(coord);
            self.changed.push(coord);
        }
        self.history = History::default();
    }

    /// Chunks whose stored patch changed since the last call (coarser levels show them).
    pub fn take_stored(&mut self) -> Vec<ChunkCoord> {
        std::mem::take(&mut self.stored)
    }

    /// Whether the store holds edits under any sample of a coarse chunk.
    pub fn stored_under(&self, key: ChunkKey) -> bool {
        self.store.iter().any(|(c, _)| key.over_level0(c))
    }

    /// The stored edits that fall on a coarse chunk's samples, as (its sample index, f32 bits):
    /// what it needs so that a crater dug nearby is still there from far away.
    pub fn coarse_patch(&self, key: ChunkKey) -> Result<Vec<(u32, u32)>, EditError> {
        let first = key.world_point(IVec3::splat(-1));
        let spacing = key.spacing();
        let mut out = Vec::new();
        for (coord, patch) in self.store.iter().filter(|&(c, _)| key.over_level0(c)) {
            let base = coord.sample_box().0;
            for (i, bits) in patch.entries().map_err(|source| EditError::Store { coord, source })? {
                let rel = base + sample_point(i) - first;
                let at = rel.div_euclid(IVec3::splat(spacing));
                if rel.rem_euclid(IVec3::splat(spacing)) == IVec3::ZERO
                    && at.cmpge(IVec3::ZERO).all()
                    && at.cmplt(IVec3::splat(CHUNK_SAMPLES as i32)).all()
                {
                    out.push((sample_index(at.x as u32, at.y as u32, at.z as u32) as u32, bits));
                }
            }
        }
        Ok(out)
    }

    /// Whether a resident chunk holds edits that the store does not have yet.
    pub fn has_unflushed(&self) -> bool {
        self.slots.any_dirty()
    }

    /// Whether any chunk holds edits: the world is more than its generation parameters.
    pub fn is_edited(&self) -> bool {
        !self.store.is_empty() || self.slots.any_dirty()
    }

    /// Starts copying every edited chunk on the GPU into the store, where it stays resident and
    /// is marked clean once its copy has landed (unless written again meanwhile). With the
    /// readbacks already on their way, that puts every edit made so far into the store.
    pub fn flush(&mut self, gpu: &Gpu) -> FlushTicket {
        let dirty = self.slots.flushable();
        self.read_out(gpu, dirty, Purpose::Flush);
        self.readbacks.ticket()
    }

    /// Whether a flush has landed: then the store holds every edit made before it. A save or
    /// flush readback that failed meanwhile fails it (its chunks stay dirty, to flush again).
    pub fn flushed(&self, ticket: FlushTicket) -> Result<bool, FlushFailed> {
        self.readbacks.landed(ticket)
    }

    /// The density cache buffer (`SAMPLES_PER_CHUNK` f32 per slot).
    pub fn cache_buffer(&self) -> &wgpu::Buffer {
        &self.cache
    }

    /// Whether a chunk has edits: its density is not the generated one.
    pub fn has_edits(&self, coord: ChunkCoord) -> bool {
        self.store.contains(coord) || self.slots.is_dirty(coord)
    }

    /// Whether the store may not hold world sample `p`'s current density yet: it was written on
    /// the GPU since its chunk's last copy, or an undo or redo is still on its way.
    pub fn is_pending_at(&self, p: glam::IVec3) -> bool {
        let (coord, _) = brush::owner(p);
        self.slots.is_written(coord, p) || !self.requests.is_empty() || !self.undoing.is_empty() || self.redoing.is_some()
    }

    pub fn store(&self) -> &EditStore {
        &self.store
    }

    pub fn stats(&self) -> EditStats {
        EditStats {
            resident_chunks: self.slots.len(),
            stored_chunks: self.store.len(),
            stored_bytes: self.store.bytes(),
            undo_steps: self.history.undo_steps(),
            redo_steps: self.history.redo_steps(),
            undo_bytes: self.history.bytes(),
            undo_limit: self.history.limit_bytes,
            cache_bytes: self.cache.size() + self.reference.size(),
        }
    }

    /// Frees the density cache on the GPU now (see [`crate::mesh::pool::MeshPool::destroy`]);
    /// the edits themselves are kept on the CPU, in the store.
    pub fn destroy(&self) {
        self.cache.destroy();
        self.reference.destroy();
    }

    /// Whether readbacks, finished strokes, undos, redos or their requests are on their way.
    pub fn is_busy(&self) -> bool {
        !self.readbacks.is_empty()
            || !self.closing.is_empty()
            || !self.undoing.is_empty()
            || self.redoing.is_some()
            || (!self.requests.is_empty() && self.can_run_requests())
    }

    /// Picks up readbacks that have arrived, finishes strokes, runs undo/redo requests and saves
    /// old edits when the cache runs low. Returns the chunks whose density changed (to re-mesh).
    /// `quiet`: no re-mesh is waiting on the GPU, so finished strokes' undo references (a
    /// density pass per chunk) may be generated now without delaying an edit from showing.
    pub fn poll(&mut self, gpu: &Gpu, quiet: bool) -> Result<Vec<ChunkCoord>, EditError> {
        self.advance(gpu, quiet)?;
        Ok(std::mem::take(&mut self.changed))
    }

    fn advance(&mut self, gpu: &Gpu, quiet: bool) -> Result<(), EditError> {
        while let Some((r, outcome)) = self.readbacks.next_landed() {
            if let Err(e) = outcome {
                self.abandon(r);
                return Err(e.into());
            }
            self.land(r)?;
        }
        // Once every readback started before an adoption has landed, it is behind us.
        let oldest = self.readbacks.oldest().unwrap_or(u64::MAX);
        self.adopted.retain(|_, at| *at >= oldest);
        self.request_references(gpu, quiet);
        while self.closing.front().is_some_and(|s| s.waiting == 0 && s.priors.is_empty()) {
            let Some(s) = self.closing.pop_front() else { break };
            if s.lost {
                continue;
            }
            let record = StrokeRecord { dabs: s.dabs, before: s.before };
            if s.redone { self.history.push_redone(record) } else { self.history.push(record) }
        }
        self.restore_undo(gpu)?;
        self.continue_redo(gpu)?;
        while self.can_run_requests() {
            let Some(request) = self.requests.pop_front() else { break };
            match request {
                Request::Undo => {
                    self.undoing.extend(self.history.undo().map(|s| s.before).unwrap_or_default());
                    self.restore_undo(gpu)?;
                }
                Request::Redo => {
                    if let Some(dabs) = self.history.redo() {
                        self.redoing = Some((self.open_stroke(true), dabs.into()));
                        self.continue_redo(gpu)?;
                    }
                }
            }
        }
        if self.slots.claimable() < LOW_WATER {
            let oldest = self.slots.oldest_dirty(MAX_DAB_CHUNKS);
            self.release(gpu, &oldest);
        }
        Ok(())
    }

    /// A readback that failed: evicted chunks stay resident (and dirty, to be saved again), a
    /// stroke whose prior density is lost can no longer be undone.
    fn abandon(&mut self, r: Readback) {
        match r.purpose {
            Purpose::Save(slots) => slots.into_iter().for_each(|(slot, id)| self.slots.abort_eviction(slot, id)),
            // The chunks simply stay dirty.
            Purpose::Flush(_) => {}
            Purpose::Snapshot(id) | Purpose::Reference(id, _) => {
                if let Some(s) = self.open_stroke_mut(id) {
                    s.waiting -= 1;
                    s.lost = true;
                }
            }
        }
    }

    /// A readback that arrived: into the store, or into its stroke's prior density.
    fn land(&mut self, r: Readback) -> Result<(), EditError> {
        let chunks = r.chunks()?;
        match r.purpose {
            Purpose::Save(ref tags) | Purpose::Flush(ref tags) => {
                let (edited, generated) = chunks.split_at(r.coords.len());
                for (((&coord, e), g), &(slot, tag)) in r.coords.iter().zip(edited).zip(generated).zip(tags) {
                    if self.adopted.get(&coord).is_none_or(|&at| r.seq() > at) {
                        self.store.insert(coord, ChunkPatch::diff(e, g));
                        self.stored.push(coord);
                    }
                    match r.purpose {
                        Purpose::Save(_) => self.slots.finish_eviction(slot, tag),
                        _ => self.slots.finish_flush(slot, coord, tag),
                    }
                }
            }
            Purpose::Snapshot(id) => {
                if let Some(s) = self.open_stroke_mut(id) {
                    s.priors.extend(r.coords.into_iter().zip(chunks));
                    s.waiting -= 1;
                }
            }
            Purpose::Reference(id, priors) => {
                if let Some(s) = self.open_stroke_mut(id) {
                    s.before.extend(r.coords.into_iter().zip(priors.iter().zip(&chunks).map(|(p, g)| ChunkPatch::diff(p, g))));
                    s.waiting -= 1;
                }
            }
        }
        Ok(())
    }
}
