//! The world: chunk coordinates, the ring of resident chunk slots that follows the camera (one box
//! per level of detail, nested, each level twice as coarse and twice as far), generating what
//! enters it in budgeted batches, nearest and in-view first, and re-meshing what the brush edits
//! (before anything else, from the editor's density cache). A mesh whose space another level
//! takes over is drawn until that level has built it, so changing levels never opens a hole, and
//! once a view is whole what a move changes is swapped in at once, so it never shows a crack.

mod budget;
pub mod build;
mod edits;
mod fade;
mod quality;
mod schedule;
pub mod strokes;
mod swap;

pub use budget::{BATCH_CHUNKS, BuildBudget, FIRST_BATCH, GpuMemory, POOL_INDICES, POOL_VERTICES};
pub use fade::Dither;
pub use quality::{FINE_BINDING, Quality};
pub use strata_core::world::{chunk, ring};

use crate::edit::{EditError, Editor, FlushFailed, FlushTicket};
use crate::gpu::{Gpu, GpuError};
use crate::mesh::pool::MeshPool;
use build::{BuildError, ChunkBuilder, ChunkMesh};
use chunk::{ChunkCoord, ChunkKey};
use ring::{RingLayout, Shells};
use std::collections::{HashMap, HashSet};
use strata_core::density::params::{ColumnBounds, DensityParams};
use strata_core::edit::store::EditStore;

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
    /// Moves of the ring drawn whole, their meshes swapped in together.
    pub swaps: u64,
    /// Waits for a swap let go (the pool full, or the camera beyond the drawn detail).
    pub let_go: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Edit(#[from] EditError),
    /// Edits are differences from the density they were made on: new parameters need a new world.
    #[error("this world has edits made on its generation parameters; changing them starts a new world (save this one first)")]
    EditsBelongToParams,
}

impl From<GpuError> for WorldError {
    fn from(e: GpuError) -> Self {
        Self::Build(e.into())
    }
}

#[derive(Clone, Debug, Default)]
struct Slot {
    /// The chunk this slot holds or is waiting for.
    key: Option<ChunkKey>,
    /// Its mesh once built (`Some` with no allocation: built, and empty), drawn.
    built: Option<ChunkMesh>,
    /// A newer mesh for the chunk, built for shells not yet swapped in: drawn from the swap.
    next: Option<ChunkMesh>,
    /// The world's edit epoch when the shown mesh's batch was submitted.
    epoch: u64,
}

/// The chunks around the camera, generated and meshed on the GPU as they come into range. The
/// world is the one owner of its generation parameters: every pass gets them from here.
pub struct World {
    params: DensityParams,
    pub layout: RingLayout,
    pub pool: MeshPool,
    pub budget: BuildBudget,
    pub stats: WorldStats,
    builder: ChunkBuilder,
    centre: Option<ChunkCoord>,
    /// The boxes of every level around the centre.
    shells: Option<Shells>,
    /// The shells the drawn meshes tile, crack-free: the last ones swapped in whole (`None`
    /// while a view fills progressively).
    drawn_shells: Option<Shells>,
    slots: Vec<Slot>,
    queue: Vec<ChunkKey>,
    /// Meshes whose space is now another level's, drawn until that level has built it, then
    /// faded out from the time they have in `.1`.
    retiring: Vec<(ChunkMesh, Option<f64>)>,
    /// Covered chunks queued or on the GPU to stand in for the finer levels while a fresh view
    /// fills (coarsest first): built, they are drawn as retiring meshes until their space is.
    stand_ins: HashSet<ChunkKey>,
    /// How long a change of level dissolves (seconds; 0: at once, as headless builds want).
    pub fade_seconds: f64,
    /// The time the fades are measured in (seconds), set by the host each frame.
    clock: f64,
    /// Chunks fading in over the meshes they replace, since when.
    fading_in: HashMap<ChunkKey, f64>,
    /// The chunks of the batch on the GPU, and the edit epoch it was submitted in.
    in_flight: Vec<ChunkKey>,
    in_flight_epoch: u64,
    /// The world's generation when that batch started: results of an older one are dropped.
    in_flight_generation: u64,
    /// Counts resets (new parameters, a world opened).
    generation: u64,
    /// Whether that batch re-meshes edited chunks.
    in_flight_edits: bool,
    /// The brush, the density cache, the edit store and undo.
    pub edits: Editor,
    /// Edited chunks in the ring waiting to be re-meshed from the density cache (first).
    remesh: Vec<ChunkCoord>,
    /// Chunks that left the ring, for the editor to save or drop.
    leaving: Vec<ChunkCoord>,
    /// Edits were made outside the full-detail box: flush them to the store when quiet.
    far_edits: bool,
    /// Counts density changes; a batch's result replaces a mesh only if it is not older.
    epoch: u64,
    /// Heightmap bounds of the chunk columns in the ring, for the empty-chunk test.
    columns: ColumnBounds,
}

impl World {
    pub fn new(gpu: &Gpu, params: DensityParams, layout: RingLayout) -> Self {
        Self::with_memory(gpu, params, layout, GpuMemory::Normal)
    }

    /// A world whose fixed GPU buffers are sized by `memory`.
    pub fn with_memory(gpu: &Gpu, params: DensityParams, layout: RingLayout, memory: GpuMemory) -> Self {
        Self {
            params,
            layout,
            pool: MeshPool::new(&gpu.device, POOL_VERTICES, POOL_INDICES, layout.slot_count() as u32),
            budget: BuildBudget::default(),
            stats: WorldStats::default(),
            builder: ChunkBuilder::new(gpu, memory.batch_chunks()),
            centre: None,
            shells: None,
            drawn_shells: None,
            slots: vec![Slot::default(); layout.slot_count()],
            queue: Vec::new(),
            retiring: Vec::new(),
            stand_ins: HashSet::new(),
            fade_seconds: 0.0,
            clock: 0.0,
            fading_in: HashMap::new(),
            in_flight: Vec::new(),
            in_flight_epoch: 0,
            in_flight_generation: 0,
            generation: 0,
            in_flight_edits: false,
            edits: Editor::with_cache(gpu, &params, memory.cache_slots()),
            remesh: Vec::new(),
            leaving: Vec::new(),
            far_edits: false,
            epoch: 0,
            columns: ColumnBounds::default(),
        }
    }

    /// The generation parameters every chunk is made from (edits are differences from them).
    pub fn params(&self) -> &DensityParams {
        &self.params
    }

    /// New generation parameters: every chunk is made again, nearest first. A world with
    /// edits refuses, since its edits belong to the parameters they were made on; use
    /// [`replace`](Self::replace) to start a new world instead.
    pub fn set_params(&mut self, gpu: &Gpu, params: DensityParams) -> Result<(), WorldError> {
        if self.edits.is_edited() {
            return Err(WorldError::EditsBelongToParams);
        }
        self.replace(gpu, params, EditStore::default());
        Ok(())
    }

    /// Becomes another world: these parameters and these edits (a world opened, or a new one).
    /// The current edits and undo history are dropped; every chunk is made again.
    pub fn replace(&mut self, gpu: &Gpu, params: DensityParams, store: EditStore) {
        self.params = params;
        self.edits.reset(gpu, &params, store);
        self.generation += 1;
        for slot in &mut self.slots {
            for a in [slot.built.take(), slot.next.take()].into_iter().flatten().filter_map(|b| b.mesh) {
                self.pool.release(a);
            }
            *slot = Slot::default();
        }
        for a in self.retiring.drain(..).filter_map(|(b, _)| b.mesh) {
            self.pool.release(a);
        }
        self.fading_in.clear();
        self.stand_ins.clear();
        self.centre = None;
        self.shells = None;
        self.drawn_shells = None;
        self.queue.clear();
        self.remesh.clear();
        self.leaving.clear();
        self.columns.clear();
    }

    /// Starts copying every edit still only on the GPU into the edit store (asynchronously):
    /// once [`flushed`](Self::flushed), the store holds every edit made before.
    pub fn flush(&mut self, gpu: &Gpu) -> FlushTicket {
        self.edits.flush(gpu)
    }

    pub fn flushed(&self, ticket: FlushTicket) -> Result<bool, FlushFailed> {
        self.edits.flushed(ticket)
    }

    /// Sets the time fades are measured in (seconds since any fixed moment).
    pub fn set_clock(&mut self, seconds: f64) {
        self.clock = seconds;
    }

    /// The built chunks with triangles, and the retiring ones still drawn.
    pub fn meshes(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.drawn().map(|(b, _)| b)
    }

    /// Whether the level-0 chunk is in the ring and built (with or without triangles; drawn, or
    /// waiting for the swap).
    pub fn is_built(&self, coord: ChunkCoord) -> bool {
        let key = ChunkKey::from(coord);
        self.shells.as_ref().is_some_and(|s| s.contains(key)) && self.slots[self.layout.slot_of(key)].latest().is_some_and(|b| b.key == key)
    }

    /// Every drawn chunk's mesh, read back (native: export and tests).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn resident_meshes(&self, gpu: &Gpu) -> Result<Vec<(ChunkKey, strata_core::mesh::Mesh)>, GpuError> {
        self.meshes().filter_map(|c| c.mesh.as_ref().map(|a| (c.key, a))).map(|(k, a)| Ok((k, self.pool.read_mesh(gpu, a)?))).collect()
    }

    /// The boxes of every level around the ring's centre, once it has one.
    pub fn shells(&self) -> Option<&Shells> {
        self.shells.as_ref()
    }

    /// How far the resident world reaches from the camera horizontally, at least (voxels).
    pub fn reach(&self) -> f32 {
        self.layout.reach()
    }

    /// Every built chunk in the ring, with or without triangles (the newest mesh of each: drawn,
    /// or waiting for the swap).
    pub fn built(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.slots.iter().filter_map(Slot::latest)
    }

    /// Chunks waiting to be generated or re-meshed, and in the batch on the GPU.
    pub fn queued(&self) -> usize {
        self.queue.len() + self.remesh.len() + self.in_flight.len()
    }

    /// Edited chunks waiting for the builder (not yet in a batch on the GPU).
    pub fn remesh_waiting(&self) -> usize {
        self.remesh.len()
    }

    /// Every chunk of the ring is built, every edit is meshed and all of it is drawn.
    pub fn is_complete(&self) -> bool {
        self.queue.is_empty()
            && self.remesh.is_empty()
            && !self.builder.is_busy()
            && self.centre.is_some()
            && self.retiring.is_empty()
            && !self.is_waiting()
    }

    /// Settled, and no change of level still dissolving: nothing changes on screen until the
    /// camera moves or the world is edited.
    pub fn is_still(&self) -> bool {
        self.is_settled() && self.fading_in.is_empty()
    }

    /// Complete, and the editor has no readback, stroke or undo still on its way.
    pub fn is_settled(&self) -> bool {
        self.is_complete() && self.leaving.is_empty() && !self.edits.is_busy()
    }

    pub fn triangles(&self) -> u64 {
        self.meshes().map(|c| u64::from(c.triangles())).sum()
    }

    /// Frees everything [`memory`](Self::memory) counts on the GPU now, for a world that is
    /// going away: a browser frees a buffer only at its next garbage collection otherwise,
    /// which GPU memory does not hurry. The world must not be stepped or drawn after.
    pub fn destroy(&self) {
        self.pool.destroy();
        self.builder.destroy();
        self.edits.destroy();
    }

    /// GPU memory by kind, in bytes.
    pub fn memory(&self) -> WorldMemory {
        let (vertices, indices, draws) = self.pool.bytes_used();
        WorldMemory {
            vertices,
            indices,
            draws,
            pool_reserved: self.pool.bytes_reserved(),
            scratch: self.builder.scratch_bytes(),
            density_cache: self.edits.stats().cache_bytes,
        }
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
    /// The editor's density cache.
    pub density_cache: u64,
}

impl WorldMemory {
    pub fn total(&self) -> u64 {
        self.pool_reserved + self.scratch + self.density_cache
    }
}
