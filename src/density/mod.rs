//! Terrain generation: the GPU density pass that evaluates, for a batch of chunks, the density
//! function whose noise, presets and CPU reference are `strata_core::density`.

pub mod gpu;
pub use strata_core::density::{noise, params};
