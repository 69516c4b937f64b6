//! Strata's core: what a program needs of a Strata world without a GPU. Chunk coordinates and
//! the ring's layout, the density function (the CPU reference), the brush and its CPU twin,
//! strokes, edit patches and the edit store, materials, the world file format, the camera pose,
//! the walker's motion and the CPU Marching Cubes. A server, a converter or a file-format test
//! builds on it alone; the `strata` library builds the GPU passes, the world and the app on it
//! and re-exports these modules at the same paths (`strata::density::params`, …).
//!
//! Nothing in this crate depends on wgpu, eframe, egui or the browser (`scripts/test.sh` checks
//! its dependency tree).

pub mod camera;
pub mod density;
pub mod edit;
pub mod material;
pub mod mesh;
pub mod motion;
pub mod rng;
pub mod save;
pub mod share;
pub mod world;
