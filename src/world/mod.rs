//! The world: chunk coordinates, the ring of resident chunk slots that follows the camera, and
//! generating what enters it in budgeted batches, nearest and in-view first.

pub mod build;
pub mod chunk;
pub mod ring;

use crate::density::params::{ColumnBounds, DensityParams};
use crate::gpu::Gpu;
use crate::mesh::pool::MeshPool;
use build::{BuildError, ChunkBuilder, ChunkMesh, DensitySource};
use chunk::{CHUNK_CELLS, ChunkCoord};
use glam::{DVec3, Vec3};
use ring::RingLayout;

/// A full queue is worked off in at most about this many batches, whatever the frame budget says.
const DRAIN_BATCHES: usize = 24;

/// The most chunks one batch may hold.
pub const BATCH_CHUNKS: usize = 64;

/// How many chunks a batch takes: grows while frames are quick, halves when one is slow, so that
/// generation adds at most `headroom` to the quickest recent frame and never stalls one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildBudget {
    pub chunks: usize,
    pub max_chunks: usize,
    /// How much longer than the quickest recent frame a frame may take (1.3: 30 % more).
    pub headroom: f32,
    /// Frames quicker than this never shrink the budget (ms).
    pub floor_ms: f32,
    /// The quickest recent frame time, slowly forgotten (ms).
    quickest_ms: f32,
}

impl Default for BuildBudget {
    fn default() -> Self {
        Self { chunks: 4, max_chunks: 32, headroom: 1.3, floor_ms: 20.0, quickest_ms: f32::INFINITY }
    }
}

impl BuildBudget {
    /// Adapts to the last frame's time.
    pub fn adapt(&mut self, last_frame_ms: f32) {
        self.quickest_ms = last_frame_ms.min(self.quickest_ms * 1.005);
        let target = (self.quickest_ms * self.headroom).max(self.floor_ms);
        if last_frame_ms > target {
            self.chunks = (self.chunks / 2).max(1);
        } else if last_frame_ms < target * 0.9 {
            self.chunks = (self.chunks + 1).min(self.max_chunks);
        }
    }
}

/// What the world has done, for the stats overlay and the flight benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldStats {
    /// Chunks that entered the ring (each takes the slot of one that left).
    pub entered: u64,
    /// Chunks sent to the GPU so far (a chunk retried after a failure counts again).
    pub generated: u64,
    /// Chunks known to be empty from the density bounds, never sent to the GPU.
    pub skipped: u64,
    /// Chunk boundaries the ring's centre has crossed.
    pub crossings: u64,
}

#[derive(Clone, Debug, Default)]
struct Slot {
    /// The chunk this slot holds or is waiting for.
    coord: Option<ChunkCoord>,
    /// Its mesh once built (`Some` with no allocation: built, and empty).
    built: Option<ChunkMesh>,
}

/// The chunks around the camera, generated and meshed on the GPU as they come into range.
pub struct World {
    pub params: DensityParams,
    pub layout: RingLayout,
    pub pool: MeshPool,
    pub budget: BuildBudget,
    pub stats: WorldStats,
    builder: ChunkBuilder,
    centre: Option<ChunkCoord>,
    slots: Vec<Slot>,
    queue: Vec<ChunkCoord>,
    /// The chunks of the batch on the GPU.
    in_flight: Vec<ChunkCoord>,
    /// Heightmap bounds of the chunk columns in the ring, for the empty-chunk test.
    columns: ColumnBounds,
}

impl World {
    pub fn new(gpu: &Gpu, params: DensityParams, layout: RingLayout) -> Self {
        Self {
            params,
            layout,
            pool: MeshPool::new(&gpu.device, 1 << 20, 1 << 22, layout.slot_count() as u32 / 2),
            budget: BuildBudget::default(),
            stats: WorldStats::default(),
            builder: ChunkBuilder::new(gpu, BATCH_CHUNKS),
            centre: None,
            slots: vec![Slot::default(); layout.slot_count()],
            queue: Vec::new(),
            in_flight: Vec::new(),
            columns: ColumnBounds::default(),
        }
    }

    /// The ring's centre for a camera: its chunk, but when the camera is high above the ground,
    /// low enough that the ground under it (down to its lowest point there) stays in the box.
    fn centre_for(&mut self, position: DVec3) -> ChunkCoord {
        let mut c = ChunkCoord::containing(position);
        if let Some((lowest, _)) = self.params.ground_range(c, &mut self.columns) {
            let ground_row = ((lowest - self.params.detail_reach) / CHUNK_CELLS as f32).floor() as i32;
            c.0.y = c.0.y.min(ground_row + self.layout.below);
        }
        c
    }

    /// Moves the ring so that it is centred on the camera: every chunk that entered is queued and
    /// takes the slot of one that left.
    pub fn follow(&mut self, position: DVec3) {
        let centre = self.centre_for(position);
        if self.centre == Some(centre) {
            return;
        }
        if let Some(old) = self.centre {
            self.stats.crossings += (centre.0 - old.0).abs().element_sum() as u64;
        }
        for coord in self.layout.entering(self.centre, centre) {
            self.stats.entered += 1;
            let slot = &mut self.slots[self.layout.slot_of(coord)];
            if let Some(a) = slot.built.take().and_then(|b| b.mesh) {
                self.pool.release(a);
            }
            slot.coord = Some(coord);
            if self.params.surely_empty(coord, &mut self.columns) {
                slot.built = Some(ChunkMesh { coord, mesh: None });
                self.stats.skipped += 1;
            } else {
                self.queue.push(coord);
            }
        }
        self.centre = Some(centre);
        let (lo, hi) = self.layout.bounds(centre);
        self.columns.retain(|&(x, z), _| (lo.x..=hi.x).contains(&x) && (lo.z..=hi.z).contains(&z));
        // Chunks that left before they were built are dropped from the queue.
        let (layout, slots) = (self.layout, &self.slots);
        self.queue.retain(|&c| slots[layout.slot_of(c)].coord == Some(c));
    }

    /// Advances generation without waiting: follows the camera, finishes the batch in flight if
    /// its counts are back, and starts the next one. Call once a frame.
    pub fn update(&mut self, gpu: &Gpu, position: DVec3, forward: Vec3) -> Result<(), BuildError> {
        self.follow(position);
        let mut full = None;
        if let Some(done) = self.builder.poll(gpu, &mut self.pool) {
            let batch = std::mem::take(&mut self.in_flight);
            let done = done.inspect_err(|_| self.requeue(batch))?;
            for chunk in done.built {
                let slot = &mut self.slots[self.layout.slot_of(chunk.coord)];
                if slot.coord == Some(chunk.coord) && slot.built.is_none() {
                    // It may have left and come back while on the GPU: then it is queued again too.
                    self.queue.retain(|&c| c != chunk.coord);
                    slot.built = Some(chunk);
                } else if let Some(a) = chunk.mesh {
                    // It left the ring while it was being built.
                    self.pool.release(a);
                }
            }
            // Chunks the full pool could not take wait for space (the panel shows why).
            self.requeue(done.unplaced);
            full = done.full;
        }
        if !self.builder.is_busy() && !self.queue.is_empty() {
            self.prioritise(position, forward);
            // However slow the frames, a long queue drains within about two dozen batches.
            let floor = self.queue.len().div_ceil(DRAIN_BATCHES);
            let n = self.queue.len().min(self.budget.chunks.max(floor)).min(self.builder.capacity());
            let batch: Vec<ChunkCoord> = self.queue.drain(self.queue.len() - n..).collect();
            if let Err(e) = self.builder.submit(gpu, &batch, DensitySource::Generate(&self.params)) {
                self.queue.extend(batch);
                return Err(e);
            }
            self.stats.generated += batch.len() as u64;
            self.in_flight = batch;
        }
        full.map_or(Ok(()), |e| Err(e.into()))
    }

    /// Queues chunks again that are still wanted, not built and not queued already.
    fn requeue(&mut self, coords: Vec<ChunkCoord>) {
        for c in coords {
            let slot = &self.slots[self.layout.slot_of(c)];
            if slot.coord == Some(c) && slot.built.is_none() && !self.queue.contains(&c) {
                self.queue.push(c);
            }
        }
    }

    /// Sorts the queue so that its end holds the nearest chunks, those in view first.
    fn prioritise(&mut self, position: DVec3, forward: Vec3) {
        let half = f64::from(CHUNK_CELLS) / 2.0;
        let key = |c: &ChunkCoord| {
            let to = (c.origin() + DVec3::splat(half) - position).as_vec3();
            let d = to.length();
            let in_view = to.dot(forward) > 0.5 * d || d < 2.0 * CHUNK_CELLS as f32;
            -(if in_view { d } else { d * 3.0 + 64.0 })
        };
        self.queue.sort_by(|a, b| key(a).total_cmp(&key(b)));
    }

    /// Builds everything the ring around `position` needs and waits for it (native).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn build_all(&mut self, gpu: &Gpu, position: DVec3) -> Result<(), BuildError> {
        let budget = self.budget;
        self.budget.chunks = self.builder.capacity();
        self.follow(position);
        let mut result = Ok(());
        while result.is_ok() && (!self.queue.is_empty() || self.builder.is_busy()) {
            result = self.update(gpu, position, Vec3::NEG_Z).and_then(|()| Ok(gpu.wait()?));
        }
        self.budget = budget;
        result?;
        Ok(gpu.finish()?)
    }

    /// The built chunks with triangles.
    pub fn meshes(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.slots.iter().filter_map(|s| s.built.as_ref()).filter(|b| b.mesh.is_some())
    }

    /// Every built chunk in the ring, with or without triangles.
    pub fn built(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.slots.iter().filter_map(|s| s.built.as_ref())
    }

    /// Chunks waiting to be generated, and in the batch on the GPU.
    pub fn queued(&self) -> usize {
        self.queue.len() + self.in_flight.len()
    }

    pub fn is_complete(&self) -> bool {
        self.queue.is_empty() && !self.builder.is_busy() && self.centre.is_some()
    }

    pub fn triangles(&self) -> u64 {
        self.meshes().map(|c| u64::from(c.triangles())).sum()
    }

    /// GPU memory by kind, in bytes.
    pub fn memory(&self) -> WorldMemory {
        let (vertices, indices, draws) = self.pool.bytes_used();
        WorldMemory { vertices, indices, draws, pool_reserved: self.pool.bytes_reserved(), scratch: self.builder.scratch_bytes() }
    }
}

/// GPU memory held by the world.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldMemory {
    pub vertices: u64,
    pub indices: u64,
    pub draws: u64,
    /// Everything the mesh pool has allocated (used or free).
    pub pool_reserved: u64,
    /// The batch builder's density and scan buffers.
    pub scratch: u64,
}

impl WorldMemory {
    pub fn total(&self) -> u64 {
        self.pool_reserved + self.scratch
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_grows_on_quick_frames_and_halves_on_slow_ones() {
        let mut b = BuildBudget::default();
        for _ in 0..10 {
            b.adapt(10.0);
        }
        assert_eq!(b.chunks, 14);
        b.adapt(40.0);
        assert_eq!(b.chunks, 7);
        // A slow machine whose frames all take 90 ms still generates: the target follows it.
        let mut slow = BuildBudget::default();
        for _ in 0..10 {
            slow.adapt(90.0);
        }
        assert!(slow.chunks > 4);
    }
}
