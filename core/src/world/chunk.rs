//! Chunk geometry: coordinates, and how a chunk's cells, points and samples are laid out.
//!
//! A chunk is `CHUNK_CELLS`³ cells. Its `CHUNK_POINTS`³ grid points are the cell corners, and its
//! `CHUNK_SAMPLES`³ density samples add a one-sample apron on every side so normals (central
//! differences) at the chunk's faces see the same neighbours as the chunk next door.

use glam::{BVec3, DVec3, IVec3};

/// Cells along one edge of a chunk.
pub const CHUNK_CELLS: u32 = 32;
/// Grid points (cell corners) along one edge.
pub const CHUNK_POINTS: u32 = CHUNK_CELLS + 1;
/// Density samples along one edge: the points plus a one-sample apron on both sides.
pub const CHUNK_SAMPLES: u32 = CHUNK_POINTS + 2;
/// Density samples in one chunk.
pub const SAMPLES_PER_CHUNK: u32 = CHUNK_SAMPLES * CHUNK_SAMPLES * CHUNK_SAMPLES;
/// Grid points in one chunk.
pub const POINTS_PER_CHUNK: u32 = CHUNK_POINTS * CHUNK_POINTS * CHUNK_POINTS;
/// Columns of grid points (x, all y, z) in a chunk: the unit the density pass's solid masks
/// and both Marching Cubes passes work in.
pub const COLUMNS_PER_CHUNK: u32 = CHUNK_POINTS * CHUNK_POINTS;

/// How far from the origin (voxels, on every axis) the command line, scripts and world files may
/// place things: f32 sample positions stay exact integers well beyond it (2²⁴).
pub const WORLD_LIMIT: f64 = 1.0e7;

/// Whether a world position is finite and within [`WORLD_LIMIT`] on every axis (the rule for
/// every position a file, a script or a client gives).
pub fn within_world(p: &[f64; 3]) -> bool {
    p.iter().all(|c| c.is_finite() && c.abs() <= WORLD_LIMIT)
}

/// Integer coordinate of a chunk; chunk `c` covers world cells `c * CHUNK_CELLS ..`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ChunkCoord(pub IVec3);

impl ChunkCoord {
    pub const fn new(x: i32, y: i32, z: i32) -> Self {
        Self(IVec3::new(x, y, z))
    }

    /// World position of the chunk's first grid point, exact in f64.
    pub fn origin(self) -> DVec3 {
        self.0.as_dvec3() * f64::from(CHUNK_CELLS)
    }

    /// Every chunk of the box `lo..=hi`, x fastest.
    pub fn all_in(lo: IVec3, hi: IVec3) -> impl Iterator<Item = ChunkCoord> {
        (lo.z..=hi.z).flat_map(move |z| (lo.y..=hi.y).flat_map(move |y| (lo.x..=hi.x).map(move |x| ChunkCoord::new(x, y, z))))
    }

    /// The world positions of the chunk's density samples, aprons included (inclusive).
    pub fn sample_box(self) -> (IVec3, IVec3) {
        let base = self.0 * CHUNK_CELLS as i32 - IVec3::ONE;
        (base, base + IVec3::splat(CHUNK_SAMPLES as i32 - 1))
    }

    /// The chunk containing a world position.
    pub fn containing(p: DVec3) -> Self {
        let c = (p / f64::from(CHUNK_CELLS)).floor();
        Self(IVec3::new(c.x as i32, c.y as i32, c.z as i32))
    }
}

/// A chunk at a level of detail: a level-`L` chunk is `CHUNK_CELLS`³ cells of `2ᴸ` voxels, and
/// its coordinate counts chunks of that size (level 0 is the editable, full-detail grid).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ChunkKey {
    pub level: u32,
    pub coord: ChunkCoord,
}

impl From<ChunkCoord> for ChunkKey {
    fn from(coord: ChunkCoord) -> Self {
        Self { level: 0, coord }
    }
}

impl ChunkKey {
    pub const fn new(level: u32, coord: ChunkCoord) -> Self {
        Self { level, coord }
    }

    /// Voxels between neighbouring samples.
    pub const fn spacing(self) -> i32 {
        1 << self.level
    }

    /// Voxels along one edge of the chunk.
    pub fn size(self) -> f64 {
        f64::from(CHUNK_CELLS) * f64::from(self.spacing())
    }

    /// World position of the chunk's first grid point, exact in f64.
    pub fn origin(self) -> DVec3 {
        self.coord.0.as_dvec3() * self.size()
    }

    /// World position (voxels) of the chunk's local sample point `p` (apron: -1 and `CHUNK_POINTS`).
    pub fn world_point(self, p: IVec3) -> IVec3 {
        (self.coord.0 * CHUNK_CELLS as i32 + p) * self.spacing()
    }

    /// The chunk one level coarser that contains this one.
    pub fn parent(self) -> Self {
        Self { level: self.level + 1, coord: ChunkCoord(self.coord.0.div_euclid(IVec3::splat(2))) }
    }

    /// The eight chunks one level finer that make up this one (its level must be above 0).
    pub fn children(self) -> impl Iterator<Item = ChunkKey> {
        let base = self.coord.0 * 2;
        ChunkCoord::all_in(base, base + IVec3::ONE).map(move |coord| Self { level: self.level - 1, coord })
    }

    /// The level-0 chunks whose samples this chunk's samples (aprons included) coincide with
    /// or lie within, as an inclusive box of level-0 chunk coordinates.
    pub fn level0_box(self) -> (IVec3, IVec3) {
        let cells = CHUNK_CELLS as i32;
        let lo = self.world_point(IVec3::splat(-1)).div_euclid(IVec3::splat(cells));
        let hi = self.world_point(IVec3::splat(CHUNK_POINTS as i32)).div_euclid(IVec3::splat(cells));
        (lo, hi)
    }

    /// Whether a level-0 chunk is in [`level0_box`](Self::level0_box): its samples may be this one's.
    pub fn over_level0(self, coord: ChunkCoord) -> bool {
        let (lo, hi) = self.level0_box();
        coord.0.cmpge(lo).all() && coord.0.cmple(hi).all()
    }
}

/// A chunk to build: which, and the faces where its neighbour is one level coarser.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ChunkBuild {
    pub key: ChunkKey,
    pub seams: u32,
}

impl From<ChunkKey> for ChunkBuild {
    fn from(key: ChunkKey) -> Self {
        Self { key, seams: 0 }
    }
}

impl From<ChunkCoord> for ChunkBuild {
    fn from(coord: ChunkCoord) -> Self {
        ChunkKey::from(coord).into()
    }
}

/// Which face of a chunk: bit `2·axis + side` of a seam mask (side 1: the face at `CHUNK_CELLS`).
pub const fn face_bit(axis: usize, high: bool) -> u32 {
    1 << (2 * axis as u32 + high as u32)
}

/// Every face's seam bit.
pub const ALL_SEAMS: u32 = 63;

/// The grid point whose sample and position stand in for local point `p` of a chunk whose
/// faces in `seams` border a chunk one level coarser: on such a face the points off the coarser
/// lattice fold onto it, each coordinate of another axis within the chunk rounded down to even
/// (`seam_point` in `shaders/chunk_job.wgsl` is the GPU's).
pub fn seam_point(seams: u32, p: IVec3) -> IVec3 {
    let f = seam_faces(seams, p);
    let inside = p.cmpge(IVec3::ZERO) & p.cmple(IVec3::splat(CHUNK_CELLS as i32));
    let fold = BVec3::new(f.y || f.z, f.x || f.z, f.x || f.y) & inside;
    IVec3::select(fold, p & IVec3::splat(!1), p)
}

/// Whether local point `p` is one of the coarser neighbour's samples on a seam face: its value
/// must then be the coarser level's.
pub fn on_seam_lattice(seams: u32, p: IVec3) -> bool {
    let inside = p.cmpge(IVec3::ZERO).all() && p.cmple(IVec3::splat(CHUNK_CELLS as i32)).all();
    inside && seam_faces(seams, p).any() && seam_point(seams, p) == p
}

/// Per axis, whether local point `p` lies on that axis's face in the seam mask, low or high
/// (`seam_faces` in `shaders/chunk_job.wgsl`).
fn seam_faces(seams: u32, p: IVec3) -> BVec3 {
    let on = |axis: usize| {
        (p[axis] == 0 && seams & face_bit(axis, false) != 0) || (p[axis] == CHUNK_CELLS as i32 && seams & face_bit(axis, true) != 0)
    };
    BVec3::new(on(0), on(1), on(2))
}

/// Index of a density sample in a chunk's sample array; `(0,0,0)` is the apron corner at local
/// point `(-1,-1,-1)`.
pub const fn sample_index(x: u32, y: u32, z: u32) -> usize {
    (x + CHUNK_SAMPLES * (y + CHUNK_SAMPLES * z)) as usize
}

/// The position in a chunk's sample array of sample `i` (the inverse of [`sample_index`]).
pub fn sample_point(i: u32) -> IVec3 {
    let n = CHUNK_SAMPLES;
    IVec3::new((i % n) as i32, (i / n % n) as i32, (i / (n * n)) as i32)
}

/// Index of a grid point in a chunk's point array.
pub const fn point_index(x: u32, y: u32, z: u32) -> usize {
    (x + CHUNK_POINTS * (y + CHUNK_POINTS * z)) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn containing_rounds_towards_negative_infinity() {
        assert_eq!(ChunkCoord::containing(DVec3::new(-0.5, 31.9, 32.0)), ChunkCoord::new(-1, 0, 1));
        assert_eq!(ChunkCoord::new(-2, 0, 3).origin(), DVec3::new(-64.0, 0.0, 96.0));
    }

    #[test]
    fn a_key_knows_its_size_parent_and_children() {
        let k = ChunkKey::new(2, ChunkCoord::new(-3, 0, 5));
        assert_eq!(k.size(), 128.0);
        assert_eq!(k.origin(), DVec3::new(-384.0, 0.0, 640.0));
        assert_eq!(k.parent(), ChunkKey::new(3, ChunkCoord::new(-2, 0, 2)));
        assert!(k.children().all(|c| c.parent() == k));
        assert_eq!(k.children().count(), 8);
        assert_eq!(k.world_point(IVec3::new(1, 0, 0)), IVec3::new(-380, 0, 640));
        // Its samples from -4 voxels before the origin to 4·33 after it, in level-0 chunks.
        assert_eq!(k.level0_box(), (IVec3::new(-13, -1, 19), IVec3::new(-8, 4, 24)));
    }

    #[test]
    fn sample_layout_has_an_apron_of_one() {
        assert_eq!(CHUNK_SAMPLES, 35);
        for i in [0, 1, 35, 1234, SAMPLES_PER_CHUNK - 1] {
            let p = sample_point(i).as_uvec3();
            assert_eq!(sample_index(p.x, p.y, p.z), i as usize);
        }
        assert_eq!(sample_index(CHUNK_SAMPLES - 1, CHUNK_SAMPLES - 1, CHUNK_SAMPLES - 1) + 1, SAMPLES_PER_CHUNK as usize);
    }

    #[test]
    fn a_seam_point_folds_onto_the_coarser_lattice_only_across_its_seam_faces() {
        let last = CHUNK_CELLS as i32;
        let side = -1..=CHUNK_POINTS as i32;
        for seams in 0..=ALL_SEAMS {
            for z in side.clone() {
                for y in side.clone() {
                    for x in side.clone() {
                        let p = IVec3::new(x, y, z);
                        // The rule, axis by axis: on a seam face of one axis, the coordinates of
                        // the other two that lie within the chunk round down to even.
                        let on =
                            |a: usize| (p[a] == 0 && seams & face_bit(a, false) != 0) || (p[a] == last && seams & face_bit(a, true) != 0);
                        let mut want = p;
                        for a in (0..3).filter(|&a| on(a)) {
                            for o in (0..3).filter(|&o| o != a && (0..=last).contains(&p[o])) {
                                want[o] = p[o] & !1;
                            }
                        }
                        assert_eq!(seam_point(seams, p), want, "seams {seams:#08b} at {p}");
                        let inside = (0..3).all(|a| (0..=last).contains(&p[a]));
                        assert_eq!(on_seam_lattice(seams, p), inside && (0..3).any(on) && want == p, "seams {seams:#08b} at {p}");
                    }
                }
            }
        }
    }
}
