//! The ring: fixed boxes of chunk slots around the camera, one per level of detail, addressed
//! toroidally (a chunk's slot is its coordinate modulo the box size on each axis). When a box
//! moves, exactly the chunks that left give their slots to exactly the chunks that entered.
//!
//! With coarse levels, the boxes nest: level `L+1`'s box holds level `L`'s, aligned to whole
//! level-`L+1` chunks, with at least one level-`L+1` chunk all round, so a chunk's neighbour across
//! a face is at most one level coarser. A chunk drawn at level `L` is in its box and not inside
//! level `L-1`'s (there the finer chunks are drawn instead).

pub use super::chunk::face_bit;
use super::chunk::{CHUNK_CELLS, ChunkCoord, ChunkKey};
use glam::IVec3;

/// The shape of the resident boxes around the centre chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RingLayout {
    /// Chunks in each horizontal direction from the centre.
    pub radius: i32,
    /// Chunk rows below and above the centre row.
    pub below: i32,
    pub above: i32,
    /// Levels of detail around the full-detail box, each twice as coarse and twice as far.
    pub coarse_levels: u32,
}

impl Default for RingLayout {
    fn default() -> Self {
        Self { radius: 4, below: 3, above: 3, coarse_levels: 6 }
    }
}

/// The most coarse levels a layout may have: level 12's chunks are 131 072 voxels wide.
pub const MAX_COARSE_LEVELS: u32 = 12;

impl RingLayout {
    /// Chunks along each axis of a level's box. With coarse levels the widths are even, so that
    /// a box is made of whole chunks of the next level.
    pub fn dims(&self) -> IVec3 {
        let rows = self.below + self.above + 1;
        if self.coarse_levels == 0 {
            IVec3::new(2 * self.radius + 1, rows, 2 * self.radius + 1)
        } else {
            IVec3::new(2 * self.radius, rows + rows % 2, 2 * self.radius)
        }
    }

    pub fn levels(&self) -> u32 {
        self.coarse_levels + 1
    }

    fn slots_per_level(&self) -> usize {
        let d = self.dims();
        (d.x * d.y * d.z) as usize
    }

    pub fn slot_count(&self) -> usize {
        self.slots_per_level() * self.levels() as usize
    }

    /// Chunks in one vertical slab of the full-detail box: what a one-chunk horizontal move brings in.
    pub fn slab(&self) -> usize {
        let d = self.dims();
        (d.x * d.y) as usize
    }

    /// How far the resident world reaches from the camera horizontally, at least, wherever the
    /// camera is (voxels): what the view distance can be. Each coarser box is placed as centred
    /// as nesting on whole chunks allows, which can cost it up to about two of its chunks.
    pub fn reach(&self) -> f32 {
        if self.coarse_levels == 0 {
            return (self.radius as f32 + 0.5) * CHUNK_CELLS as f32;
        }
        let top = (CHUNK_CELLS << self.coarse_levels) as f32;
        (self.radius - 2).max(1) as f32 * top
    }

    /// Why the layout cannot nest its levels, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        if self.radius < 1 || self.below < 0 || self.above < 0 {
            return Err(format!("a ring needs a radius of at least 1 and no negative rows, not {self:?}"));
        }
        if self.coarse_levels > MAX_COARSE_LEVELS {
            return Err(format!("at most {MAX_COARSE_LEVELS} coarse levels, not {}", self.coarse_levels));
        }
        if self.coarse_levels > 0 && self.radius < 3 {
            return Err(format!("levels of detail need a radius of at least 3, not {} (or no coarse levels)", self.radius));
        }
        if self.coarse_levels > 0 && self.dims().y < 6 {
            return Err(format!("levels of detail need at least 5 rows of chunks, not {}", self.below + self.above + 1));
        }
        Ok(())
    }

    /// The slot a chunk lives in, wherever its box is.
    pub fn slot_of(&self, key: ChunkKey) -> usize {
        let d = self.dims();
        let s = key.coord.0.rem_euclid(d);
        key.level as usize * self.slots_per_level() + (s.x + d.x * (s.y + d.y * s.z)) as usize
    }

    /// The boxes of every level around the full-detail centre chunk.
    pub fn shells(&self, centre: ChunkCoord) -> Shells {
        let c = centre.0;
        if self.coarse_levels == 0 {
            let lo = IVec3::new(c.x - self.radius, c.y - self.below, c.z - self.radius);
            return Shells { boxes: vec![(lo, lo + self.dims() - IVec3::ONE)] };
        }
        let d = self.dims();
        let before = IVec3::new(self.radius, self.below, self.radius);
        // The full-detail box starts on an even chunk, with the centre in its middle two.
        let mut lo = (c - before + IVec3::ONE) & IVec3::splat(!1);
        let mut boxes = vec![(lo, lo + d - IVec3::ONE)];
        for level in 1..self.levels() {
            let parent = lo / 2;
            let camera = c.div_euclid(IVec3::splat(1 << level));
            let ideal = camera - before;
            lo = IVec3::from_array(std::array::from_fn(|axis| {
                // Even starts that keep at least one chunk of this level around the finer box.
                (parent[axis] - d[axis] / 2 + 1..parent[axis])
                    .filter(|a| a % 2 == 0)
                    .min_by_key(|a| (a - ideal[axis]).abs())
                    // None only for boxes under six chunks, which `check` refuses.
                    .unwrap_or((parent[axis] - 1) & !1)
            }));
            boxes.push((lo, lo + d - IVec3::ONE));
        }
        Shells { boxes }
    }
}

/// The nested boxes of every level around one centre (inclusive chunk coordinates per level).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shells {
    boxes: Vec<(IVec3, IVec3)>,
}

impl Shells {
    /// Lowest and highest chunk of a level's box.
    pub fn bounds(&self, level: u32) -> (IVec3, IVec3) {
        self.boxes[level as usize]
    }

    pub fn levels(&self) -> u32 {
        self.boxes.len() as u32
    }

    /// Whether the chunk is in its level's box (drawn, or covered by finer chunks).
    pub fn contains(&self, key: ChunkKey) -> bool {
        self.boxes.get(key.level as usize).is_some_and(|&(lo, hi)| key.coord.0.cmpge(lo).all() && key.coord.0.cmple(hi).all())
    }

    /// Whether the chunk's space is drawn by finer chunks (it lies in the next finer box).
    pub fn covered(&self, key: ChunkKey) -> bool {
        key.level > 0 && key.children().next().is_some_and(|child| self.contains(child))
    }

    /// Whether the chunk is drawn: in its box and not covered.
    pub fn shows(&self, key: ChunkKey) -> bool {
        self.contains(key) && !self.covered(key)
    }

    /// The faces of a shown chunk whose neighbour is one level coarser (a [`face_bit`] mask).
    pub fn seams(&self, key: ChunkKey) -> u32 {
        if key.level + 1 >= self.levels() {
            return 0;
        }
        let (lo, hi) = self.bounds(key.level);
        let c = key.coord.0;
        let face = |axis: usize, high: bool| if c[axis] == if high { hi[axis] } else { lo[axis] } { face_bit(axis, high) } else { 0 };
        (0..3).map(|axis| face(axis, false) | face(axis, true)).sum()
    }

    /// Every chunk of every box, covered ones included, finest level first.
    pub fn chunks(&self) -> impl Iterator<Item = ChunkKey> + '_ {
        (0..self.levels()).flat_map(move |level| {
            let (lo, hi) = self.bounds(level);
            ChunkCoord::all_in(lo, hi).map(move |coord| ChunkKey::new(level, coord))
        })
    }

    /// The chunks of these shells that `from` did not hold (all of them from `None`).
    pub fn entering(&self, from: Option<&Shells>) -> Vec<ChunkKey> {
        self.chunks().filter(|&k| from.is_none_or(|f| !f.contains(k))).collect()
    }

    /// The chunk that draws the space at world position `p` (voxels): the finest level whose
    /// box holds it, or `None` beyond the coarsest.
    pub fn owner(&self, p: IVec3) -> Option<ChunkKey> {
        (0..self.levels())
            .map(|level| ChunkKey::new(level, ChunkCoord(p.div_euclid(IVec3::splat((CHUNK_CELLS as i32) << level)))))
            .find(|&k| self.contains(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{HashMap, HashSet};

    fn layout() -> RingLayout {
        RingLayout { radius: 3, below: 1, above: 2, coarse_levels: 0 }
    }

    fn lod() -> RingLayout {
        RingLayout { radius: 4, below: 3, above: 3, coarse_levels: 4 }
    }

    #[test]
    fn every_chunk_of_the_boxes_has_its_own_slot() {
        for l in [layout(), lod(), RingLayout { radius: 3, below: 2, above: 2, coarse_levels: 2 }] {
            for centre in [ChunkCoord::new(0, 0, 0), ChunkCoord::new(-7, 3, 1_000_000), ChunkCoord::new(31_250, -2, -31_250)] {
                let slots: HashSet<usize> = l.shells(centre).chunks().map(|k| l.slot_of(k)).collect();
                assert_eq!(slots.len(), l.slot_count(), "no slot holds two chunks");
                assert!(slots.iter().all(|&s| s < l.slot_count()));
            }
        }
    }

    /// Moves the boxes, checking that the chunks entering take exactly the slots of those leaving.
    fn check_move(l: RingLayout, from: ChunkCoord, to: ChunkCoord) -> usize {
        let (a, b) = (l.shells(from), l.shells(to));
        let old: HashSet<ChunkKey> = a.chunks().collect();
        let new: HashSet<ChunkKey> = b.chunks().collect();
        let entering: HashSet<ChunkKey> = b.entering(Some(&a)).into_iter().collect();
        let leaving: HashSet<ChunkKey> = old.difference(&new).copied().collect();
        assert_eq!(entering, new.difference(&old).copied().collect(), "{from:?} -> {to:?}");
        let freed: HashSet<usize> = leaving.iter().map(|&c| l.slot_of(c)).collect();
        let taken: HashSet<usize> = entering.iter().map(|&c| l.slot_of(c)).collect();
        assert_eq!(freed, taken, "{from:?} -> {to:?}: entering chunks take exactly the slots that left");
        // The chunks that stay keep their slots.
        let mut by_slot: HashMap<usize, ChunkKey> = old.iter().map(|&c| (l.slot_of(c), c)).collect();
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
                    check_move(lod(), from, to);
                }
            }
        }
        assert_eq!(check_move(l, from, ChunkCoord(from.0 + IVec3::X)), l.slab());
    }

    #[test]
    fn multi_chunk_jumps_and_teleports() {
        for l in [layout(), lod()] {
            let from = ChunkCoord::new(0, 0, 0);
            check_move(l, from, ChunkCoord::new(2, 0, 0));
            check_move(l, from, ChunkCoord::new(3, -2, 5));
            // Far enough that nothing overlaps: everything is new, every slot is reused.
            assert_eq!(check_move(l, from, ChunkCoord::new(-31_250, 1, 31_250)), l.slot_count());
            assert_eq!(l.shells(from).entering(None).len(), l.slot_count());
            assert!(l.shells(from).entering(Some(&l.shells(from))).is_empty());
        }
        assert_eq!(check_move(layout(), ChunkCoord::new(0, 0, 0), ChunkCoord::new(2, 0, 0)), 2 * layout().slab());
    }

    #[test]
    fn levels_nest_with_a_coarse_chunk_all_round_and_the_camera_inside() {
        let l = lod();
        for x in -40..40 {
            for (y, z) in [(0, 0), (-3, 17), (5, -1_000_001)] {
                let centre = ChunkCoord::new(x * 7, y, z);
                let shells = l.shells(centre);
                assert!(shells.shows(ChunkKey::from(centre)), "the camera's chunk is at full detail");
                for level in 1..shells.levels() {
                    let (flo, fhi) = shells.bounds(level - 1);
                    let (lo, hi) = shells.bounds(level);
                    assert!(flo.cmpeq(flo & IVec3::splat(!1)).all() && (fhi + IVec3::ONE) % 2 == IVec3::ZERO, "whole coarser chunks");
                    assert!(
                        flo.div_euclid(IVec3::splat(2)).cmpgt(lo).all() && fhi.div_euclid(IVec3::splat(2)).cmplt(hi).all(),
                        "{centre:?} level {level}: a chunk all round"
                    );
                }
            }
        }
    }

    #[test]
    fn the_coarsest_box_reaches_at_least_the_view_distance_all_round() {
        for l in [lod(), RingLayout::default(), RingLayout { radius: 3, below: 3, above: 2, coarse_levels: 2 }, layout()] {
            let (top, reach) = (l.coarse_levels, f64::from(l.reach()));
            let size = f64::from(CHUNK_CELLS << top);
            for i in -3000..3000 {
                let p = glam::DVec3::new(f64::from(i) * 13.7 + 0.5, 0.0, f64::from(i) * -7.3 + 1e6);
                let (lo, hi) = l.shells(ChunkCoord::containing(p)).bounds(top);
                for axis in [0, 2] {
                    let nearest = (p[axis] - f64::from(lo[axis]) * size).min(f64::from(hi[axis] + 1) * size - p[axis]);
                    assert!(nearest >= reach - 16.0, "{l:?} at {p:?}: the world ends {nearest:.0} voxels away, not {reach}");
                }
            }
        }
        assert!(RingLayout::default().reach() >= 4096.0, "the default view reaches 4096 voxels");
    }

    #[test]
    fn every_point_has_one_shown_owner_and_neighbours_differ_by_at_most_one_level() {
        let l = lod();
        let shells = l.shells(ChunkCoord::new(3, -1, -6));
        let (lo, hi) = shells.bounds(shells.levels() - 1);
        let step = 16;
        let size = (CHUNK_CELLS as i32) << (shells.levels() - 1);
        for x in (lo.x * size..=hi.x * size + size - 1).step_by(step * 8) {
            for y in (lo.y * size..=hi.y * size + size - 1).step_by(step * 8) {
                for z in (lo.z * size..=hi.z * size + size - 1).step_by(step) {
                    let p = IVec3::new(x, y, z);
                    let owner = shells.owner(p).expect("inside the coarsest box");
                    assert!(shells.shows(owner));
                    let shown: Vec<ChunkKey> = (0..shells.levels())
                        .map(|level| ChunkKey::new(level, ChunkCoord(p.div_euclid(IVec3::splat((CHUNK_CELLS as i32) << level)))))
                        .filter(|&k| shells.shows(k))
                        .collect();
                    assert_eq!(shown, vec![owner], "one level draws each point");
                    // The neighbour across each face is at the same level or one coarser or finer,
                    // and one coarser exactly where the seam mask says.
                    for axis in 0..3 {
                        for high in [false, true] {
                            let size = owner.size() as i32;
                            let mut probe = owner.origin().as_ivec3() + IVec3::splat(size / 2);
                            probe[axis] = owner.origin().as_ivec3()[axis] + if high { size } else { -1 };
                            let Some(next) = shells.owner(probe) else { continue };
                            assert!(next.level.abs_diff(owner.level) <= 1, "{owner:?} next to {next:?}");
                            let seam = shells.seams(owner) & face_bit(axis, high) != 0;
                            assert_eq!(seam, next.level == owner.level + 1, "{owner:?} face {axis} {high}: {next:?}");
                        }
                    }
                }
            }
        }
    }
}
