//! Worlds that last: the world file format (shared by the native file and the browser's
//! storage), what a save has still to write, and the saving itself — atomically to a file
//! natively, into IndexedDB in the browser.
//!
//! A save never blocks a frame and never loses an edit: it flushes the edits still only on the
//! GPU into the edit store (asynchronously), then writes; a chunk counts as saved only once its
//! write is confirmed (the file renamed into place, the IndexedDB transaction complete).

pub use strata_core::save::format;
pub mod saver;
pub mod screenshot;

#[cfg(target_arch = "wasm32")]
pub mod browser;
#[cfg(not(target_arch = "wasm32"))]
pub mod file;
#[cfg(target_arch = "wasm32")]
mod idb;
#[cfg(target_arch = "wasm32")]
mod lock;

use crate::world::World;
use eframe::egui;
use format::{CameraPose, WorldFile, WorldHeader};
use std::collections::HashMap;
use strata_core::camera::Camera;
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::Brush;
use strata_core::edit::store::{ChunkPatch, EditStore};
use strata_core::world::chunk::ChunkCoord;

/// What a save writes: the header, every edited chunk, and the revision each chunk had (to
/// confirm once the write has landed).
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub header: WorldHeader,
    pub chunks: Vec<(ChunkCoord, ChunkPatch)>,
    pub revisions: Vec<(ChunkCoord, u64)>,
}

impl Snapshot {
    /// The world's edit store as it is now, with its camera and brush. Take it once a
    /// [`World::flush`] has landed, so that it holds every edit.
    pub fn of(world: &World, camera: &Camera, brush: &Brush) -> Self {
        Self::new(world.params(), world.edits.store(), CameraPose::of(camera), *brush)
    }

    pub fn new(params: &DensityParams, store: &EditStore, camera: CameraPose, brush: Brush) -> Self {
        Self {
            header: WorldHeader { params: *params, camera, brush },
            chunks: store.iter().map(|(c, p)| (c, p.clone())).collect(),
            revisions: store.revisions().collect(),
        }
    }

    /// The world file's bytes.
    pub fn encode(&self) -> Result<Vec<u8>, format::EncodeError> {
        format::encode(&self.header, self.chunks.iter().map(|(c, p)| (*c, p)))
    }
}

/// What a person asks of the world's storage (the panel, shortcuts, dropped files).
#[derive(Clone, Debug, PartialEq)]
pub enum WorldRequest {
    /// Save where the world lives (natively, asks for a path the first time).
    Save,
    /// Save to this path (native) and live there from now on.
    SaveAs(String),
    /// Open the world at this path (native) or with this id (browser).
    Open(String),
    /// Open a world file already read and checked (a host handed it over).
    OpenFile { name: String, file: WorldFile },
    /// Download the world as a file (browser).
    Download,
    /// Pick a world file to open (browser: the file chooser).
    Pick,
    /// A new world with these generation parameters and no edits (natively: untitled).
    New(DensityParams),
    /// Forget a saved world (browser).
    Delete(String),
    /// Open an autosave another session left (native): the edits it holds come back, unsaved,
    /// in the world it belongs to.
    Recover(String),
    /// Keep an autosave as a world file of its own and offer it no more (native).
    SetAside(String),
    /// Ask the tab that edits this world to hand it over (browser).
    TakeOver,
    /// Go on with the world as shown, as a new world of its own (browser).
    OpenCopy,
}

impl WorldRequest {
    /// Whether acting on it replaces the world in memory (so unsaved edits would go).
    pub fn replaces_world(&self) -> bool {
        matches!(self, Self::Open(_) | Self::OpenFile { .. } | Self::Pick | Self::New(_) | Self::Recover(_))
    }
}

/// Something the person decides: a sentence, and the choices the panel shows as buttons.
#[derive(Clone, Debug, PartialEq)]
pub struct Offer {
    pub sentence: String,
    pub choices: Vec<(String, WorldRequest)>,
}

/// Where saving stands, for the panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StorageStatus {
    /// The world's name (its file, or its name in the browser's list).
    pub name: String,
    /// Its id in the browser's storage, once it is stored there (a link can name it).
    pub id: Option<String>,
    /// Every edit is in storage.
    pub saved: bool,
    pub saving: bool,
    /// The last failure, in one sentence; cleared by the next successful save.
    pub error: Option<String>,
    /// Where autosaves go and whether one is newer than the world.
    pub autosave: Option<String>,
    /// Saved worlds to open: `(id, name)` (browser: its list; native: world files beside this one).
    pub worlds: Vec<(String, String)>,
    /// What waits on the person's choice (natively, autosaves with work the world lacks).
    pub offers: Vec<Offer>,
    /// Said once, not an error (where an autosave was moved aside).
    pub notice: Option<String>,
}

/// The world opened by a request: the camera and brush it was saved with.
pub struct Opened {
    pub camera: Camera,
    pub brush: Brush,
}

/// What the app's storage works on, once a frame.
pub struct SaveContext<'a> {
    pub world: &'a mut World,
    pub gpu: &'a crate::gpu::Gpu,
    pub camera: &'a Camera,
    pub brush: &'a Brush,
    /// Seconds since the app started.
    pub now: f64,
    /// A stroke is being drawn (autosaves wait for it to end).
    pub stroking: bool,
}

/// The app's storage: world files natively ([`file::DiskStorage`]), IndexedDB in the browser.
pub trait WorldStorage {
    /// Advances saves and starts the autosaves that are due; a world that finished opening
    /// (a file read asynchronously) comes back.
    fn update(&mut self, cx: &mut SaveContext) -> Option<Opened>;
    /// A file dropped on the window: what to do with it, now or (browser) once it is read.
    fn dropped(&mut self, file: egui::DroppedFileHandle) -> Option<WorldRequest>;
    /// Acts on a request; an opened world's camera and brush come back.
    fn request(&mut self, request: WorldRequest, cx: &mut SaveContext) -> Option<Opened>;
    fn status(&self, world: &World) -> StorageStatus;
    /// The window is closing: writes what is not saved yet, and lets a save in flight finish.
    /// `Ok(true)` once nothing is left to write; `Err` holds one sentence when a write failed.
    /// Storage that a host or the page guards itself has nothing to do.
    fn closing(&mut self, _cx: &mut SaveContext) -> Result<bool, String> {
        Ok(true)
    }
    /// The frame has ended: nothing changes the world until the next one.
    fn end_frame(&mut self, _world: &World) {}
    /// The app's context, to ask for a frame when something lands between frames (storage that
    /// works asynchronously: the browser's).
    fn wake_with(&mut self, _ctx: egui::Context) {}
    /// Whether it writes unsaved edits by itself once they are due (autosave), which an idle
    /// app must wake for.
    fn autosaves(&self) -> bool {
        true
    }
    /// Why the world may not be edited here now (another tab edits it), in one sentence.
    fn read_only(&self) -> Option<&str> {
        None
    }
}

/// A world kept only in memory, for a host that saves and loads it itself (an embedded
/// instance, through its handle). World files handed to it open.
#[derive(Debug, Default)]
pub struct HostStorage {
    error: Option<String>,
}

impl WorldStorage for HostStorage {
    fn update(&mut self, _: &mut SaveContext) -> Option<Opened> {
        None
    }

    fn dropped(&mut self, _: egui::DroppedFileHandle) -> Option<WorldRequest> {
        self.error = Some("this page keeps its world itself: open files through the page".into());
        None
    }

    fn request(&mut self, request: WorldRequest, cx: &mut SaveContext) -> Option<Opened> {
        match request {
            WorldRequest::OpenFile { file, .. } => {
                self.error = None;
                Some(open(cx.world, cx.gpu, file))
            }
            _ => {
                self.error = Some("this page keeps its world itself: save and open it through the page".into());
                None
            }
        }
    }

    fn autosaves(&self) -> bool {
        false
    }

    fn status(&self, world: &World) -> StorageStatus {
        StorageStatus { name: "embedded world".into(), saved: !world.edits.is_edited(), error: self.error.clone(), ..Default::default() }
    }
}

pub use strata_core::save::format::new_world;

/// Opens a world into `world`: its parameters and edits replace the current ones. Returns the
/// camera and brush it was saved with.
pub fn open(world: &mut World, gpu: &crate::gpu::Gpu, file: WorldFile) -> Opened {
    world.replace(gpu, file.header.params, EditStore::from_chunks(file.chunks));
    Opened { camera: file.header.camera.camera(), brush: file.header.brush }
}

/// Which revision of each chunk a place of storage is known to hold: a chunk whose store
/// revision differs still has to be written there (or deleted, if the store no longer holds
/// it). Marks change only when a write is confirmed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SavedMarks {
    confirmed: HashMap<ChunkCoord, u64>,
}

impl SavedMarks {
    /// Everything in `store` is saved (it was just read from storage).
    pub fn all_saved(store: &EditStore) -> Self {
        Self { confirmed: store.revisions().collect() }
    }

    /// What storage holds once `file` was read from it.
    pub fn of_file(file: &WorldFile) -> Self {
        Self::all_saved(&EditStore::from_chunks(file.chunks.clone()))
    }

    /// The chunks still to write: `(chunk, revision, patch)`, `None` for a chunk to delete.
    pub fn pending<'a>(&self, store: &'a EditStore) -> Vec<(ChunkCoord, u64, Option<&'a ChunkPatch>)> {
        store
            .revisions()
            .filter(|(c, r)| self.confirmed.get(c) != Some(r))
            .filter_map(|(c, r)| match store.get(c) {
                Some(p) => Some((c, r, Some(p))),
                // Removed before it was ever saved: nothing to delete.
                None => self.confirmed.contains_key(&c).then_some((c, r, None)),
            })
            .collect()
    }

    /// Whether `store` has nothing left to write here.
    pub fn is_saved(&self, store: &EditStore) -> bool {
        self.pending(store).is_empty()
    }

    /// Writes of these revisions were confirmed.
    pub fn confirm(&mut self, written: &[(ChunkCoord, u64)]) {
        self.confirmed.extend(written.iter().copied());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_core::density::params::DensityParams;

    fn patch(seed: u32) -> ChunkPatch {
        let generated = DensityParams::terrain(seed).chunk_field(ChunkCoord::new(0, 0, 0));
        let mut edited = generated.clone();
        edited[100] += 1.0;
        ChunkPatch::diff(&edited, &generated)
    }

    #[test]
    fn a_chunk_is_pending_until_the_write_of_its_latest_revision_is_confirmed() {
        let (a, b) = (ChunkCoord::new(0, 0, 0), ChunkCoord::new(1, 0, 0));
        let mut store = EditStore::default();
        let mut marks = SavedMarks::default();
        store.insert(a, patch(1));
        store.insert(b, patch(2));
        let pending = marks.pending(&store);
        assert_eq!(pending.len(), 2);
        // A write of a's first revision is confirmed after a was edited again: still pending.
        let first: Vec<(ChunkCoord, u64)> = pending.iter().map(|&(c, r, _)| (c, r)).collect();
        store.insert(a, patch(3));
        marks.confirm(&first);
        assert_eq!(marks.pending(&store).iter().map(|p| p.0).collect::<Vec<_>>(), vec![a]);
        // Undone to the generated density, a saved chunk must be deleted from storage.
        store.insert(b, ChunkPatch::unchanged());
        let mut pending: Vec<(ChunkCoord, bool)> = marks.pending(&store).iter().map(|&(c, _, p)| (c, p.is_some())).collect();
        pending.sort_by_key(|(c, _)| c.0.x);
        assert_eq!(pending, vec![(a, true), (b, false)]);
        let all: Vec<(ChunkCoord, u64)> = marks.pending(&store).iter().map(|&(c, r, _)| (c, r)).collect();
        marks.confirm(&all);
        assert!(marks.is_saved(&store));
        // A chunk made and undone between two saves needs nothing.
        let c = ChunkCoord::new(5, 0, 0);
        store.insert(c, patch(4));
        store.insert(c, ChunkPatch::unchanged());
        assert!(marks.is_saved(&store));
        assert!(SavedMarks::all_saved(&store).is_saved(&store));
    }
}
