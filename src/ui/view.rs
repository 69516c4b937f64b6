//! The View section and the help overlay: how the world is shown (sea, distance, fog, sun, debug
//! views, the minimap), and every control in one place.

use crate::render::renderer::{Look, TerrainView};
use eframe::egui;

/// How the person wants the world shown; remembered between sessions.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViewSettings {
    /// The sea's height; `None`: no sea.
    pub sea_level: Option<f32>,
    /// How far the view reaches (the fog's end), as a share of the built ring's reach.
    pub distance: f32,
    /// Where the fog starts, as a share of the view's reach.
    pub fog: f32,
    /// The sun's compass bearing and elevation, degrees.
    pub sun: [f32; 2],
    pub terrain: TerrainView,
    pub chunk_borders: bool,
    pub minimap: bool,
}

impl Default for ViewSettings {
    fn default() -> Self {
        let (bearing, elevation) = Look::default().sun_angles();
        Self {
            sea_level: Look::default().sea_level,
            distance: 1.0,
            fog: 0.4,
            sun: [bearing, elevation],
            terrain: TerrainView::Shaded,
            chunk_borders: false,
            minimap: true,
        }
    }
}

impl ViewSettings {
    /// Whether every value is one the panel could have set.
    pub fn is_valid(&self) -> bool {
        let finite = [self.distance, self.fog, self.sun[0], self.sun[1], self.sea_level.unwrap_or(0.0)].iter().all(|v| v.is_finite());
        finite
            && (0.1..=1.0).contains(&self.distance)
            && (0.0..=0.95).contains(&self.fog)
            && self.sea_level.is_none_or(|l| l.abs() <= 1.0e6)
    }

    /// Applies the settings to a frame's look; `reach` is the distance the built ring covers.
    pub fn apply(&self, look: &mut Look, reach: f32, has_sea: bool) {
        look.fog_end = (reach * self.distance.clamp(0.1, 1.0)).max(48.0);
        look.fog_start = look.fog_end * self.fog.clamp(0.0, 0.95);
        look.sun_dir = Look::sun_from(self.sun[0], self.sun[1]);
        look.sea_level = self.sea_level.filter(|_| has_sea);
        look.view = self.terrain;
        look.chunk_borders = self.chunk_borders;
    }
}

pub fn view_panel(ui: &mut egui::Ui, v: &mut ViewSettings) {
    let mut sea = v.sea_level.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut sea, "sea");
        let mut level = v.sea_level.unwrap_or(crate::render::renderer::SEA_LEVEL);
        ui.add_enabled(sea, egui::Slider::new(&mut level, -60.0..=80.0).text("level"));
        v.sea_level = sea.then_some(level);
    });
    ui.add(egui::Slider::new(&mut v.distance, 0.2..=1.0).text("distance"));
    ui.add(egui::Slider::new(&mut v.fog, 0.0..=0.9).text("fog start"));
    ui.add(egui::Slider::new(&mut v.sun[0], 0.0..=360.0).text("sun bearing").suffix("°"));
    ui.add(egui::Slider::new(&mut v.sun[1], 2.0..=90.0).text("sun height").suffix("°"));
    ui.horizontal(|ui| {
        for t in TerrainView::ALL {
            ui.selectable_value(&mut v.terrain, t, t.name());
        }
    });
    ui.horizontal(|ui| {
        ui.checkbox(&mut v.chunk_borders, "chunk borders");
        ui.checkbox(&mut v.minimap, "minimap (M)");
    });
}

/// Every control, for the help overlay (F1 or H).
pub const HELP: &[(&str, &str)] = &[
    ("W A S D", "move"),
    ("Space / E, Q", "up, down (flying)"),
    ("G", "walk on the ground, or fly"),
    ("Space", "jump (walking)"),
    ("Shift", "move faster"),
    ("right-drag, arrows", "look around"),
    ("click the view", "capture the mouse (Esc releases it)"),
    ("left-drag, hold", "sculpt with the brush"),
    ("Alt", "invert raise and dig"),
    ("1 – 5", "raise, dig, smooth, flatten, paint"),
    ("wheel, [ ]", "brush radius"),
    ("Ctrl+Z, Ctrl+Shift+Z", "undo, redo"),
    ("Ctrl+S", "save the world"),
    ("Ctrl+Shift+S", "download the world (browser)"),
    ("F2", "screenshot (PNG)"),
    ("M", "minimap"),
    ("Tab", "hide or show the panel"),
    ("F1, H", "this help"),
    ("one finger, two fingers", "look, move (touch)"),
];

pub fn help_window(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Controls").open(open).collapsible(false).resizable(false).anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0]).show(
        ctx,
        |ui| {
            egui::Grid::new("help").num_columns(2).striped(true).show(ui, |ui| {
                for (keys, what) in HELP {
                    ui.monospace(*keys);
                    ui.label(*what);
                    ui.end_row();
                }
            });
        },
    );
}
