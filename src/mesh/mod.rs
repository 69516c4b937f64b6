//! Marching Cubes: the GPU passes that mesh a batch of chunks straight into the draw pool; the
//! case tables, the vertex and the CPU reference mesher are `strata_core::mesh`.

pub use strata_core::mesh::*;

pub mod gpu;
pub mod pool;
