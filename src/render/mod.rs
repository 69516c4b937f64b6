//! Drawing: the camera, the sky and terrain passes, and the offscreen target every frame is
//! rendered into (the window shows it through egui; headless commands read it back as a PNG).

pub use strata_core::camera;
pub mod renderer;
pub mod scale;
pub mod screenshot;
pub mod target;

pub use camera::Camera;
pub use renderer::Renderer;
pub use target::RenderTarget;
