//! The frame loop inside eframe (window and browser): advance generation, move the camera,
//! sculpt where the cursor points, render the scene into its offscreen target, and show it with
//! the panels. A host (the web page, an embedding page) drives it with [`Command`]s and hears
//! from it through a [`FrameSink`]; the app knows nothing of pages or elements.

mod host;
mod input;
mod pace;
mod view;

pub use host::{Command, FrameReport, FrameSink, Hosting, PeerMarker, Reply, Screenshot, Sharing};
pub use view::{eframe_gpu, wgpu_options};

use crate::edit::FlushTicket;
use crate::gpu::Gpu;
use crate::map::Minimap;
use crate::motion::WorldMotion;
use crate::render::pick::{Hit, Picker};
use crate::render::scale::ResolutionGovernor;
use crate::render::target::Capture;
use crate::render::{Camera, RenderTarget};
use crate::save::{WorldRequest, WorldStorage};
use crate::scene::{Scene, SceneOptions};
use crate::ui::generation::GenerationRequest;
use crate::ui::{self, Controls, Settings, SidePanel, Status};
use crate::world::strokes::ScriptRun;
use eframe::egui;
use strata_core::density::params::DensityKind;
use strata_core::edit::brush::Plane;

/// The person's edits of one frame in a shared world, reported to the host.
#[derive(Default)]
struct SharedInput {
    dabs: Vec<strata_core::edit::brush::Dab>,
    stroke_ended: bool,
    undo: bool,
    redo: bool,
}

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
    panel: SidePanel,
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
    /// The world is shared: who is here, and the connection in words.
    sharing: Option<Sharing>,
    /// While shared, what this frame's person did, for the host: see [`FrameReport::dabs`].
    shared_input: SharedInput,
    close: Close,
    /// When the next frame is asked for (see `pace.rs`).
    pace: pace::Pace,
    /// Asks for a frame when a host's command comes between frames.
    ctx: egui::Context,
}

/// Where closing the window stands.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Close {
    Open,
    /// Asked: the storage is writing what is unsaved first.
    Saving,
    /// Nothing is left to write: the close goes ahead.
    Allowed,
    /// A write failed and the person was told: closing again quits without it (until the
    /// world is saved again, when closing is guarded anew).
    Failed,
}

/// How long a change of level of detail dissolves on screen (seconds).
pub const LEVEL_FADE_SECONDS: f64 = 0.5;

/// How often the scene is drawn while the first ring fills (seconds).
const LOADING_DRAW_SECONDS: f64 = 0.5;

/// Heightmap rows the minimap samples per frame: about 25 µs each natively (a few times that in
/// wasm), so a map takes a few frames and no frame more than a millisecond or two.
const MINIMAP_ROWS: usize = 32;

/// The sea level the minimap shades below (far below everything when there is no sea).
fn controls_sea_level(c: &Controls) -> f32 {
    c.view.sea_level.unwrap_or(-1.0e6)
}

impl StrataApp {
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        options: &SceneOptions,
        mut storage: Box<dyn WorldStorage>,
        hosting: Hosting,
    ) -> Result<Self, String> {
        let gpu = eframe_gpu(cc, hosting.shared_device.as_ref())?;
        log::info!("GPU: {} ({:?})", gpu.info.name, gpu.info.backend);
        if let Some(why) = crate::world::GpuMemory::shortfall(&gpu.device.limits()) {
            return Err(why);
        }
        let ctx = cc.egui_ctx.clone();
        let waker = ctx.clone();
        gpu.errors.wake_with(move || waker.request_repaint());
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
        storage.wake_with(ctx.clone());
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
            panel: SidePanel::new(hosting.panel),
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
            sharing: None,
            shared_input: SharedInput::default(),
            close: Close::Open,
            pace: pace::Pace::new(&scene_camera),
            ctx,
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
        // After an idle spell the time since the last frame is not what a frame costs.
        let timed = self.pace.awake;
        if timed {
            self.frame_ms = self.frame_ms * 0.9 + real_ms * 0.1;
        }
        if self.controls.render_scale != self.resolution.setting {
            self.resolution = ResolutionGovernor::new(self.controls.render_scale);
        }
        // Only frames that drew the scene say what drawing costs (while loading, most do not).
        if std::mem::take(&mut self.drew_scene) && timed {
            self.resolution.adapt(real_ms);
        }
        if let Some(hit) = self.picker.poll() {
            self.hover = hit;
        }
        // Once a frame with terrain has gone out, the editor's pipelines: made earlier, a
        // software GPU would compile them before the first terrain.
        if self.scene.last_frame.triangles_drawn > 0 {
            self.scene.world.edits.prepare(&self.gpu);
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
        self.guard_close(ui);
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
        // Once the view's width is known (egui's content rect), the panel opens or waits behind its button.
        self.panel.settle(ui.ctx().content_rect().width());
        let mut panel_width = 0.0;
        if self.panel.is_open() {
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
                sharing: self
                    .sharing
                    .as_ref()
                    .map(|s| ui::SharedStatus { status: &s.status, peers: s.peers.iter().map(|p| (p.name.as_str(), p.colour)).collect() }),
            };
            panel_width = ui::side_panel(ui, &mut self.panel, &mut self.controls, &status);
        }
        ui::panel_button(ui, &mut self.panel);
        ui::view::help_window(ui.ctx(), &mut self.controls.help);
        if std::mem::take(&mut self.controls.teleport) {
            self.scene.camera.position = glam::DVec3::from_array(self.controls.destination);
        }
        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| self.view(ui, frame, dt));
        self.frames += 1;
        self.pace(ui, &storage);
        if let Some(sink) = &mut self.sink {
            let world = &self.scene.world;
            let edits = world.edits.stats();
            let ready = world.is_complete();
            sink(&FrameReport {
                frames: self.frames,
                ready,
                // A complete world covers its view: the walk over every level stops once it is.
                covered: ready || world.is_covered(),
                idle: !self.pace.awake,
                camera: self.scene.camera,
                chunks: world.built().count(),
                queued: world.queued(),
                triangles: world.triangles(),
                frame_ms: real_ms,
                render_scale: self.resolution.scale(),
                edits: self.edits,
                locked: self.locked,
                panel_width,
                motion: self.motion.controller.mode,
                grounded: self.motion.controller.is_grounded(),
                wants_pointer_lock: self.wants_lock,
                undo_steps: edits.undo_steps,
                redo_steps: edits.redo_steps,
                saved: storage.saved,
                storage_error: storage.error.as_deref(),
                read_only: self.storage.read_only(),
                hit: self.hover.is_some(),
                error: self.errors.last().map(String::as_str),
                cursor: self.hover.map(|h| h.position),
                dabs: &self.shared_input.dabs,
                stroke_ended: self.shared_input.stroke_ended,
                undo_asked: self.shared_input.undo,
                redo_asked: self.shared_input.redo,
            });
        }
        self.shared_input = SharedInput::default();
        self.storage.end_frame(&self.scene.world);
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
