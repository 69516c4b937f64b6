//! The world: chunk coordinates, the set of chunks that should be resident around the camera,
//! and building their meshes in budgeted batches.

pub mod build;
pub mod chunk;

use crate::density::params::DensityParams;
use crate::gpu::Gpu;
use crate::mesh::pool::MeshPool;
use build::{BuildError, ChunkBuilder, ChunkMesh, DensitySource};
use chunk::ChunkCoord;
use glam::IVec3;
use std::collections::VecDeque;

/// Which chunks make up the world around a centre chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WorldExtent {
    /// Chunks in each horizontal direction from the centre.
    pub radius: i32,
    /// Lowest and highest chunk row (world `y / 32`).
    pub rows: (i32, i32),
}

impl Default for WorldExtent {
    fn default() -> Self {
        Self { radius: 6, rows: (-2, 4) }
    }
}

impl WorldExtent {
    /// Every chunk of the block around `centre`, nearest first.
    pub fn chunks_around(&self, centre: ChunkCoord) -> Vec<ChunkCoord> {
        let r = self.radius;
        let mut v: Vec<ChunkCoord> = (self.rows.0..=self.rows.1)
            .flat_map(|y| (-r..=r).flat_map(move |z| (-r..=r).map(move |x| (x, y, z))))
            .map(|(x, y, z)| ChunkCoord(IVec3::new(centre.0.x + x, y, centre.0.z + z)))
            .collect();
        v.sort_by_key(|c| {
            let d = c.0 - centre.0;
            (d.x * d.x + d.z * d.z, d.y.abs(), c.0.x, c.0.y, c.0.z)
        });
        v
    }
}

/// Default batch size: many chunks per submission, since per-dispatch overhead dominates.
pub const BATCH_CHUNKS: usize = 64;

/// The chunks around a centre, generated and meshed on the GPU.
pub struct World {
    pub params: DensityParams,
    pub extent: WorldExtent,
    pub pool: MeshPool,
    builder: ChunkBuilder,
    chunks: Vec<ChunkMesh>,
    queue: VecDeque<ChunkCoord>,
}

impl World {
    pub fn new(gpu: &Gpu, params: DensityParams, extent: WorldExtent, centre: ChunkCoord) -> Self {
        Self {
            params,
            extent,
            pool: MeshPool::new(&gpu.device, 1 << 20, 1 << 22, 1024),
            builder: ChunkBuilder::new(gpu, BATCH_CHUNKS),
            chunks: Vec::new(),
            queue: extent.chunks_around(centre).into(),
        }
    }

    pub fn chunks(&self) -> &[ChunkMesh] {
        &self.chunks
    }

    /// Chunks still waiting to be built.
    pub fn queued(&self) -> usize {
        self.queue.len() + if self.builder.is_busy() { self.builder.capacity() } else { 0 }
    }

    /// Advances generation without waiting: finishes the batch in flight if its counts are back,
    /// and starts the next one. Call once a frame.
    pub fn update(&mut self, gpu: &Gpu) -> Result<(), BuildError> {
        if let Some(done) = self.builder.poll(gpu, &mut self.pool) {
            self.chunks.extend(done?);
        }
        if !self.builder.is_busy() && !self.queue.is_empty() {
            let n = self.queue.len().min(self.builder.capacity());
            let batch: Vec<ChunkCoord> = self.queue.drain(..n).collect();
            self.builder.submit(gpu, &batch, DensitySource::Generate(&self.params))?;
        }
        Ok(())
    }

    /// Builds everything queued and waits for it (native).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn build_all(&mut self, gpu: &Gpu) -> Result<(), BuildError> {
        let coords: Vec<ChunkCoord> = self.queue.drain(..).collect();
        let built = self.builder.build_blocking(gpu, &mut self.pool, &coords, DensitySource::Generate(&self.params))?;
        self.chunks.extend(built);
        Ok(())
    }

    pub fn triangles(&self) -> u64 {
        self.chunks.iter().map(|c| u64::from(c.triangles())).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_is_complete_and_nearest_first() {
        let e = WorldExtent { radius: 2, rows: (-1, 1) };
        let v = e.chunks_around(ChunkCoord::new(10, 0, -3));
        assert_eq!(v.len(), 5 * 5 * 3);
        assert_eq!(v[0], ChunkCoord::new(10, 0, -3));
        let unique: std::collections::HashSet<_> = v.iter().collect();
        assert_eq!(unique.len(), v.len());
    }
}
