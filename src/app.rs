//! The frame loop inside eframe (window and browser): advance generation, move the camera,
//! sculpt where the cursor points, render the scene into its offscreen target, and show it with
//! the panels.

use crate::edit::EditError;
use crate::edit::brush::{BRUSH_RATE, Brush, BrushMode, BrushShape, Dab, Plane, RADIUS_RANGE};
use crate::edit::pick::{Hit, Picker};
use crate::gpu::Gpu;
use crate::render::RenderTarget;
use crate::render::renderer::BrushPreview;
use crate::save::{SaveContext, WorldRequest, WorldStorage};
use crate::scene::{Scene, SceneOptions};
use crate::ui::{self, Controls, Status};
use eframe::egui;
use glam::Vec3;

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
    frames: u64,
    frame_ms: f32,
    errors: Vec<String>,
}

/// What a frame reports to the page (browser tests read it from the body's data attributes).
#[derive(Clone, Debug, Default)]
pub struct FrameReport<'a> {
    pub frames: u64,
    pub ready: bool,
    pub position: glam::DVec3,
    pub triangles: u64,
    pub undo_steps: usize,
    pub redo_steps: usize,
    /// Every edit is in storage.
    pub saved: bool,
    /// Why the last save failed, in one sentence.
    pub storage_error: Option<&'a str>,
    /// Whether the cursor is on the terrain.
    pub hit: bool,
    pub error: Option<&'a str>,
}

/// The preview colour of each mode.
fn mode_color(mode: BrushMode) -> Vec3 {
    match mode {
        BrushMode::Raise => Vec3::new(0.35, 0.95, 0.45),
        BrushMode::Dig => Vec3::new(1.0, 0.45, 0.25),
        BrushMode::Smooth => Vec3::new(0.4, 0.7, 1.0),
        BrushMode::Flatten => Vec3::new(1.0, 0.9, 0.3),
    }
}

/// The eframe wgpu configuration: the same device limits as headless runs (WebGPU defaults).
pub fn wgpu_options() -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = std::sync::Arc::new(crate::gpu::device_descriptor);
    egui_wgpu::WgpuConfiguration { wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup), ..Default::default() }
}

impl StrataApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: &SceneOptions, storage: Box<dyn WorldStorage>) -> Result<Self, String> {
        let rs = cc.wgpu_render_state.as_ref().ok_or("eframe started without its wgpu renderer")?;
        let gpu = Gpu::from_parts(rs.device.clone(), rs.queue.clone(), rs.adapter.get_info());
        log::info!("GPU: {} ({:?})", gpu.info.name, gpu.info.backend);
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let scene = Scene::new(&gpu, options);
        let picker = Picker::new(&gpu);
        let mut controls = Controls::default();
        if let Some(w) = &options.world {
            controls.brush = w.header.brush;
        }
        Ok(Self {
            gpu,
            scene,
            target: None,
            controls,
            picker,
            hover: None,
            stroke_plane: None,
            storage,
            frames: 0,
            frame_ms: 0.0,
            errors: Vec::new(),
        })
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
        if undo || std::mem::take(&mut self.controls.undo) {
            edits.undo();
        }
        if redo || std::mem::take(&mut self.controls.redo) {
            edits.redo();
        }
        let mode = if invert { brush.mode.inverted() } else { brush.mode };
        let held = response.is_pointer_button_down_on() && ui.input(|i| i.pointer.primary_down());
        if !held {
            edits.end_stroke();
            self.stroke_plane = None;
        }
        let over = response.hovered() || held;
        self.scene.renderer.brush = self.hover.filter(|_| over).map(|h| BrushPreview {
            centre: h.position,
            radius: brush.radius,
            cube: brush.shape == BrushShape::Cube,
            color: mode_color(mode),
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
        let stroking = self.scene.world.edits.is_stroking();
        let mut cx = SaveContext {
            world: &mut self.scene.world,
            gpu: &self.gpu,
            camera: &self.scene.camera,
            brush: &self.controls.brush,
            now: ui.input(|i| i.time),
            stroking,
        };
        let opened = self.storage.update(&mut cx);
        let opened = opened.or_else(|| requests.into_iter().find_map(|r| self.storage.request(r, &mut cx)));
        if let Some(opened) = opened {
            self.scene.camera = opened.camera;
            self.controls.brush = opened.brush;
            self.controls.discard_unsaved = false;
            self.hover = None;
        }
    }

    fn fly(&mut self, ui: &egui::Ui, look: egui::Vec2, dt: f32) {
        use egui::Key;
        let cam = &mut self.scene.camera;
        cam.yaw += look.x * 0.004;
        cam.pitch -= look.y * 0.004;
        cam.clamp_pitch();
        let (mut dir, mut fast) = (Vec3::ZERO, false);
        ui.input(|i| {
            let key = |k: Key| if i.key_down(k) { 1.0 } else { 0.0 };
            dir += cam.forward() * (key(Key::W) - key(Key::S));
            dir += cam.right() * (key(Key::D) - key(Key::A));
            dir.y += key(Key::Space) + key(Key::E) - key(Key::Q) - if i.modifiers.ctrl { 1.0 } else { 0.0 };
            cam.yaw += (key(Key::ArrowRight) - key(Key::ArrowLeft)) * 1.5 * dt;
            cam.pitch += (key(Key::ArrowUp) - key(Key::ArrowDown)) * 1.0 * dt;
            fast = i.modifiers.shift;
        });
        cam.clamp_pitch();
        let speed = self.controls.speed * if fast { 4.0 } else { 1.0 };
        cam.position += (dir.normalize_or_zero() * speed * dt).as_dvec3();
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
        Some(*id)
    }
}

impl eframe::App for StrataApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let dt = ui.input(|i| i.stable_dt).min(0.1);
        self.frame_ms = self.frame_ms * 0.9 + dt * 1000.0 * 0.1;
        if let Some(hit) = self.picker.poll() {
            self.hover = hit;
        }
        self.scene.world.budget.adapt(dt * 1000.0);
        self.errors.extend(self.gpu.errors.take());
        // The panel shows the latest few; an error repeated every frame must not grow without bound.
        let excess = self.errors.len().saturating_sub(8);
        self.errors.drain(..excess);
        self.keep(ui);
        let storage = self.storage.status(&self.scene.world);
        let status = Status {
            storage: &storage,
            adapter: &self.gpu.info.name,
            frame_ms: self.frame_ms,
            chunks: self.scene.world.built().count(),
            queued: self.scene.world.queued(),
            triangles: self.scene.world.triangles(),
            drawn: self.scene.last_frame,
            memory: self.scene.world.memory(),
            edits: self.scene.world.edits.stats(),
            camera: self.scene.camera,
            errors: &self.errors,
        };
        ui::side_panel(ui, &mut self.controls, &status);
        if std::mem::take(&mut self.controls.teleport) {
            self.scene.camera.position = glam::DVec3::from_array(self.controls.destination);
        }
        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| {
            let size = ui.available_size();
            let ppp = ui.ctx().pixels_per_point();
            let pixels = [(size.x * ppp).round().max(1.0) as u32, (size.y * ppp).round().max(1.0) as u32];
            let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
            let look = if response.dragged_by(egui::PointerButton::Secondary) { response.drag_delta() } else { egui::Vec2::ZERO };
            if response.hovered() || response.has_focus() {
                self.fly(ui, look, dt);
            }
            self.sculpt(ui, &response, dt);
            let cursor = response.hover_pos().or(response.interact_pointer_pos()).map(|p| {
                let d = (p - rect.min) * ppp;
                [d.x.max(0.0) as u32, d.y.max(0.0) as u32]
            });
            if cursor.is_none() {
                self.hover = None;
            }
            // After the brush, so a dab's chunks start re-meshing this frame and show in the next.
            let (position, forward) = (self.scene.camera.position, self.scene.camera.forward());
            if let Err(e) = self.scene.world.update(&self.gpu, position, forward) {
                self.errors.push(e.to_string());
            }
            if let Some(id) = self.render_scene(frame, pixels, cursor) {
                let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
                ui.painter().image(id, rect, uv, egui::Color32::WHITE);
            }
        });
        self.frames += 1;
        #[cfg(target_arch = "wasm32")]
        crate::web::report_frame(&FrameReport {
            frames: self.frames,
            ready: self.scene.world.is_complete(),
            position: self.scene.camera.position,
            triangles: self.scene.world.triangles(),
            undo_steps: self.scene.world.edits.stats().undo_steps,
            redo_steps: self.scene.world.edits.stats().redo_steps,
            saved: storage.saved,
            storage_error: storage.error.as_deref(),
            hit: self.hover.is_some(),
            error: self.errors.last().map(String::as_str),
        });
        ui.ctx().request_repaint();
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
    eframe::run_native("Strata", native, Box::new(move |cc| Ok(Box::new(StrataApp::new(cc, &options, Box::new(storage))?))))
        .map_err(|e| format!("the window could not be opened: {e}"))
}
