//! Following the camera: the ring recentred on the camera's chunk, what entered it queued
//! (or built empty without GPU work where it provably is), and each frame's batch, nearest and
//! in view first, within the budget; the edited chunks' re-meshes go before it.

use super::WorldError;
use super::build::{BuildError, ChunkBuild, ChunkMesh, DensitySource};
use super::chunk::{CHUNK_CELLS, ChunkCoord, ChunkKey};
use super::ring::Shells;
use super::{FIRST_BATCH, World};
use crate::gpu::Gpu;
use glam::{DVec3, Vec3};
use std::collections::HashSet;

/// A full queue is worked off in at most about this many batches, whatever the frame budget says.
const DRAIN_BATCHES: usize = 24;

impl World {
    /// The ring's centre for a camera: its chunk; without coarse levels, when the camera is high
    /// above the ground, low enough that the ground under it (down to its lowest point there)
    /// stays in the box (with them, coarser levels show it).
    pub(super) fn centre_for(&mut self, position: DVec3) -> ChunkCoord {
        let mut c = ChunkCoord::containing(position);
        if self.layout.coarse_levels > 0 {
            return c;
        }
        if let Some((lowest, _)) = self.params.ground_range(c, &mut self.columns) {
            let ground_row = ((lowest - self.params.detail_reach) / CHUNK_CELLS as f32).floor() as i32;
            c.0.y = c.0.y.min(ground_row + self.layout.below);
        }
        c
    }
    /// Moves the ring so that it is centred on the camera: every chunk that entered takes the
    /// slot of one that left and is queued if it is drawn; chunks that another level now draws,
    /// or whose seams changed, are retired or queued again.
    pub fn follow(&mut self, position: DVec3) {
        let centre = self.centre_for(position);
        if self.centre == Some(centre) {
            return;
        }
        self.stop_waiting_if_left(centre);
        if let Some(old) = self.centre {
            self.stats.crossings += (centre.0 - old.0).abs().element_sum() as u64;
        }
        let shells = self.layout.shells(centre);
        let fresh = self.shells.is_none();
        for key in shells.entering(self.shells.as_ref()) {
            self.stats.entered += 1;
            let i = self.layout.slot_of(key);
            self.retire_slot(i);
            let slot = &mut self.slots[i];
            if let Some(old) = slot.key.replace(key)
                && old.level == 0
            {
                self.leaving.push(old.coord);
            }
            slot.epoch = 0;
        }
        self.centre = Some(centre);
        // Every held chunk, entered or staying: drawn ones need a mesh with today's seams,
        // covered ones give theirs up (drawn until the finer chunks are built).
        for i in 0..self.slots.len() {
            let Some(key) = self.slots[i].key else { continue };
            if !shells.shows(key) {
                self.retire_slot(i);
            } else if self.slots[i].needs(shells.seams(key)) {
                self.schedule(key, &shells);
            }
        }
        // A fresh view fills coarsest first: covered chunks stand in for the finer levels, so
        // the whole view shows coarse early and the detail dissolves in as it arrives.
        if fresh && self.fade_seconds > 0.0 {
            for key in shells.chunks().filter(|&k| shells.covered(k)) {
                if !self.provably_empty(key) {
                    self.stand_ins.insert(key);
                    self.queue.push(key);
                }
            }
        }
        let boxes: Vec<_> = (0..shells.levels()).map(|l| shells.bounds(l)).collect();
        self.columns.retain(|&(level, x, z), _| {
            boxes.get(level as usize).is_some_and(|(lo, hi)| (lo.x..=hi.x).contains(&x) && (lo.z..=hi.z).contains(&z))
        });
        // Chunks no longer drawn are dropped from the queues, and stand-ins no longer covered.
        self.stand_ins.retain(|&k| shells.contains(k) && shells.covered(k));
        self.queue.retain(|k| shells.shows(*k) || self.stand_ins.contains(k));
        self.remesh.retain(|&c| shells.shows(c.into()));
        self.shells = Some(shells);
    }
    /// Queues a drawn chunk for building: edited level-0 chunks are re-meshed from the density
    /// cache; chunks the bounds prove empty, and ones buried deep under the ground (where no cave
    /// can open, at the levels that carve caves), are built at once with no GPU work and no
    /// triangles (unless edits lie under them).
    pub(super) fn schedule(&mut self, key: ChunkKey, shells: &Shells) {
        if key.level == 0 && self.edits.has_edits(key.coord) {
            self.queue_remesh(key.coord);
        } else if self.provably_empty(key) {
            let empty = ChunkMesh { key, seams: shells.seams(key), mesh: None };
            let now = self.fits_drawn(&empty);
            self.place(empty, now);
            self.stats.skipped += 1;
        } else if !self.queue.contains(&key) {
            self.queue.push(key);
        }
    }
    /// Whether a chunk has no triangles, proven without GPU work: above the highest possible
    /// ground, or buried where no cave can open, and with no edits stored under it.
    fn provably_empty(&mut self, key: ChunkKey) -> bool {
        !(key.level > 0 && self.edits.stored_under(key))
            && (self.params.surely_empty(key, &mut self.columns) || self.params.buried(key, &mut self.columns))
    }
    /// A batch is on the GPU now.
    pub(super) fn started(&mut self, batch: Vec<ChunkKey>, edits: bool) {
        self.in_flight = batch;
        self.in_flight_epoch = self.epoch;
        self.in_flight_generation = self.generation;
        self.in_flight_edits = edits;
    }
    /// Advances generation without waiting: follows the camera, finishes the batch in flight if
    /// its counts are back, and starts the next one. Call once a frame.
    pub fn update(&mut self, gpu: &Gpu, position: DVec3, forward: Vec3) -> Result<(), WorldError> {
        self.follow(position);
        // No edit is on its way to the screen: the editor may do its deferred work.
        let quiet = self.remesh.is_empty() && !self.in_flight_edits;
        let leaving = std::mem::take(&mut self.leaving);
        self.edits.release(gpu, &leaving);
        let mut full = None;
        if let Some(done) = self.builder.poll(gpu, &mut self.pool) {
            let batch = std::mem::take(&mut self.in_flight);
            self.in_flight_edits = false;
            let done = done.inspect_err(|_| self.requeue(batch))?;
            let stale = self.in_flight_generation != self.generation;
            let now = done.built.iter().all(|c| self.fits_drawn(c));
            for chunk in done.built {
                if stale {
                    // Made from another world's parameters or edits.
                    if let Some(a) = chunk.mesh {
                        self.pool.release(a);
                    }
                    continue;
                }
                let key = chunk.key;
                let wanted = self.shells.as_ref().filter(|s| s.shows(key)).map(|s| s.seams(key));
                let i = self.layout.slot_of(key);
                let slot = &self.slots[i];
                if slot.key == Some(key) && slot.epoch <= self.in_flight_epoch && wanted.is_some() {
                    let stale_seams = wanted != Some(chunk.seams);
                    self.place(chunk, now);
                    self.slots[i].epoch = self.in_flight_epoch;
                    // It may have left and come back while on the GPU, or its neighbours changed
                    // level: then it is queued again, with the seams it needs now.
                    if !stale_seams {
                        self.queue.retain(|&c| c != key);
                    } else if let Some(shells) = self.shells.take() {
                        self.schedule(key, &shells);
                        self.shells = Some(shells);
                    }
                } else if self.stand_ins.remove(&key) && slot.key == Some(key) && !self.space_built(key) {
                    // A stand-in, drawn until the finer levels have built its space.
                    self.retiring.push((chunk, None));
                } else if let Some(a) = chunk.mesh {
                    // It left the ring while it was being built, or a newer mesh is shown.
                    self.pool.release(a);
                }
            }
            // Chunks the full pool could not take wait for space (the panel shows why), and
            // what waits for the swap is drawn now: the meshes it replaces free the space.
            if !stale {
                self.requeue(done.unplaced);
            }
            if done.full.is_some() {
                self.stop_waiting();
            }
            full = done.full;
        }
        self.swap_when_built();
        self.release_retired();
        if !self.builder.is_busy() && !self.remesh.is_empty() {
            self.submit_remesh(gpu)?;
        }
        // After the edits' batch: the editor's saves and undo references queue behind it; what an
        // undo changed is re-meshed from the next frame.
        let changed = self.edits.poll(gpu, quiet)?;
        self.changed(changed);
        let stored = self.edits.take_stored();
        self.restore_coarse(stored);
        // Edits beyond the full-detail box reach the coarse levels through the store.
        if self.far_edits && !self.edits.is_busy() {
            self.far_edits = false;
            self.edits.flush(gpu);
        }
        if !self.builder.is_busy() && !self.queue.is_empty() {
            self.prioritise(position, forward);
            // However slow the frames, a long queue drains within about two dozen batches; the
            // first terrain comes from a short one.
            let floor = self.queue.len().div_ceil(DRAIN_BATCHES);
            let most = if self.meshes().next().is_none() { FIRST_BATCH } else { usize::MAX };
            let n = self.queue.len().min(self.budget.chunks.max(floor)).min(most).min(self.builder.capacity());
            let batch: Vec<ChunkKey> = self.queue.drain(self.queue.len() - n..).collect();
            let patches = match self.coarse_patches(&batch) {
                Ok(p) => p,
                Err(e) => {
                    self.queue.extend(batch);
                    return Err(e.into());
                }
            };
            let source = DensitySource::Patched { params: &self.params, patches: &patches };
            if let Err(e) = self.builder.submit(gpu, &self.with_seams(&batch), source) {
                self.queue.extend(batch);
                return Err(e.into());
            }
            self.stats.generated += batch.len() as u64;
            self.started(batch, false);
        }
        full.map_or(Ok(()), |e| Err(BuildError::from(e).into()))
    }
    /// The chunks with the seams their neighbours' levels ask for now.
    pub(super) fn with_seams(&self, keys: &[ChunkKey]) -> Vec<ChunkBuild> {
        let seams = |k: ChunkKey| self.shells.as_ref().map_or(0, |s| s.seams(k));
        keys.iter().map(|&key| ChunkBuild { key, seams: seams(key) }).collect()
    }
    /// Queues chunks again that are still drawn and not queued already: edited ones for
    /// re-meshing, the rest for generation if not built with the seams they need.
    pub(super) fn requeue(&mut self, keys: Vec<ChunkKey>) {
        for key in keys {
            let slot = &self.slots[self.layout.slot_of(key)];
            if self.stand_ins.contains(&key) {
                if slot.key == Some(key) && !self.queue.contains(&key) {
                    self.queue.push(key);
                }
                continue;
            }
            if slot.key != Some(key) || !self.shells.as_ref().is_some_and(|s| s.shows(key)) {
                continue;
            }
            if key.level == 0 && self.edits.has_edits(key.coord) {
                self.queue_remesh(key.coord);
            } else if self.shells.as_ref().is_some_and(|s| slot.needs(s.seams(key))) && !self.queue.contains(&key) {
                self.queue.push(key);
            }
        }
    }
    /// Sorts the queue so that its end holds what is built next: while a fresh view fills, the
    /// coarsest level first; then what is in view before what is behind; then the nearest.
    /// Stand-ins whose space the finer levels have built meanwhile are dropped.
    pub(super) fn prioritise(&mut self, position: DVec3, forward: Vec3) {
        let (stand_ins, standing) = (std::mem::take(&mut self.stand_ins), self.standing());
        let (needed, built): (HashSet<_>, HashSet<_>) = stand_ins.into_iter().partition(|&k| !self.space_drawn(k, &standing));
        self.queue.retain(|k| !built.contains(k));
        self.stand_ins = needed;
        let coarse_first = !self.stand_ins.is_empty();
        let order = |c: &ChunkKey| {
            let to = (c.origin() + DVec3::splat(c.size() / 2.0) - position).as_vec3();
            let d = to.length();
            let in_view = to.dot(forward) > 0.5 * d || d < 2.0 * c.size() as f32;
            (if coarse_first { c.level } else { 0 }, in_view, std::cmp::Reverse(d.to_bits()))
        };
        self.queue.sort_by_key(order);
    }
    /// Builds everything the ring around `position` needs and waits for it (native).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn build_all(&mut self, gpu: &Gpu, position: DVec3) -> Result<(), WorldError> {
        let budget = self.budget;
        self.budget.chunks = self.builder.capacity();
        self.follow(position);
        let mut result = Ok(());
        while result.is_ok() && !self.is_settled() {
            result = self.update(gpu, position, Vec3::NEG_Z).and_then(|()| Ok(gpu.wait()?));
        }
        self.budget = budget;
        result?;
        Ok(gpu.finish()?)
    }
}
