//! The world's side of sculpting: a dab through the editor, the edited chunks re-meshed first
//! from the editor's density cache, and coarse chunks rebuilt over the edits stored under them.

use super::build::DensitySource;
use super::chunk::{self, CHUNK_CELLS, ChunkCoord, ChunkKey};
use super::{World, WorldError};
use crate::edit::EditError;
use crate::gpu::Gpu;
use strata_core::edit::brush::Dab;

impl World {
    /// Coarse chunks whose samples a newly stored edit falls on are built again, with it.
    pub(super) fn restore_coarse(&mut self, stored: Vec<ChunkCoord>) {
        let Some(shells) = self.shells.take() else { return };
        let mut wanted = Vec::new();
        for coord in stored {
            for level in 1..shells.levels() {
                let size = CHUNK_CELLS as i32;
                let centre = ChunkCoord((coord.0 * size).div_euclid(glam::IVec3::splat(size << level)));
                for around in ChunkCoord::all_in(centre.0 - glam::IVec3::ONE, centre.0 + glam::IVec3::ONE) {
                    let key = ChunkKey::new(level, around);
                    if shells.shows(key) && key.over_level0(coord) && !wanted.contains(&key) {
                        wanted.push(key);
                    }
                }
            }
        }
        for key in wanted {
            self.schedule(key, &shells);
        }
        self.shells = Some(shells);
    }
    /// Whether a level-0 chunk is in the ring.
    pub(super) fn holds(&self, coord: ChunkCoord) -> bool {
        self.slots[self.layout.slot_of(coord.into())].key == Some(coord.into())
    }
    /// Chunks whose density changed: those in the ring are re-meshed before anything else;
    /// coarser levels show the rest once it is stored.
    pub(super) fn changed(&mut self, coords: Vec<ChunkCoord>) {
        if coords.is_empty() {
            return;
        }
        self.epoch += 1;
        let (held, far): (Vec<ChunkCoord>, Vec<ChunkCoord>) = coords.into_iter().partition(|&c| self.holds(c));
        self.far_edits |= !far.is_empty();
        for c in held {
            self.queue.retain(|&q| q != c.into());
            self.queue_remesh(c);
        }
    }
    pub(super) fn queue_remesh(&mut self, coord: ChunkCoord) {
        if !self.remesh.contains(&coord) {
            self.remesh.push(coord);
        }
    }
    /// Applies one brush dab; the chunks it touched are re-meshed by the next
    /// [`update`](Self::update)s, the old meshes drawn until the new ones are placed.
    pub fn dab(&mut self, gpu: &Gpu, dab: &Dab) -> Result<(), EditError> {
        let touched = self.edits.dab(gpu, dab)?;
        self.changed(touched);
        Ok(())
    }
    /// Starts a batch re-meshing edited chunks from their density cache slots.
    pub(super) fn submit_remesh(&mut self, gpu: &Gpu) -> Result<(), WorldError> {
        let n = self.remesh.len().min(self.builder.capacity());
        let batch: Vec<ChunkCoord> = self.remesh.drain(..n).collect();
        let slots = match self.edits.slots_for(gpu, &batch) {
            Ok(slots) => slots,
            Err(e) => {
                self.remesh.splice(0..0, batch);
                // A full cache frees up as its saves land: try again next frame.
                return if matches!(e, EditError::CacheFull(_)) { Ok(()) } else { Err(e.into()) };
            }
        };
        let source = DensitySource::Slots { buffer: self.edits.cache_buffer(), slots: &slots };
        let keys: Vec<ChunkKey> = batch.iter().map(|&c| c.into()).collect();
        if let Err(e) = self.builder.submit(gpu, &self.with_seams(&keys), source) {
            self.remesh.splice(0..0, batch);
            return Err(e.into());
        }
        self.started(keys, true);
        Ok(())
    }
    /// The stored edits under a batch's coarse chunks, as the batch's sample index and bits.
    pub(super) fn coarse_patches(&self, batch: &[ChunkKey]) -> Result<Vec<[u32; 2]>, EditError> {
        let mut out = Vec::new();
        for (i, &key) in (0u32..).zip(batch) {
            if key.level > 0 && self.edits.stored_under(key) {
                out.extend(self.edits.coarse_patch(key)?.into_iter().map(|(s, bits)| [i * chunk::SAMPLES_PER_CHUNK + s, bits]));
            }
        }
        Ok(out)
    }
    /// Applies scripted strokes and waits for their readbacks (native); the chunks are re-meshed
    /// by the next updates.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn apply_strokes(&mut self, gpu: &Gpu, strokes: &[crate::edit::script::ScriptedStroke]) -> Result<(), EditError> {
        let touched = crate::edit::script::apply(gpu, &mut self.edits, strokes)?;
        self.changed(touched);
        Ok(())
    }
}
