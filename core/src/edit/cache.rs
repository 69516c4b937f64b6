//! Which chunks' density is resident on the GPU, in which slot of the density cache buffer, and
//! which of them hold edits not yet saved to the [`EditStore`](super::store::EditStore). Pure
//! bookkeeping; `strata::edit::Editor` owns the buffer.
//!
//! A slot being evicted keeps its data until its readback has landed in the store; asked for
//! again meanwhile, it is simply taken back.

use crate::world::chunk::ChunkCoord;
use glam::IVec3;
use std::collections::HashMap;

/// Chunks whose density the GPU holds at once: a dab of the largest radius touches at most 64,
/// a rebuild batch 64. 320 × 171.5 KB = 55 MB.
pub const CACHE_SLOTS: u32 = 320;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    coord: ChunkCoord,
    /// Written since it was loaded or last saved.
    dirty: bool,
    /// When it was last used, for least-recently-used eviction.
    used: u64,
    /// The eviction whose readback is on its way, if any.
    evicting: Option<u64>,
    /// Counts writes, so that a flush whose readback lands after a newer write leaves it dirty.
    writes: u64,
    /// The world samples written since it was last clean (a box, inclusive): outside it the
    /// store (or the generator) still has its density.
    written: Option<(IVec3, IVec3)>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("every slot of the density cache is in use; edits wait for their saves to finish")]
pub struct CacheFull;

/// What a chunk leaving the cache needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Eviction {
    /// It was clean: its slot is free already.
    Freed,
    /// Its slot must be read back into the store; call [`SlotMap::finish_eviction`] after.
    Save { slot: u32, id: u64 },
}

#[derive(Debug)]
pub struct SlotMap {
    entries: Vec<Option<Entry>>,
    index: HashMap<ChunkCoord, u32>,
    free: Vec<u32>,
    tick: u64,
    evictions: u64,
}

impl SlotMap {
    pub fn new(slots: u32) -> Self {
        Self { entries: vec![None; slots as usize], index: HashMap::new(), free: (0..slots).rev().collect(), tick: 1, evictions: 0 }
    }

    /// Starts a new operation: slots used from now on are not evicted until the next one.
    pub fn next_tick(&mut self) {
        self.tick += 1;
    }

    /// The chunk's slot, if resident (an eviction in progress is cancelled).
    pub fn get(&mut self, coord: ChunkCoord) -> Option<u32> {
        let slot = *self.index.get(&coord)?;
        let e = self.entries[slot as usize].as_mut()?;
        e.used = self.tick;
        e.evicting = None;
        Some(slot)
    }

    pub fn contains(&self, coord: ChunkCoord) -> bool {
        self.index.contains_key(&coord)
    }

    /// Whether the chunk is resident with unsaved edits.
    pub fn is_dirty(&self, coord: ChunkCoord) -> bool {
        self.index.get(&coord).and_then(|&s| self.entries[s as usize]).is_some_and(|e| e.dirty)
    }

    /// A slot for a chunk not resident: a free one, or the least recently used clean one.
    pub fn claim(&mut self, coord: ChunkCoord) -> Result<u32, CacheFull> {
        debug_assert!(!self.contains(coord));
        let slot = match self.free.pop() {
            Some(s) => s,
            None => {
                let (slot, old) = self
                    .entries
                    .iter()
                    .enumerate()
                    .filter_map(|(i, e)| e.map(|e| (i as u32, e)))
                    .filter(|(_, e)| !e.dirty && e.evicting.is_none() && e.used < self.tick)
                    .min_by_key(|(_, e)| e.used)
                    .ok_or(CacheFull)?;
                self.index.remove(&old.coord);
                slot
            }
        };
        self.entries[slot as usize] = Some(Entry { coord, dirty: false, used: self.tick, evicting: None, writes: 0, written: None });
        self.index.insert(coord, slot);
        Ok(slot)
    }

    /// The chunk's samples in the world box `written` (inclusive) were written.
    pub fn mark_dirty(&mut self, coord: ChunkCoord, written: (IVec3, IVec3)) {
        if let Some(e) = self.index.get(&coord).and_then(|&s| self.entries[s as usize].as_mut()) {
            e.dirty = true;
            e.writes += 1;
            e.written = Some(e.written.map_or(written, |(lo, hi)| (lo.min(written.0), hi.max(written.1))));
        }
    }

    /// Whether world sample `p` of the chunk was written since the chunk was last clean.
    pub fn is_written(&self, coord: ChunkCoord, p: IVec3) -> bool {
        let entry = self.index.get(&coord).and_then(|&s| self.entries[s as usize]);
        entry.and_then(|e| e.written.filter(|_| e.dirty)).is_some_and(|(lo, hi)| p.cmpge(lo).all() && p.cmple(hi).all())
    }

    /// Dirty chunks not being evicted, to copy into the store while they stay resident:
    /// `(chunk, slot, writes so far)` each.
    pub fn flushable(&self) -> Vec<(ChunkCoord, u32, u64)> {
        let mut out: Vec<(ChunkCoord, u32, u64)> = (0..)
            .zip(&self.entries)
            .filter_map(|(slot, e)| e.filter(|e| e.dirty && e.evicting.is_none()).map(|e| (e.coord, slot, e.writes)))
            .collect();
        out.sort_by_key(|(c, _, _)| c.0.to_array());
        out
    }

    /// A flush's readback of `coord` reached the store: it is clean unless written since.
    pub fn finish_flush(&mut self, slot: u32, coord: ChunkCoord, writes: u64) {
        if let Some(e) = self.entries[slot as usize].as_mut().filter(|e| e.coord == coord && e.writes == writes) {
            e.dirty = false;
            e.written = None;
        }
    }

    /// Whether any resident chunk holds edits the store does not have yet.
    pub fn any_dirty(&self) -> bool {
        self.entries.iter().flatten().any(|e| e.dirty)
    }

    /// Takes a chunk out of the cache: clean ones at once, dirty ones once saved.
    pub fn evict(&mut self, coord: ChunkCoord) -> Option<Eviction> {
        let slot = *self.index.get(&coord)?;
        let e = self.entries[slot as usize].as_mut()?;
        if e.evicting.is_some() {
            return None;
        }
        if !e.dirty {
            self.release(slot);
            return Some(Eviction::Freed);
        }
        self.evictions += 1;
        e.evicting = Some(self.evictions);
        Some(Eviction::Save { slot, id: self.evictions })
    }

    /// Drops a chunk from the cache at once, edited or not, saving nothing: its density is
    /// replaced from elsewhere (a shared world's authoritative patch).
    pub fn forget(&mut self, coord: ChunkCoord) {
        if let Some(&slot) = self.index.get(&coord) {
            self.release(slot);
        }
    }

    /// The readback of eviction `id` reached the store: the slot is free unless the chunk was
    /// taken back meanwhile (then it stays, still dirty, as it may have been written since).
    pub fn finish_eviction(&mut self, slot: u32, id: u64) {
        if self.entries[slot as usize].is_some_and(|e| e.evicting == Some(id)) {
            self.release(slot);
        }
    }

    /// The readback of eviction `id` failed: the chunk stays, dirty, to be saved again later.
    pub fn abort_eviction(&mut self, slot: u32, id: u64) {
        if let Some(e) = self.entries[slot as usize].as_mut().filter(|e| e.evicting == Some(id)) {
            e.evicting = None;
        }
    }

    fn release(&mut self, slot: u32) {
        if let Some(e) = self.entries[slot as usize].take() {
            self.index.remove(&e.coord);
            self.free.push(slot);
        }
    }

    /// Whether `n` chunks can be claimed in this tick (free slots, or clean ones not used in it).
    pub fn can_claim(&self, n: usize) -> bool {
        let recyclable = self.entries.iter().flatten().filter(|e| !e.dirty && e.evicting.is_none() && e.used < self.tick).count();
        self.free.len() + recyclable >= n
    }

    /// Slots free or clean (claimable without a save).
    pub fn claimable(&self) -> usize {
        self.entries.iter().filter(|e| e.is_none_or(|e| !e.dirty && e.evicting.is_none())).count()
    }

    /// The least recently used dirty chunks not being evicted, oldest first.
    pub fn oldest_dirty(&self, n: usize) -> Vec<ChunkCoord> {
        let mut dirty: Vec<Entry> =
            self.entries.iter().flatten().filter(|e| e.dirty && e.evicting.is_none() && e.used < self.tick).copied().collect();
        dirty.sort_by_key(|e| e.used);
        dirty.into_iter().take(n).map(|e| e.coord).collect()
    }

    /// How many chunks it holds at most.
    pub fn capacity(&self) -> u32 {
        self.entries.len() as u32
    }

    /// Resident chunks.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(x: i32) -> ChunkCoord {
        ChunkCoord::new(x, 0, 0)
    }

    const EVERYWHERE: (IVec3, IVec3) = (IVec3::MIN, IVec3::MAX);

    #[test]
    fn a_dirty_chunk_knows_which_samples_were_written_until_it_is_clean_again() {
        let mut m = SlotMap::new(4);
        let slot = m.claim(c(0)).unwrap();
        assert!(!m.is_written(c(0), IVec3::new(5, 5, 5)), "clean");
        m.mark_dirty(c(0), (IVec3::new(0, 0, 0), IVec3::new(8, 8, 8)));
        m.mark_dirty(c(0), (IVec3::new(20, 2, 2), IVec3::new(24, 4, 4)));
        assert!(m.is_written(c(0), IVec3::new(5, 5, 5)));
        assert!(m.is_written(c(0), IVec3::new(16, 3, 3)), "the box covers both writes");
        assert!(!m.is_written(c(0), IVec3::new(16, 12, 3)));
        let (_, _, writes) = m.flushable()[0];
        m.finish_flush(slot, c(0), writes);
        assert!(!m.is_written(c(0), IVec3::new(5, 5, 5)), "clean again once its copy landed");
    }

    #[test]
    fn clean_chunks_are_recycled_least_recently_used_first_but_not_within_one_tick() {
        let mut m = SlotMap::new(2);
        let a = m.claim(c(0)).expect("free slot");
        m.claim(c(1)).expect("free slot");
        assert_eq!(m.claim(c(2)), Err(CacheFull), "both are in use this tick");
        assert!(!m.can_claim(1));
        m.next_tick();
        m.get(c(1));
        m.next_tick();
        assert!(m.can_claim(2) && !m.can_claim(3));
        assert_eq!(m.claim(c(2)), Ok(a), "chunk 0 was used longest ago");
        assert!(!m.contains(c(0)) && m.contains(c(1)));
    }

    #[test]
    fn dirty_chunks_are_never_recycled_before_they_are_saved() {
        let mut m = SlotMap::new(1);
        m.claim(c(0)).expect("free slot");
        m.mark_dirty(c(0), EVERYWHERE);
        m.next_tick();
        assert_eq!(m.claim(c(1)), Err(CacheFull));
        assert_eq!(m.oldest_dirty(4), vec![c(0)]);
        let Some(Eviction::Save { slot, id }) = m.evict(c(0)) else { panic!("a dirty chunk is saved") };
        assert_eq!(m.claim(c(1)), Err(CacheFull), "its readback is still on the way");
        m.finish_eviction(slot, id);
        assert!(m.claim(c(1)).is_ok());
    }

    #[test]
    fn a_flush_cleans_a_chunk_only_if_it_was_not_written_since() {
        let mut m = SlotMap::new(4);
        let a = m.claim(c(0)).expect("free slot");
        let b = m.claim(c(1)).expect("free slot");
        m.mark_dirty(c(0), EVERYWHERE);
        m.mark_dirty(c(1), EVERYWHERE);
        let flush = m.flushable();
        assert_eq!(flush, vec![(c(0), a, 1), (c(1), b, 1)]);
        m.mark_dirty(c(1), EVERYWHERE);
        for (coord, slot, writes) in flush {
            m.finish_flush(slot, coord, writes);
        }
        assert!(!m.is_dirty(c(0)) && m.contains(c(0)), "flushed and still resident");
        assert!(m.is_dirty(c(1)), "written after its flush began");
        assert_eq!(m.flushable(), vec![(c(1), b, 2)]);
        // A chunk being evicted is saved by its eviction, not flushed.
        assert!(matches!(m.evict(c(1)), Some(Eviction::Save { .. })));
        assert!(m.flushable().is_empty() && m.any_dirty());
    }

    #[test]
    fn a_chunk_taken_back_during_its_eviction_stays() {
        let mut m = SlotMap::new(4);
        m.claim(c(0)).expect("free slot");
        m.mark_dirty(c(0), EVERYWHERE);
        let Some(Eviction::Save { slot, id }) = m.evict(c(0)) else { panic!("a dirty chunk is saved") };
        assert_eq!(m.get(c(0)), Some(slot));
        m.finish_eviction(slot, id);
        assert!(m.contains(c(0)) && m.is_dirty(c(0)));
        // Evicted again, only the newer readback frees it.
        let Some(Eviction::Save { id: second, .. }) = m.evict(c(0)) else { panic!("still dirty") };
        m.finish_eviction(slot, id);
        assert!(m.contains(c(0)));
        m.finish_eviction(slot, second);
        assert!(!m.contains(c(0)));
        // A failed save keeps the chunk, still dirty.
        m.claim(c(2)).expect("free slot");
        m.mark_dirty(c(2), EVERYWHERE);
        let Some(Eviction::Save { slot, id }) = m.evict(c(2)) else { panic!("dirty") };
        m.abort_eviction(slot, id);
        assert!(m.is_dirty(c(2)) && m.evict(c(2)).is_some());
        assert_eq!(m.evict(c(1)), None);
        m.claim(c(1)).expect("free slot");
        assert_eq!(m.evict(c(1)), Some(Eviction::Freed));
    }
}
