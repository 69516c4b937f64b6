//! The minimap, painted over the view's bottom-left corner: water, height contours, an N and the
//! camera as an arrow at the centre. North is up: screen right is +x (east) and screen up is
//! -z, the camera's forward at yaw 0, so the arrow points where the camera looks.

use crate::map::{ContourKind, HALF_EXTENT, MapGrid, Minimap, SAMPLES, SPACING, VIEW_RADIUS};
use eframe::egui::{self, Align2, Color32, FontId, Pos2, Rect, Stroke, Vec2};
use glam::{DVec2, DVec3};

/// The map's side in points, where the view has room for it.
pub const SIDE: f32 = 200.0;
/// Its largest share of the view's smaller side, so a small embed keeps the terrain in sight
/// (a 480×400 view gets a map of 120 points).
const SHARE_OF_VIEW: f32 = 0.3;
/// Space between the map and the view's edges, in points.
const MARGIN: f32 = 10.0;

const BACKGROUND: Color32 = Color32::from_rgba_premultiplied(18, 24, 18, 200);
const WATER: Color32 = Color32::from_rgba_premultiplied(24, 66, 120, 150);
const CONTOUR: Color32 = Color32::from_rgba_premultiplied(150, 120, 88, 170);
const SHORELINE: Color32 = Color32::from_rgb(236, 214, 140);

/// Where the map is on screen and which square of the world it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapFrame {
    pub rect: Rect,
    /// World x and z at the rect's centre.
    pub centre: DVec2,
    /// Voxels from the centre to each edge.
    pub radius: f64,
}

impl MapFrame {
    /// The screen position of world `(x, z)`: east right, north (-z) up.
    pub fn to_screen(&self, xz: DVec2) -> Pos2 {
        let d = (xz - self.centre).as_vec2() * self.points_per_voxel();
        self.rect.center() + Vec2::new(d.x, d.y)
    }

    fn points_per_voxel(&self) -> f32 {
        self.rect.width() / (2.0 * self.radius) as f32
    }
}

/// The screen direction of the camera's forward at `yaw` ([`Camera::forward`] in x and z; z
/// grows down the screen).
///
/// [`Camera::forward`]: strata_core::camera::Camera::forward
pub fn heading(yaw: f32) -> Vec2 {
    let (sin, cos) = yaw.sin_cos();
    Vec2::new(sin, -cos)
}

/// Paints the map in the bottom-left corner of `view` (the page keeps the top-right for its
/// Copy link button and the bottom-right for its help card), centred on the camera.
pub fn show(ui: &egui::Ui, view: Rect, map: &Minimap, camera_position: DVec3, yaw: f32) {
    let side = SIDE.min(SHARE_OF_VIEW * view.width().min(view.height()));
    let rect = Rect::from_min_size(egui::pos2(view.left() + MARGIN, view.bottom() - MARGIN - side), egui::vec2(side, side));
    let frame = MapFrame { rect, centre: DVec2::new(camera_position.x, camera_position.z), radius: VIEW_RADIUS };
    let painter = ui.painter().with_clip_rect(rect);
    painter.rect_filled(rect, 4.0, BACKGROUND);
    let text = |pos, anchor, text: &str| painter.text(pos, anchor, text, FontId::proportional(12.0), Color32::from_white_alpha(220));
    match map.grid() {
        Some(grid) => {
            paint_water(ui.ctx(), &painter, &frame, grid);
            paint_contours(&painter, &frame, grid);
        }
        None => {
            let why = if map.filling().is_some() { "mapping…" } else { "no heightmap to map" };
            text(rect.center() + egui::vec2(0.0, 16.0), Align2::CENTER_TOP, why);
        }
    }
    text(rect.center_top() + egui::vec2(0.0, 3.0), Align2::CENTER_TOP, "N");
    let (c, ahead) = (rect.center(), heading(yaw));
    let right = -ahead.rot90();
    // Tip, back right, back left: clockwise on screen, the winding epaint fills fastest.
    let arrow = vec![c + ahead * 9.0, c - ahead * 5.0 + right * 5.5, c - ahead * 5.0 - right * 5.5];
    painter.add(egui::Shape::convex_polygon(arrow, Color32::WHITE, Stroke::new(1.0, Color32::BLACK)));
}

/// The water mask as a texture, one texel per sample, made once per grid.
fn paint_water(ctx: &egui::Context, painter: &egui::Painter, frame: &MapFrame, grid: &MapGrid) {
    let id = egui::Id::unique("strata-minimap-water");
    let cached = ctx.data(|d| d.get_temp::<(u64, egui::TextureHandle)>(id)).filter(|(generation, _)| *generation == grid.generation);
    let texture = cached.map(|(_, t)| t).unwrap_or_else(|| {
        let pixels = grid.water.iter().map(|&w| if w { WATER } else { Color32::TRANSPARENT }).collect();
        let texture = ctx.load_texture("minimap water", egui::ColorImage::new([SAMPLES, SAMPLES], pixels), egui::TextureOptions::LINEAR);
        ctx.data_mut(|d| d.insert_temp(id, (grid.generation, texture.clone())));
        texture
    });
    // Texel centres on the samples: the image reaches half a spacing past the outer ones.
    let reach = DVec2::splat(HALF_EXTENT + f64::from(SPACING) / 2.0);
    let rect = Rect::from_min_max(frame.to_screen(grid.centre - reach), frame.to_screen(grid.centre + reach));
    let uv = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
    painter.image(texture.id(), rect, uv, Color32::WHITE);
}

fn paint_contours(painter: &egui::Painter, frame: &MapFrame, grid: &MapGrid) {
    let (origin, scale) = (frame.to_screen(grid.centre), frame.points_per_voxel());
    for c in grid.contours.iter().filter(|c| c.line.points.len() >= 2) {
        let stroke = match c.kind {
            ContourKind::Intermediate => Stroke::new(0.7, CONTOUR),
            ContourKind::Index => Stroke::new(1.4, CONTOUR),
            ContourKind::Shoreline => Stroke::new(1.4, SHORELINE),
        };
        let points = c.line.points.iter().map(|p| origin + Vec2::new(p.x, p.y) * scale).collect();
        painter.add(if c.line.closed { egui::Shape::closed_line(points, stroke) } else { egui::Shape::line(points, stroke) });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_core::camera::Camera;

    fn frame() -> MapFrame {
        let rect = Rect::from_min_size(egui::pos2(600.0, 10.0), egui::vec2(200.0, 200.0));
        MapFrame { rect, centre: DVec2::new(1_000_000.0, -300_000.0), radius: 100.0 }
    }

    fn close(a: Pos2, b: Pos2) -> bool {
        a.distance(b) < 1e-3
    }

    #[test]
    fn north_is_up_and_east_is_right() {
        let f = frame();
        let c = f.rect.center();
        assert!(close(f.to_screen(f.centre), c));
        assert!(close(f.to_screen(f.centre + DVec2::new(0.0, -50.0)), c - egui::vec2(0.0, 50.0)), "north (-z) is up");
        assert!(close(f.to_screen(f.centre + DVec2::new(100.0, 0.0)), f.rect.right_center()), "east (+x) is right, at the edge");
        assert!(close(f.to_screen(f.centre + DVec2::new(-100.0, 100.0)), f.rect.left_bottom()));
    }

    #[test]
    fn the_arrow_points_where_the_camera_looks() {
        let f = frame();
        assert!((heading(0.0) - egui::vec2(0.0, -1.0)).length() < 1e-6, "yaw 0 looks north, up the map");
        assert!((heading(std::f32::consts::FRAC_PI_2) - egui::vec2(1.0, 0.0)).length() < 1e-6, "turning right looks east");
        for yaw in [0.0, 0.4, 2.0, -2.9] {
            let forward = Camera { yaw, pitch: -0.5, ..Camera::default() }.forward();
            let ahead = f.centre + DVec2::new(f64::from(forward.x), f64::from(forward.z)) * 60.0;
            let on_map = (f.to_screen(ahead) - f.rect.center()).normalized();
            assert!((on_map - heading(yaw)).length() < 1e-4, "yaw {yaw}: the camera looks {on_map:?}, the arrow {:?}", heading(yaw));
        }
    }
}
