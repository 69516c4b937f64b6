//! Brush maths: what one dab of a brush does to the density, the box of samples it reads and
//! writes, and the CPU reference of `shaders/brush.wgsl` + `shaders/brush_store.wgsl`.
//!
//! A dab computes the new density of every sample in its box once, reading each neighbour from
//! the chunk that owns it, and then writes each value into every chunk holding that sample
//! (interiors and aprons alike). Duplicated samples therefore stay bit-identical across chunk
//! borders, whatever the mode — smoothing included, which reads beyond a chunk's apron.

use crate::material::{Material, material_of, with_material};
use crate::world::chunk::{CHUNK_CELLS, ChunkCoord, sample_index};
use glam::{DVec3, IVec3, Vec3};
use std::collections::HashMap;

/// Radii the brush accepts, in voxels.
pub const RADIUS_RANGE: std::ops::RangeInclusive<f32> = 1.0..=32.0;
/// Edits never push density beyond ±this (voxels); generated values further out are kept.
pub const DENSITY_LIMIT: f32 = 64.0;
/// How fast a strength-1 brush works: voxels per second for raise/dig, blend rate for the others.
pub const BRUSH_RATE: f32 = 8.0;
/// Samples per workgroup of the brush passes (`@workgroup_size`).
pub const BRUSH_WORKGROUP: u32 = 64;

/// What a brush does. The discriminants are shared with WGSL.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum BrushMode {
    /// Adds density: the surface grows outwards.
    Raise = 0,
    /// Subtracts density: digs into the ground.
    Dig = 1,
    /// Blends the density towards the mean of each sample and its six neighbours.
    Smooth = 2,
    /// Blends the density towards the signed distance of a plane.
    Flatten = 3,
    /// Paints a material onto the samples (the shape stays). The strength is the coverage: a
    /// sample takes the paint where strength × weight passes a dither threshold of its own, so
    /// a light brush speckles, a strong one covers, and the rim always frays softly.
    Paint = 4,
}

impl BrushMode {
    pub const ALL: [BrushMode; 5] = [Self::Raise, Self::Dig, Self::Smooth, Self::Flatten, Self::Paint];

    pub fn name(self) -> &'static str {
        match self {
            Self::Raise => "raise",
            Self::Dig => "dig",
            Self::Smooth => "smooth",
            Self::Flatten => "flatten",
            Self::Paint => "paint",
        }
    }

    /// Raise becomes dig and dig raise (the modifier key); the others stay.
    pub fn inverted(self) -> Self {
        match self {
            Self::Raise => Self::Dig,
            Self::Dig => Self::Raise,
            other => other,
        }
    }
}

/// The brush's shape. The discriminants are shared with WGSL.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum BrushShape {
    Sphere = 0,
    Cube = 1,
}

impl BrushShape {
    pub const ALL: [BrushShape; 2] = [Self::Sphere, Self::Cube];

    pub fn name(self) -> &'static str {
        match self {
            Self::Sphere => "sphere",
            Self::Cube => "cube",
        }
    }
}

/// The brush a person holds (saved with a world).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Brush {
    pub mode: BrushMode,
    pub shape: BrushShape,
    /// Voxels, within [`RADIUS_RANGE`].
    pub radius: f32,
    /// 1 is the normal rate; scales `amount` per second while dragging.
    pub strength: f32,
    /// The outer share of the radius over which the brush fades to nothing (0 a hard edge, 1
    /// soft from the centre). The last field: a format 1 world file's header ends before it.
    pub falloff: f32,
}

/// The falloff of a brush that does not say (and of every brush before it could).
pub const DEFAULT_FALLOFF: f32 = 0.5;

impl Default for Brush {
    fn default() -> Self {
        Self { mode: BrushMode::Raise, shape: BrushShape::Sphere, radius: 6.0, strength: 1.0, falloff: DEFAULT_FALLOFF }
    }
}

/// The strongest a brush may be (100 times the normal rate).
pub const STRENGTH_LIMIT: f32 = 100.0;

impl Brush {
    /// What the brush needs to be usable, if it is not (a world file's or a host's brush).
    pub fn problem(&self) -> Option<String> {
        if !RADIUS_RANGE.contains(&self.radius) {
            return Some(format!("a radius from {} to {} voxels", RADIUS_RANGE.start(), RADIUS_RANGE.end()));
        }
        if !(self.strength.is_finite() && self.strength > 0.0 && self.strength <= STRENGTH_LIMIT) {
            return Some(format!("a strength above 0 and at most {STRENGTH_LIMIT}"));
        }
        if !(0.0..=1.0).contains(&self.falloff) {
            return Some("a falloff from 0 to 1".into());
        }
        None
    }
}

/// The plane flatten blends towards: through `point`, solid on the side away from `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: DVec3,
    pub normal: Vec3,
}

/// One application of a brush at one place: a frame of a drag or a step of a scripted stroke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dab {
    pub brush: Brush,
    pub centre: DVec3,
    /// Raise/dig: density added at full weight (voxels). Smooth/flatten: the blend is
    /// `1 - exp(-amount * weight)`. Paint ignores it (its coverage is the strength). A drag
    /// uses `strength * BRUSH_RATE * frame time`, so the result does not depend on the frame
    /// rate.
    pub amount: f32,
    /// Flatten's plane; `None` is the horizontal plane through the centre.
    pub plane: Option<Plane>,
    /// What paint lays down (the other modes keep each sample's material).
    pub material: Material,
}

/// `Dab` in `shaders/brush_common.wgsl`.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct DabUniform {
    /// World position of the box's first sample.
    pub box_lo: [i32; 4],
    /// Samples along x, y, z; w: all of them.
    pub box_size: [u32; 4],
    /// The first chunk of the dab's chunk box.
    pub table_lo: [i32; 4],
    /// Chunks along x, y, z; w: all of them.
    pub table_size: [u32; 4],
    /// The centre relative to `box_lo` (small, so exact far from the origin); w: the radius.
    pub centre: [f32; 4],
    /// Flatten's plane normal; w: its offset, `dot(normal, point - box_lo)`.
    pub plane: [f32; 4],
    pub mode: u32,
    pub shape: u32,
    pub amount: f32,
    pub limit: f32,
    pub material: u32,
    pub falloff: f32,
    pub pad: [u32; 2],
}

impl Dab {
    /// The world positions of the samples the dab may change, inclusive.
    pub fn sample_box(&self) -> (IVec3, IVec3) {
        let r = f64::from(self.brush.radius);
        let lo = (self.centre - r).floor();
        let hi = (self.centre + r).ceil();
        (IVec3::new(lo.x as i32, lo.y as i32, lo.z as i32), IVec3::new(hi.x as i32, hi.y as i32, hi.z as i32))
    }

    /// The chunks the dab touches, inclusive: those holding a sample of its box (aprons
    /// included). They also own every neighbour smoothing reads.
    pub fn chunk_box(&self) -> (IVec3, IVec3) {
        let (lo, hi) = self.sample_box();
        // Chunk c holds samples c*CELLS - 1 ..= c*CELLS + CELLS + 1.
        let cells = CHUNK_CELLS as i32;
        ((lo - 2).div_euclid(IVec3::splat(cells)), (hi + 1).div_euclid(IVec3::splat(cells)))
    }

    /// Every chunk the dab touches, x fastest (the order of the GPU table).
    pub fn chunks(&self) -> Vec<ChunkCoord> {
        let (lo, hi) = self.chunk_box();
        ChunkCoord::all_in(lo, hi).collect()
    }

    /// The uniform the brush passes read.
    pub fn uniform(&self) -> DabUniform {
        let (lo, hi) = self.sample_box();
        let (clo, chi) = self.chunk_box();
        let size = (hi - lo + 1).as_uvec3();
        let chunks = (chi - clo + 1).as_uvec3();
        let centre = (self.centre - lo.as_dvec3()).as_vec3();
        let plane = self.plane.unwrap_or(Plane { point: self.centre, normal: Vec3::Y });
        let normal = plane.normal.normalize_or(Vec3::Y);
        let offset = normal.dot((plane.point - lo.as_dvec3()).as_vec3());
        DabUniform {
            box_lo: lo.extend(0).to_array(),
            box_size: size.extend(size.element_product()).to_array(),
            table_lo: clo.extend(0).to_array(),
            table_size: chunks.extend(chunks.element_product()).to_array(),
            centre: centre.extend(self.brush.radius).to_array(),
            plane: normal.extend(offset).to_array(),
            mode: self.brush.mode as u32,
            shape: self.brush.shape as u32,
            // Paint does not build up with time: its coverage is the brush's strength.
            amount: if self.brush.mode == BrushMode::Paint { self.brush.strength } else { self.amount },
            limit: DENSITY_LIMIT,
            material: self.material as u32,
            falloff: self.brush.falloff,
            pad: [0; 2],
        }
    }
}

/// The brush weight at `q` from the centre: 1 inside, a smoothstep to 0 over the outer
/// `falloff` of the radius (a hard edge at falloff 0).
fn weight(u: &DabUniform, q: Vec3) -> f32 {
    let d = if u.shape == BrushShape::Cube as u32 { q.abs().max_element() } else { q.length() };
    let r = d / u.centre[3];
    if u.falloff <= 0.0 {
        return if r <= 1.0 { 1.0 } else { 0.0 };
    }
    let s = ((r - (1.0 - u.falloff)) / u.falloff).clamp(0.0, 1.0);
    1.0 - s * s * (3.0 - 2.0 * s)
}

/// Paint's dither threshold of world sample `p`, in 0..1: a sample takes the paint once the
/// dab's coverage passes it, so a light stroke speckles and a held one covers. As
/// `paint_threshold` in `shaders/brush.wgsl`.
pub fn paint_threshold(p: IVec3) -> f32 {
    let mut h = (p.x as u32).wrapping_mul(0x8da6_b343) ^ (p.y as u32).wrapping_mul(0xd816_3841) ^ (p.z as u32).wrapping_mul(0xcb1a_b31f);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// The chunk owning world sample `p` (each chunk owns its cells' first corners), and the index
/// of `p` among that chunk's samples.
pub fn owner(p: IVec3) -> (ChunkCoord, usize) {
    let cells = IVec3::splat(CHUNK_CELLS as i32);
    let c = p.div_euclid(cells);
    let l = (p - c * cells + 1).as_uvec3();
    (ChunkCoord(c), sample_index(l.x, l.y, l.z))
}

/// Applies a dab to chunk samples on the CPU, exactly as the two brush passes do. Every chunk of
/// [`Dab::chunks`] must be present.
pub fn apply_cpu(dab: &Dab, chunks: &mut HashMap<ChunkCoord, Vec<f32>>) {
    let u = dab.uniform();
    let lo = IVec3::from_slice(&u.box_lo[..3]);
    let [sx, sy, sz, samples] = u.box_size;
    let hi = lo + glam::UVec3::new(sx, sy, sz).as_ivec3() - 1;
    // The box sample with flat index i, as `box_local` in brush_common.wgsl.
    let box_local = |i: u32| glam::UVec3::new(i % sx, i / sx % sy, i / (sx * sy));
    // The few chunks a read can land in (the box and one sample around it, for smooth), kept
    // as a list: finding a sample's chunk by hashing was most of a dab's cost.
    let near: Vec<(ChunkCoord, &[f32])> =
        chunks.iter().filter(|(c, _)| overlap(c.sample_box(), (lo - 1, hi + 1)).is_some()).map(|(&c, s)| (c, s.as_slice())).collect();
    let read = |p: IVec3| {
        let (c, i) = owner(p);
        near.iter().find(|(k, _)| *k == c).map_or(0.0, |(_, s)| s[i])
    };
    let centre = Vec3::from_slice(&u.centre[..3]);
    let normal = Vec3::from_slice(&u.plane[..3]);
    // The brush pass: every new value from the old ones.
    let out: Vec<f32> = (0..samples)
        .map(|i| {
            let local = box_local(i);
            let p = lo + local.as_ivec3();
            let old = read(p);
            let rel = local.as_vec3();
            let w = weight(&u, rel - centre);
            if w <= 0.0 {
                return old;
            }
            let blend = 1.0 - (-u.amount * w).exp();
            let new = match dab.brush.mode {
                BrushMode::Raise => old + u.amount * w,
                BrushMode::Dig => old - u.amount * w,
                BrushMode::Smooth => {
                    let mut sum = old;
                    for axis in [IVec3::X, IVec3::Y, IVec3::Z] {
                        sum += read(p + axis) + read(p - axis);
                    }
                    old + (sum / 7.0 - old) * blend
                }
                BrushMode::Flatten => old + ((u.plane[3] - normal.dot(rel)) - old) * blend,
                BrushMode::Paint => {
                    let covered = (u.amount * w).min(1.0) > paint_threshold(p);
                    return if covered { with_material(old, dab.material) } else { old };
                }
            };
            with_material(new.clamp(old.min(-u.limit), old.max(u.limit)), material_of(old))
        })
        .collect();
    // The store pass: each value into every chunk holding its sample.
    for (c, field) in chunks.iter_mut() {
        let held = c.sample_box();
        let Some((a, b)) = overlap(held, (lo, hi)) else { continue };
        let base = held.0;
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                for x in a.x..=b.x {
                    let (l, k) = ((IVec3::new(x, y, z) - base).as_uvec3(), (IVec3::new(x, y, z) - lo).as_uvec3());
                    field[sample_index(l.x, l.y, l.z)] = out[(k.x + sx * (k.y + sy * k.z)) as usize];
                }
            }
        }
    }
}

/// Where two inclusive boxes of samples meet, if they do.
fn overlap((alo, ahi): (IVec3, IVec3), (blo, bhi): (IVec3, IVec3)) -> Option<(IVec3, IVec3)> {
    let (lo, hi) = (alo.max(blo), ahi.min(bhi));
    lo.cmple(hi).all().then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::chunk::{CHUNK_SAMPLES, SAMPLES_PER_CHUNK};

    fn dab(mode: BrushMode, centre: DVec3, radius: f32) -> Dab {
        Dab {
            brush: Brush { mode, shape: BrushShape::Sphere, radius, ..Brush::default() },
            centre,
            amount: 2.0,
            plane: None,
            material: Material::Rock,
        }
    }

    /// Chunks filled with a plane's density plus a ripple (unpainted, as generated density is),
    /// keyed by coordinate.
    fn field(d: &Dab) -> HashMap<ChunkCoord, Vec<f32>> {
        d.chunks()
            .into_iter()
            .map(|c| {
                let mut s = vec![0.0; SAMPLES_PER_CHUNK as usize];
                for z in 0..CHUNK_SAMPLES {
                    for y in 0..CHUNK_SAMPLES {
                        for x in 0..CHUNK_SAMPLES {
                            let p = c.0 * 32 - 1 + glam::UVec3::new(x, y, z).as_ivec3();
                            let d = 3.0 - p.y as f32 + ((p.x * 7 + p.z * 13) % 5) as f32 * 0.3;
                            s[sample_index(x, y, z)] = with_material(d, Material::Auto);
                        }
                    }
                }
                (c, s)
            })
            .collect()
    }

    #[test]
    fn the_falloff_sets_how_softly_the_brush_fades_to_its_rim() {
        let at = |falloff: f32, r: f32| {
            let d = Dab { brush: Brush { falloff, radius: 10.0, ..Brush::default() }, ..dab(BrushMode::Raise, DVec3::ZERO, 10.0) };
            weight(&d.uniform(), Vec3::new(r * 10.0, 0.0, 0.0))
        };
        assert_eq!((at(0.0, 0.99), at(0.0, 1.01)), (1.0, 0.0), "a hard edge");
        assert_eq!(at(0.5, 0.49), 1.0, "the inner half is full strength");
        assert!((at(0.5, 0.75) - 0.5).abs() < 1e-5, "half way across the fade");
        assert!(at(1.0, 0.3) < 1.0 && at(1.0, 0.3) > at(1.0, 0.6), "soft from the centre");
        assert_eq!(at(1.0, 1.0), 0.0);
        assert!(Brush { falloff: 1.5, ..Brush::default() }.problem().is_some());
        assert!(Brush { falloff: f32::NAN, ..Brush::default() }.problem().is_some());
    }

    #[test]
    fn a_dab_at_a_corner_touches_the_eight_chunks_there() {
        let d = dab(BrushMode::Dig, DVec3::new(32.0, 0.0, -32.0), 8.0);
        let (lo, hi) = d.chunk_box();
        assert_eq!((lo, hi), (IVec3::new(0, -1, -2), IVec3::new(1, 0, -1)));
        assert_eq!(d.chunks().len(), 8);
    }

    #[test]
    fn the_chunk_box_holds_every_sample_and_neighbour_a_dab_uses() {
        for centre in [DVec3::new(0.5, -3.2, 31.9), DVec3::new(-33.0, 64.7, 1.0e6), DVec3::new(31.0, 1.0, -1.0)] {
            for radius in [1.0, 7.5, 32.0] {
                let d = dab(BrushMode::Smooth, centre, radius);
                let (lo, hi) = d.sample_box();
                let (clo, chi) = d.chunk_box();
                for p in [lo - 1, hi + 1] {
                    let (c, _) = owner(p);
                    assert!(c.0.cmpge(clo).all() && c.0.cmple(chi).all(), "{p} is owned outside the box");
                }
                // Chunks just outside the box hold no sample of it.
                let below = clo - 1;
                assert!((below * 32 + 33).cmplt(lo).any() || (below * 32 - 1).cmpgt(hi).any());
            }
        }
    }

    #[test]
    fn duplicated_samples_stay_identical_across_chunk_borders() {
        for mode in BrushMode::ALL {
            let d = dab(mode, DVec3::new(32.2, 1.0, 0.4), 9.0);
            let mut chunks = field(&d);
            for _ in 0..3 {
                apply_cpu(&d, &mut chunks);
            }
            let mut seen: HashMap<IVec3, u32> = HashMap::new();
            for (c, s) in &chunks {
                for z in 0..CHUNK_SAMPLES {
                    for y in 0..CHUNK_SAMPLES {
                        for x in 0..CHUNK_SAMPLES {
                            let p = c.0 * 32 - 1 + glam::UVec3::new(x, y, z).as_ivec3();
                            let v = s[sample_index(x, y, z)].to_bits();
                            assert_eq!(*seen.entry(p).or_insert(v), v, "{mode:?}: sample {p} differs between chunks");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn raise_and_dig_change_only_inside_the_radius_and_respect_the_limit() {
        let d = dab(BrushMode::Raise, DVec3::new(5.0, 2.0, 5.0), 4.0);
        let before = field(&d);
        let mut after = before.clone();
        for _ in 0..100 {
            apply_cpu(&Dab { amount: 10.0, ..d }, &mut after);
        }
        for (c, s) in &after {
            for (i, (&a, &b)) in s.iter().zip(&before[c]).enumerate() {
                let l = IVec3::new(i as i32 % 35, i as i32 / 35 % 35, i as i32 / 1225);
                let p = (c.0 * 32 - 1 + l).as_dvec3();
                if p.distance(d.centre) > 4.0 {
                    assert_eq!(a.to_bits(), b.to_bits(), "{p} is outside the brush");
                } else {
                    assert!(a <= DENSITY_LIMIT.max(b) && a >= b);
                }
            }
        }
        let centre = owner(IVec3::new(5, 2, 5));
        assert_eq!(after[&centre.0][centre.1], DENSITY_LIMIT);
    }
}
