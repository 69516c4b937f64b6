//! Scripted strokes (`--edits strokes.json`): a JSON list of strokes, each a brush held at one
//! place for some steps, so the command line and the tests can sculpt without a person.
//!
//! ```json
//! [{ "mode": "dig", "shape": "sphere", "centre": [0, 20, 0], "radius": 8, "strength": 2, "steps": 3 },
//!  { "mode": "flatten", "centre": [40, 12, 0], "radius": 10, "normal": [0, 1, 0.2] }]
//! ```

use super::brush::{Brush, BrushMode, BrushShape, Dab, Plane};
use crate::material::Material;
use crate::world::chunk::{WORLD_LIMIT, within_world};
use glam::{DVec3, Vec3};

/// One stroke of a script.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
        if !within_world(&self.centre) {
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
