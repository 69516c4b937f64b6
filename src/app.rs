//! The frame loop inside eframe (window and browser): advance generation, move the camera,
//! sculpt where the cursor points, render the scene into its offscreen target, and show it with
//! the panels. A host (the web page, an embedding page) drives it with [`Command`]s and hears
//! from it through a [`FrameSink`]; the app knows nothing of pages or elements.

use crate::edit::{EditError, FlushTicket};
use crate::gpu::{DeviceErrors, Gpu};
use crate::map::Minimap;
use crate::motion::{MotionInput, MotionMode, WorldMotion};
use crate::render::pick::{Hit, Picker};
use crate::render::renderer::BrushPreview;
use crate::render::scale::{RenderScale, ResolutionGovernor};
use crate::render::target::Capture;
use crate::render::{Camera, RenderTarget};
use crate::save::screenshot;
use crate::save::{SaveContext, Snapshot, WorldRequest, WorldStorage, format};
use crate::scene::{Scene, SceneOptions};
use crate::ui::generation::GenerationRequest;
use crate::ui::{self, Controls, Settings, Status};
use crate::world::strokes::ScriptRun;
use eframe::egui;
use glam::{Vec2, Vec3};
use strata_core::density::params::DensityKind;
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::{BRUSH_RATE, Brush, BrushMode, BrushShape, Dab, Plane, RADIUS_RANGE};
use strata_core::edit::script::ScriptedStroke;
use strata_core::material::Material;

pub struct StrataApp {
    gpu: Gpu,
    scene: Scene,
    target: Option<(RenderTarget, egui::TextureId)>,
    controls: Controls,
    picker: Picker,
    /// The terrain under the cursor, from the last pick.
    hover: Option<Hit>,
    /// Flatten's plane, fixed at the stroke's first hit.
    stroke_plane: Option<Plane>,
    /// Where the world is saved: its file natively, IndexedDB in the browser.
    storage: Box<dyn WorldStorage>,
    panel: bool,
    resolution: ResolutionGovernor,
    sink: Option<FrameSink>,
    /// Commands from the host, acted on at the next frame.
    inbox: Vec<Command>,
    scripts: Vec<(ScriptRun, Reply<()>)>,
    /// Scripts applied, waiting for their chunks to be re-meshed.
    applied: Vec<Reply<()>>,
    /// Screenshots asked for, taken from the next frame rendered.
    capture_next: Vec<Reply<Screenshot>>,
    captures: Vec<(Capture, Reply<Screenshot>)>,
    /// The screenshot key's captures, kept as PNGs when they land.
    screenshots: Vec<Capture>,
    /// Build throughput while chunks are queued: (chunks generated, seconds), decaying.
    build_rate: (f32, f32),
    generated: u64,
    /// The corner map's contours, traced a few rows a frame.
    minimap: Minimap,
    saves: Vec<(FlushTicket, Reply<Vec<u8>>)>,
    /// The mouse is captured (pointer lock): it looks around, the brush works at the centre.
    locked: bool,
    /// Movement of the captured mouse since the last frame, in pixels.
    look: egui::Vec2,
    /// A click on the view asks the host to capture the mouse.
    wants_lock: bool,
    /// Finished edits: strokes, undos, redos and scripts (a host's `edit` events count them).
    edits: u64,
    /// The first ring is filling and the camera has not moved from where it started.
    loading: bool,
    /// When the scene was last drawn (seconds).
    drawn_at: f64,
    /// The last frame drew the scene (its duration is what the resolution governor follows).
    drew_scene: bool,
    start_camera: Camera,
    /// Flies or walks the camera.
    motion: WorldMotion,
    frames: u64,
    frame_ms: f32,
    errors: Vec<String>,
}

/// How the app is hosted: what it shows and who hears about its frames.
pub struct Hosting {
    /// The side panel (stats, brush, world).
    pub panel: bool,
    pub render_scale: RenderScale,
    pub sink: Option<FrameSink>,
    /// The errors of a device the app shares with others (a page's instances share one); `None`
    /// when eframe's device is the app's own.
    pub shared_device: Option<DeviceErrors>,
}

impl Default for Hosting {
    fn default() -> Self {
        Self { panel: true, render_scale: RenderScale::Auto, sink: None, shared_device: None }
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
    /// Opens a world file's bytes in place of the world.
    Open(Vec<u8>, Reply<()>),
}

/// What a frame reports to its host (the page turns it into events and data attributes).
#[derive(Clone, Debug)]
pub struct FrameReport<'a> {
    pub frames: u64,
    pub ready: bool,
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
    /// A click on the view asks to capture the mouse (the host requests pointer lock).
    pub wants_pointer_lock: bool,
    pub undo_steps: usize,
    pub redo_steps: usize,
    /// Every edit is in storage.
    pub saved: bool,
    /// Why the last save failed, in one sentence.
    pub storage_error: Option<&'a str>,
    /// Whether the cursor is on the terrain.
    pub hit: bool,
    /// Flying or walking, and whether the walker stands on the ground.
    pub motion: MotionMode,
    pub grounded: bool,
    pub error: Option<&'a str>,
}

/// How long a change of level of detail dissolves on screen (seconds).
const LEVEL_FADE_SECONDS: f64 = 0.5;

/// How often the scene is drawn while the first ring fills (seconds).
const LOADING_DRAW_SECONDS: f64 = 0.5;

/// What the storage works on this frame.
fn save_context<'a>(scene: &'a mut Scene, gpu: &'a Gpu, brush: &'a Brush, now: f64) -> SaveContext<'a> {
    SaveContext { stroking: scene.world.edits.is_stroking(), world: &mut scene.world, gpu, camera: &scene.camera, brush, now }
}

/// Heightmap rows the minimap samples per frame: about 25 µs each natively (a few times that in
/// wasm), so a map takes a few frames and no frame more than a millisecond or two.
const MINIMAP_ROWS: usize = 32;

/// The sea level the minimap shades below (far below everything when there is no sea).
fn controls_sea_level(c: &Controls) -> f32 {
    c.view.sea_level.unwrap_or(-1.0e6)
}

/// The preview colour of each mode; paint shows the colour it lays down.
fn mode_color(mode: BrushMode, paint: Material) -> Vec3 {
    match mode {
        BrushMode::Raise => Vec3::new(0.35, 0.95, 0.45),
        BrushMode::Dig => Vec3::new(1.0, 0.45, 0.25),
        BrushMode::Smooth => Vec3::new(0.4, 0.7, 1.0),
        BrushMode::Flatten => Vec3::new(1.0, 0.9, 0.3),
        BrushMode::Paint => paint.swatch(),
    }
}

/// The GPU eframe started with (its renderer's device, queue and adapter), the dark theme set.
/// `shared`: the errors of that device when other apps draw with it too.
pub fn eframe_gpu(cc: &eframe::CreationContext<'_>, shared: Option<&DeviceErrors>) -> Result<Gpu, String> {
    let rs = cc.wgpu_render_state.as_ref().ok_or("eframe started without its wgpu renderer")?;
    cc.egui_ctx.set_theme(egui::Theme::Dark);
    let (device, queue, info) = (rs.device.clone(), rs.queue.clone(), rs.adapter.get_info());
    Ok(match shared {
        Some(errors) => Gpu::sharing(device, queue, info, errors),
        None => Gpu::from_parts(device, queue, info),
    })
}

/// The eframe wgpu configuration of the native window: the same device limits as headless runs
/// (WebGPU defaults). A page's instances share the page's device instead (web/src/gpu.rs).
pub fn wgpu_options() -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = std::sync::Arc::new(crate::gpu::device_descriptor);
    egui_wgpu::WgpuConfiguration { wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup), ..Default::default() }
}

impl StrataApp {
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        options: &SceneOptions,
        storage: Box<dyn WorldStorage>,
        hosting: Hosting,
    ) -> Result<Self, String> {
        let gpu = eframe_gpu(cc, hosting.shared_device.as_ref())?;
        log::info!("GPU: {} ({:?})", gpu.info.name, gpu.info.backend);
        let mut scene = Scene::new(&gpu, options);
        // A change of level dissolves over this long on screen (headless builds switch at once).
        scene.world.fade_seconds = LEVEL_FADE_SECONDS;
        let scene_camera = scene.camera;
        let picker = Picker::new(&gpu);
        let mut controls = Controls { render_scale: hosting.render_scale, ..Controls::default() };
        if let Some(settings) = cc.storage.and_then(|s| eframe::get_value::<Settings>(s, Settings::KEY)) {
            settings.apply(&mut controls);
        }
        if let Some(w) = &options.world {
            controls.brush = w.header.brush;
        }
        let minimap = Minimap::new(controls_sea_level(&controls));
        let controls_speed = controls.speed;
        Ok(Self {
            gpu,
            scene,
            target: None,
            controls,
            picker,
            hover: None,
            stroke_plane: None,
            storage,
            panel: hosting.panel,
            resolution: ResolutionGovernor::new(hosting.render_scale),
            sink: hosting.sink,
            inbox: Vec::new(),
            scripts: Vec::new(),
            applied: Vec::new(),
            capture_next: Vec::new(),
            captures: Vec::new(),
            screenshots: Vec::new(),
            build_rate: (0.0, 0.0),
            generated: 0,
            minimap,
            saves: Vec::new(),
            locked: false,
            look: egui::Vec2::ZERO,
            wants_lock: false,
            edits: 0,
            loading: true,
            drawn_at: f64::NEG_INFINITY,
            drew_scene: false,
            start_camera: scene_camera,
            motion: WorldMotion::new(controls_speed),
            frames: 0,
            frame_ms: 0.0,
            errors: Vec::new(),
        })
    }

    /// Frees the world's GPU memory now, for an app about to be dropped by its host (a page's
    /// instances share one device, which goes on after this app).
    pub fn destroy_gpu(&mut self) {
        self.scene.world.destroy();
        if let Some((target, _)) = self.target.take() {
            target.color.destroy();
            target.depth.destroy();
        }
    }

    /// Queues a host's command for the next frame.
    pub fn command(&mut self, command: Command) {
        self.inbox.push(command);
    }

    /// The mouse was captured by (or released from) the view.
    pub fn set_pointer_locked(&mut self, locked: bool) {
        self.locked = locked;
    }

    /// Movement of the captured mouse, in pixels.
    pub fn look(&mut self, dx: f32, dy: f32) {
        if self.locked {
            self.look += egui::vec2(dx, dy);
        }
    }

    /// The query string of a link that reproduces this view (see [`crate::options::view_query`]).
    pub fn view_query(&self) -> String {
        let stored = self.storage.status(&self.scene.world).id;
        crate::options::view_query(self.scene.world.params(), &self.scene.camera, self.scene.world.layout, stored.as_deref())
    }

    /// Acts on the host's commands, and answers those whose work has finished.
    fn serve(&mut self) {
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
                Command::Params(p, reply) => reply(self.scene.world.set_params(&self.gpu, p).map_err(|e| e.to_string())),
                Command::Strokes(strokes, reply) => self.scripts.push((ScriptRun::new(&strokes), reply)),
                Command::Screenshot(reply) => self.capture_next.push(reply),
                Command::Save(reply) => self.saves.push((self.scene.world.flush(&self.gpu), reply)),
                Command::Open(bytes, reply) => match format::decode(&bytes) {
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
                done => {
                    reply(done.map(|_| Snapshot::of(world, &self.scene.camera, &self.controls.brush).encode()).map_err(|e| e.to_string()))
                }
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

    /// The Generation section's request: this world made again, or a new one.
    fn regenerate(&mut self) {
        match self.controls.generation_request.take() {
            Some(GenerationRequest::Regenerate(params)) => {
                if let Err(e) = self.scene.world.set_params(&self.gpu, params) {
                    self.errors.push(e.to_string());
                }
                self.controls.generation = None;
            }
            Some(GenerationRequest::NewWorld(params)) => self.controls.world_request = Some(WorldRequest::New(params)),
            None => {}
        }
    }

    /// Keys that are not the brush's or the camera's: mode 1–5, the minimap (M), help (F1, H),
    /// screenshot (F2), the panel (Tab). None while a text field has the keyboard.
    fn shortcuts(&mut self, ui: &egui::Ui) {
        use egui::Key;
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        ui.input(|i| {
            let c = &mut self.controls;
            for (key, mode) in [Key::Num1, Key::Num2, Key::Num3, Key::Num4, Key::Num5].into_iter().zip(BrushMode::ALL) {
                if i.key_pressed(key) {
                    c.brush.mode = mode;
                }
            }
            c.view.minimap ^= i.key_pressed(Key::M);
            if i.key_pressed(Key::G) {
                c.motion = match c.motion {
                    MotionMode::Fly => MotionMode::Walk,
                    MotionMode::Walk => MotionMode::Fly,
                };
            }
            c.help ^= i.key_pressed(Key::F1) || i.key_pressed(Key::H);
            c.screenshot |= i.key_pressed(Key::F2);
            self.panel ^= i.key_pressed(Key::Tab);
        });
    }

    /// The brush: held left button sculpts at the cursor, Alt inverts raise/dig, the wheel or
    /// `[` `]` size it, Ctrl+Z / Ctrl+Shift+Z (or Ctrl+Y) undo and redo.
    fn sculpt(&mut self, ui: &egui::Ui, response: &egui::Response, dt: f32) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let brush = &mut self.controls.brush;
        let (scroll, grow, shrink, invert) = ui.input(|i| {
            let scroll = if response.hovered() { i.smooth_scroll_delta.y } else { 0.0 };
            (scroll, i.key_pressed(Key::CloseBracket), i.key_pressed(Key::OpenBracket), i.modifiers.alt)
        });
        let factor = (scroll * 0.003).exp() * if grow { 1.25 } else { 1.0 } / if shrink { 1.25 } else { 1.0 };
        brush.radius = (brush.radius * factor).clamp(*RADIUS_RANGE.start(), *RADIUS_RANGE.end());
        let redo = ui.input_mut(|i| {
            i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z))
                || i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y))
        });
        let undo = ui.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z)));
        let edits = &mut self.scene.world.edits;
        let undo = undo || std::mem::take(&mut self.controls.undo);
        let redo = redo || std::mem::take(&mut self.controls.redo);
        if undo {
            edits.undo();
        }
        if redo {
            edits.redo();
        }
        let mode = if invert { brush.mode.inverted() } else { brush.mode };
        // A click captures the mouse (where the host offers it); a press held or dragged sculpts.
        // With the mouse captured, any press sculpts at the centre.
        let primary = ui.input(|i| i.pointer.primary_down());
        let touching = ui.input(|i| i.any_touches());
        let held = primary && !touching && (self.locked || response.dragged_by(egui::PointerButton::Primary));
        self.wants_lock = !self.locked && response.clicked();
        let ended = !held && edits.is_stroking();
        self.edits += u64::from(undo) + u64::from(redo) + u64::from(ended);
        if !held {
            edits.end_stroke();
            self.stroke_plane = None;
        }
        let over = response.hovered() || held || self.locked;
        self.scene.renderer.brush = self.hover.filter(|_| over).map(|h| BrushPreview {
            centre: h.position,
            radius: brush.radius,
            cube: brush.shape == BrushShape::Cube,
            color: mode_color(mode, self.controls.paint),
        });
        let Some(hit) = self.hover.filter(|_| held) else { return };
        if !edits.is_stroking() {
            edits.begin_stroke();
            let normal = if self.controls.flatten_level { Vec3::Y } else { hit.normal };
            self.stroke_plane = Some(Plane { point: hit.position, normal });
        }
        let dab = Dab {
            brush: Brush { mode, ..*brush },
            centre: hit.position,
            amount: brush.strength * BRUSH_RATE * dt,
            plane: self.stroke_plane,
            material: self.controls.paint,
        };
        match self.scene.world.dab(&self.gpu, &dab) {
            // The undo or redo asked for first is still landing: this frame's dab waits.
            Ok(()) | Err(EditError::Undoing) => {}
            Err(e) => self.errors.push(e.to_string()),
        }
    }

    /// Saving and opening: the storage's own pace (autosaves), Ctrl+S, the panel's requests and
    /// world files dropped on the window.
    fn keep(&mut self, ui: &egui::Ui) {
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
        for f in ui.input(|i| i.raw.dropped_files.clone()) {
            requests.extend(self.storage.dropped(f));
        }
        let now = ui.input(|i| i.time);
        let mut cx = save_context(&mut self.scene, &self.gpu, &self.controls.brush, now);
        let opened = self.storage.update(&mut cx);
        let opened = opened.or_else(|| requests.into_iter().find_map(|r| self.storage.request(r, &mut cx)));
        if let Some(opened) = opened {
            self.adopt(opened);
        }
    }

    /// The person's motion input this frame: `look` turns (pixels of mouse or finger), `glide`
    /// moves (pixels of two fingers: up is forward), the keys fly or walk.
    fn motion_input(&mut self, ui: &egui::Ui, look: egui::Vec2, glide: egui::Vec2, dt: f32) -> MotionInput {
        use egui::Key;
        let look = look + std::mem::take(&mut self.look);
        ui.input(|i| {
            let key = |k: Key| if i.key_down(k) { 1.0 } else { 0.0 };
            let up = key(Key::Space) + key(Key::E) - key(Key::Q) - if i.modifiers.ctrl { 1.0 } else { 0.0 };
            MotionInput {
                movement: Vec3::new(key(Key::D) - key(Key::A), up, key(Key::W) - key(Key::S)),
                turn: Vec2::new(
                    look.x * 0.004 + (key(Key::ArrowRight) - key(Key::ArrowLeft)) * 1.5 * dt,
                    -look.y * 0.004 + (key(Key::ArrowUp) - key(Key::ArrowDown)) * dt,
                ),
                glide: Vec2::new(glide.x, glide.y),
                fast: i.modifiers.shift,
                jump: i.key_down(Key::Space),
            }
        })
    }

    /// Moves the camera: flying, or walking on what the world knows of its ground.
    fn walk_or_fly(&mut self, input: &MotionInput, dt: f32) {
        let controller = &mut self.motion.controller;
        controller.fly_speed = self.controls.speed;
        controller.set_mode(self.controls.motion);
        self.motion.step(&self.gpu, &mut self.scene.world, &mut self.scene.camera, input, dt);
    }

    /// Renders the scene at `size` physical pixels and returns the texture egui shows; picks the
    /// terrain under `cursor` (physical pixels in the image) from the frame's depth.
    fn render_scene(&mut self, frame: &eframe::Frame, size: [u32; 2], cursor: Option<[u32; 2]>) -> Option<egui::TextureId> {
        let rs = frame.wgpu_render_state()?;
        let stale = self.target.as_ref().is_none_or(|(t, _)| [t.width, t.height] != size);
        if stale {
            let target = RenderTarget::new(&self.gpu, size[0], size[1]);
            let mut renderer = rs.renderer.write();
            let id = match self.target.take() {
                Some((_, id)) => {
                    renderer.update_egui_texture_from_wgpu_texture(&rs.device, &target.display_view, wgpu::FilterMode::Linear, id);
                    id
                }
                None => renderer.register_native_texture(&rs.device, &target.display_view, wgpu::FilterMode::Linear),
            };
            self.target = Some((target, id));
        }
        let (target, id) = self.target.as_ref()?;
        let mut encoder = self.gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("scene") });
        self.scene.render(&self.gpu, &mut encoder, target);
        if let Some(pixel) = cursor {
            self.picker.request(&self.gpu, &mut encoder, target, &self.scene.camera, pixel);
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.picker.submitted();
        for reply in self.capture_next.drain(..) {
            self.captures.push((target.capture(&self.gpu), reply));
        }
        if std::mem::take(&mut self.controls.screenshot) {
            self.screenshots.push(target.capture(&self.gpu));
        }
        Some(*id)
    }
}

impl eframe::App for StrataApp {
    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, Settings::KEY, &Settings::of(&self.controls));
    }

    /// Lets the web handle reach the app inside eframe's runner.
    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        // Motion steps are clamped (a stall must not fling the camera); the figures are real.
        let (dt, real_ms) = ui.input(|i| (i.stable_dt.min(0.1), i.unstable_dt * 1000.0));
        self.frame_ms = self.frame_ms * 0.9 + real_ms * 0.1;
        if self.controls.render_scale != self.resolution.setting {
            self.resolution = ResolutionGovernor::new(self.controls.render_scale);
        }
        // Only frames that drew the scene say what drawing costs (while loading, most do not).
        if std::mem::take(&mut self.drew_scene) {
            self.resolution.adapt(real_ms);
        }
        if let Some(hit) = self.picker.poll() {
            self.hover = hit;
        }
        self.scene.world.budget.adapt(dt * 1000.0);
        if self.loading {
            // Before the person moves, the first ring may take whole frames: a generous budget.
            self.loading = self.scene.camera == self.start_camera && !self.scene.world.is_complete();
            self.scene.world.budget.chunks = self.scene.world.budget.max_chunks;
        }
        self.errors.extend(self.gpu.errors.take());
        // The panel shows the latest few; an error repeated every frame must not grow without bound.
        let excess = self.errors.len().saturating_sub(8);
        self.errors.drain(..excess);
        self.serve();
        self.shortcuts(ui);
        self.regenerate();
        self.keep(ui);
        let world = &self.scene.world;
        let reach = world.reach();
        self.controls.view.apply(&mut self.scene.renderer.look, reach, world.params().kind() == DensityKind::Terrain);
        self.scene.renderer.look.time = ui.input(|i| i.time) as f32;
        self.scene.renderer.look.textured = self.resolution.textured();
        self.measure_builds(dt);
        if self.controls.view.minimap {
            let sea = controls_sea_level(&self.controls);
            if self.minimap.sea_level() != sea {
                self.minimap = Minimap::new(sea);
            }
            let p = self.scene.camera.position;
            self.minimap.update(self.scene.world.params(), glam::DVec2::new(p.x, p.z), MINIMAP_ROWS);
        }
        let storage = self.storage.status(&self.scene.world);
        if self.panel {
            let status = Status {
                storage: &storage,
                adapter: &self.gpu.info.name,
                frame_ms: self.frame_ms,
                render_scale: self.resolution.scale(),
                chunks: self.scene.world.built().count(),
                queued: self.scene.world.queued(),
                triangles: self.scene.world.triangles(),
                drawn: self.scene.last_frame,
                memory: self.scene.world.memory(),
                edits: self.scene.world.edits.stats(),
                camera: self.scene.camera,
                errors: &self.errors,
                params: *self.scene.world.params(),
                edited: self.scene.world.edits.is_edited(),
                chunk_ms: (self.build_rate.0 > 4.0).then(|| self.build_rate.1 * 1000.0 / self.build_rate.0),
                waiting_for_ground: self.motion.controller.is_waiting(),
            };
            ui::side_panel(ui, &mut self.controls, &status);
        }
        ui::view::help_window(ui.ctx(), &mut self.controls.help);
        if std::mem::take(&mut self.controls.teleport) {
            self.scene.camera.position = glam::DVec3::from_array(self.controls.destination);
        }
        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| self.view(ui, frame, dt));
        self.frames += 1;
        if let Some(sink) = &mut self.sink {
            let world = &self.scene.world;
            let edits = world.edits.stats();
            sink(&FrameReport {
                frames: self.frames,
                ready: world.is_complete(),
                camera: self.scene.camera,
                chunks: world.built().count(),
                queued: world.queued(),
                triangles: world.triangles(),
                frame_ms: real_ms,
                render_scale: self.resolution.scale(),
                edits: self.edits,
                locked: self.locked,
                motion: self.motion.controller.mode,
                grounded: self.motion.controller.is_grounded(),
                wants_pointer_lock: self.wants_lock,
                undo_steps: edits.undo_steps,
                redo_steps: edits.redo_steps,
                saved: storage.saved,
                storage_error: storage.error.as_deref(),
                hit: self.hover.is_some(),
                error: self.errors.last().map(String::as_str),
            });
        }
        ui.ctx().request_repaint();
    }
}

impl StrataApp {
    /// Seconds and chunks generated while the queue is busy: the build time per chunk the
    /// panel shows (decaying, so it follows the GPU's present pace).
    fn measure_builds(&mut self, dt: f32) {
        let generated = self.scene.world.stats.generated;
        let new = generated.saturating_sub(self.generated) as f32;
        self.generated = generated;
        if self.scene.world.queued() > 0 || new > 0.0 {
            let (chunks, seconds) = self.build_rate;
            self.build_rate = (chunks * 0.98 + new, seconds * 0.98 + dt);
        }
    }

    /// The terrain view: flying, sculpting, generation, and the frame itself (at the render
    /// scale; egui stretches it over the view).
    fn view(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, dt: f32) {
        let size = ui.available_size();
        let ppp = ui.ctx().pixels_per_point() * self.resolution.scale();
        let side = self.gpu.device.limits().max_texture_dimension_2d as f32;
        let pixels = [(size.x * ppp).round().clamp(1.0, side) as u32, (size.y * ppp).round().clamp(1.0, side) as u32];
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
        // Touch: one finger drags the view around, two move the camera (and do not sculpt).
        let (touching, glide) = ui.input(|i| (i.any_touches(), i.multi_touch().map(|m| m.translation_delta)));
        let one_finger = touching && glide.is_none() && response.dragged_by(egui::PointerButton::Primary);
        let look = if response.dragged_by(egui::PointerButton::Secondary) || one_finger { response.drag_delta() } else { egui::Vec2::ZERO };
        // The person steers while the view has them; a walker keeps falling either way.
        let input = if response.hovered() || response.has_focus() || self.locked || touching {
            self.motion_input(ui, look, glide.unwrap_or_default(), dt)
        } else {
            MotionInput::default()
        };
        self.walk_or_fly(&input, dt);
        self.sculpt(ui, &response, dt);
        // A captured mouse aims with the centre of the view.
        let pointer = if self.locked { Some(rect.center()) } else { response.hover_pos().or(response.interact_pointer_pos()) };
        let cursor = pointer.map(|p| {
            let d = (p - rect.min) * ppp;
            [d.x.max(0.0) as u32, d.y.max(0.0) as u32]
        });
        if cursor.is_none() {
            self.hover = None;
        }
        // After the brush, so a dab's chunks start re-meshing this frame and show in the next.
        let (position, forward) = (self.scene.camera.position, self.scene.camera.forward());
        self.scene.world.set_clock(ui.input(|i| i.time));
        if let Err(e) = self.scene.world.update(&self.gpu, position, forward) {
            self.errors.push(e.to_string());
        }
        // While the first ring fills and nobody moves, the GPU's time goes to building it: the
        // terrain is drawn twice a second (a software GPU builds several times faster so).
        let now = ui.input(|i| i.time);
        let drawn = if self.loading
            && self.target.is_some()
            && now - self.drawn_at < LOADING_DRAW_SECONDS
            && self.capture_next.is_empty()
            && !self.controls.screenshot
        {
            self.target.as_ref().map(|(_, id)| *id)
        } else {
            self.drawn_at = now;
            self.drew_scene = true;
            self.render_scene(frame, pixels, cursor)
        };
        if let Some(id) = drawn {
            let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
            ui.painter().image(id, rect, uv, egui::Color32::WHITE);
        }
        if self.controls.view.minimap {
            ui::minimap::show(ui, rect, &self.minimap, self.scene.camera.position, self.scene.camera.yaw);
        }
        if self.locked {
            let (c, stroke) = (rect.center(), egui::Stroke::new(1.5, egui::Color32::from_white_alpha(200)));
            ui.painter().line_segment([c - egui::vec2(7.0, 0.0), c + egui::vec2(7.0, 0.0)], stroke);
            ui.painter().line_segment([c - egui::vec2(0.0, 7.0), c + egui::vec2(0.0, 7.0)], stroke);
        }
    }
}

/// Opens the native window; its world is saved to `storage`.
#[cfg(not(target_arch = "wasm32"))]
pub fn run_window(options: SceneOptions, storage: crate::save::file::DiskStorage) -> Result<(), String> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("Strata").with_inner_size([1280.0, 800.0]),
        wgpu_options: wgpu_options(),
        ..Default::default()
    };
    eframe::run_native(
        "Strata",
        native,
        Box::new(move |cc| Ok(Box::new(StrataApp::new(cc, &options, Box::new(storage), Hosting::default())?))),
    )
    .map_err(|e| format!("the window could not be opened: {e}"))
}
