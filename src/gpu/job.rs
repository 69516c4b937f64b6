//! The chunk job: one chunk of a batch as every chunk pass reads it (`shaders/chunk_job.wgsl`),
//! from the density pass through `mc_count` and `mc_emit` to the editor's passes.

use super::shaders::Prelude;
use strata_core::world::chunk::ChunkBuild;

/// `ChunkJob::flags`: the chunk has triangles and a place in the pool (else `mc_emit` skips it).
pub const JOB_PLACED: u32 = 1;
/// `ChunkJob::flags`: the density pass wrote the chunk's solid masks, so `mc_count` need not
/// read its samples (generated, unpatched chunks without seams: a seam folds the samples).
pub const JOB_MASKED: u32 = 2;
/// `ChunkJob::flags`: where the seam mask (`ring::face_bit`s) starts.
pub const JOB_SEAMS_SHIFT: u32 = 8;
/// `ChunkJob::flags`: where the level starts.
pub const JOB_LEVEL_SHIFT: u32 = 16;

/// One chunk of a batch as the shaders see it (`shaders/chunk_job.wgsl`).
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ChunkJob {
    /// xyz: the chunk (at its level); w: the slot of its samples in the density buffer the
    /// density pass writes.
    pub coord: [i32; 4],
    pub vertex_base: u32,
    pub index_base: u32,
    pub draw_slot: u32,
    /// [`JOB_PLACED`], [`JOB_MASKED`], the seam mask and the level.
    pub flags: u32,
}

impl ChunkJob {
    /// A chunk not (yet) placed in the pool, its density in slot `density_slot`.
    pub fn at(c: impl Into<ChunkBuild>, density_slot: u32) -> Self {
        let c = c.into();
        let k = c.key.coord.0;
        Self {
            coord: [k.x, k.y, k.z, density_slot as i32],
            flags: c.seams << JOB_SEAMS_SHIFT | c.key.level << JOB_LEVEL_SHIFT,
            ..Default::default()
        }
    }
}

/// The job's flags, for the shaders that read [`ChunkJob`].
pub fn constants(p: &mut Prelude) {
    p.u32("JOB_PLACED", JOB_PLACED);
    p.u32("JOB_MASKED", JOB_MASKED);
    p.u32("JOB_SEAMS_SHIFT", JOB_SEAMS_SHIFT);
    p.u32("JOB_LEVEL_SHIFT", JOB_LEVEL_SHIFT);
}
