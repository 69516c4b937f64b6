//! Worlds as bytes: the world file format (shared by the native file, the browser's storage and
//! the server), and natively, reading it and writing it atomically.

pub mod format;

#[cfg(not(target_arch = "wasm32"))]
pub mod autosave;
#[cfg(not(target_arch = "wasm32"))]
pub mod file;
