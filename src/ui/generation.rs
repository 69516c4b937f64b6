//! The Generation section: the terrain's parameters as sliders, applied when a slider is let go.
//! A world without edits is made again on the spot; a world with edits keeps them against its
//! own parameters, so the panel says so and offers a new world instead.

use super::Controls;
use eframe::egui;
use strata_core::density::params::{DensityKind, DensityParams};

/// What the person asked of the world's generation this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GenerationRequest {
    /// Make this world again with these parameters (it has no edits).
    Regenerate(DensityParams),
    /// Start a new world with these parameters (this one keeps its edits where it is stored).
    NewWorld(DensityParams),
}

pub fn generation_panel(ui: &mut egui::Ui, controls: &mut Controls, current: &DensityParams, edited: bool) {
    if current.kind() != DensityKind::Terrain {
        ui.label(egui::RichText::new(format!("a {} preset: its shape comes from --density", current.kind().name())).small());
        return;
    }
    let mut draft = controls.generation.unwrap_or(*current);
    let let_go = |r: egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
    let slider = |ui: &mut egui::Ui, value: &mut f32, range: std::ops::RangeInclusive<f32>, text: &str| {
        let_go(ui.add(egui::Slider::new(value, range).text(text)))
    };
    let mut released = let_go(ui.add(egui::DragValue::new(&mut draft.seed).prefix("seed ").range(0..=u32::MAX)));
    released |= slider(ui, &mut draft.height_amplitude, 0.0..=160.0, "height");
    released |= slider(ui, &mut draft.surface_level, -60.0..=60.0, "surface");
    released |= slider(ui, &mut draft.mountains, 0.0..=4.0, "mountains");
    released |= slider(ui, &mut draft.cave_amount, 0.0..=3.0, "caves");
    released |= let_go(ui.add(egui::Slider::new(&mut draft.frequency, 1.0 / 160.0..=1.0 / 10.0).logarithmic(true).text("frequency")));
    released |= slider(ui, &mut draft.detail_amplitude, 0.0..=24.0, "detail");
    released |= let_go(ui.add(egui::Slider::new(&mut draft.octaves, 1..=8).text("octaves")));
    released |= slider(ui, &mut draft.lacunarity, 1.5..=3.0, "lacunarity");
    released |= slider(ui, &mut draft.gain, 0.2..=0.8, "gain");
    let draft = draft.with_derived();
    let changed = draft != *current;
    controls.generation = changed.then_some(draft);
    if edited && changed {
        ui.colored_label(
            egui::Color32::from_rgb(240, 200, 110),
            "This world has edits, made on its own generation: changing it starts a new world, and this one keeps its edits where it is saved.",
        );
        ui.horizontal(|ui| {
            if ui.button("New world with these").clicked() {
                controls.generation_request = Some(GenerationRequest::NewWorld(draft));
            }
            if ui.button("Keep this world").clicked() {
                controls.generation = None;
            }
        });
    } else if changed && released {
        controls.generation_request = Some(GenerationRequest::Regenerate(draft));
    }
    ui.label(egui::RichText::new("Let go of a slider to make the world again, nearest chunks first").small());
}
