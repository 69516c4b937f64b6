//! The world: chunk coordinates, the ring of resident chunk slots that follows the camera (one box
//! per level of detail, nested, each level twice as coarse and twice as far), generating what
//! enters it in budgeted batches, nearest and in-view first, and re-meshing what the brush edits
//! (before anything else, from the editor's density cache). A mesh whose space another level
//! takes over is drawn until that level has built it, so changing levels never opens a hole.

pub mod build;
pub mod strokes;
pub use strata_core::world::{chunk, ring};

use crate::edit::{EditError, Editor, FlushFailed, FlushTicket};
use crate::gpu::{Gpu, GpuError};
use crate::mesh::pool::MeshPool;
use build::{BuildError, ChunkBuild, ChunkBuilder, ChunkMesh, DensitySource};
use chunk::{CHUNK_CELLS, ChunkCoord, ChunkKey};
use glam::{DVec3, Vec3};
use ring::{RingLayout, Shells};
use std::collections::HashMap;
use strata_core::density::params::{ColumnBounds, DensityParams};
use strata_core::edit::brush::Dab;
use strata_core::edit::store::EditStore;

/// A full queue is worked off in at most about this many batches, whatever the frame budget says.
const DRAIN_BATCHES: usize = 24;

/// The most chunks one batch may hold.
pub const BATCH_CHUNKS: usize = 64;

/// How much GPU memory a world's fixed buffers take: the density cache and the batch buffers
/// (the mesh pool grows with what is resident). Several instances on one page each take theirs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GpuMemory {
    /// A 64-chunk batch and 320 cache slots: about 100 MiB, the quickest to fill a ring.
    #[default]
    Normal,
    /// A 16-chunk batch and the smallest cache: about 38 MiB.
    Small,
}

impl GpuMemory {
    pub fn batch_chunks(self) -> usize {
        match self {
            Self::Normal => BATCH_CHUNKS,
            Self::Small => 16,
        }
    }

    pub fn cache_slots(self) -> u32 {
        match self {
            Self::Normal => strata_core::edit::cache::CACHE_SLOTS,
            Self::Small => crate::edit::MIN_CACHE_SLOTS,
        }
    }
}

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
    /// Its mesh once built (`Some` with no allocation: built, and empty).
    built: Option<ChunkMesh>,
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
    slots: Vec<Slot>,
    queue: Vec<ChunkKey>,
    /// Meshes whose space is now another level's, drawn until that level has built it, then
    /// faded out from the time they have in `.1`.
    retiring: Vec<(ChunkMesh, Option<f64>)>,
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
            pool: MeshPool::new(&gpu.device, 1 << 20, 1 << 22, layout.slot_count() as u32),
            budget: BuildBudget::default(),
            stats: WorldStats::default(),
            builder: ChunkBuilder::new(gpu, memory.batch_chunks()),
            centre: None,
            shells: None,
            slots: vec![Slot::default(); layout.slot_count()],
            queue: Vec::new(),
            retiring: Vec::new(),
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
            if let Some(a) = slot.built.take().and_then(|b| b.mesh) {
                self.pool.release(a);
            }
            *slot = Slot::default();
        }
        for a in self.retiring.drain(..).filter_map(|(b, _)| b.mesh) {
            self.pool.release(a);
        }
        self.fading_in.clear();
        self.centre = None;
        self.shells = None;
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

    /// The ring's centre for a camera: its chunk; without coarse levels, when the camera is high
    /// above the ground, low enough that the ground under it (down to its lowest point there)
    /// stays in the box (with them, coarser levels show it).
    fn centre_for(&mut self, position: DVec3) -> ChunkCoord {
        let mut c = ChunkCoord::containing(position);
        if self.layout.coarse_levels > 0 {
            return c;
        }
        if let Some((lowest, _)) = self.params.ground_range(c, &mut self.columns) {
            let ground_row = ((lowest - self.params.detail_reach) / CHUNK_CELLS as f32).floor() as i32;
            c.0.y = c.0.y.min(ground_row + self.layout.below);
        }
        c
    }

    /// Moves the ring so that it is centred on the camera: every chunk that entered takes the
    /// slot of one that left and is queued if it is drawn; chunks that another level now draws,
    /// or whose seams changed, are retired or queued again.
    pub fn follow(&mut self, position: DVec3) {
        let centre = self.centre_for(position);
        if self.centre == Some(centre) {
            return;
        }
        if let Some(old) = self.centre {
            self.stats.crossings += (centre.0 - old.0).abs().element_sum() as u64;
        }
        let shells = self.layout.shells(centre);
        for key in shells.entering(self.shells.as_ref()) {
            self.stats.entered += 1;
            let slot = &mut self.slots[self.layout.slot_of(key)];
            self.retiring.extend(slot.built.take().filter(|b| b.mesh.is_some()).map(|b| (b, None)));
            if let Some(old) = slot.key.replace(key)
                && old.level == 0
            {
                self.leaving.push(old.coord);
            }
            slot.epoch = 0;
        }
        self.centre = Some(centre);
        // Every held chunk, entered or staying: drawn ones need a mesh with today's seams,
        // covered ones give theirs up (drawn until the finer chunks are built).
        for i in 0..self.slots.len() {
            let Some(key) = self.slots[i].key else { continue };
            if !shells.shows(key) {
                self.retiring.extend(self.slots[i].built.take().filter(|b| b.mesh.is_some()).map(|b| (b, None)));
            } else if self.slots[i].built.as_ref().is_none_or(|b| b.seams != shells.seams(key)) {
                self.schedule(key, &shells);
            }
        }
        let boxes: Vec<_> = (0..shells.levels()).map(|l| shells.bounds(l)).collect();
        self.columns.retain(|&(level, x, z), _| {
            boxes.get(level as usize).is_some_and(|(lo, hi)| (lo.x..=hi.x).contains(&x) && (lo.z..=hi.z).contains(&z))
        });
        // Chunks no longer drawn are dropped from the queues.
        self.queue.retain(|&k| shells.shows(k));
        self.remesh.retain(|&c| shells.shows(c.into()));
        self.shells = Some(shells);
    }

    /// Queues a drawn chunk for building: edited level-0 chunks are re-meshed from the density
    /// cache; chunks the bounds prove empty, and ones buried deep under the ground (where no cave
    /// can open, at the levels that carve caves), are built at once with no GPU work and no
    /// triangles (unless edits lie under them).
    fn schedule(&mut self, key: ChunkKey, shells: &Shells) {
        if key.level == 0 && self.edits.has_edits(key.coord) {
            self.queue_remesh(key.coord);
        } else if !(key.level > 0 && self.edits.stored_under(key))
            && (self.params.surely_empty(key, &mut self.columns) || self.params.buried(key, &mut self.columns))
        {
            let slot = &mut self.slots[self.layout.slot_of(key)];
            if let Some(a) = slot.built.replace(ChunkMesh { key, seams: shells.seams(key), mesh: None }).and_then(|b| b.mesh) {
                self.pool.release(a);
            }
            self.stats.skipped += 1;
        } else if !self.queue.contains(&key) {
            self.queue.push(key);
        }
    }

    /// Whether the space of a chunk (drawn, covered, or outside its box) is drawn by built
    /// chunks of the levels that now own it.
    fn space_built(&self, key: ChunkKey) -> bool {
        let Some(shells) = &self.shells else { return true };
        if shells.shows(key) {
            self.slots[self.layout.slot_of(key)].built.as_ref().is_some_and(|b| b.key == key)
        } else if shells.contains(key) {
            key.children().all(|child| self.space_built(child))
        } else if key.level + 1 < shells.levels() {
            self.space_built(key.parent())
        } else {
            true
        }
    }

    /// Retired meshes whose space is built again start fading out; those done are released.
    fn release_retired(&mut self) {
        let mut retiring = std::mem::take(&mut self.retiring);
        for (b, since) in &mut retiring {
            if since.is_none() && self.space_built(b.key) {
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

    /// Sets the time fades are measured in (seconds since any fixed moment).
    pub fn set_clock(&mut self, seconds: f64) {
        self.clock = seconds;
    }

    /// Coarse chunks whose samples a newly stored edit falls on are built again, with it.
    fn restore_coarse(&mut self, stored: Vec<ChunkCoord>) {
        let Some(shells) = self.shells.take() else { return };
        let mut wanted = Vec::new();
        for coord in stored {
            for level in 1..shells.levels() {
                let size = CHUNK_CELLS as i32;
                let centre = ChunkCoord((coord.0 * size).div_euclid(glam::IVec3::splat(size << level)));
                for around in ChunkCoord::all_in(centre.0 - glam::IVec3::ONE, centre.0 + glam::IVec3::ONE) {
                    let key = ChunkKey::new(level, around);
                    if shells.shows(key) && key.over_level0(coord) && !wanted.contains(&key) {
                        wanted.push(key);
                    }
                }
            }
        }
        for key in wanted {
            self.schedule(key, &shells);
        }
        self.shells = Some(shells);
    }

    /// Whether a level-0 chunk is in the ring.
    fn holds(&self, coord: ChunkCoord) -> bool {
        self.slots[self.layout.slot_of(coord.into())].key == Some(coord.into())
    }

    /// Chunks whose density changed: those in the ring are re-meshed before anything else;
    /// coarser levels show the rest once it is stored.
    fn changed(&mut self, coords: Vec<ChunkCoord>) {
        if coords.is_empty() {
            return;
        }
        self.epoch += 1;
        let (held, far): (Vec<ChunkCoord>, Vec<ChunkCoord>) = coords.into_iter().partition(|&c| self.holds(c));
        self.far_edits |= !far.is_empty();
        for c in held {
            self.queue.retain(|&q| q != c.into());
            self.queue_remesh(c);
        }
    }

    fn queue_remesh(&mut self, coord: ChunkCoord) {
        if !self.remesh.contains(&coord) {
            self.remesh.push(coord);
        }
    }

    /// A batch is on the GPU now.
    fn started(&mut self, batch: Vec<ChunkKey>, edits: bool) {
        self.in_flight = batch;
        self.in_flight_epoch = self.epoch;
        self.in_flight_generation = self.generation;
        self.in_flight_edits = edits;
    }

    /// Applies one brush dab; the chunks it touched are re-meshed by the next
    /// [`update`](Self::update)s, the old meshes drawn until the new ones are placed.
    pub fn dab(&mut self, gpu: &Gpu, dab: &Dab) -> Result<(), EditError> {
        let touched = self.edits.dab(gpu, dab)?;
        self.changed(touched);
        Ok(())
    }

    /// Advances generation without waiting: follows the camera, finishes the batch in flight if
    /// its counts are back, and starts the next one. Call once a frame.
    pub fn update(&mut self, gpu: &Gpu, position: DVec3, forward: Vec3) -> Result<(), WorldError> {
        self.follow(position);
        // No edit is on its way to the screen: the editor may do its deferred work.
        let quiet = self.remesh.is_empty() && !self.in_flight_edits;
        let leaving = std::mem::take(&mut self.leaving);
        self.edits.release(gpu, &leaving);
        let mut full = None;
        if let Some(done) = self.builder.poll(gpu, &mut self.pool) {
            let batch = std::mem::take(&mut self.in_flight);
            self.in_flight_edits = false;
            let done = done.inspect_err(|_| self.requeue(batch))?;
            let stale = self.in_flight_generation != self.generation;
            for chunk in done.built {
                if stale {
                    // Made from another world's parameters or edits.
                    if let Some(a) = chunk.mesh {
                        self.pool.release(a);
                    }
                    continue;
                }
                let key = chunk.key;
                let wanted = self.shells.as_ref().filter(|s| s.shows(key)).map(|s| s.seams(key));
                let slot = &mut self.slots[self.layout.slot_of(key)];
                if slot.key == Some(key) && slot.epoch <= self.in_flight_epoch && wanted.is_some() {
                    let stale_seams = wanted != Some(chunk.seams);
                    // A chunk new here fades in over the meshes of the level it replaces.
                    let new_here = slot.built.as_ref().is_none_or(|b| b.key != key);
                    if new_here && self.fade_seconds > 0.0 && self.retiring.iter().any(|(r, _)| overlaps(r.key, key)) {
                        self.fading_in.insert(key, self.clock);
                    }
                    // The old mesh was drawn until now.
                    if let Some(a) = slot.built.replace(chunk).and_then(|b| b.mesh) {
                        self.pool.release(a);
                    }
                    slot.epoch = self.in_flight_epoch;
                    // It may have left and come back while on the GPU, or its neighbours changed
                    // level: then it is queued again, with the seams it needs now.
                    if !stale_seams {
                        self.queue.retain(|&c| c != key);
                    } else if let Some(shells) = self.shells.take() {
                        self.schedule(key, &shells);
                        self.shells = Some(shells);
                    }
                } else if let Some(a) = chunk.mesh {
                    // It left the ring while it was being built, or a newer mesh is shown.
                    self.pool.release(a);
                }
            }
            // Chunks the full pool could not take wait for space (the panel shows why).
            if !stale {
                self.requeue(done.unplaced);
            }
            full = done.full;
        }
        self.release_retired();
        if !self.builder.is_busy() && !self.remesh.is_empty() {
            self.submit_remesh(gpu)?;
        }
        // After the edits' batch: the editor's saves and undo references queue behind it; what an
        // undo changed is re-meshed from the next frame.
        let changed = self.edits.poll(gpu, quiet)?;
        self.changed(changed);
        let stored = self.edits.take_stored();
        self.restore_coarse(stored);
        // Edits beyond the full-detail box reach the coarse levels through the store.
        if self.far_edits && !self.edits.is_busy() {
            self.far_edits = false;
            self.edits.flush(gpu);
        }
        if !self.builder.is_busy() && !self.queue.is_empty() {
            self.prioritise(position, forward);
            // However slow the frames, a long queue drains within about two dozen batches.
            let floor = self.queue.len().div_ceil(DRAIN_BATCHES);
            let n = self.queue.len().min(self.budget.chunks.max(floor)).min(self.builder.capacity());
            let batch: Vec<ChunkKey> = self.queue.drain(self.queue.len() - n..).collect();
            let patches = match self.coarse_patches(&batch) {
                Ok(p) => p,
                Err(e) => {
                    self.queue.extend(batch);
                    return Err(e.into());
                }
            };
            let source = DensitySource::Patched { params: &self.params, patches: &patches };
            if let Err(e) = self.builder.submit(gpu, &self.with_seams(&batch), source) {
                self.queue.extend(batch);
                return Err(e.into());
            }
            self.stats.generated += batch.len() as u64;
            self.started(batch, false);
        }
        full.map_or(Ok(()), |e| Err(BuildError::from(e).into()))
    }

    /// Starts a batch re-meshing edited chunks from their density cache slots.
    fn submit_remesh(&mut self, gpu: &Gpu) -> Result<(), WorldError> {
        let n = self.remesh.len().min(self.builder.capacity());
        let batch: Vec<ChunkCoord> = self.remesh.drain(..n).collect();
        let slots = match self.edits.slots_for(gpu, &batch) {
            Ok(slots) => slots,
            Err(e) => {
                self.remesh.splice(0..0, batch);
                // A full cache frees up as its saves land: try again next frame.
                return if matches!(e, EditError::CacheFull(_)) { Ok(()) } else { Err(e.into()) };
            }
        };
        let source = DensitySource::Slots { buffer: self.edits.cache_buffer(), slots: &slots };
        let keys: Vec<ChunkKey> = batch.iter().map(|&c| c.into()).collect();
        if let Err(e) = self.builder.submit(gpu, &self.with_seams(&keys), source) {
            self.remesh.splice(0..0, batch);
            return Err(e.into());
        }
        self.started(keys, true);
        Ok(())
    }

    /// The stored edits under a batch's coarse chunks, as the batch's sample index and bits.
    fn coarse_patches(&self, batch: &[ChunkKey]) -> Result<Vec<[u32; 2]>, EditError> {
        let mut out = Vec::new();
        for (i, &key) in (0u32..).zip(batch) {
            if key.level > 0 && self.edits.stored_under(key) {
                out.extend(self.edits.coarse_patch(key)?.into_iter().map(|(s, bits)| [i * chunk::SAMPLES_PER_CHUNK + s, bits]));
            }
        }
        Ok(out)
    }

    /// The chunks with the seams their neighbours' levels ask for now.
    fn with_seams(&self, keys: &[ChunkKey]) -> Vec<ChunkBuild> {
        let seams = |k: ChunkKey| self.shells.as_ref().map_or(0, |s| s.seams(k));
        keys.iter().map(|&key| ChunkBuild { key, seams: seams(key) }).collect()
    }

    /// Queues chunks again that are still drawn and not queued already: edited ones for
    /// re-meshing, the rest for generation if not built.
    fn requeue(&mut self, keys: Vec<ChunkKey>) {
        for key in keys {
            let slot = &self.slots[self.layout.slot_of(key)];
            if slot.key != Some(key) || !self.shells.as_ref().is_some_and(|s| s.shows(key)) {
                continue;
            }
            if key.level == 0 && self.edits.has_edits(key.coord) {
                self.queue_remesh(key.coord);
            } else if slot.built.is_none() && !self.queue.contains(&key) {
                self.queue.push(key);
            }
        }
    }

    /// Sorts the queue so that its end holds the nearest chunks, those in view first.
    fn prioritise(&mut self, position: DVec3, forward: Vec3) {
        let key = |c: &ChunkKey| {
            let to = (c.origin() + DVec3::splat(c.size() / 2.0) - position).as_vec3();
            let d = to.length();
            let in_view = to.dot(forward) > 0.5 * d || d < 2.0 * c.size() as f32;
            -(if in_view { d } else { d * 3.0 + 64.0 })
        };
        self.queue.sort_by(|a, b| key(a).total_cmp(&key(b)));
    }

    /// Builds everything the ring around `position` needs and waits for it (native).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn build_all(&mut self, gpu: &Gpu, position: DVec3) -> Result<(), WorldError> {
        let budget = self.budget;
        self.budget.chunks = self.builder.capacity();
        self.follow(position);
        let mut result = Ok(());
        while result.is_ok() && !self.is_settled() {
            result = self.update(gpu, position, Vec3::NEG_Z).and_then(|()| Ok(gpu.wait()?));
        }
        self.budget = budget;
        result?;
        Ok(gpu.finish()?)
    }

    /// Applies scripted strokes and waits for their readbacks (native); the chunks are re-meshed
    /// by the next updates.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn apply_strokes(&mut self, gpu: &Gpu, strokes: &[crate::edit::script::ScriptedStroke]) -> Result<(), EditError> {
        let touched = crate::edit::script::apply(gpu, &mut self.edits, strokes)?;
        self.changed(touched);
        Ok(())
    }

    /// The built chunks with triangles, and the retiring ones still drawn.
    pub fn meshes(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.drawn().map(|(b, _)| b)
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

    /// Whether the level-0 chunk is in the ring and built (with or without triangles).
    pub fn is_built(&self, coord: ChunkCoord) -> bool {
        let key = ChunkKey::from(coord);
        self.shells.as_ref().is_some_and(|s| s.contains(key))
            && self.slots[self.layout.slot_of(key)].built.as_ref().is_some_and(|b| b.key == key)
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

    /// Every built chunk in the ring, with or without triangles.
    pub fn built(&self) -> impl Iterator<Item = &ChunkMesh> {
        self.slots.iter().filter_map(|s| s.built.as_ref())
    }

    /// Chunks waiting to be generated or re-meshed, and in the batch on the GPU.
    pub fn queued(&self) -> usize {
        self.queue.len() + self.remesh.len() + self.in_flight.len()
    }

    /// Edited chunks waiting for the builder (not yet in a batch on the GPU).
    pub fn remesh_waiting(&self) -> usize {
        self.remesh.len()
    }

    /// Every chunk of the ring is built and every edit is meshed.
    pub fn is_complete(&self) -> bool {
        self.queue.is_empty() && self.remesh.is_empty() && !self.builder.is_busy() && self.centre.is_some() && self.retiring.is_empty()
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
fn overlaps(a: ChunkKey, b: ChunkKey) -> bool {
    let (a0, b0) = (a.origin(), b.origin());
    let (a1, b1) = (a0 + DVec3::splat(a.size()), b0 + DVec3::splat(b.size()));
    a0.cmplt(b1).all() && b0.cmplt(a1).all()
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
