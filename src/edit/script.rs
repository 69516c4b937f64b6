//! Scripted strokes (`--edits strokes.json`): a JSON list of strokes, each a brush held at one
//! place for some steps, so the command line and the tests can sculpt without a person.
//!
//! ```json
//! [{ "mode": "dig", "shape": "sphere", "centre": [0, 20, 0], "radius": 8, "strength": 2, "steps": 3 },
//!  { "mode": "flatten", "centre": [40, 12, 0], "radius": 10, "normal": [0, 1, 0.2] }]
//! ```

use super::brush::{Brush, BrushMode, BrushShape, Dab, Plane, RADIUS_RANGE};
use super::{EditError, Editor};
use crate::gpu::Gpu;
use crate::world::chunk::ChunkCoord;
use glam::{DVec3, Vec3};
use std::path::Path;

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

#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("cannot read the strokes file `{path}`: {reason}")]
    Read { path: String, reason: String },
    #[error("the strokes file `{path}` is not a valid list of strokes: {reason}")]
    Parse { path: String, reason: String },
    #[error("stroke {index} of `{path}` is not valid: it needs {why}")]
    Invalid { path: String, index: usize, why: String },
}

/// The most steps one scripted stroke may take.
pub const MAX_STEPS: u32 = 10_000;

impl ScriptedStroke {
    /// Why the stroke cannot be applied, if it cannot.
    fn problem(&self) -> Option<String> {
        let limit = 1.0e7;
        if !self.centre.iter().all(|c| c.is_finite() && c.abs() <= limit) {
            return Some(format!("a centre within ±{limit} voxels"));
        }
        if !RADIUS_RANGE.contains(&self.radius) {
            return Some(format!("a radius from {} to {}", RADIUS_RANGE.start(), RADIUS_RANGE.end()));
        }
        if !(self.strength.is_finite() && self.strength > 0.0 && self.strength <= 100.0) {
            return Some("a strength above 0 and at most 100".into());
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

    /// The stroke's dabs, one per step.
    pub fn dabs(&self) -> Vec<Dab> {
        let centre = DVec3::from_array(self.centre);
        let brush = Brush { mode: self.mode, shape: self.shape, radius: self.radius, strength: self.strength };
        let plane = self.normal.map(|n| Plane { point: centre, normal: Vec3::from_array(n).normalize() });
        vec![Dab { brush, centre, amount: self.strength, plane }; self.steps as usize]
    }
}

/// Parses a script; `path` names it in errors.
pub fn parse(text: &str, path: &str) -> Result<Vec<ScriptedStroke>, ScriptError> {
    let strokes: Vec<ScriptedStroke> =
        serde_json::from_str(text).map_err(|e| ScriptError::Parse { path: path.into(), reason: e.to_string() })?;
    for (index, s) in strokes.iter().enumerate() {
        if let Some(why) = s.problem() {
            return Err(ScriptError::Invalid { path: path.into(), index: index + 1, why });
        }
    }
    Ok(strokes)
}

/// Reads and parses a strokes file.
pub fn load(path: &Path) -> Result<Vec<ScriptedStroke>, ScriptError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScriptError::Read { path: name.clone(), reason: e.to_string() })?;
    parse(&text, &name)
}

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

/// Waits until every readback and request has landed; returns the chunks that changed.
pub fn settle(gpu: &Gpu, editor: &mut Editor) -> Result<Vec<ChunkCoord>, EditError> {
    let mut changed = editor.poll(gpu, true)?;
    while editor.is_busy() {
        gpu.wait()?;
        changed.extend(editor.poll(gpu, true)?);
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_script_parses_with_defaults() {
        let s = parse(r#"[{"mode": "dig", "centre": [1, 2, 3], "radius": 8}, {"mode": "flatten", "shape": "cube", "centre": [0, 0, 0], "radius": 4, "steps": 3, "normal": [0, 2, 0]}]"#, "s.json")
            .expect("valid");
        assert_eq!((s[0].shape, s[0].strength, s[0].steps), (BrushShape::Sphere, 1.0, 1));
        let dabs = s[1].dabs();
        assert_eq!(dabs.len(), 3);
        assert_eq!(dabs[0].plane.map(|p| p.normal), Some(Vec3::Y));
    }

    #[test]
    fn bad_scripts_name_the_problem_in_one_sentence() {
        let cases = [
            (r#"[{"mode": "dgi", "centre": [0, 0, 0], "radius": 8}]"#, "unknown variant `dgi`"),
            (r#"[{"mode": "dig", "centre": [0, 0], "radius": 8}]"#, "not a valid list"),
            (
                r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 80}]"#,
                "stroke 1 of `s.json` is not valid: it needs a radius from 1 to 32",
            ),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "steps": 0}]"#, "from 1 to 10000 steps"),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "strength": -1}]"#, "a strength above 0"),
            (r#"[{"mode": "dig", "centre": [0, 0, 1e300], "radius": 8}]"#, "a centre within"),
            (r#"[{"mode": "flatten", "centre": [0, 0, 0], "radius": 8, "normal": [0, 0, 0]}]"#, "non-zero normal"),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "colour": 3}]"#, "unknown field `colour`"),
            (r#"{"mode": "dig"}"#, "not a valid list"),
            ("", "not a valid list"),
        ];
        for (text, expected) in cases {
            let e = parse(text, "s.json").expect_err(text).to_string();
            assert!(e.contains(expected), "{text}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
