//! The ring: a fixed box of chunk slots around the camera, addressed toroidally (a chunk's slot is
//! its coordinate modulo the box size on each axis). When the box moves, exactly the chunks that
//! left give their slots to exactly the chunks that entered; nothing else changes.

use super::chunk::ChunkCoord;
use glam::IVec3;

/// The shape of the resident box around the centre chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RingLayout {
    /// Chunks in each horizontal direction from the centre.
    pub radius: i32,
    /// Chunk rows below and above the centre row.
    pub below: i32,
    pub above: i32,
}

impl Default for RingLayout {
    fn default() -> Self {
        Self { radius: 8, below: 3, above: 3 }
    }
}

impl RingLayout {
    /// Chunks along each axis of the box.
    pub fn dims(&self) -> IVec3 {
        IVec3::new(2 * self.radius + 1, self.below + self.above + 1, 2 * self.radius + 1)
    }

    pub fn slot_count(&self) -> usize {
        let d = self.dims();
        (d.x * d.y * d.z) as usize
    }

    /// Chunks in one vertical slab: what a one-chunk horizontal move brings in.
    pub fn slab(&self) -> usize {
        let d = self.dims();
        (d.x * d.y) as usize
    }

    /// The slot a chunk lives in, wherever the box is.
    pub fn slot_of(&self, c: ChunkCoord) -> usize {
        let d = self.dims();
        let s = c.0.rem_euclid(d);
        (s.x + d.x * (s.y + d.y * s.z)) as usize
    }

    /// Lowest and highest chunk of the box around `centre` (inclusive).
    pub fn bounds(&self, centre: ChunkCoord) -> (IVec3, IVec3) {
        let c = centre.0;
        (
            IVec3::new(c.x - self.radius, c.y - self.below, c.z - self.radius),
            IVec3::new(c.x + self.radius, c.y + self.above, c.z + self.radius),
        )
    }

    pub fn contains(&self, centre: ChunkCoord, c: ChunkCoord) -> bool {
        let (lo, hi) = self.bounds(centre);
        c.0.cmpge(lo).all() && c.0.cmple(hi).all()
    }

    /// Every chunk of the box around `centre`.
    pub fn chunks(&self, centre: ChunkCoord) -> impl Iterator<Item = ChunkCoord> {
        let (lo, hi) = self.bounds(centre);
        ChunkCoord::all_in(lo, hi)
    }

    /// The chunks that enter when the box moves from `from` to `to` (all of them from `None`).
    pub fn entering(&self, from: Option<ChunkCoord>, to: ChunkCoord) -> Vec<ChunkCoord> {
        self.chunks(to).filter(|&c| from.is_none_or(|f| !self.contains(f, c))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{HashMap, HashSet};

    fn layout() -> RingLayout {
        RingLayout { radius: 3, below: 1, above: 2 }
    }

    #[test]
    fn every_chunk_of_the_box_has_its_own_slot() {
        let l = layout();
        for centre in [ChunkCoord::new(0, 0, 0), ChunkCoord::new(-7, 3, 1_000_000), ChunkCoord::new(31_250, -2, -31_250)] {
            let slots: HashSet<usize> = l.chunks(centre).map(|c| l.slot_of(c)).collect();
            assert_eq!(slots.len(), l.slot_count(), "no slot holds two coordinates");
            assert!(slots.iter().all(|&s| s < l.slot_count()));
        }
    }

    /// Moves the box, checking that the chunks entering take exactly the slots of those leaving.
    fn check_move(l: RingLayout, from: ChunkCoord, to: ChunkCoord) -> usize {
        let old: HashSet<ChunkCoord> = l.chunks(from).collect();
        let new: HashSet<ChunkCoord> = l.chunks(to).collect();
        let entering: HashSet<ChunkCoord> = l.entering(Some(from), to).into_iter().collect();
        let leaving: HashSet<ChunkCoord> = old.difference(&new).copied().collect();
        assert_eq!(entering, new.difference(&old).copied().collect(), "{from:?} -> {to:?}");
        let freed: HashSet<usize> = leaving.iter().map(|&c| l.slot_of(c)).collect();
        let taken: HashSet<usize> = entering.iter().map(|&c| l.slot_of(c)).collect();
        assert_eq!(freed, taken, "{from:?} -> {to:?}: entering chunks take exactly the slots that left");
        // The chunks that stay keep their slots.
        let mut by_slot: HashMap<usize, ChunkCoord> = old.iter().map(|&c| (l.slot_of(c), c)).collect();
        for &c in &entering {
            by_slot.insert(l.slot_of(c), c);
        }
        assert_eq!(by_slot.values().copied().collect::<HashSet<_>>(), new);
        entering.len()
    }

    #[test]
    fn a_move_in_any_of_the_26_directions_recycles_exactly_the_slabs_that_left() {
        let l = layout();
        let d = l.dims();
        let from = ChunkCoord::new(5, -1, -9);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let to = ChunkCoord(from.0 + IVec3::new(dx, dy, dz));
                    let n = check_move(l, from, to);
                    let stay = (d.x - dx.abs()) * (d.y - dy.abs()) * (d.z - dz.abs());
                    assert_eq!(n as i32, d.x * d.y * d.z - stay, "move {dx},{dy},{dz}");
                }
            }
        }
        assert_eq!(check_move(l, from, ChunkCoord(from.0 + IVec3::X)), l.slab());
    }

    #[test]
    fn multi_chunk_jumps_and_teleports() {
        let l = layout();
        let from = ChunkCoord::new(0, 0, 0);
        assert_eq!(check_move(l, from, ChunkCoord::new(2, 0, 0)), 2 * l.slab());
        check_move(l, from, ChunkCoord::new(3, -2, 5));
        // Far enough that nothing overlaps: everything is new, every slot is reused.
        assert_eq!(check_move(l, from, ChunkCoord::new(40, 0, 0)), l.slot_count());
        assert_eq!(check_move(l, from, ChunkCoord::new(-31_250, 1, 31_250)), l.slot_count());
        assert_eq!(l.entering(None, from).len(), l.slot_count());
        assert!(l.entering(Some(from), from).is_empty());
    }
}
