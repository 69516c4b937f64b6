//! The person's input: shortcuts, the brush at the cursor (and undo and redo), and the keys,
//! mouse and fingers that fly or walk the camera.

use super::StrataApp;
use crate::edit::EditError;
use crate::motion::MotionInput;
use crate::render::renderer::BrushPreview;
use eframe::egui;
use glam::{Vec2, Vec3};
use strata_core::edit::brush::{BRUSH_RATE, Brush, BrushMode, BrushShape, Dab, Plane, RADIUS_RANGE};
use strata_core::material::Material;
use strata_core::motion::MotionMode;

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

/// The motion the keys, `look` and `glide` ask for this frame. Keys held with Ctrl or Cmd are a
/// shortcut (Ctrl+S saves, Ctrl+Shift+S downloads), not a move: the camera stays where it was
/// while one is pressed, which is also why Ctrl is not a key that flies down.
fn key_motion(i: &egui::InputState, look: egui::Vec2, glide: egui::Vec2, dt: f32) -> MotionInput {
    use egui::Key;
    let shortcut = i.modifiers.ctrl || i.modifiers.command;
    let key = |k: Key| if i.key_down(k) && !shortcut { 1.0 } else { 0.0 };
    MotionInput {
        movement: Vec3::new(key(Key::D) - key(Key::A), key(Key::Space) + key(Key::E) - key(Key::Q), key(Key::W) - key(Key::S)),
        turn: Vec2::new(
            look.x * 0.004 + (key(Key::ArrowRight) - key(Key::ArrowLeft)) * 1.5 * dt,
            -look.y * 0.004 + (key(Key::ArrowUp) - key(Key::ArrowDown)) * dt,
        ),
        glide: Vec2::new(glide.x, glide.y),
        fast: i.modifiers.shift,
        jump: key(Key::Space) > 0.0,
    }
}

impl StrataApp {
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

    /// Keys that are not the brush's or the camera's: mode 1–5, the minimap (M), help (F1, H),
    /// screenshot (F2), the panel (Tab). None while a text field has the keyboard.
    pub(super) fn shortcuts(&mut self, ui: &egui::Ui) {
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
            if i.key_pressed(Key::Tab) {
                self.panel.toggle();
            }
        });
    }

    /// The brush: held left button sculpts at the cursor (not on a shared world's view link), Alt inverts raise/dig, the wheel or
    /// `[` `]` size it, Ctrl+Z / Ctrl+Shift+Z (or Ctrl+Y) undo and redo.
    pub(super) fn sculpt(&mut self, ui: &egui::Ui, response: &egui::Response, dt: f32) {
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
        // A shared world's undo is the server's: the host takes it there.
        if self.sharing.is_some() {
            self.shared_input.undo |= undo;
            self.shared_input.redo |= redo;
        } else if let Some(why) = (undo || redo).then(|| self.storage.read_only()).flatten() {
            // Shown, not edited here: an undo would change what is never written.
            say_once(&mut self.errors, why);
        } else {
            if undo {
                edits.undo();
            }
            if redo {
                edits.redo();
            }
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
        self.shared_input.stroke_ended |= ended && self.sharing.is_some();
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
        let view_only = self.sharing.as_ref().is_some_and(|s| !s.can_edit).then_some(VIEW_ONLY);
        if let Some(why) = view_only.or_else(|| self.storage.read_only()) {
            say_once(&mut self.errors, why);
            return;
        }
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
            Ok(()) if self.sharing.is_some() => self.shared_input.dabs.push(dab),
            // The undo or redo asked for first is still landing: this frame's dab waits.
            Ok(()) | Err(EditError::Undoing) => {}
            Err(e) => self.errors.push(e.to_string()),
        }
    }

    /// The person's motion input this frame: `look` turns (pixels of mouse or finger), `glide`
    /// moves (pixels of two fingers: up is forward), the keys fly or walk.
    pub(super) fn motion_input(&mut self, ui: &egui::Ui, look: egui::Vec2, glide: egui::Vec2, dt: f32) -> MotionInput {
        let look = look + std::mem::take(&mut self.look);
        ui.input(|i| key_motion(i, look, glide, dt))
    }

    /// Moves the camera: flying, or walking on what the world knows of its ground.
    pub(super) fn walk_or_fly(&mut self, input: &MotionInput, dt: f32) {
        let controller = &mut self.motion.controller;
        controller.fly_speed = self.controls.speed;
        controller.set_mode(self.controls.motion);
        self.motion.step(&self.gpu, &mut self.scene.world, &mut self.scene.camera, input, dt);
    }
}

/// Says `why` unless it is what was said last (a refusal repeats every frame the person tries).
fn say_once(errors: &mut Vec<String>, why: &str) {
    if errors.last().map(String::as_str) != Some(why) {
        errors.push(why.into());
    }
}

/// What a view link's brush says.
const VIEW_ONLY: &str = "this is a view link: it can watch the world but not edit it";

#[cfg(test)]
mod tests {
    use super::key_motion;
    use eframe::egui::{self, Event, Key, Modifiers, RawInput};
    use glam::Vec3;

    /// The motion one frame gives while `keys` are held with `modifiers`.
    fn movement_holding(keys: &[Key], modifiers: Modifiers) -> Vec3 {
        let keys = keys.iter().map(|&key| Event::Key { key, physical_key: None, pressed: true, repeat: false, modifiers });
        let events = std::iter::once(Event::ModifiersChanged(modifiers)).chain(keys).collect();
        let ctx = egui::Context::default();
        let mut movement = None;
        let _ = ctx.run_ui(RawInput { events, ..RawInput::default() }, |ui| {
            movement = Some(ui.input(|i| key_motion(i, egui::Vec2::ZERO, egui::Vec2::ZERO, 0.1)).movement);
        });
        movement.expect("the pass ran")
    }

    #[test]
    fn keys_fly() {
        assert_eq!(movement_holding(&[Key::S], Modifiers::NONE), Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(movement_holding(&[Key::D, Key::Space], Modifiers::SHIFT), Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(movement_holding(&[Key::A, Key::Q], Modifiers::NONE), Vec3::new(-1.0, -1.0, 0.0));
    }

    #[test]
    fn a_held_shortcut_does_not_move_the_camera() {
        let ctrl = Modifiers::CTRL | Modifiers::COMMAND;
        for (keys, modifiers) in [
            (&[][..], ctrl),
            (&[Key::S][..], ctrl),
            (&[Key::S][..], ctrl | Modifiers::SHIFT),
            (&[Key::Z][..], ctrl),
            (&[Key::W][..], Modifiers::MAC_CMD | Modifiers::COMMAND),
        ] {
            assert_eq!(movement_holding(keys, modifiers), Vec3::ZERO, "{keys:?} with {modifiers:?}");
        }
    }
}
