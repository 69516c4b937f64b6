//! Where chunks are: chunk coordinates and levels of detail, samples within a chunk, and the
//! ring's layout of nested boxes around the camera.

pub mod chunk;
pub mod ring;
