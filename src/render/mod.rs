//! Drawing: the camera, the sky and terrain passes, the offscreen target every frame is
//! rendered into (the window shows it through egui; headless commands read it back as a PNG),
//! and picking the terrain point under the cursor from that target's depth.

pub use strata_core::camera;
mod frustum;
pub mod look;
pub mod pick;
pub mod renderer;
pub mod scale;
pub mod target;
mod textures;

pub use camera::Camera;
pub use renderer::Renderer;
pub use target::RenderTarget;
