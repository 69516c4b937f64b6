//! Strokes and their undo and redo: a stroke opens on its first dab, keeps the prior density of
//! every chunk it touches (read back asynchronously, kept as patches), and closes into the
//! history; undo writes the priors back, redo replays the dabs.

use super::residency::Generation;
use super::{EditError, Editor, MAX_DAB_CHUNKS};
use crate::gpu::Gpu;
use std::collections::HashSet;
use strata_core::edit::brush::Dab;
use strata_core::edit::cache::CacheFull;
use strata_core::edit::store::ChunkPatch;
use strata_core::world::chunk::ChunkCoord;

/// A stroke being drawn, or finished and waiting for its prior density to come back.
#[derive(Debug)]
pub(super) struct OpenStroke {
    pub(super) id: u64,
    pub(super) dabs: Vec<Dab>,
    pub(super) before: Vec<(ChunkCoord, ChunkPatch)>,
    /// Prior density read back, waiting for its generated reference to become a patch. The
    /// reference is generated off the edit's critical path: once a batch of priors is full, or
    /// when the stroke has ended.
    pub(super) priors: Vec<(ChunkCoord, Vec<f32>)>,
    /// Chunks whose prior density is kept or asked for.
    pub(super) saved: HashSet<ChunkCoord>,
    /// Readbacks still on their way.
    pub(super) waiting: usize,
    /// A redo: it goes back on the undo stack without clearing redo.
    pub(super) redone: bool,
    /// A readback of its prior density failed: it cannot be undone.
    pub(super) lost: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Request {
    Undo,
    Redo,
}

impl Editor {
    /// Starts a stroke: one undo step until [`end_stroke`](Self::end_stroke).
    pub fn begin_stroke(&mut self) {
        self.end_stroke();
        self.stroke = Some(self.open_stroke(false));
    }
    pub(super) fn open_stroke(&mut self, redone: bool) -> OpenStroke {
        self.strokes += 1;
        OpenStroke {
            id: self.strokes,
            dabs: Vec::new(),
            before: Vec::new(),
            priors: Vec::new(),
            saved: HashSet::new(),
            waiting: 0,
            redone,
            lost: false,
        }
    }
    /// Ends the stroke; it becomes undoable once its prior density has come back.
    pub fn end_stroke(&mut self) {
        if let Some(s) = self.stroke.take()
            && !s.dabs.is_empty()
        {
            self.closing.push_back(s);
        }
    }
    pub fn is_stroking(&self) -> bool {
        self.stroke.is_some()
    }
    /// Asks to undo the last stroke; done by [`poll`](Self::poll) once every stroke is saved.
    /// Pressed during a drag, it undoes the drag so far; the brush goes on after it.
    pub fn undo(&mut self) {
        self.split_stroke();
        self.requests.push_back(Request::Undo);
    }
    pub fn redo(&mut self) {
        self.split_stroke();
        self.requests.push_back(Request::Redo);
    }
    /// Ends a stroke with dabs and opens an empty one in its place.
    pub(super) fn split_stroke(&mut self) {
        if self.stroke.as_ref().is_some_and(|s| !s.dabs.is_empty()) {
            self.end_stroke();
            self.stroke = Some(self.open_stroke(false));
        }
    }
    /// Whether undo/redo requests can run: no stroke has dabs in flight or unsaved priors, and
    /// no undo or redo is still being applied.
    pub(super) fn can_run_requests(&self) -> bool {
        self.stroke.as_ref().is_none_or(|s| s.dabs.is_empty())
            && self.closing.is_empty()
            && self.undoing.is_empty()
            && self.redoing.is_none()
    }
    /// The stroke being drawn, redone or closing with this id.
    pub(super) fn open_stroke_mut(&mut self, id: u64) -> Option<&mut OpenStroke> {
        let redoing = self.redoing.as_mut().map(|(s, _)| s);
        self.stroke.iter_mut().chain(redoing).chain(self.closing.iter_mut()).find(|s| s.id == id)
    }
    /// Writes back as much of the undo in progress as the cache has room for.
    pub(super) fn restore_undo(&mut self, gpu: &Gpu) -> Result<(), EditError> {
        while !self.undoing.is_empty() {
            self.slots.next_tick();
            let mut generation = Generation::default();
            let mut part = Vec::new();
            while part.len() < MAX_DAB_CHUNKS {
                let Some((coord, patch)) = self.undoing.front() else { break };
                let coord = *coord;
                let entries = patch.entries().map_err(|source| EditError::Store { coord, source })?;
                let slot = match self.slots.get(coord) {
                    Some(s) => s,
                    None => match self.slots.claim(coord) {
                        Ok(s) => s,
                        // The rest waits for saves to free slots.
                        Err(CacheFull) => break,
                    },
                };
                generation.add(coord, slot, &entries);
                self.slots.mark_dirty(coord, coord.sample_box());
                part.push(coord);
                self.undoing.pop_front();
            }
            if part.is_empty() {
                break;
            }
            let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("undo") });
            self.record_generation(gpu, &mut encoder, generation);
            gpu.queue.submit([encoder.finish()]);
            self.changed.extend(part);
        }
        Ok(())
    }
    /// Replays as much of the redo in progress as the cache has room for.
    pub(super) fn continue_redo(&mut self, gpu: &Gpu) -> Result<(), EditError> {
        let Some((mut stroke, mut dabs)) = self.redoing.take() else { return Ok(()) };
        while let Some(d) = dabs.front().copied() {
            match self.apply_dab(gpu, &d, Some(&mut stroke)) {
                Ok(touched) => {
                    self.changed.extend(touched);
                    dabs.pop_front();
                }
                Err(e) => {
                    self.redoing = Some((stroke, dabs));
                    // A full cache frees up as its saves land: the redo goes on in a later poll.
                    return if matches!(e, EditError::CacheFull(_)) { Ok(()) } else { Err(e) };
                }
            }
        }
        if !stroke.dabs.is_empty() {
            self.closing.push_back(stroke);
        }
        Ok(())
    }
}
