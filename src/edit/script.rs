//! Scripted strokes applied to a [`World`]: from the frame loop ([`ScriptRun`]) or at once,
//! headless. The strokes and their rules are `strata_core::edit::script`.

pub use strata_core::edit::script::*;

use super::EditError;
#[cfg(not(target_arch = "wasm32"))]
use super::Editor;
use super::brush::Dab;
use crate::gpu::Gpu;
use crate::world::World;
#[cfg(not(target_arch = "wasm32"))]
use crate::world::chunk::ChunkCoord;

/// Strokes applied from the frame loop, where nothing may wait for the GPU (the browser's
/// handle): as many dabs a frame as the editor takes; a refused one is tried again next frame.
#[derive(Clone, Debug)]
pub struct ScriptRun {
    /// Each dab, and whether it begins and ends its stroke.
    dabs: std::collections::VecDeque<(Dab, bool, bool)>,
}

impl ScriptRun {
    /// The most dabs one frame applies, so a long script never stalls a frame.
    const DABS_PER_FRAME: usize = 32;

    pub fn new(strokes: &[ScriptedStroke]) -> Self {
        let dabs = strokes
            .iter()
            .flat_map(|s| {
                let dabs = s.dabs();
                let last = dabs.len() - 1;
                dabs.into_iter().enumerate().map(move |(i, d)| (d, i == 0, i == last))
            })
            .collect();
        Self { dabs }
    }

    /// Applies this frame's dabs (the world re-meshes what they touch); returns whether every
    /// dab is applied.
    pub fn advance(&mut self, world: &mut World, gpu: &Gpu) -> Result<bool, EditError> {
        for _ in 0..Self::DABS_PER_FRAME {
            let Some(&(dab, begins, ends)) = self.dabs.front() else { break };
            if begins && !world.edits.is_stroking() {
                world.edits.begin_stroke();
            }
            match world.dab(gpu, &dab) {
                Ok(()) => {}
                Err(EditError::CacheFull(_) | EditError::Undoing) => return Ok(false),
                Err(e) => {
                    world.edits.end_stroke();
                    return Err(e);
                }
            }
            if ends {
                world.edits.end_stroke();
            }
            self.dabs.pop_front();
        }
        Ok(self.dabs.is_empty())
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Applies strokes, each one undo step, waiting for the GPU where the cache must save first.
/// Returns every chunk written.
pub fn apply(gpu: &Gpu, editor: &mut Editor, strokes: &[ScriptedStroke]) -> Result<Vec<ChunkCoord>, EditError> {
    let mut touched = Vec::new();
    for stroke in strokes {
        editor.begin_stroke();
        for dab in stroke.dabs() {
            touched.extend(dab_waiting(gpu, editor, &dab)?);
        }
        editor.end_stroke();
    }
    touched.extend(settle(gpu, editor)?);
    touched.sort_by_key(|c| c.0.to_array());
    touched.dedup();
    Ok(touched)
}

#[cfg(not(target_arch = "wasm32"))]
/// A dab, retried once the cache's saves have landed (when it is full) or a pending undo has
/// been applied. Returns the chunks it wrote and any the undo changed.
pub fn dab_waiting(gpu: &Gpu, editor: &mut Editor, dab: &Dab) -> Result<Vec<ChunkCoord>, EditError> {
    let mut changed = Vec::new();
    let mut idle = false;
    loop {
        match editor.dab(gpu, dab) {
            Ok(touched) => return Ok([changed, touched].concat()),
            // Polling runs pending undos and starts the saves a low cache needs. Refused again
            // after a poll that left nothing on its way, the dab never will go.
            Err(EditError::CacheFull(_) | EditError::Undoing) if !idle => {
                changed.extend(editor.poll(gpu, true)?);
                idle = !editor.is_busy();
                if !idle {
                    gpu.wait()?;
                }
            }
            Err(e) => return Err(e),
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Flushes every edit into the store and waits for it (a save from the command line, tests):
/// afterwards the store holds every edit made before.
pub fn flush_all(gpu: &Gpu, editor: &mut Editor) -> Result<(), EditError> {
    let ticket = editor.flush(gpu);
    settle(gpu, editor)?;
    match editor.flushed(ticket)? {
        true => Ok(()),
        false => Err(EditError::Gpu(crate::gpu::GpuError::Readback("a flush did not land after the GPU settled".into()))),
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Waits until every readback and request has landed; returns the chunks that changed.
pub fn settle(gpu: &Gpu, editor: &mut Editor) -> Result<Vec<ChunkCoord>, EditError> {
    let mut changed = editor.poll(gpu, true)?;
    while editor.is_busy() {
        gpu.wait()?;
        changed.extend(editor.poll(gpu, true)?);
    }
    Ok(changed)
}
