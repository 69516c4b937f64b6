//! What a chunk provably holds before any of it is generated: above the highest possible ground
//! it is empty; buried under the lowest, and where no cave can open, it is solid. The ring
//! builds such chunks without GPU work.

use super::noise::perlin3_range;
use super::params::{CAVE_LEVELS, CAVE_SEED_A, CAVE_SEED_B, DensityKind, DensityParams};
use crate::world::chunk::{CHUNK_POINTS, ChunkKey};
use glam::{IVec3, Vec3};

/// Heightmap (lowest, highest) per chunk column `(level, x, z)`.
pub type ColumnBounds = std::collections::HashMap<(u32, i32, i32), (f32, f32)>;

impl DensityParams {
    /// Whether every sample of the chunk is surely air, so it need not be generated at all. Uses
    /// the exact heightmap range of the chunk's sample columns (cached per chunk column in
    /// `columns`) and the most the detail noise can add; caves only remove material.
    pub fn surely_empty(&self, key: impl Into<ChunkKey>, columns: &mut ColumnBounds) -> bool {
        let key = key.into();
        let (first, last) = (key.world_point(IVec3::splat(-1)).as_vec3(), key.world_point(IVec3::splat(CHUNK_POINTS as i32)).as_vec3());
        match self.kind() {
            DensityKind::Terrain => {
                let (_, highest_ground) = self.ground_range(key, columns).unwrap_or_default();
                // One voxel of slack covers the GPU's rounding of the same heights.
                first.y > highest_ground + self.detail_reach + 1.0
            }
            DensityKind::Plane => first.y > self.shape[0] + 1.0,
            DensityKind::Sphere => {
                let nearest = Vec3::from_array(self.center).clamp(first, last);
                nearest.distance(Vec3::from_array(self.center)) > self.shape[0] + 1.0
            }
            DensityKind::Torus | DensityKind::Gyroid => false,
        }
    }
    /// Whether a chunk lies so deep under the terrain that it is solid through: more than its
    /// own size below the lowest ground of its column (and the detail's reach), and, at a level
    /// that carves caves, where the cave noise provably carves nothing. Such chunks are left out.
    pub fn buried(&self, key: ChunkKey, columns: &mut ColumnBounds) -> bool {
        let (first, last) = (key.world_point(IVec3::splat(-1)), key.world_point(IVec3::splat(CHUNK_POINTS as i32)));
        let top = last.y as f32;
        let deep = self.ground_range(key, columns).is_some_and(|(lowest, _)| top < lowest - self.detail_reach - key.size() as f32);
        let carves = key.level < CAVE_LEVELS && self.cave_amount > 0.0;
        deep && (!carves || self.surely_uncarved(first.as_dvec3(), last.as_dvec3()))
    }
    /// Whether no cave can open anywhere in the box of world positions `lo..=hi`: a tunnel needs
    /// both cave noises within its width of zero (`sqrt(a² + b²)` under it), so a box where
    /// either stays outside is uncarved. Proven by [`perlin3_range`] on the box, halving it
    /// where that is not enough, down to boxes too small to be worth it (then it says no).
    pub(super) fn surely_uncarved(&self, lo: glam::DVec3, hi: glam::DVec3) -> bool {
        // Lattice units: below this the bound is tight, and the chunk is likely carved.
        const SMALLEST: f64 = 0.04;
        let f = f64::from(self.cave_frequency);
        // A thousandth of slack covers the f32 rounding of the noise and its input.
        let width = 0.07 * f64::from(self.cave_amount) + 1e-3;
        let apart = |seed: u32| {
            let (least, most) = perlin3_range(lo * f, hi * f, seed);
            least > width || most < -width
        };
        if apart(self.seed ^ CAVE_SEED_A) || apart(self.seed ^ CAVE_SEED_B) {
            return true;
        }
        if (hi - lo).max_element() * f < SMALLEST {
            return false;
        }
        let mid = (lo + hi) * 0.5;
        (0..8).all(|i: u32| {
            let pick = glam::BVec3::new(i & 1 == 1, i & 2 == 2, i & 4 == 4);
            self.surely_uncarved(glam::DVec3::select(pick, mid, lo), glam::DVec3::select(pick, hi, mid))
        })
    }
    /// The heightmap's lowest and highest value over a chunk column's sample columns (terrain
    /// only), cached: exact for the samples the chunk has, at its level's spacing.
    pub fn ground_range(&self, key: impl Into<ChunkKey>, columns: &mut ColumnBounds) -> Option<(f32, f32)> {
        let key = key.into();
        (self.kind() == DensityKind::Terrain)
            .then(|| *columns.entry((key.level, key.coord.0.x, key.coord.0.z)).or_insert_with(|| self.column_range(key)))
    }
    /// Lowest and highest heightmap value over a chunk column's sample columns.
    pub(super) fn column_range(&self, key: ChunkKey) -> (f32, f32) {
        let mut range = (f32::INFINITY, f32::NEG_INFINITY);
        for z in -1..=CHUNK_POINTS as i32 {
            for x in -1..=CHUNK_POINTS as i32 {
                let p = key.world_point(IVec3::new(x, 0, z)).as_vec3();
                let h = self.column_height(p.x, p.z);
                range = (range.0.min(h), range.1.max(h));
            }
        }
        range
    }
}
