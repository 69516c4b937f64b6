//! What the ground is made of: the materials, how a density sample carries a painted one, and
//! the automatic choice by slope and height (the CPU twin of `material_weights` in
//! `shaders/terrain.wgsl`). `textures.rs` generates the materials' textures at start-up.
//!
//! A painted material rides in the lowest [`MATERIAL_BITS`] mantissa bits of the density
//! sample itself. Generated density has them clear (automatic), the brush's shaping modes keep
//! them, and the paint mode sets them. So everything that keeps density bit for bit — the
//! cache, patches, undo and redo, eviction, world files, the browser's store — keeps the
//! material too, at no cost in memory or bindings; the density loses 3 of its 24 bits of
//! precision (a relative change below 10⁻⁶, far below anything the mesh can show).

pub mod textures;

/// Mantissa bits of a density sample that hold its painted material.
pub const MATERIAL_BITS: u32 = 3;
const MATERIAL_MASK: u32 = (1 << MATERIAL_BITS) - 1;
/// The f32 exponent field: zero for ±0 and subnormals, which never carry a material (setting
/// their low bits would move a zero to the solid side).
const EXPONENT_MASK: u32 = 0x7f80_0000;

/// A material a sample can be painted with; `Auto` lets slope and height choose. The
/// discriminants are what the density samples and the vertices carry (shared with WGSL).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum Material {
    #[default]
    Auto = 0,
    Grass = 1,
    Rock = 2,
    Dirt = 3,
    Sand = 4,
    Snow = 5,
}

impl Material {
    /// Every material, `Auto` first.
    pub const ALL: [Material; 6] = [Self::Auto, Self::Grass, Self::Rock, Self::Dirt, Self::Sand, Self::Snow];
    /// The materials that have a texture: layer `m as usize - 1` of the texture array.
    pub const PAINTED: [Material; 5] = [Self::Grass, Self::Rock, Self::Dirt, Self::Sand, Self::Snow];

    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Grass => "grass",
            Self::Rock => "rock",
            Self::Dirt => "dirt",
            Self::Sand => "sand",
            Self::Snow => "snow",
        }
    }

    /// Its colour in the panel and the paint brush's preview (linear RGB); `Auto` is white.
    pub fn swatch(self) -> glam::Vec3 {
        match self {
            Self::Auto => glam::Vec3::ONE,
            m => textures::PALETTE[m as usize - 1][1],
        }
    }

    /// The material with this id; ids no material has (a corrupt sample) read as `Auto`.
    pub fn from_id(id: u32) -> Self {
        Self::ALL.get(id as usize).copied().unwrap_or(Self::Auto)
    }
}

/// The material a density sample carries.
pub fn material_of(d: f32) -> Material {
    Material::from_id(d.to_bits() & MATERIAL_MASK)
}

/// `d` carrying material `m` (unchanged if `d` is ±0 or subnormal). As `with_material` in
/// `shaders/material.wgsl`.
pub fn with_material(d: f32, m: Material) -> f32 {
    let bits = d.to_bits();
    if bits & EXPONENT_MASK == 0 {
        return d;
    }
    f32::from_bits((bits & !MATERIAL_MASK) | m as u32)
}

/// The automatic choice of material by slope and height, with soft blends. Heights are world
/// heights; `slope` is `1 - normal.y` (0 flat, 1 vertical, 2 overhanging).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MaterialRules {
    /// Sand up to this height above the sea.
    pub beach: f32,
    /// Snow on flat ground from this height up.
    pub snow_line: f32,
    /// Dirt from this slope up (between grass and rock).
    pub dirt_slope: f32,
    /// Rock from this slope up.
    pub cliff_slope: f32,
    /// Snow holds on slopes below this.
    pub snow_slope: f32,
    /// Width of each height blend (voxels).
    pub height_blend: f32,
    /// Width of each slope blend.
    pub slope_blend: f32,
}

impl Default for MaterialRules {
    fn default() -> Self {
        Self { beach: 2.5, snow_line: 58.0, dirt_slope: 0.2, cliff_slope: 0.32, snow_slope: 0.3, height_blend: 6.0, slope_blend: 0.08 }
    }
}

fn smoothstep(edge: f32, width: f32, x: f32) -> f32 {
    let t = ((x - edge) / width.max(1e-4) + 0.5).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl MaterialRules {
    /// The weights of [`Material::PAINTED`] (summing to 1) at a point of this slope and height
    /// above `sea_level`: grass, then dirt on slopes, sand by the sea, rock on cliffs, snow on
    /// high flats, each blended over its width centred on its threshold.
    pub fn weights(&self, slope: f32, height: f32, sea_level: f32) -> [f32; 5] {
        let mut w = [1.0, 0.0, 0.0, 0.0, 0.0];
        let mut blend = |layer: usize, t: f32| {
            for (i, v) in w.iter_mut().enumerate() {
                *v = if i == layer { *v + (1.0 - *v) * t } else { *v * (1.0 - t) };
            }
        };
        blend(2, smoothstep(self.dirt_slope, self.slope_blend, slope));
        blend(3, 1.0 - smoothstep(sea_level + self.beach, self.height_blend, height));
        blend(1, smoothstep(self.cliff_slope, self.slope_blend, slope));
        blend(4, smoothstep(self.snow_line, self.height_blend, height) * (1.0 - smoothstep(self.snow_slope, self.slope_blend, slope)));
        w
    }

    /// What a person may set, if a value is not usable.
    pub fn problem(&self) -> Option<&'static str> {
        let all = [self.beach, self.snow_line, self.dirt_slope, self.cliff_slope, self.snow_slope, self.height_blend, self.slope_blend];
        if all.iter().any(|v| !v.is_finite()) {
            return Some("material rules must be finite numbers");
        }
        if self.height_blend <= 0.0 || self.slope_blend <= 0.0 {
            return Some("material blend widths must be above 0");
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEA: f32 = -6.0;

    fn dominant(w: [f32; 5]) -> Material {
        let i = (0..5).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
        Material::PAINTED[i]
    }

    #[test]
    fn flats_are_grass_cliffs_rock_shores_sand_and_high_flats_snow() {
        let r = MaterialRules::default();
        assert_eq!(dominant(r.weights(0.02, 30.0, SEA)), Material::Grass);
        assert_eq!(dominant(r.weights(0.25, 30.0, SEA)), Material::Dirt);
        assert_eq!(dominant(r.weights(0.6, 30.0, SEA)), Material::Rock);
        assert_eq!(dominant(r.weights(0.02, SEA + 0.5, SEA)), Material::Sand);
        assert_eq!(dominant(r.weights(0.02, SEA - 10.0, SEA)), Material::Sand, "the sea floor is sand");
        assert_eq!(dominant(r.weights(0.05, 140.0, SEA)), Material::Snow);
        assert_eq!(dominant(r.weights(0.8, 140.0, SEA)), Material::Rock, "snow does not hold on cliffs");
        assert_eq!(dominant(r.weights(1.8, 30.0, SEA)), Material::Rock, "overhangs are rock");
    }

    #[test]
    fn weights_sum_to_one_and_blend_softly_across_each_threshold() {
        let r = MaterialRules::default();
        for slope in [0.0, 0.1, 0.2, 0.31, 0.5, 1.0, 2.0] {
            for height in [-50.0, SEA, -2.0, 0.0, 97.0, 100.0, 103.0, 300.0] {
                let w = r.weights(slope, height, SEA);
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{slope} {height}: {w:?}");
                assert!(w.iter().all(|v| (0.0..=1.0).contains(v)));
            }
        }
        // Half way across the cliff threshold, grass/dirt and rock share the point.
        let mid = r.weights(r.cliff_slope, 30.0, SEA);
        assert!((mid[1] - 0.5).abs() < 1e-5, "{mid:?}");
        // A step of a tenth of the width changes the weight only a little: no hard edges.
        let step = r.slope_blend * 0.1;
        let (a, b) = (r.weights(r.cliff_slope, 30.0, SEA)[1], r.weights(r.cliff_slope + step, 30.0, SEA)[1]);
        assert!((b - a) > 0.0 && (b - a) < 0.2, "{a} → {b}");
    }

    #[test]
    fn the_thresholds_are_the_parameters() {
        let r = MaterialRules { snow_line: 20.0, beach: 10.0, ..MaterialRules::default() };
        assert_eq!(dominant(r.weights(0.02, 40.0, SEA)), Material::Snow);
        assert_eq!(dominant(r.weights(0.02, SEA + 8.0, SEA)), Material::Sand);
        assert_eq!(dominant(MaterialRules::default().weights(0.02, SEA + 8.0, SEA)), Material::Grass);
        assert!(MaterialRules { height_blend: 0.0, ..r }.problem().is_some());
        assert!(MaterialRules { beach: f32::NAN, ..r }.problem().is_some());
    }

    #[test]
    fn a_sample_carries_its_material_through_every_bit_operation() {
        for d in [1.0f32, -3.75, 63.9, -0.001, 1.0e-30] {
            for m in Material::ALL {
                let p = with_material(d, m);
                assert_eq!(material_of(p), m, "{d} painted {m:?}");
                assert_eq!(p > 0.0, d > 0.0, "the sign is kept");
                assert!((p - d).abs() <= d.abs() * 1e-6, "{d} → {p}");
                assert_eq!(with_material(with_material(p, Material::Auto), m).to_bits(), p.to_bits());
            }
        }
        // Zero and subnormals carry nothing: a zero must not become solid.
        assert_eq!(with_material(0.0, Material::Rock).to_bits(), 0);
        assert_eq!(with_material(-0.0, Material::Rock).to_bits(), (-0.0f32).to_bits());
        assert_eq!(with_material(1.0e-40, Material::Snow).to_bits(), 1.0e-40f32.to_bits());
        assert_eq!(Material::from_id(7), Material::Auto);
    }
}
