//! Scripted strokes (`--edits strokes.json`): a JSON list of strokes, each a brush held at one
//! place for some steps, so the command line and the tests can sculpt without a person.
//!
//! ```json
//! [{ "mode": "dig", "shape": "sphere", "centre": [0, 20, 0], "radius": 8, "strength": 2, "steps": 3 },
//!  { "mode": "flatten", "centre": [40, 12, 0], "radius": 10, "normal": [0, 1, 0.2] }]
//! ```

use super::EditError;
#[cfg(not(target_arch = "wasm32"))]
use super::Editor;
use super::brush::{Brush, BrushMode, BrushShape, Dab, Plane};
use crate::gpu::Gpu;
use crate::material::Material;
use crate::world::World;
#[cfg(not(target_arch = "wasm32"))]
use crate::world::chunk::ChunkCoord;
use crate::world::chunk::WORLD_LIMIT;
use glam::{DVec3, Vec3};

/// One stroke of a script.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptedStroke {
    pub mode: BrushMode,
    #[serde(default = "sphere")]
    pub shape: BrushShape,
    pub centre: [f64; 3],
    pub radius: f32,
    /// Density added per step (raise/dig), or the blend rate (smooth/flatten).
    #[serde(default = "one")]
    pub strength: f32,
    #[serde(default = "one_step")]
    pub steps: u32,
    /// Flatten's plane normal (default straight up); the plane goes through the centre.
    #[serde(default)]
    pub normal: Option<[f32; 3]>,
    /// What paint lays down (`auto` takes paint off again).
    #[serde(default)]
    pub material: Material,
    /// The outer share of the radius over which the brush fades (default 0.5).
    #[serde(default = "half")]
    pub falloff: f32,
}

fn half() -> f32 {
    super::brush::DEFAULT_FALLOFF
}

fn sphere() -> BrushShape {
    BrushShape::Sphere
}

fn one() -> f32 {
    1.0
}

fn one_step() -> u32 {
    1
}

/// The most steps one scripted stroke may take.
pub const MAX_STEPS: u32 = 10_000;

impl ScriptedStroke {
    /// Why the stroke cannot be applied, if it cannot: what it needs, as "it needs …" ends.
    pub fn problem(&self) -> Option<String> {
        if !self.centre.iter().all(|c| c.is_finite() && c.abs() <= WORLD_LIMIT) {
            return Some(format!("a centre within ±{WORLD_LIMIT} voxels"));
        }
        if let Some(why) = self.brush().problem() {
            return Some(why);
        }
        if !(1..=MAX_STEPS).contains(&self.steps) {
            return Some(format!("from 1 to {MAX_STEPS} steps"));
        }
        if let Some(n) = self.normal
            && !(n.iter().all(|v| v.is_finite()) && Vec3::from_array(n).length() > 1e-6)
        {
            return Some("a finite, non-zero normal".into());
        }
        None
    }

    /// The brush the stroke holds.
    pub fn brush(&self) -> Brush {
        Brush { mode: self.mode, shape: self.shape, radius: self.radius, strength: self.strength, falloff: self.falloff }
    }

    /// The stroke's dabs, one per step.
    pub fn dabs(&self) -> Vec<Dab> {
        let centre = DVec3::from_array(self.centre);
        let brush = self.brush();
        let plane = self.normal.map(|n| Plane { point: centre, normal: Vec3::from_array(n).normalize() });
        vec![Dab { brush, centre, amount: self.strength, plane, material: self.material }; self.steps as usize]
    }
}

/// The first stroke that cannot be applied, as `(its number from 1, what it needs)`.
pub fn check(strokes: &[ScriptedStroke]) -> Result<(), (usize, String)> {
    match strokes.iter().enumerate().find_map(|(i, s)| s.problem().map(|why| (i + 1, why))) {
        Some(bad) => Err(bad),
        None => Ok(()),
    }
}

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
