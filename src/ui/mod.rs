//! The egui panels: read plain status values and edit plain settings; no GPU state lives here.

pub mod generation;
pub mod minimap;
pub mod view;

use crate::edit::EditStats;
use crate::render::renderer::FrameStats;
use crate::render::scale::RenderScale;
use crate::save::{StorageStatus, WorldRequest};
use eframe::egui;
use generation::GenerationRequest;
use strata_core::camera::Camera;
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::{Brush, BrushMode, BrushShape, RADIUS_RANGE};
use strata_core::material::Material;
use strata_core::motion::MotionMode;
use strata_core::world::chunk::WORLD_LIMIT;
use view::ViewSettings;

/// Settings the person changes from the panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    /// Fly speed in voxels per second.
    pub speed: f32,
    /// Flying, or walking on the ground (G).
    pub motion: MotionMode,
    /// How the view's resolution follows the GPU.
    pub render_scale: RenderScale,
    /// Where the teleport fields point.
    pub destination: [f64; 3],
    /// Set by the Go button; the app moves the camera and clears it.
    pub teleport: bool,
    pub brush: Brush,
    /// What the paint brush lays down.
    pub paint: Material,
    /// Flatten towards a level plane instead of the surface's own slope.
    pub flatten_level: bool,
    /// Set by the Undo and Redo buttons; the app acts and clears them.
    pub undo: bool,
    pub redo: bool,
    /// What the World section asked for; the app acts and clears it.
    pub world_request: Option<WorldRequest>,
    /// The path typed under Save as / Open (native).
    pub world_path: String,
    /// Opening another world or starting a new one may drop unsaved edits: asked first.
    pub discard_unsaved: bool,
    /// Generation parameters being changed in the panel, not yet applied.
    pub generation: Option<DensityParams>,
    /// What the Generation section asked for; the app acts and clears it.
    pub generation_request: Option<GenerationRequest>,
    pub view: ViewSettings,
    pub help: bool,
    /// Set by the Screenshot button and F2; the app takes one and clears it.
    pub screenshot: bool,
}

impl Default for Controls {
    fn default() -> Self {
        Self {
            speed: 24.0,
            motion: MotionMode::Fly,
            render_scale: RenderScale::Auto,
            destination: [0.0, 60.0, 0.0],
            teleport: false,
            brush: Brush::default(),
            paint: Material::Rock,
            flatten_level: false,
            undo: false,
            redo: false,
            world_request: None,
            world_path: String::new(),
            discard_unsaved: false,
            generation: None,
            generation_request: None,
            view: ViewSettings::default(),
            help: false,
            screenshot: false,
        }
    }
}

impl Controls {
    /// Whether another world may replace this one (a button, a dropped file): nothing unsaved
    /// would be lost (`saved`), or the person said to discard it.
    pub fn may_leave(&self, saved: bool) -> bool {
        saved || self.discard_unsaved
    }
}

/// The part of the controls remembered between sessions (eframe keeps it: in a file natively,
/// in the browser's local storage on the web).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    pub speed: f32,
    pub brush: Brush,
    pub paint: Material,
    pub flatten_level: bool,
    pub view: ViewSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self::of(&Controls::default())
    }
}

impl Settings {
    /// The key they are kept under.
    pub const KEY: &'static str = "strata.settings";

    pub fn of(c: &Controls) -> Self {
        Self { speed: c.speed, brush: c.brush, paint: c.paint, flatten_level: c.flatten_level, view: c.view }
    }

    /// Puts remembered settings into the controls; values that are out of range are left as
    /// they are (a settings file is input like any other).
    pub fn apply(&self, c: &mut Controls) {
        if self.speed.is_finite() && (2.0..=400.0).contains(&self.speed) {
            c.speed = self.speed;
        }
        if self.brush.problem().is_none() {
            c.brush = self.brush;
        }
        c.paint = self.paint;
        c.flatten_level = self.flatten_level;
        if self.view.is_valid() {
            c.view = self.view;
        }
    }
}

/// What the panel shows.
pub struct Status<'a> {
    pub storage: &'a StorageStatus,
    pub adapter: &'a str,
    pub frame_ms: f32,
    /// The resolution the view is drawn at, per axis.
    pub render_scale: f32,
    pub chunks: usize,
    pub queued: usize,
    pub triangles: u64,
    pub drawn: FrameStats,
    pub memory: crate::world::WorldMemory,
    pub edits: EditStats,
    pub camera: Camera,
    pub errors: &'a [String],
    pub params: DensityParams,
    /// The world has edits (its generation can no longer change).
    pub edited: bool,
    /// Milliseconds of GPU work per generated chunk (density and meshing), when measured.
    pub chunk_ms: Option<f32>,
    /// The walker waits for ground that is not built (or not read back) yet.
    pub waiting_for_ground: bool,
    /// The world is shared: the connection in words, and who is here with their colour.
    pub sharing: Option<SharedStatus<'a>>,
}

/// A shared world as the panel shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct SharedStatus<'a> {
    pub status: &'a str,
    pub peers: Vec<(&'a str, [u8; 3])>,
}

/// The open side panel's width (points).
const PANEL_WIDTH: f32 = 230.0;

/// Views narrower than this (points) start with the panel collapsed: open, its `PANEL_WIDTH` would
/// take more than a third of the view and crowd the terrain it is there to change.
pub const PANEL_CROWDS_BELOW: f32 = 700.0;

/// How the host set the side panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PanelChoice {
    /// Open where the view is at least [`PANEL_CROWDS_BELOW`] wide, else collapsed behind a button.
    Auto,
    /// Open at any size.
    Open,
    /// Neither panel nor button (Tab still shows it).
    Hidden,
}

/// The side panel as shown: the host's choice and whether it is open, decided at the first
/// frame that knows the view's width and the person's from then on (a resize leaves it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SidePanel {
    choice: PanelChoice,
    open: Option<bool>,
}

impl SidePanel {
    pub fn new(choice: PanelChoice) -> Self {
        Self { choice, open: None }
    }

    /// Decides, once, whether the panel starts open in a view `width` points wide (0 while the
    /// width is not known).
    pub fn settle(&mut self, width: f32) {
        if self.open.is_none() && width > 0.0 {
            self.open = Some(match self.choice {
                PanelChoice::Auto => width >= PANEL_CROWDS_BELOW,
                PanelChoice::Open => true,
                PanelChoice::Hidden => false,
            });
        }
    }

    pub fn is_open(&self) -> bool {
        self.open == Some(true)
    }

    /// Opens a closed panel or closes an open one (Tab, the panel's buttons).
    pub fn toggle(&mut self) {
        self.open = Some(!self.is_open());
    }

    /// A closed panel leaves a button that opens it, unless the host hid the panel.
    pub fn has_button(&self) -> bool {
        self.open == Some(false) && self.choice != PanelChoice::Hidden
    }
}

/// The button a closed panel leaves at the view's top left.
pub fn panel_button(ui: &egui::Ui, panel: &mut SidePanel) {
    if !panel.has_button() {
        return;
    }
    let corner = ui.ctx().content_rect().min + egui::vec2(8.0, 8.0);
    egui::Area::new(egui::Id::unique("strata-panel-button")).fixed_pos(corner).show(ui.ctx(), |ui| {
        if ui.button("» Panel").on_hover_text("Open the panel (Tab)").clicked() {
            panel.toggle();
        }
    });
}

/// The open panel, with a button that collapses it; returns its width (points).
pub fn side_panel(ui: &mut egui::Ui, panel: &mut SidePanel, controls: &mut Controls, s: &Status) -> f32 {
    let shown = egui::Panel::left("strata-panel").resizable(false).default_size(PANEL_WIDTH).show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.heading("Strata");
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("«").on_hover_text("Collapse the panel (Tab)").clicked() {
                    panel.toggle();
                }
            });
        });
        egui::ScrollArea::vertical().show(ui, |ui| panel_contents(ui, controls, s));
    });
    shown.response.rect.width()
}

fn panel_contents(ui: &mut egui::Ui, controls: &mut Controls, s: &Status) {
    ui.label(egui::RichText::new(s.adapter).small());
    // Errors first, where they cannot scroll out of sight.
    for e in s.errors.iter().rev().take(3) {
        ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
    }
    world_status(ui, controls, s.storage);
    if let Some(sharing) = &s.sharing {
        ui.label(egui::RichText::new(format!("Shared: {}", sharing.status)).strong());
        for &(name, [r, g, b]) in &sharing.peers {
            ui.colored_label(egui::Color32::from_rgb(r, g, b), format!("● {name}"));
        }
    }
    ui.separator();
    egui::Grid::new("stats").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.monospace(v);
            ui.end_row();
        };
        row("frame", format!("{:.1} ms ({:.0} fps)", s.frame_ms, 1000.0 / s.frame_ms.max(0.1)));
        row("resolution", format!("{:.0} %", s.render_scale * 100.0));
        row("chunks", format!("{} built, {} queued", s.chunks, s.queued));
        row("drawn", format!("{} ({} culled)", s.drawn.chunks_drawn, s.drawn.chunks_culled));
        row("triangles", format!("{:.2} M", s.triangles as f64 / 1e6));
        if let Some(ms) = s.chunk_ms {
            row("per chunk", format!("{ms:.2} ms"));
        }
        let mib = |b: u64| b as f64 / (1 << 20) as f64;
        let m = s.memory;
        row("GPU memory", format!("{:.1} MiB", mib(m.total())));
        row("  vertices", format!("{:.1} MiB", mib(m.vertices)));
        row("  indices", format!("{:.1} MiB", mib(m.indices)));
        row("  pool free", format!("{:.1} MiB", mib(m.pool_reserved - m.vertices - m.indices - m.draws)));
        row("  batch", format!("{:.1} MiB", mib(m.scratch)));
        row("  density", format!("{:.1} MiB", mib(m.density_cache)));
        let p = s.camera.position;
        row("position", format!("{:.0}, {:.0}, {:.0}", p.x, p.y, p.z));
    });
    ui.separator();
    ui.horizontal(|ui| {
        ui.selectable_value(&mut controls.motion, MotionMode::Fly, "Fly");
        ui.selectable_value(&mut controls.motion, MotionMode::Walk, "Walk");
        if s.waiting_for_ground {
            ui.label(egui::RichText::new("waiting for the ground…").small());
        }
    });
    ui.add(egui::Slider::new(&mut controls.speed, 2.0..=400.0).logarithmic(true).text("fly speed"));
    resolution_choice(ui, &mut controls.render_scale);
    ui.horizontal(|ui| {
        for (axis, v) in ["x", "y", "z"].iter().zip(controls.destination.iter_mut()) {
            ui.label(*axis);
            ui.add(egui::DragValue::new(v).speed(16.0).range(-WORLD_LIMIT..=WORLD_LIMIT).max_decimals(0));
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Teleport").clicked() {
            controls.teleport = true;
        }
        if ui.button("Screenshot").on_hover_text("F2").clicked() {
            controls.screenshot = true;
        }
        if ui.button("Help").on_hover_text("F1").clicked() {
            controls.help = true;
        }
    });
    ui.label(egui::RichText::new("WASD move · Space/E up · Q down · G walk\nShift faster · right-drag or arrows to look").small());
    ui.separator();
    brush_panel(ui, controls, &s.edits);
    ui.separator();
    ui.collapsing("Generation", |ui| generation::generation_panel(ui, controls, &s.params, s.edited));
    ui.collapsing("View", |ui| view::view_panel(ui, &mut controls.view));
    ui.separator();
    world_panel(ui, controls, s.storage, &s.params);
}

/// The view's resolution: automatic (lowered while frames are slow) or fixed.
fn resolution_choice(ui: &mut egui::Ui, scale: &mut RenderScale) {
    let name = |s: RenderScale| match s {
        RenderScale::Auto => "auto".to_string(),
        RenderScale::Fixed(f) => format!("{:.0} %", f * 100.0),
    };
    egui::ComboBox::from_label("resolution").selected_text(name(*scale)).show_ui(ui, |ui| {
        for choice in
            [RenderScale::Auto, RenderScale::Fixed(1.0), RenderScale::Fixed(0.75), RenderScale::Fixed(0.5), RenderScale::Fixed(0.25)]
        {
            ui.selectable_value(scale, choice, name(choice));
        }
    });
}

/// The world's name and whether it is saved, at the top; a storage failure with its way out.
fn world_status(ui: &mut egui::Ui, controls: &mut Controls, s: &StorageStatus) {
    let state = if s.saving {
        "saving…"
    } else if s.saved {
        "saved"
    } else {
        "unsaved edits"
    };
    ui.horizontal_wrapped(|ui| {
        ui.strong("World");
        ui.label(&s.name);
        let color = if s.saved { egui::Color32::from_rgb(140, 210, 140) } else { egui::Color32::from_rgb(240, 200, 110) };
        ui.colored_label(color, state);
    });
    if let Some(e) = &s.error {
        ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
        if cfg!(target_arch = "wasm32") && ui.button("Download world").clicked() {
            controls.world_request = Some(WorldRequest::Download);
        }
    }
    if let Some(n) = &s.notice {
        ui.label(egui::RichText::new(n).small());
    }
    for offer in &s.offers {
        ui.colored_label(egui::Color32::from_rgb(240, 200, 110), &offer.sentence);
        ui.horizontal_wrapped(|ui| {
            for (label, request) in &offer.choices {
                // A choice that replaces the world asks first, as Open does.
                let enabled = !request.replaces_world() || controls.may_leave(s.saved);
                if ui.add_enabled(enabled, egui::Button::new(label)).clicked() {
                    controls.world_request = Some(request.clone());
                }
            }
        });
    }
}

/// Saving and opening worlds: the actions this platform has.
fn world_panel(ui: &mut egui::Ui, controls: &mut Controls, s: &StorageStatus, params: &DensityParams) {
    ui.strong("World");
    let web = cfg!(target_arch = "wasm32");
    // Opening or starting another world drops edits that are not saved: ask first.
    let may_leave = controls.may_leave(s.saved);
    let mut request = None;
    ui.horizontal_wrapped(|ui| {
        if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
            request = Some(WorldRequest::Save);
        }
        if web {
            if ui.button("Download world").on_hover_text("Ctrl+Shift+S").clicked() {
                request = Some(WorldRequest::Download);
            }
            if ui.add_enabled(may_leave, egui::Button::new("Open file…")).clicked() {
                request = Some(WorldRequest::Pick);
            }
        }
    });
    if !s.saved {
        ui.checkbox(&mut controls.discard_unsaved, "discard unsaved edits to open another world");
    }
    if request.is_some() {
        controls.world_request = request;
    }
    if web {
        if ui.add_enabled(may_leave, egui::Button::new("New world")).clicked() {
            controls.world_request = Some(WorldRequest::New(*params));
        }
    } else {
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut controls.world_path).hint_text("cave.strata").desired_width(120.0));
            if ui.button("Save as").clicked() {
                controls.world_request = Some(WorldRequest::SaveAs(controls.world_path.clone()));
            }
            if ui.add_enabled(may_leave, egui::Button::new("Open")).clicked() {
                controls.world_request = Some(WorldRequest::Open(controls.world_path.clone()));
            }
        });
    }
    for (id, name) in &s.worlds {
        ui.horizontal(|ui| {
            if ui.add_enabled(may_leave, egui::Button::new(format!("Open {name}")).small()).clicked() {
                controls.world_request = Some(WorldRequest::Open(id.clone()));
            }
            if web && ui.small_button("Delete").clicked() {
                controls.world_request = Some(WorldRequest::Delete(id.clone()));
            }
        });
    }
    if let Some(a) = &s.autosave {
        ui.label(egui::RichText::new(format!("autosave: {a}")).small());
    }
    ui.label(egui::RichText::new("Drop a .strata file on the window to open it").small());
}

fn brush_panel(ui: &mut egui::Ui, controls: &mut Controls, e: &EditStats) {
    let brush = &mut controls.brush;
    ui.horizontal_wrapped(|ui| {
        for mode in BrushMode::ALL {
            ui.selectable_value(&mut brush.mode, mode, mode.name());
        }
    });
    ui.horizontal(|ui| {
        for shape in BrushShape::ALL {
            ui.selectable_value(&mut brush.shape, shape, shape.name());
        }
        if brush.mode == BrushMode::Flatten {
            ui.checkbox(&mut controls.flatten_level, "level");
        }
    });
    if brush.mode == BrushMode::Paint {
        ui.horizontal_wrapped(|ui| {
            for m in Material::ALL {
                let c = m.swatch().powf(1.0 / 2.2) * 255.0;
                let text = egui::RichText::new(m.name()).color(egui::Color32::from_rgb(c.x as u8, c.y as u8, c.z as u8));
                ui.selectable_value(&mut controls.paint, m, text).on_hover_text(if m == Material::Auto {
                    "takes paint off: slope and height choose again"
                } else {
                    "paints this material"
                });
            }
        });
    }
    ui.add(egui::Slider::new(&mut brush.radius, RADIUS_RANGE).logarithmic(true).text("radius"));
    ui.add(egui::Slider::new(&mut brush.strength, 0.1..=4.0).logarithmic(true).text(if brush.mode == BrushMode::Paint {
        "coverage"
    } else {
        "strength"
    }));
    ui.add(egui::Slider::new(&mut brush.falloff, 0.0..=1.0).text("falloff"));
    ui.horizontal(|ui| {
        controls.undo |= ui.add_enabled(e.undo_steps > 0, egui::Button::new(format!("Undo ({})", e.undo_steps))).clicked();
        controls.redo |= ui.add_enabled(e.redo_steps > 0, egui::Button::new(format!("Redo ({})", e.redo_steps))).clicked();
    });
    let mib = |b: usize| b as f64 / (1 << 20) as f64;
    ui.label(egui::RichText::new(format!("undo memory {:.1} of {:.0} MiB", mib(e.undo_bytes), mib(e.undo_limit))).small());
    ui.label(egui::RichText::new(format!("{} edited chunks saved ({:.2} MiB)", e.stored_chunks, mib(e.stored_bytes))).small());
    ui.label(
        egui::RichText::new("Left-drag sculpts · Alt inverts raise/dig\nwheel or [ ] radius · Ctrl+Z undo · Ctrl+Shift+Z redo").small(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use eframe::Storage as _;
    use std::collections::HashMap;

    /// eframe's storage as a map (a file natively, local storage on the web).
    #[derive(Default)]
    struct Kept(HashMap<String, String>);

    impl eframe::Storage for Kept {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_string(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }

    fn restored(kept: &Kept) -> Controls {
        let mut controls = Controls::default();
        if let Some(s) = eframe::get_value::<Settings>(kept, Settings::KEY) {
            s.apply(&mut controls);
        }
        controls
    }

    #[test]
    fn settings_survive_a_restart_and_bad_ones_are_left_out() {
        let c = Controls {
            speed: 80.0,
            brush: Brush { mode: BrushMode::Paint, radius: 11.0, ..Brush::default() },
            paint: Material::Snow,
            view: ViewSettings { sea_level: Some(12.0), sun: [200.0, 35.0], minimap: false, ..ViewSettings::default() },
            ..Controls::default()
        };
        let mut kept = Kept::default();
        eframe::set_value(&mut kept, Settings::KEY, &Settings::of(&c));
        assert_eq!(Settings::of(&restored(&kept)), Settings::of(&c), "every remembered setting comes back");

        // A hand-edited or damaged file: what is out of range is left at its default, the rest kept.
        let bad = Settings {
            speed: f32::NAN,
            brush: Brush { radius: 900.0, ..c.brush },
            view: ViewSettings { distance: 7.0, ..c.view },
            ..Settings::of(&c)
        };
        eframe::set_value(&mut kept, Settings::KEY, &bad);
        let back = restored(&kept);
        let defaults = Controls::default();
        assert_eq!((back.speed, back.brush, back.view), (defaults.speed, defaults.brush, defaults.view));
        assert_eq!(back.paint, Material::Snow);
        kept.set_string(Settings::KEY, "not settings at all".into());
        assert_eq!(Settings::of(&restored(&kept)), Settings::of(&defaults), "unreadable settings are the defaults");
    }

    #[test]
    fn view_settings_set_the_fog_sun_and_sea_of_a_frame() {
        let mut look = crate::render::renderer::Look::default();
        let v = ViewSettings { distance: 0.5, fog: 0.25, sun: [90.0, 30.0], sea_level: Some(5.0), ..ViewSettings::default() };
        v.apply(&mut look, 272.0, true);
        assert_eq!((look.fog_end, look.fog_start), (136.0, 34.0));
        assert!((look.sun_dir - glam::Vec3::new(0.866, 0.5, 0.0)).length() < 1e-3, "east, 30° up: {}", look.sun_dir);
        assert_eq!(look.sea_level, Some(5.0));
        v.apply(&mut look, 272.0, false);
        assert_eq!(look.sea_level, None, "no sea where the world has no heightmap");
        let (bearing, elevation) = look.sun_angles();
        assert!((bearing - 90.0).abs() < 1e-3 && (elevation - 30.0).abs() < 1e-3);
        assert!(ViewSettings::default().is_valid() && !ViewSettings { fog: f32::INFINITY, ..v }.is_valid());
    }

    #[test]
    fn the_panel_starts_open_where_it_leaves_room_and_then_is_the_persons() {
        let start = |choice, width| {
            let mut p = SidePanel::new(choice);
            p.settle(width);
            (p.is_open(), p.has_button())
        };
        assert_eq!(start(PanelChoice::Auto, 480.0), (false, true), "a small embed: collapsed behind its button");
        assert_eq!(start(PanelChoice::Auto, 699.0), (false, true));
        assert_eq!(start(PanelChoice::Auto, PANEL_CROWDS_BELOW), (true, false));
        assert_eq!(start(PanelChoice::Auto, 960.0), (true, false), "the page");
        assert_eq!(start(PanelChoice::Open, 300.0), (true, false));
        assert_eq!(start(PanelChoice::Hidden, 1920.0), (false, false), "neither panel nor button");

        // Undecided until the width is known; decided once, then toggled by the person only.
        let mut p = SidePanel::new(PanelChoice::Auto);
        p.settle(0.0);
        assert!(!p.is_open() && !p.has_button());
        p.settle(480.0);
        p.toggle();
        p.settle(1920.0);
        assert!(p.is_open(), "opened by the person, and left open by a resize");
        p.toggle();
        p.settle(1920.0);
        assert_eq!((p.is_open(), p.has_button()), (false, true));

        // A hidden panel opens with Tab and closes to nothing.
        let mut p = SidePanel::new(PanelChoice::Hidden);
        p.settle(480.0);
        p.toggle();
        assert!(p.is_open());
        p.toggle();
        assert_eq!((p.is_open(), p.has_button()), (false, false));
    }
}
