//! Sculpting as data: the brush and its CPU twin, scripted strokes and their rules, the exact
//! patches edited chunks are kept as, the density cache's slot map, and undo history.

pub mod brush;
pub mod cache;
pub mod history;
pub mod script;
pub mod store;
