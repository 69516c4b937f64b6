//! The window's world files: saves through [`Saver`] (the file itself, atomic, is
//! `strata_core::save::file`), the autosave beside the world, and the world files in its folder.

pub use strata_core::save::file::*;

use super::saver::{PendingWrite, Saver, StartWrite};
use super::{Opened, SaveContext, SavedMarks, Snapshot, StorageStatus, WorldRequest, WorldStorage};
use std::path::{Path, PathBuf};
use strata_core::camera::Camera;
use strata_core::edit::brush::Brush;

impl PendingWrite for FileSave {
    fn poll(&mut self) -> Option<Result<(), String>> {
        FileSave::poll(self).map(|r| r.map_err(|e| e.to_string()))
    }
}

/// How often the window autosaves while there are unsaved edits.
pub const AUTOSAVE_SECONDS: f64 = 30.0;

/// The window's storage: the world's file, its autosave beside it, and the world files in its
/// folder to open.
pub struct DiskStorage {
    path: Option<PathBuf>,
    main: Saver<FileSave>,
    autosave: Saver<FileSave>,
    last_autosave: f64,
    error: Option<String>,
    /// An autosave newer than the world was found when it was opened.
    newer_autosave: bool,
    /// World files beside the world, refreshed now and then.
    listed: (f64, Vec<(String, String)>),
}

/// Writes the flushed world to `path` on a thread.
fn start_file(path: PathBuf, camera: Camera, brush: Brush) -> StartWrite<FileSave> {
    Box::new(move |world, _| {
        let snapshot = Snapshot::of(world, &camera, &brush);
        let bytes = snapshot.encode().map_err(|e| e.to_string())?;
        Ok((FileSave::start(path, bytes), snapshot.revisions))
    })
}

fn modified(path: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

impl DiskStorage {
    /// Storage for a world that lives at `path` (if it was opened from a file, `saved` holds
    /// what it held then).
    pub fn new(path: Option<PathBuf>, saved: SavedMarks) -> Self {
        let autosave = autosave_path(path.as_deref());
        let newer_autosave = match (path.as_deref().and_then(modified), modified(&autosave)) {
            (Some(world), Some(auto)) => auto > world,
            (None, Some(_)) => true,
            _ => false,
        };
        Self {
            path,
            main: Saver::new(saved.clone()),
            autosave: Saver::new(saved),
            last_autosave: 0.0,
            error: None,
            newer_autosave,
            listed: (f64::NEG_INFINITY, Vec::new()),
        }
    }

    /// The world files in the world's folder (or the current one).
    fn list(&self) -> Vec<(String, String)> {
        let folder = self.path.as_deref().and_then(Path::parent).filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut found: Vec<(String, String)> = std::fs::read_dir(folder)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == EXTENSION))
            .map(|p| (p.display().to_string(), p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()))
            .collect();
        let autosave = autosave_path(self.path.as_deref());
        if self.newer_autosave && !found.iter().any(|(p, _)| Path::new(p) == autosave) {
            found.push((autosave.display().to_string(), "autosave".into()));
        }
        found.sort();
        found
    }

    fn save_to(&mut self, path: PathBuf, cx: &mut SaveContext) {
        if !self.main.request(cx.world, cx.gpu, start_file(path, *cx.camera, *cx.brush)) {
            self.error = Some("a save is already on its way; try again in a moment".into());
        }
    }

    fn open(&mut self, path: PathBuf, cx: &mut SaveContext) -> Option<Opened> {
        let file = read(&path).map_err(|e| self.error = Some(e.to_string())).ok()?;
        let opened = super::open(cx.world, cx.gpu, file);
        let is_autosave = path.to_string_lossy().ends_with(&format!(".autosave.{EXTENSION}"));
        // An autosave opened is saved nowhere yet: the next Save asks where to.
        let (home, saved) =
            if is_autosave { (None, SavedMarks::default()) } else { (Some(path), SavedMarks::all_saved(cx.world.edits.store())) };
        *self = Self::new(home, saved);
        Some(opened)
    }
}

impl WorldStorage for DiskStorage {
    fn dropped(&mut self, file: eframe::egui::DroppedFileHandle) -> Option<WorldRequest> {
        Some(WorldRequest::Open(file.path().display().to_string()))
    }

    fn update(&mut self, cx: &mut SaveContext) -> Option<Opened> {
        match self.main.update(cx.world) {
            Some(Ok(())) => {
                self.error = None;
                // The world file now holds everything its autosave did.
                if !self.autosave.is_busy() {
                    let _ = std::fs::remove_file(autosave_path(self.path.as_deref()));
                    self.newer_autosave = false;
                }
            }
            Some(Err(e)) => self.error = Some(e),
            None => {}
        }
        if let Some(Err(e)) = self.autosave.update(cx.world) {
            self.error = Some(format!("the autosave failed: {e}"));
        }
        let due = cx.now - self.last_autosave >= AUTOSAVE_SECONDS;
        if due && !cx.stroking && !self.main.is_busy() && !self.main.is_saved(cx.world) && !self.autosave.is_saved(cx.world) {
            self.last_autosave = cx.now;
            let path = autosave_path(self.path.as_deref());
            self.autosave.request(cx.world, cx.gpu, start_file(path, *cx.camera, *cx.brush));
        }
        if cx.now - self.listed.0 > 2.0 {
            self.listed = (cx.now, self.list());
        }
        None
    }

    fn request(&mut self, request: WorldRequest, cx: &mut SaveContext) -> Option<Opened> {
        match request {
            WorldRequest::Save => match self.path.clone() {
                Some(p) => self.save_to(p, cx),
                None => self.error = Some("this world has no file yet: type a path under Save as".into()),
            },
            WorldRequest::SaveAs(p) => {
                let p = p.trim();
                if p.is_empty() {
                    self.error = Some("type a path to save the world to, such as cave.strata".into());
                    return None;
                }
                let mut path = PathBuf::from(p);
                if path.extension().is_none_or(|e| e != EXTENSION) {
                    path.set_extension(EXTENSION);
                }
                self.path = Some(path.clone());
                // A new place holds nothing yet.
                self.main = Saver::new(SavedMarks::default());
                self.save_to(path, cx);
            }
            WorldRequest::Open(p) => return self.open(PathBuf::from(p), cx),
            WorldRequest::OpenFile { file, .. } => {
                let opened = super::open(cx.world, cx.gpu, file);
                *self = Self::new(None, SavedMarks::default());
                return Some(opened);
            }
            WorldRequest::New(params) => {
                let opened = super::open(cx.world, cx.gpu, super::new_world(params, *cx.brush));
                *self = Self::new(None, SavedMarks::default());
                return Some(opened);
            }
            WorldRequest::Download | WorldRequest::Pick | WorldRequest::Delete(_) => {
                self.error = Some("that is for worlds in the browser; natively, use Save as and Open".into());
            }
        }
        None
    }

    fn status(&self, world: &crate::world::World) -> StorageStatus {
        let name = self.path.as_deref().map_or_else(|| "untitled".to_string(), |p| p.display().to_string());
        let autosave = autosave_path(self.path.as_deref()).display().to_string();
        StorageStatus {
            name,
            saved: self.main.is_saved(world),
            saving: self.main.is_busy(),
            error: self.error.clone(),
            autosave: Some(if self.newer_autosave { format!("{autosave} (newer than the world: open it to recover)") } else { autosave }),
            worlds: self.listed.1.clone(),
            id: None,
        }
    }
}
