//! Changing levels without a hole or a pop: a mesh whose space another level takes over is kept
//! (retiring) until that space is built, then both dissolve through complementary [`Dither`]s.

use super::World;
use super::build::ChunkMesh;
use super::chunk::{ChunkCoord, ChunkKey};
use glam::DVec3;
use std::collections::HashSet;

/// The share of a chunk's pixels drawn while it fades: those whose dither value (the same per
/// pixel for every chunk) is in `[from, to)`. A chunk fading in and the one it replaces keep
/// complementary shares, so together they cover every pixel once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dither(pub [f32; 2]);

impl Dither {
    /// Every pixel.
    pub const ALL: Self = Self([0.0, 2.0]);

    /// Fading in, `t` of the way (0..=1).
    pub fn fading_in(t: f32) -> Self {
        if t >= 1.0 { Self::ALL } else { Self([0.0, t.max(0.0)]) }
    }

    /// Fading out, `t` of the way.
    pub fn fading_out(t: f32) -> Self {
        Self([t.clamp(0.0, 1.0), 2.0])
    }
}

/// Whether two chunks' spaces overlap.
pub(super) fn overlaps(a: ChunkKey, b: ChunkKey) -> bool {
    let (a0, b0) = (a.origin(), b.origin());
    let (a1, b1) = (a0 + DVec3::splat(a.size()), b0 + DVec3::splat(b.size()));
    a0.cmplt(b1).all() && b0.cmplt(a1).all()
}

impl World {
    /// Whether the space of a chunk (drawn, covered, or outside its box) is drawn by built
    /// chunks of the levels that now own it, or by meshes still standing in for them.
    pub(super) fn space_built(&self, key: ChunkKey) -> bool {
        self.space_drawn(key, &self.standing())
    }
    /// Whether the whole ring's space is drawn: by each level's built chunks, or by meshes
    /// standing in for them (the whole view shows, coarse where its detail is still coming).
    pub fn is_covered(&self) -> bool {
        let Some(shells) = &self.shells else { return false };
        if self.drawn_shells.is_some() {
            return true;
        }
        let (standing, top) = (self.standing(), shells.levels() - 1);
        let (lo, hi) = shells.bounds(top);
        ChunkCoord::all_in(lo, hi).all(|c| self.space_drawn(ChunkKey::new(top, c), &standing))
    }
    /// The retiring meshes not fading yet: each still draws its chunk's space.
    pub(super) fn standing(&self) -> HashSet<ChunkKey> {
        self.retiring.iter().filter(|(_, since)| since.is_none()).map(|(b, _)| b.key).collect()
    }
    pub(super) fn space_drawn(&self, key: ChunkKey, standing: &HashSet<ChunkKey>) -> bool {
        let Some(shells) = &self.shells else { return true };
        if shells.shows(key) {
            self.slots[self.layout.slot_of(key)].built.as_ref().is_some_and(|b| b.key == key)
        } else if shells.contains(key) {
            standing.contains(&key) || key.children().all(|child| self.space_drawn(child, standing))
        } else if key.level + 1 < shells.levels() {
            self.space_drawn(key.parent(), standing)
        } else {
            true
        }
    }
    /// Whether what replaces a retiring mesh is drawn: its space without the mesh itself.
    fn replaced(&self, key: ChunkKey, standing: &HashSet<ChunkKey>) -> bool {
        match &self.shells {
            Some(shells) if shells.contains(key) && shells.covered(key) => key.children().all(|child| self.space_drawn(child, standing)),
            _ => self.space_drawn(key, standing),
        }
    }
    /// Retired meshes whose space is built again start fading out; those done are released.
    /// While newer meshes wait for the swap, every retired one stays: the drawn view is whole.
    pub(super) fn release_retired(&mut self) {
        if self.is_waiting() {
            return;
        }
        let standing = self.standing();
        let mut retiring = std::mem::take(&mut self.retiring);
        for (b, since) in &mut retiring {
            if since.is_none() && self.replaced(b.key, &standing) {
                *since = Some(self.clock);
            }
        }
        let (clock, fade) = (self.clock, self.fade_seconds);
        let (done, waiting): (Vec<_>, Vec<_>) = retiring.into_iter().partition(|(_, since)| since.is_some_and(|t| clock - t >= fade));
        for a in done.into_iter().filter_map(|(b, _)| b.mesh) {
            self.pool.release(a);
        }
        self.retiring = waiting;
        self.fading_in.retain(|_, since| clock - *since < fade);
    }
    /// What to draw: the built chunks with triangles and the retiring ones, each with the share
    /// of its pixels it keeps while a change of level dissolves.
    pub fn drawn(&self) -> impl Iterator<Item = (&ChunkMesh, Dither)> {
        let t = |since: f64| ((self.clock - since) / self.fade_seconds.max(1e-9)) as f32;
        let built = self
            .slots
            .iter()
            .filter_map(|s| s.built.as_ref())
            .map(move |b| (b, self.fading_in.get(&b.key).map_or(Dither::ALL, |&since| Dither::fading_in(t(since)))));
        let retiring = self.retiring.iter().map(move |(b, since)| (b, since.map_or(Dither::ALL, |s| Dither::fading_out(t(s)))));
        built.chain(retiring).filter(|(b, _)| b.mesh.is_some())
    }
}
