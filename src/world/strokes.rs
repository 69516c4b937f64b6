//! Scripted strokes applied to the [`World`] from the frame loop, where nothing may wait for the
//! GPU (the browser's handle); the strokes themselves are `strata_core::edit::script`.

use super::World;
use crate::edit::EditError;
use crate::gpu::Gpu;
use strata_core::edit::brush::Dab;
use strata_core::edit::script::ScriptedStroke;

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
