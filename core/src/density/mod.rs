//! Terrain generation as the CPU computes it: gradient noise, the density function and its
//! presets (the reference the GPU density pass is tested against), and the proofs that a chunk
//! is empty or buried.

mod bounds;
pub mod noise;
pub mod params;
mod spec;
