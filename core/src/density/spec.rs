//! Density as text: `terrain:octaves=6,caves=0`, `sphere:radius=20`. Every key a preset takes,
//! the rule each value follows and the one sentence that says so when it does not.

use super::params::{DensityError, DensityKind, DensityParams, MAX_OCTAVES};
use crate::world::chunk::WORLD_LIMIT;

/// A seed written as text; `Err` says what it should be.
pub fn parse_seed(text: &str) -> Result<u32, &'static str> {
    text.trim().parse().map_err(|_| "expected a whole number from 0 to 4294967295")
}

impl DensityKind {
    /// The parameters `--density name:key=value` accepts for this kind.
    pub(super) fn keys(self) -> &'static [&'static str] {
        match self {
            Self::Terrain => &[
                "seed",
                "octaves",
                "frequency",
                "lacunarity",
                "gain",
                "detail",
                "surface",
                "height",
                "height_frequency",
                "height_octaves",
                "mountains",
                "caves",
                "cave_frequency",
            ],
            Self::Sphere => &["radius", "x", "y", "z"],
            Self::Torus => &["major", "minor", "x", "y", "z"],
            Self::Gyroid => &["period", "thickness"],
            Self::Plane => &["height"],
        }
    }
}

impl DensityParams {
    /// Checks every parameter against the rules `--density` enforces (a world file's parameters
    /// get no more trust than typed ones). The derived `detail_reach` is recomputed by the caller.
    pub fn check(&self) -> Result<(), DensityError> {
        let kind = DensityKind::ALL.get(self.kind as usize).copied().ok_or_else(|| DensityError::BadValue {
            key: "kind".into(),
            value: self.kind.to_string(),
            reason: "expected a density preset from 0 to 4",
        })?;
        let terrain = DensityKind::Terrain.keys().iter().filter(|k| **k != "seed");
        for &key in terrain.chain(kind.keys().iter().filter(|k| !DensityKind::Terrain.keys().contains(k))) {
            let Some(rule) = rule(kind, key).or_else(|| rule(DensityKind::Terrain, key)) else { continue };
            let v = rule.field.get(self);
            if !(v.is_finite() && (rule.ok)(v)) {
                return Err(DensityError::BadValue { key: key.to_string(), value: v.to_string(), reason: rule.reason });
            }
        }
        Ok(())
    }
    /// Parses `name` or `name:key=value,key=value`, e.g. `sphere:radius=20` or
    /// `terrain:octaves=6,caves=0`. `seed` seeds the terrain unless the spec sets one.
    pub fn parse(spec: &str, seed: u32) -> Result<Self, DensityError> {
        let (name, args) = spec.trim().split_once(':').unwrap_or((spec.trim(), ""));
        let kind = DensityKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| DensityError::UnknownPreset(name.to_string()))?;
        let mut p = Self { seed, ..Self::preset(kind) };
        for arg in args.split(',').map(str::trim).filter(|a| !a.is_empty()) {
            let (key, value) = arg.split_once('=').ok_or_else(|| DensityError::MissingValue(arg.to_string()))?;
            let (key, value) = (key.trim(), value.trim());
            if !kind.keys().contains(&key) {
                return Err(DensityError::UnknownParameter { preset: kind.name(), key: key.to_string(), allowed: kind.keys().join(", ") });
            }
            p.set(kind, key, value)?;
        }
        Ok(p.with_derived())
    }
    /// The spec that [`parse`](Self::parse) turns back into these parameters (with `seed`):
    /// the preset's name and every parameter that differs from it, e.g. `terrain:caves=0`.
    /// A link to a view carries its world this way.
    pub fn spec(&self) -> String {
        let kind = self.kind();
        let preset = Self { seed: self.seed, ..Self::preset(kind) };
        let changed: Vec<String> = kind
            .keys()
            .iter()
            .filter_map(|&key| {
                let field = rule(kind, key)?.field;
                (field.get(self) != field.get(&preset)).then(|| format!("{key}={}", field.get(self)))
            })
            .collect();
        if changed.is_empty() { kind.name().to_string() } else { format!("{}:{}", kind.name(), changed.join(",")) }
    }
    fn set(&mut self, kind: DensityKind, key: &str, value: &str) -> Result<(), DensityError> {
        let bad = |reason| DensityError::BadValue { key: key.to_string(), value: value.to_string(), reason };
        if key == "seed" {
            self.seed = parse_seed(value).map_err(bad)?;
            return Ok(());
        }
        let rule = rule(kind, key).ok_or_else(|| bad("it does not apply to this preset"))?;
        let v = value.parse::<f64>().ok().filter(|v| v.is_finite() && (rule.ok)(*v)).ok_or_else(|| bad(rule.reason))?;
        rule.field.set(self, v);
        Ok(())
    }
}

/// A parameter of [`DensityParams`] that `--density` sets and world files carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Field {
    Octaves,
    HeightOctaves,
    Frequency,
    HeightFrequency,
    CaveFrequency,
    Lacunarity,
    Gain,
    Detail,
    Height,
    Surface,
    Mountains,
    Caves,
    Shape0,
    Shape1,
    Center(usize),
}

impl Field {
    fn get(self, p: &DensityParams) -> f64 {
        match self {
            Self::Octaves => f64::from(p.octaves),
            Self::HeightOctaves => f64::from(p.height_octaves),
            Self::Frequency => f64::from(p.frequency),
            Self::HeightFrequency => f64::from(p.height_frequency),
            Self::CaveFrequency => f64::from(p.cave_frequency),
            Self::Lacunarity => f64::from(p.lacunarity),
            Self::Gain => f64::from(p.gain),
            Self::Detail => f64::from(p.detail_amplitude),
            Self::Height => f64::from(p.height_amplitude),
            Self::Surface => f64::from(p.surface_level),
            Self::Mountains => f64::from(p.mountains),
            Self::Caves => f64::from(p.cave_amount),
            Self::Shape0 => f64::from(p.shape[0]),
            Self::Shape1 => f64::from(p.shape[1]),
            Self::Center(i) => f64::from(p.center[i]),
        }
    }

    /// Sets a value its rule accepted (whole numbers for octaves, within f32 for the rest).
    fn set(self, p: &mut DensityParams, v: f64) {
        let f = v as f32;
        match self {
            Self::Octaves => p.octaves = v as u32,
            Self::HeightOctaves => p.height_octaves = v as u32,
            Self::Frequency => p.frequency = f,
            Self::HeightFrequency => p.height_frequency = f,
            Self::CaveFrequency => p.cave_frequency = f,
            Self::Lacunarity => p.lacunarity = f,
            Self::Gain => p.gain = f,
            Self::Detail => p.detail_amplitude = f,
            Self::Height => p.height_amplitude = f,
            Self::Surface => p.surface_level = f,
            Self::Mountains => p.mountains = f,
            Self::Caves => p.cave_amount = f,
            Self::Shape0 => p.shape[0] = f,
            Self::Shape1 => p.shape[1] = f,
            Self::Center(i) => p.center[i] = f,
        }
    }
}

/// What a parameter accepts, and the sentence that says so.
struct Rule {
    field: Field,
    ok: fn(f64) -> bool,
    reason: &'static str,
}

/// The rule for `key` in a preset of `kind` (the terrain keys apply to every preset's terrain fields).
fn rule(kind: DensityKind, key: &str) -> Option<Rule> {
    let r = |field, ok: fn(f64) -> bool, reason| Some(Rule { field, ok, reason });
    const OCTAVES: &str = "expected a whole number of octaves from 1 to 12";
    const _: () = assert!(MAX_OCTAVES == 12, "the message above says 12");
    const FREQUENCY: &str = "expected a frequency above 0 and at most 1 (cycles per voxel)";
    const SIZE: &str = "expected a size above 0";
    const COORD: &str = "expected a coordinate within ±10000000";
    let octaves = |v: f64| v.fract() == 0.0 && (1.0..=f64::from(MAX_OCTAVES)).contains(&v);
    let frequency = |v: f64| v > 0.0 && v <= 1.0;
    let positive = |v: f64| v > 0.0 && v <= f64::from(f32::MAX);
    let coord = |v: f64| v.abs() <= WORLD_LIMIT;
    match (kind, key) {
        (_, "octaves") => r(Field::Octaves, octaves, OCTAVES),
        (_, "height_octaves") => r(Field::HeightOctaves, octaves, OCTAVES),
        (_, "frequency") => r(Field::Frequency, frequency, FREQUENCY),
        (_, "height_frequency") => r(Field::HeightFrequency, frequency, FREQUENCY),
        (_, "cave_frequency") => r(Field::CaveFrequency, frequency, FREQUENCY),
        (_, "lacunarity") => r(Field::Lacunarity, |v| (1.0..=4.0).contains(&v), "expected a lacunarity from 1 to 4"),
        (_, "gain") => r(Field::Gain, |v| v > 0.0 && v <= 1.0, "expected a gain above 0 and at most 1"),
        (_, "detail") => r(Field::Detail, |v| (0.0..=256.0).contains(&v), "expected an amplitude from 0 to 256 voxels"),
        (DensityKind::Terrain, "height") => {
            r(Field::Height, |v| (0.0..=4096.0).contains(&v), "expected an amplitude from 0 to 4096 voxels")
        }
        (_, "height") => r(Field::Shape0, coord, "expected a height within ±10000000"),
        (_, "surface") => r(Field::Surface, coord, "expected a level within ±10000000"),
        (_, "mountains") => r(Field::Mountains, |v| (0.0..=8.0).contains(&v), "expected a mountain lift from 0 to 8"),
        (_, "caves") => r(Field::Caves, |v| (0.0..=4.0).contains(&v), "expected a cave amount from 0 (none) to 4"),
        (_, "radius" | "major" | "period") => r(Field::Shape0, positive, SIZE),
        (DensityKind::Gyroid, "thickness") => r(Field::Shape1, |v| v > 0.0 && v < 3.0, "expected a thickness above 0 and below 3"),
        (_, "minor") => r(Field::Shape1, positive, SIZE),
        (_, "x") => r(Field::Center(0), coord, COORD),
        (_, "y") => r(Field::Center(1), coord, COORD),
        (_, "z") => r(Field::Center(2), coord, COORD),
        _ => None,
    }
}
