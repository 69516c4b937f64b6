//! Undo and redo: one step per stroke (press to release). A stroke keeps the prior density of
//! every chunk it wrote, as a compressed patch against the generated density (nearly nothing for
//! a chunk never edited before); undo writes it back bit for bit. Redo replays the stroke's
//! dabs on that same density, which gives the same bits again (the passes are deterministic).
//! The compressed priors are bounded; the oldest strokes are dropped first.

use super::brush::Dab;
use super::store::ChunkPatch;
use crate::world::chunk::ChunkCoord;
use std::collections::VecDeque;

/// The default bound on the compressed prior density kept for undo.
pub const UNDO_LIMIT_BYTES: usize = 64 << 20;

/// A finished stroke: its dabs and the density of each chunk it wrote, from before it.
#[derive(Clone, Debug, Default)]
pub struct StrokeRecord {
    pub dabs: Vec<Dab>,
    pub before: Vec<(ChunkCoord, ChunkPatch)>,
}

impl StrokeRecord {
    pub fn bytes(&self) -> usize {
        self.before.iter().map(|(_, p)| p.len()).sum()
    }
}

#[derive(Debug)]
pub struct History {
    undo: VecDeque<StrokeRecord>,
    /// Undone strokes' dabs, most recent last.
    redo: Vec<Vec<Dab>>,
    bytes: usize,
    pub limit_bytes: usize,
    /// Strokes dropped to stay within the limit.
    pub dropped: usize,
}

impl Default for History {
    fn default() -> Self {
        Self { undo: VecDeque::new(), redo: Vec::new(), bytes: 0, limit_bytes: UNDO_LIMIT_BYTES, dropped: 0 }
    }
}

impl History {
    /// A new stroke: it can be undone; what was undone before can no longer be redone.
    pub fn push(&mut self, stroke: StrokeRecord) {
        self.redo.clear();
        self.push_undo(stroke);
    }

    /// A redone stroke: the strokes undone after it stay redoable.
    pub fn push_redone(&mut self, stroke: StrokeRecord) {
        self.push_undo(stroke);
    }

    fn push_undo(&mut self, stroke: StrokeRecord) {
        self.bytes += stroke.bytes();
        self.undo.push_back(stroke);
        while self.bytes > self.limit_bytes {
            let Some(old) = self.undo.pop_front() else { break };
            self.bytes -= old.bytes();
            self.dropped += 1;
        }
    }

    /// The last stroke, to undo; its dabs become redoable.
    pub fn undo(&mut self) -> Option<StrokeRecord> {
        let stroke = self.undo.pop_back()?;
        self.bytes -= stroke.bytes();
        self.redo.push(stroke.dabs.clone());
        Some(stroke)
    }

    /// The dabs of the last undone stroke, to replay.
    pub fn redo(&mut self) -> Option<Vec<Dab>> {
        self.redo.pop()
    }

    pub fn undo_steps(&self) -> usize {
        self.undo.len()
    }

    pub fn redo_steps(&self) -> usize {
        self.redo.len()
    }

    /// Compressed prior density held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(bytes: usize) -> StrokeRecord {
        StrokeRecord { dabs: Vec::new(), before: vec![(ChunkCoord::new(0, 0, 0), ChunkPatch::from_bytes(vec![0; bytes]))] }
    }

    #[test]
    fn the_oldest_strokes_are_dropped_beyond_the_limit() {
        let mut h = History { limit_bytes: 100, ..Default::default() };
        for _ in 0..5 {
            h.push(stroke(30));
        }
        assert_eq!((h.undo_steps(), h.bytes(), h.dropped), (3, 90, 2));
    }

    #[test]
    fn a_new_stroke_clears_redo_but_a_redone_one_does_not() {
        let mut h = History::default();
        h.push(stroke(1));
        h.push(stroke(1));
        assert!(h.undo().is_some() && h.undo().is_some() && h.undo().is_none());
        assert_eq!(h.redo_steps(), 2);
        assert!(h.redo().is_some());
        h.push_redone(stroke(1));
        assert_eq!((h.undo_steps(), h.redo_steps()), (1, 1));
        h.push(stroke(1));
        assert_eq!(h.redo_steps(), 0);
        assert_eq!(h.bytes(), 2);
    }
}
