//! The terrain view: the GPU eframe hands the app, the frame laid out (motion, brush, world
//! update, the render target at the render scale, picking under the cursor) and drawn.

use super::{LOADING_DRAW_SECONDS, StrataApp};
use crate::gpu::{DeviceErrors, Gpu};
use crate::motion::MotionInput;
use crate::render::{Camera, RenderTarget};
use crate::ui;
use eframe::egui;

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
    /// The terrain view: flying, sculpting, generation, and the frame itself (at the render
    /// scale; egui stretches it over the view).
    pub(super) fn view(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, dt: f32) {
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
        if let Some(sharing) = &self.sharing {
            peer_markers(ui, rect, &self.scene.camera, &sharing.peers);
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
        // A new pick only for what the last one did not see: a still cursor lets the app idle.
        if let Some(pixel) = cursor
            && !self.picker.is_busy()
            && self.pace.pick_anew(pixel, &self.scene.camera, self.scene.world.triangles())
        {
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

/// Where world point `p` is drawn in the view `rect`, if it is in front of the camera.
fn screen_point(camera: &crate::render::Camera, rect: egui::Rect, p: glam::DVec3) -> Option<egui::Pos2> {
    let clip = camera.view_proj(rect.aspect_ratio()) * (p - camera.position).as_vec3().extend(1.0);
    if clip.w <= Camera::NEAR {
        return None;
    }
    let ndc = clip.truncate() / clip.w;
    let at = egui::pos2(rect.center().x + ndc.x * rect.width() / 2.0, rect.center().y - ndc.y * rect.height() / 2.0);
    rect.expand(40.0).contains(at).then_some(at)
}

/// The others in a shared world: a ring in their colour where each one's camera is, with their
/// name, and a dot where their brush points.
fn peer_markers(ui: &egui::Ui, rect: egui::Rect, camera: &crate::render::Camera, peers: &[crate::app::PeerMarker]) {
    let painter = ui.painter().with_clip_rect(rect);
    for peer in peers {
        let [r, g, b] = peer.colour;
        let colour = egui::Color32::from_rgb(r, g, b);
        if let Some(at) = screen_point(camera, rect, peer.position) {
            painter.circle(at, 7.0, colour.gamma_multiply(0.6), egui::Stroke::new(2.0, egui::Color32::WHITE));
            let font = egui::FontId::proportional(13.0);
            painter.text(at + egui::vec2(0.0, -12.0), egui::Align2::CENTER_BOTTOM, &peer.name, font, egui::Color32::WHITE);
        }
        if let Some(at) = peer.cursor.and_then(|c| screen_point(camera, rect, c)) {
            painter.circle(at, 4.0, colour, egui::Stroke::new(1.0, egui::Color32::BLACK));
        }
    }
}
