//! Terrain generation: gradient noise, the density function and its presets (the CPU reference),
//! and the GPU density pass that evaluates the same function for a batch of chunks.

pub mod gpu;
pub mod noise;
pub mod params;
