//! Scripted strokes applied through the [`Editor`] at once, waiting for the GPU where it must
//! (native: the command line and the tests). The strokes and their rules are
//! `strata_core::edit::script`; `crate::world::strokes` applies them from the frame loop.

pub use strata_core::edit::script::*;

#[cfg(not(target_arch = "wasm32"))]
use {super::EditError, super::Editor, super::brush::Dab, crate::gpu::Gpu, strata_core::world::chunk::ChunkCoord};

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
