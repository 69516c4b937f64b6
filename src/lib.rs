//! Strata: an infinite, editable voxel terrain on WebGPU. Density comes from noise on the GPU,
//! Marching Cubes in WGSL compute shaders meshes it, and the same code runs in a browser, in a
//! native window, and headless on lavapipe. See docs/ARCHITECTURE.md for the rooms.

pub mod app;
pub mod density;
pub mod edit;
pub mod gpu;
pub mod mesh;
pub mod render;
pub mod save;
pub mod scene;
pub mod ui;
pub mod world;

#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
pub mod export;
#[cfg(target_arch = "wasm32")]
pub mod web;
