//! Strata: an infinite, editable voxel terrain on WebGPU. Density comes from noise on the GPU,
//! Marching Cubes in WGSL compute shaders meshes it, and the same code runs in a browser, in a
//! native window, and headless on lavapipe. See docs/ARCHITECTURE.md for the rooms.
//!
//! This crate is the library: the terrain, the world around a camera, the brush, world files
//! and the app. The `strata` command (`cli/`) and the browser's embed API (`web/`) are built on
//! it. Headless, a world is a few lines — generate, sculpt, render:
//!
//! ```
//! use strata::density::params::DensityParams;
//! use strata::edit::brush::{BrushMode, BrushShape};
//! use strata::edit::script::ScriptedStroke;
//! use strata::gpu::Gpu;
//! use strata::material::Material;
//! use strata::scene::{Scene, SceneOptions};
//! use strata::world::ring::RingLayout;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let gpu = Gpu::headless(true)?; // the software adapter (lavapipe), as in CI
//! let options = SceneOptions {
//!     density: DensityParams::parse("sphere:radius=20", 0)?,
//!     layout: Some(RingLayout { radius: 1, coarse_levels: 0, ..RingLayout::default() }),
//!     ..SceneOptions::default()
//! };
//! let mut scene = Scene::new(&gpu, &options);
//! scene.camera.position = glam::DVec3::new(0.0, 10.0, 60.0);
//! scene.camera.pitch = -0.15;
//! let dig = ScriptedStroke {
//!     mode: BrushMode::Dig,
//!     shape: BrushShape::Sphere,
//!     centre: [0.0, 0.0, 20.0],
//!     radius: 8.0,
//!     strength: 4.0,
//!     steps: 3,
//!     normal: None,
//!     material: Material::Auto,
//!     falloff: 0.5,
//! };
//! scene.world.apply_strokes(&gpu, &[dig])?;
//! let rgba = scene.render_headless(&gpu, 64, 48)?; // RGBA8 rows, ready for a PNG encoder
//! assert_eq!(rgba.len(), 64 * 48 * 4);
//! assert!(scene.world.triangles() > 1000, "the dug sphere is meshed");
//! # Ok(())
//! # }
//! ```
//!
//! `examples/headless.rs` adds a PNG and a glTF export; `strata::app` runs the same world in a
//! window or a browser canvas.

pub mod app;
pub mod bench;
pub mod density;
pub mod edit;
pub mod gpu;
pub mod map;
pub mod mesh;
pub mod motion;
pub mod options;
pub mod render;
pub mod save;
pub mod scene;
pub mod ui;
pub mod world;

/// The modules that need no GPU, at the paths they have always had here.
pub use strata_core::material;

#[cfg(not(target_arch = "wasm32"))]
pub mod export;
