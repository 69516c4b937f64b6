//! Moving without a crack. Seams make a chunk's face match the coarser level beside it, so a
//! chunk and its neighbours must change together: once a view is whole, what a move of the ring
//! builds waits aside (each slot's `next`) while the meshes drawn before stay, and all of it is
//! swapped in at once when the last chunk the new shells show is built. The drawn meshes always
//! tile one set of shells, each with the seams that set gives it.
//!
//! The wait is let go (everything built is drawn at once, as while a view fills) when it cannot
//! end well: the mesh pool is full, or the camera has left the drawn full-detail box.

use super::build::ChunkMesh;
use super::chunk::ChunkCoord;
use super::fade::overlaps;
use super::ring::Shells;
use super::{Slot, World};

impl Slot {
    /// The newest mesh built for the slot's chunk: waiting for the swap, or drawn.
    pub(super) fn latest(&self) -> Option<&ChunkMesh> {
        self.next.as_ref().or(self.built.as_ref())
    }

    /// Whether the slot's chunk must be built (again) for these seams.
    pub(super) fn needs(&self, seams: u32) -> bool {
        self.latest().is_none_or(|b| b.seams != seams)
    }
}

impl World {
    /// The shells the drawn meshes tile without a crack: the last ones swapped in whole, or
    /// while a view fills (or after the wait was let go), the ring's own.
    pub fn drawn_shells(&self) -> Option<&Shells> {
        self.drawn_shells.as_ref().or(self.shells.as_ref())
    }

    /// Whether the drawn meshes are a whole view that newer meshes wait to replace together.
    pub(super) fn is_waiting(&self) -> bool {
        self.drawn_shells.is_some() && self.drawn_shells != self.shells
    }

    /// Whether a new mesh can be drawn at once and keep the drawn meshes tiling their shells:
    /// no whole view yet, or it replaces the same chunk with the same seams (an edit).
    pub(super) fn fits_drawn(&self, chunk: &ChunkMesh) -> bool {
        let drawn = self.slots[self.layout.slot_of(chunk.key)].built.as_ref();
        self.drawn_shells.is_none() || drawn.is_some_and(|b| b.key == chunk.key && b.seams == chunk.seams)
    }

    /// Puts a chunk's new mesh in its slot: drawn at once if `now` (where it, and every mesh
    /// of its batch, [`fits_drawn`](Self::fits_drawn)), else at the swap. A batch's meshes go
    /// one way together: an edit's chunks drawn half before and half after the swap would cut
    /// its surface along their faces.
    pub(super) fn place(&mut self, chunk: ChunkMesh, now: bool) {
        let i = self.layout.slot_of(chunk.key);
        let old = if now {
            let next = self.slots[i].next.take();
            self.show(i, chunk);
            next
        } else {
            self.slots[i].next.replace(chunk)
        };
        self.release(old);
    }

    /// Draws a mesh in its slot from now; a chunk new here fades in over the meshes it replaces.
    fn show(&mut self, i: usize, chunk: ChunkMesh) {
        let new_here = self.slots[i].built.as_ref().is_none_or(|b| b.key != chunk.key);
        if new_here && self.fade_seconds > 0.0 && self.retiring.iter().any(|(r, _)| overlaps(r.key, chunk.key)) {
            self.fading_in.insert(chunk.key, self.clock);
        }
        let old = self.slots[i].built.replace(chunk);
        self.release(old);
    }

    /// Empties a slot whose chunk is no longer drawn there: its drawn mesh retires (drawn
    /// until its space is built again), the one waiting for the swap is dropped.
    pub(super) fn retire_slot(&mut self, i: usize) {
        let (drawn, waiting) = (self.slots[i].built.take(), self.slots[i].next.take());
        self.retiring.extend(drawn.filter(|b| b.mesh.is_some()).map(|b| (b, None)));
        self.release(waiting);
    }

    pub(super) fn release(&mut self, chunk: Option<ChunkMesh>) {
        if let Some(a) = chunk.and_then(|c| c.mesh) {
            self.pool.release(a);
        }
    }

    /// Once nothing the shells show is still to be built, swaps in every mesh that waited: the
    /// drawn meshes tile the ring's shells from now (and the meshes they replace retire).
    pub(super) fn swap_when_built(&mut self) {
        if self.queue.is_empty() && self.remesh.is_empty() && !self.builder.is_busy() && self.shells.is_some() {
            self.show_waiting();
            if self.drawn_shells != self.shells {
                self.stats.swaps += u64::from(self.drawn_shells.is_some());
                self.drawn_shells = self.shells.clone();
            }
        }
    }

    /// Draws what waits now and waits no more until the next whole view.
    pub(super) fn stop_waiting(&mut self) {
        self.stats.let_go += u64::from(self.is_waiting());
        self.show_waiting();
        self.drawn_shells = None;
    }

    /// Lets the wait go if the camera's chunk is outside the drawn full-detail box: holding on
    /// would leave it among coarse meshes.
    pub(super) fn stop_waiting_if_left(&mut self, camera: ChunkCoord) {
        let inside = |s: &Shells| {
            let (lo, hi) = s.bounds(0);
            camera.0.cmpge(lo).all() && camera.0.cmple(hi).all()
        };
        if self.drawn_shells.as_ref().is_some_and(|s| !inside(s)) {
            self.stop_waiting();
        }
    }

    fn show_waiting(&mut self) {
        for i in 0..self.slots.len() {
            if let Some(next) = self.slots[i].next.take() {
                self.show(i, next);
            }
        }
    }
}
