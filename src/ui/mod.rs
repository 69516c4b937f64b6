//! The egui panels: read plain status values and edit plain settings; no GPU state lives here.

pub mod minimap;

use crate::edit::EditStats;
use crate::edit::brush::{Brush, BrushMode, BrushShape, RADIUS_RANGE};
use crate::render::Camera;
use crate::render::renderer::FrameStats;
use crate::render::scale::RenderScale;
use crate::save::{StorageStatus, WorldRequest};
use eframe::egui;

/// Settings the person changes from the panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    /// Fly speed in voxels per second.
    pub speed: f32,
    /// How the view's resolution follows the GPU.
    pub render_scale: RenderScale,
    /// Where the teleport fields point.
    pub destination: [f64; 3],
    /// Set by the Go button; the app moves the camera and clears it.
    pub teleport: bool,
    pub brush: Brush,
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
}

impl Default for Controls {
    fn default() -> Self {
        Self {
            speed: 24.0,
            render_scale: RenderScale::Auto,
            destination: [0.0, 60.0, 0.0],
            teleport: false,
            brush: Brush::default(),
            flatten_level: false,
            undo: false,
            redo: false,
            world_request: None,
            world_path: String::new(),
            discard_unsaved: false,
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
}

pub fn side_panel(ui: &mut egui::Ui, controls: &mut Controls, s: &Status) {
    egui::Panel::left("strata-panel").resizable(false).default_size(230.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| panel_contents(ui, controls, s));
    });
}

fn panel_contents(ui: &mut egui::Ui, controls: &mut Controls, s: &Status) {
    ui.heading("Strata");
    ui.label(egui::RichText::new(s.adapter).small());
    // Errors first, where they cannot scroll out of sight.
    for e in s.errors.iter().rev().take(3) {
        ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
    }
    world_status(ui, controls, s.storage);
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
    ui.add(egui::Slider::new(&mut controls.speed, 2.0..=400.0).logarithmic(true).text("speed"));
    resolution_choice(ui, &mut controls.render_scale);
    ui.horizontal(|ui| {
        for (axis, v) in ["x", "y", "z"].iter().zip(controls.destination.iter_mut()) {
            ui.label(*axis);
            ui.add(egui::DragValue::new(v).speed(16.0).range(-1.0e7..=1.0e7).max_decimals(0));
        }
    });
    if ui.button("Teleport").clicked() {
        controls.teleport = true;
    }
    ui.label(egui::RichText::new("WASD move · Space/E up · Q/Ctrl down\nShift faster · right-drag or arrows to look").small());
    ui.separator();
    brush_panel(ui, controls, &s.edits);
    ui.separator();
    world_panel(ui, controls, s.storage);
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
}

/// Saving and opening worlds: the actions this platform has.
fn world_panel(ui: &mut egui::Ui, controls: &mut Controls, s: &StorageStatus) {
    ui.strong("World");
    let mut ask = |r: WorldRequest| controls.world_request = Some(r);
    let web = cfg!(target_arch = "wasm32");
    ui.horizontal_wrapped(|ui| {
        if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
            ask(WorldRequest::Save);
        }
        if web {
            if ui.button("Download world").on_hover_text("Ctrl+Shift+S").clicked() {
                ask(WorldRequest::Download);
            }
            if ui.button("Open file…").clicked() {
                ask(WorldRequest::Pick);
            }
        }
    });
    // Opening or starting another world drops edits that are not saved: ask first.
    let may_leave = s.saved || {
        ui.checkbox(&mut controls.discard_unsaved, "discard unsaved edits to open another world");
        controls.discard_unsaved
    };
    if web {
        if ui.add_enabled(may_leave, egui::Button::new("New world")).clicked() {
            controls.world_request = Some(WorldRequest::New);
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
    ui.add(egui::Slider::new(&mut brush.radius, RADIUS_RANGE).logarithmic(true).text("radius"));
    ui.add(egui::Slider::new(&mut brush.strength, 0.1..=4.0).logarithmic(true).text("strength"));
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
