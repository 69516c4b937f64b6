//! What a host sees of the app: how it is hosted, the [`Command`]s it sends (answered through
//! [`Reply`]s), the [`FrameReport`] it hears after every frame, and the storage's requests
//! (saving, opening) the app serves each frame.

use super::{Close, StrataApp};
use crate::gpu::{DeviceErrors, Gpu};
use crate::render::Camera;
use crate::render::scale::RenderScale;
use crate::save::screenshot;
use crate::save::{SaveContext, Snapshot, WorldRequest, format};
use crate::scene::Scene;
use crate::ui::PanelChoice;
use crate::world::strokes::ScriptRun;
use eframe::egui;
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::{Brush, Dab};
use strata_core::edit::script::ScriptedStroke;
use strata_core::edit::store::ChunkPatch;
use strata_core::material::Material;
use strata_core::motion::MotionMode;
use strata_core::world::chunk::ChunkCoord;

/// How the app is hosted: what it shows and who hears about its frames.
pub struct Hosting {
    /// The side panel (stats, brush, world).
    pub panel: PanelChoice,
    pub render_scale: RenderScale,
    pub sink: Option<FrameSink>,
    /// The errors of a device the app shares with others (a page's instances share one); `None`
    /// when eframe's device is the app's own.
    pub shared_device: Option<DeviceErrors>,
}

impl Default for Hosting {
    fn default() -> Self {
        Self { panel: PanelChoice::Auto, render_scale: RenderScale::Auto, sink: None, shared_device: None }
    }
}

/// Hears the [`FrameReport`] after every frame.
pub type FrameSink = Box<dyn FnMut(&FrameReport)>;

/// How a [`Command`] ended: `Err` holds one sentence for the person.
pub type Reply<T> = Box<dyn FnOnce(Result<T, String>)>;

/// A frame as RGBA8 (sRGB) rows, top first.
#[derive(Clone, Debug, PartialEq)]
pub struct Screenshot {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// A person in a shared world, as the host hears of them: drawn over the view as a marker.
#[derive(Clone, Debug, PartialEq)]
pub struct PeerMarker {
    pub name: String,
    /// sRGB.
    pub colour: [u8; 3],
    pub position: glam::DVec3,
    /// Where their brush points, when it is on the terrain.
    pub cursor: Option<glam::DVec3>,
}

/// The world is shared through a server: the host (its live connection) sends the person's
/// dabs and takes their undo and redo to the server, and tells the app who is here and how the
/// connection is, in words for the panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sharing {
    pub status: String,
    pub peers: Vec<PeerMarker>,
    /// False for a view link: the brush does nothing and says why.
    pub can_edit: bool,
}

/// What a host asks of the app; each is acted on at the next frame, and those with a reply
/// answer once done.
pub enum Command {
    /// Moves the camera and/or turns it (yaw and pitch in radians); what is left out stays.
    Camera { position: Option<glam::DVec3>, look: Option<(f32, f32)> },
    /// The brush, and what its paint mode lays down (`None`: as it was).
    Brush(Brush, Option<Material>),
    /// New generation parameters (refused once the world has edits: they belong to the old ones).
    Params(DensityParams, Reply<()>),
    /// Scripted strokes; answered once they are applied and re-meshed.
    Strokes(Vec<ScriptedStroke>, Reply<()>),
    /// The next frame's terrain view.
    Screenshot(Reply<Screenshot>),
    /// The world file's bytes, with every edit flushed from the GPU first.
    Save(Reply<Vec<u8>>),
    /// Opens a world file's bytes in place of the world; refused while the world has edits
    /// that are not saved, unless `discard_unsaved`.
    Open { bytes: Vec<u8>, discard_unsaved: bool, reply: Reply<()> },
    /// A shared world's authoritative chunks: each becomes its generated density with this
    /// patch, over whatever was drawn (`Editor::adopt`).
    Adopt(Vec<(ChunkCoord, ChunkPatch)>),
    /// The world is shared (or, with `None`, no longer): see [`Sharing`].
    Sharing(Option<Sharing>),
    /// Take over the world another tab edits, or go on with a copy of it (see
    /// [`WorldRequest::TakeOver`]); answered once asked.
    Handover(WorldRequest, Reply<()>),
}

/// What a frame reports to its host (the page turns it into events and data attributes).
#[derive(Clone, Debug)]
pub struct FrameReport<'a> {
    pub frames: u64,
    pub ready: bool,
    /// The whole view is drawn, coarse where its detail is still coming ([`World::is_covered`]).
    ///
    /// [`World::is_covered`]: crate::world::World::is_covered
    pub covered: bool,
    /// This frame asked for no next one: nothing changes until input or a command wakes the app.
    pub idle: bool,
    pub camera: Camera,
    /// Chunks built and waiting to be.
    pub chunks: usize,
    pub queued: usize,
    pub triangles: u64,
    /// The last frame's real duration (ms), and the resolution it was drawn at (per axis).
    pub frame_ms: f32,
    pub render_scale: f32,
    /// Finished edits so far (strokes, undos, redos, scripts).
    pub edits: u64,
    /// The mouse is captured by the view.
    pub locked: bool,
    /// The open side panel's width in points, where the view begins (0 while it is closed).
    pub panel_width: f32,
    /// A click on the view asks to capture the mouse (the host requests pointer lock).
    pub wants_pointer_lock: bool,
    pub undo_steps: usize,
    pub redo_steps: usize,
    /// Every edit is in storage.
    pub saved: bool,
    /// Why the last save failed, in one sentence.
    pub storage_error: Option<&'a str>,
    /// Why the world may not be edited here (another tab edits it), in one sentence.
    pub read_only: Option<&'a str>,
    /// Whether the cursor is on the terrain.
    pub hit: bool,
    /// Flying or walking, and whether the walker stands on the ground.
    pub motion: MotionMode,
    pub grounded: bool,
    pub error: Option<&'a str>,
    /// The terrain under the cursor.
    pub cursor: Option<glam::DVec3>,
    /// While shared: the dabs the person laid this frame, whether their stroke ended, and
    /// whether they asked to undo or redo (the host takes these to the server).
    pub dabs: &'a [Dab],
    pub stroke_ended: bool,
    pub undo_asked: bool,
    pub redo_asked: bool,
}

const UNSAVED: &str =
    "this instance has edits that are not saved, so the world was not opened over them: save them first, or load with { discard: true }";

/// What the storage works on this frame.
fn save_context<'a>(scene: &'a mut Scene, gpu: &'a Gpu, brush: &'a Brush, now: f64) -> SaveContext<'a> {
    SaveContext { stroking: scene.world.edits.is_stroking(), world: &mut scene.world, gpu, camera: &scene.camera, brush, now }
}

impl StrataApp {
    /// Queues a host's command for the next frame.
    pub fn command(&mut self, command: Command) {
        self.inbox.push(command);
        self.ctx.request_repaint();
    }

    /// The query string of a link that reproduces this view (see [`crate::options::view_query`]).
    pub fn view_query(&self) -> String {
        let stored = self.storage.status(&self.scene.world).id;
        crate::options::view_query(self.scene.world.params(), &self.scene.camera, self.scene.world.layout, stored.as_deref())
    }

    /// Acts on the host's commands, and answers those whose work has finished.
    pub(super) fn serve(&mut self) {
        for command in std::mem::take(&mut self.inbox) {
            match command {
                Command::Camera { position, look } => {
                    let c = &mut self.scene.camera;
                    c.position = position.unwrap_or(c.position);
                    (c.yaw, c.pitch) = look.unwrap_or((c.yaw, c.pitch));
                }
                Command::Brush(b, paint) => {
                    self.controls.brush = b;
                    self.controls.paint = paint.unwrap_or(self.controls.paint);
                }
                Command::Params(p, reply) => match self.storage.read_only() {
                    Some(why) => reply(Err(why.to_string())),
                    None => reply(self.scene.world.set_params(&self.gpu, p).map_err(|e| e.to_string())),
                },
                Command::Strokes(strokes, reply) => match self.storage.read_only() {
                    Some(why) => reply(Err(why.to_string())),
                    None => self.scripts.push((ScriptRun::new(&strokes), reply)),
                },
                Command::Screenshot(reply) => self.capture_next.push(reply),
                Command::Save(reply) => self.saves.push((self.scene.world.flush(&self.gpu), reply)),
                Command::Adopt(chunks) => self.scene.world.edits.adopt(chunks),
                Command::Sharing(sharing) => self.sharing = sharing,
                Command::Handover(request, reply) => {
                    if request == WorldRequest::TakeOver && self.storage.read_only().is_none() {
                        reply(Err("this instance edits its world already: there is nothing to take over".into()));
                        continue;
                    }
                    let mut cx = save_context(&mut self.scene, &self.gpu, &self.controls.brush, 0.0);
                    if let Some(o) = self.storage.request(request, &mut cx) {
                        self.adopt(o);
                    }
                    reply(Ok(()));
                }
                Command::Open { discard_unsaved: false, reply, .. } if !self.storage.status(&self.scene.world).saved => {
                    reply(Err(UNSAVED.into()));
                }
                Command::Open { bytes, reply, .. } => match format::decode(&bytes) {
                    Err(e) => reply(Err(format!("this is not a world Strata can open: {e}"))),
                    Ok(file) => {
                        let request = WorldRequest::OpenFile { name: "world".into(), file };
                        let mut cx = save_context(&mut self.scene, &self.gpu, &self.controls.brush, 0.0);
                        let opened = self.storage.request(request, &mut cx);
                        match opened {
                            Some(o) => {
                                self.adopt(o);
                                reply(Ok(()));
                            }
                            None => reply(Err(self
                                .storage
                                .status(&self.scene.world)
                                .error
                                .unwrap_or_else(|| "the world could not be opened".into()))),
                        }
                    }
                },
            }
        }
        // One script at a time, in the order they came.
        let advanced = self.scripts.first_mut().map(|(run, _)| run.advance(&mut self.scene.world, &self.gpu));
        match advanced {
            Some(Ok(true)) => {
                let (_, reply) = self.scripts.remove(0);
                self.applied.push(reply);
                self.edits += 1;
            }
            Some(Err(e)) => {
                let (_, reply) = self.scripts.remove(0);
                reply(Err(e.to_string()));
            }
            Some(Ok(false)) | None => {}
        }
        if self.scene.world.is_settled() {
            for reply in self.applied.drain(..) {
                reply(Ok(()));
            }
        }
        for (ticket, reply) in std::mem::take(&mut self.saves) {
            let world = &self.scene.world;
            match world.flushed(ticket) {
                Ok(false) => self.saves.push((ticket, reply)),
                done => reply(
                    done.map_err(|e| e.to_string())
                        .and_then(|_| Snapshot::of(world, &self.scene.camera, &self.controls.brush).encode().map_err(|e| e.to_string())),
                ),
            }
        }
        for (capture, reply) in std::mem::take(&mut self.captures) {
            match capture.poll() {
                None => self.captures.push((capture, reply)),
                Some(rgba) => {
                    let (width, height) = (capture.width, capture.height);
                    reply(rgba.map(|rgba| Screenshot { width, height, rgba }).map_err(|e| e.to_string()));
                }
            }
        }
        for capture in std::mem::take(&mut self.screenshots) {
            match capture.poll() {
                None => self.screenshots.push(capture),
                Some(rgba) => match rgba.map_err(|e| e.to_string()).and_then(|rgba| screenshot::keep(capture.width, capture.height, &rgba))
                {
                    Ok(name) => log::info!("screenshot: {name}"),
                    Err(e) => self.errors.push(e),
                },
            }
        }
    }

    /// A world was opened: its camera and brush come with it.
    fn adopt(&mut self, opened: crate::save::Opened) {
        self.scene.camera = opened.camera;
        self.controls.brush = opened.brush;
        self.controls.discard_unsaved = false;
        self.controls.generation = None;
        self.hover = None;
    }

    /// The window's close: it waits until the storage has written every edit (a save in flight
    /// lands first; an untitled world goes to its autosave, which the next start offers). A
    /// write that fails keeps the window open and says why; closing again then quits.
    pub(super) fn guard_close(&mut self, ui: &egui::Ui) {
        let asked = ui.input(|i| i.viewport().close_requested());
        match self.close {
            Close::Allowed => return,
            Close::Failed if asked => return,
            Close::Failed => {
                if self.storage.status(&self.scene.world).saved {
                    self.close = Close::Open;
                }
                return;
            }
            Close::Open | Close::Saving => {}
        }
        if asked {
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.close = Close::Saving;
        }
        if self.close == Close::Open {
            return;
        }
        let now = ui.input(|i| i.time);
        let mut cx = save_context(&mut self.scene, &self.gpu, &self.controls.brush, now);
        match self.storage.closing(&mut cx) {
            Ok(false) => {}
            Ok(true) => {
                self.close = Close::Allowed;
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
            Err(e) => {
                self.errors.push(format!(
                    "the window stayed open to keep your edits ({e}): save them somewhere else with Save as, or close it again to quit without them"
                ));
                self.close = Close::Failed;
            }
        }
    }

    /// Saving and opening: the storage's own pace (autosaves), Ctrl+S, the panel's requests and
    /// world files dropped on the window.
    pub(super) fn keep(&mut self, ui: &egui::Ui) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let mut requests: Vec<WorldRequest> = self.controls.world_request.take().into_iter().collect();
        // In the browser, Ctrl+Shift+S downloads the world as a file.
        if cfg!(target_arch = "wasm32")
            && ui.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::S)))
        {
            requests.push(WorldRequest::Download);
        }
        if ui.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S))) {
            requests.push(WorldRequest::Save);
        }
        // A dropped world replaces this one, so it asks first as New and Open do.
        let dropped = ui.input(|i| i.raw.dropped_files.clone());
        let may_leave = !dropped.is_empty() && self.controls.may_leave(self.storage.status(&self.scene.world).saved);
        for f in dropped {
            if may_leave {
                requests.extend(self.storage.dropped(f));
            } else {
                let name = f.path().display().to_string();
                self.errors.push(format!(
                    "`{name}` was not opened: this world has edits that are not saved yet; save or download it first, or tick \"discard unsaved edits\" in the panel and drop it again"
                ));
            }
        }
        let now = ui.input(|i| i.time);
        let mut cx = save_context(&mut self.scene, &self.gpu, &self.controls.brush, now);
        let opened = self.storage.update(&mut cx);
        let opened = opened.or_else(|| requests.into_iter().find_map(|r| self.storage.request(r, &mut cx)));
        if let Some(opened) = opened {
            self.adopt(opened);
        }
    }
}
