//! The window's world files: saves through [`Saver`] (the file itself, atomic, is
//! `strata_core::save::file`), the session's autosave and the ones other sessions left, the close
//! that saves first, and the world files in its folder.

pub use strata_core::save::autosave::*;
pub use strata_core::save::file::*;

use super::saver::{PendingWrite, Saver, StartWrite};
use super::{Offer, Opened, SaveContext, SavedMarks, Snapshot, StorageStatus, WorldRequest, WorldStorage};
use std::path::{Path, PathBuf};
use std::time::SystemTime;
use strata_core::camera::Camera;
use strata_core::edit::brush::Brush;

impl PendingWrite for FileSave {
    fn poll(&mut self) -> Option<Result<(), String>> {
        FileSave::poll(self).map(|r| r.map_err(|e| e.to_string()))
    }
}

/// How often the window autosaves while there are unsaved edits.
pub const AUTOSAVE_SECONDS: f64 = 30.0;

/// The window's storage: the world's file, this session's autosave (see
/// [`strata_core::save::autosave`]), the autosaves other sessions left that it offers, and the
/// world files in its folder to open.
pub struct DiskStorage {
    path: Option<PathBuf>,
    main: Saver<FileSave>,
    autosave: Saver<FileSave>,
    autosaves: Autosaves,
    last_autosave: f64,
    error: Option<String>,
    notice: Option<String>,
    /// Autosaves another session left with work this world lacks, offered until the person
    /// opens one or sets it aside.
    waiting: Vec<Waiting>,
    /// Autosave files whose every edit the world in memory holds (this session's own, one it
    /// recovered): once the world's file holds them too, they go.
    held: Vec<PathBuf>,
    /// The window is closing and the save that lets it close has started.
    closing: bool,
    /// When the world's file was last changed as this window knows it (opened or saved here):
    /// a file changed since then was written by someone else, and is not overwritten unasked.
    known: Option<SystemTime>,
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

/// Why a save did not overwrite the world's file.
fn changed_elsewhere(path: &Path) -> String {
    format!(
        "`{}` was changed by another window or program since it was opened or saved here, so it was not overwritten: use Save as to keep this window's edits under another name",
        path.display()
    )
}

/// How long ago `when` was, in words.
fn ago(when: SystemTime) -> String {
    let seconds = SystemTime::now().duration_since(when).map_or(0, |d| d.as_secs());
    match seconds {
        0..60 => "less than a minute ago".into(),
        60..7200 => format!("{} minutes ago", seconds / 60),
        7200..172_800 => format!("{} hours ago", seconds / 3600),
        _ => format!("{} days ago", seconds / 86_400),
    }
}

impl DiskStorage {
    /// Storage for a world that lives at `path` (if it was opened from a file, `saved` holds
    /// what it held then), autosaving as `autosaves` says.
    pub fn new(path: Option<PathBuf>, saved: SavedMarks, autosaves: Autosaves) -> Self {
        Self {
            waiting: autosaves.waiting(path.as_deref()),
            known: path.as_deref().and_then(modified),
            path,
            main: Saver::new(saved.clone()),
            autosave: Saver::new(saved),
            autosaves,
            last_autosave: 0.0,
            error: None,
            notice: None,
            held: Vec::new(),
            closing: false,
            listed: (f64::NEG_INFINITY, Vec::new()),
        }
    }

    /// The window's storage at start, for the world file it was asked to open (`file`: what
    /// that held, when it exists). An autosave asked for is a recovery: it belongs to the world
    /// it was made for (or is untitled), its edits unsaved until they are saved there.
    pub fn at_start(path: Option<PathBuf>, file: Option<&super::format::WorldFile>, autosaves: Autosaves) -> Self {
        match path {
            Some(autosave) if is_autosave(&autosave) => {
                let mut storage = Self::new(world_of(&autosave), SavedMarks::default(), autosaves);
                storage.recovered(autosave);
                storage
            }
            path => Self::new(path, file.map(SavedMarks::of_file).unwrap_or_default(), autosaves),
        }
    }

    /// The world in memory was opened from `autosave`: it is offered no more, and goes once
    /// the world's file holds its edits.
    fn recovered(&mut self, autosave: PathBuf) {
        self.waiting.retain(|w| w.path != autosave);
        self.held.push(autosave);
    }

    /// This storage for another world (opened, or new): the session and its notice stay.
    fn become_world(&mut self, path: Option<PathBuf>, saved: SavedMarks) {
        let notice = self.notice.take();
        *self = Self::new(path, saved, self.autosaves.clone());
        self.notice = notice;
    }

    /// The world files in the world's folder (or the current one), autosaves left out: the
    /// ones worth opening are offered.
    fn list(&self) -> Vec<(String, String)> {
        let folder = self.path.as_deref().and_then(Path::parent).filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut found: Vec<(String, String)> = std::fs::read_dir(folder)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == EXTENSION) && !is_autosave(p))
            .map(|p| (p.display().to_string(), p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()))
            .collect();
        found.sort();
        found
    }

    /// Whether the world's file changed since this window opened or saved it (another window
    /// or program wrote it).
    fn changed_elsewhere(&self) -> bool {
        self.known.is_some() && self.path.as_deref().and_then(modified) != self.known
    }

    fn save_to(&mut self, path: PathBuf, cx: &mut SaveContext) {
        if !self.main.request(cx.world, cx.gpu, start_file(path, *cx.camera, *cx.brush)) {
            self.error = Some("a save is already on its way; try again in a moment".into());
        }
    }

    fn open(&mut self, path: PathBuf, cx: &mut SaveContext) -> Option<Opened> {
        if is_autosave(&path) {
            return self.recover(path, cx);
        }
        let file = read(&path).map_err(|e| self.error = Some(e.to_string())).ok()?;
        let opened = super::open(cx.world, cx.gpu, file);
        self.become_world(Some(path), SavedMarks::all_saved(cx.world.edits.store()));
        Some(opened)
    }

    /// Opens an autosave in place of the world: it belongs to the world it was made for (the
    /// next Save writes there), its edits unsaved until then.
    fn recover(&mut self, autosave: PathBuf, cx: &mut SaveContext) -> Option<Opened> {
        let file = read(&autosave).map_err(|e| self.error = Some(e.to_string())).ok()?;
        let opened = super::open(cx.world, cx.gpu, file);
        self.become_world(world_of(&autosave), SavedMarks::default());
        self.recovered(autosave);
        Some(opened)
    }

    fn set_aside(&mut self, autosave: PathBuf) {
        match set_aside(&autosave) {
            Ok(kept) => {
                self.waiting.retain(|w| w.path != autosave);
                self.notice = Some(format!("the autosave is kept as `{}`; open it from there whenever you like", kept.display()));
                self.listed.0 = f64::NEG_INFINITY;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Where this session autosaves the world.
    fn own_autosave(&self) -> PathBuf {
        self.autosaves.path(self.path.as_deref())
    }

    fn start_autosave(&mut self, cx: &mut SaveContext) {
        self.last_autosave = cx.now;
        let path = self.own_autosave();
        self.autosave.request(cx.world, cx.gpu, start_file(path, *cx.camera, *cx.brush));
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
                self.known = self.path.as_deref().and_then(modified);
            }
            Some(Err(e)) => self.error = Some(e),
            None => {}
        }
        match self.autosave.update(cx.world) {
            Some(Ok(())) => {
                let own = self.own_autosave();
                if !self.held.contains(&own) {
                    self.held.push(own);
                }
            }
            Some(Err(e)) => self.error = Some(format!("the autosave failed: {e}")),
            None => {}
        }
        // Once the world's file holds every edit, the autosaves this world was made of are
        // redundant (and only then: an autosave may be all there is of an edit).
        let idle = !self.main.is_busy() && !self.autosave.is_busy();
        if idle && !self.held.is_empty() && self.main.is_saved(cx.world) {
            for path in self.held.drain(..) {
                let _ = std::fs::remove_file(path);
            }
        }
        let due = cx.now - self.last_autosave >= AUTOSAVE_SECONDS;
        if due && idle && !cx.stroking && !self.main.is_saved(cx.world) && !self.autosave.is_saved(cx.world) {
            self.start_autosave(cx);
        }
        if cx.now - self.listed.0 > 2.0 {
            self.listed = (cx.now, self.list());
        }
        None
    }

    fn closing(&mut self, cx: &mut SaveContext) -> Result<bool, String> {
        if self.main.is_busy() || self.autosave.is_busy() {
            return Ok(false);
        }
        // An untitled world is kept as this session's autosave, which the next start offers; so
        // is one whose file someone else wrote meanwhile (it is not overwritten unasked).
        let to_autosave = self.path.is_none() || self.changed_elsewhere();
        if self.main.is_saved(cx.world) || (to_autosave && self.autosave.is_saved(cx.world)) {
            return Ok(true);
        }
        if std::mem::replace(&mut self.closing, true)
            && let Some(e) = &self.error
        {
            self.closing = false;
            return Err(e.clone());
        }
        self.error = None;
        match self.path.clone() {
            Some(p) if !to_autosave => self.save_to(p, cx),
            _ => self.start_autosave(cx),
        }
        Ok(false)
    }

    fn request(&mut self, request: WorldRequest, cx: &mut SaveContext) -> Option<Opened> {
        self.notice = None;
        match request {
            WorldRequest::Save => match self.path.clone() {
                Some(p) if self.changed_elsewhere() => self.error = Some(changed_elsewhere(&p)),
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
                if is_autosave(&path) {
                    self.error = Some("that name is for autosaves: choose another, such as cave.strata".into());
                    return None;
                }
                self.path = Some(path.clone());
                // A new place holds nothing yet, and neither does the autosave beside it.
                self.main = Saver::new(SavedMarks::default());
                self.autosave = Saver::new(SavedMarks::default());
                self.known = None;
                self.save_to(path, cx);
            }
            WorldRequest::Open(p) => return self.open(PathBuf::from(p), cx),
            WorldRequest::Recover(p) => return self.recover(PathBuf::from(p), cx),
            WorldRequest::SetAside(p) => self.set_aside(PathBuf::from(p)),
            WorldRequest::OpenFile { file, .. } => {
                let opened = super::open(cx.world, cx.gpu, file);
                self.become_world(None, SavedMarks::default());
                return Some(opened);
            }
            WorldRequest::New(params) => {
                let opened = super::open(cx.world, cx.gpu, super::new_world(params, *cx.brush));
                self.become_world(None, SavedMarks::default());
                return Some(opened);
            }
            WorldRequest::Download | WorldRequest::Pick | WorldRequest::Delete(_) | WorldRequest::TakeOver | WorldRequest::OpenCopy => {
                self.error = Some("that is for worlds in the browser; natively, use Save as and Open".into());
            }
        }
        None
    }

    fn status(&self, world: &crate::world::World) -> StorageStatus {
        let name = self.path.as_deref().map_or_else(|| "untitled".to_string(), |p| p.display().to_string());
        let whose = if self.path.is_some() { "this world" } else { "an untitled world" };
        let offers = self
            .waiting
            .iter()
            .map(|w| {
                let path = w.path.display().to_string();
                Offer {
                    sentence: format!("`{path}`, an autosave of {whose} from {}, holds edits that were never saved", ago(w.modified)),
                    choices: vec![
                        ("Open it".into(), WorldRequest::Recover(path.clone())),
                        ("Keep it aside".into(), WorldRequest::SetAside(path)),
                    ],
                }
            })
            .collect();
        StorageStatus {
            name,
            saved: self.main.is_saved(world),
            saving: self.main.is_busy(),
            error: self.error.clone(),
            autosave: Some(self.own_autosave().display().to_string()),
            worlds: self.listed.1.clone(),
            id: None,
            offers,
            notice: self.notice.clone(),
        }
    }
}
