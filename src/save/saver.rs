//! One save at a time, without blocking a frame: flush the GPU's edits into the store, then
//! write (a file natively, IndexedDB in the browser), then — only once the write is confirmed —
//! mark what it wrote as saved. The app runs [`Saver::update`] once a frame.

use super::SavedMarks;
use crate::edit::FlushTicket;
use crate::gpu::Gpu;
use crate::world::World;
use strata_core::world::chunk::ChunkCoord;

/// A write on its way to storage.
pub trait PendingWrite {
    /// Its outcome, once known: `Err` holds one sentence for the person.
    fn poll(&mut self) -> Option<Result<(), String>>;
}

/// Starts the write of a flushed world: the write, and the chunk revisions it makes saved.
pub type StartWrite<W> = Box<dyn FnOnce(&World, &SavedMarks) -> Result<(W, Vec<(ChunkCoord, u64)>), String>>;

enum Phase<W> {
    Flushing(FlushTicket, StartWrite<W>),
    Writing(W, Vec<(ChunkCoord, u64)>),
}

/// Saves to one place of storage, keeping its [`SavedMarks`].
pub struct Saver<W> {
    pub marks: SavedMarks,
    phase: Option<Phase<W>>,
}

impl<W: PendingWrite> Saver<W> {
    pub fn new(marks: SavedMarks) -> Self {
        Self { marks, phase: None }
    }

    pub fn is_busy(&self) -> bool {
        self.phase.is_some()
    }

    /// Whether the storage holds every edit of `world` (none waits on the GPU or in the store).
    pub fn is_saved(&self, world: &World) -> bool {
        !world.edits.has_unflushed() && self.marks.is_saved(world.edits.store())
    }

    /// Starts a save unless one is on its way (then returns false).
    pub fn request(&mut self, world: &mut World, gpu: &Gpu, start: StartWrite<W>) -> bool {
        if self.phase.is_some() {
            return false;
        }
        self.phase = Some(Phase::Flushing(world.flush(gpu), start));
        true
    }

    /// Advances the save; returns its outcome once it has one.
    pub fn update(&mut self, world: &World) -> Option<Result<(), String>> {
        match self.phase.take()? {
            Phase::Flushing(ticket, start) => match world.flushed(ticket) {
                Ok(false) => self.phase = Some(Phase::Flushing(ticket, start)),
                Ok(true) => match start(world, &self.marks) {
                    Ok((write, revisions)) => self.phase = Some(Phase::Writing(write, revisions)),
                    Err(e) => return Some(Err(e)),
                },
                Err(e) => return Some(Err(e.to_string())),
            },
            Phase::Writing(mut write, revisions) => match write.poll() {
                None => self.phase = Some(Phase::Writing(write, revisions)),
                Some(result) => {
                    if result.is_ok() {
                        self.marks.confirm(&revisions);
                    }
                    return Some(result);
                }
            },
        }
        None
    }
}
