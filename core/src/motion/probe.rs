//! What walking knows of the ground: the density at any point, from the CPU twin of the
//! generator and the edits in the store, or "not yet" where the GPU holds edits the store has not
//! seen or the ground is not built. Not knowing makes the player wait; it never makes them fall.

use crate::density::params::DensityParams;
use crate::edit::brush::owner;
use crate::edit::store::EditStore;
use crate::material::{Material, with_material};
use crate::world::chunk::ChunkCoord;
use glam::{DVec3, IVec3, Vec3};
use std::collections::HashMap;

/// Density samples at integer grid points, the values the meshes are the zero set of.
pub trait DensityProbe {
    /// The sample at `p` (positive is solid), or `None` while it is not known yet.
    fn sample(&mut self, p: IVec3) -> Option<f32>;
}

/// The density between the samples, trilinear as marching cubes reads it along its edges, and
/// its gradient; `None` if a sample is not known yet.
pub fn field(probe: &mut impl DensityProbe, p: DVec3) -> Option<(f32, Vec3)> {
    let base = p.floor();
    let t = (p - base).as_vec3();
    let b = IVec3::new(base.x as i32, base.y as i32, base.z as i32);
    let mut c = [0.0f32; 8];
    for (i, v) in c.iter_mut().enumerate() {
        let corner = IVec3::new((i & 1) as i32, ((i >> 1) & 1) as i32, (i >> 2) as i32);
        *v = probe.sample(b + corner)?;
    }
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    // Along x first, then y, then z; the gradient from the same edges.
    let x = |y: usize, z: usize| (c[2 * y + 4 * z], c[1 + 2 * y + 4 * z]);
    let (x00, x10, x01, x11) = (x(0, 0), x(1, 0), x(0, 1), x(1, 1));
    let e = |(a, b): (f32, f32)| lerp(a, b, t.x);
    let (y0, y1) = (lerp(e(x00), e(x10), t.y), lerp(e(x01), e(x11), t.y));
    let value = lerp(y0, y1, t.z);
    let d = |(a, b): (f32, f32)| b - a;
    let gx = lerp(lerp(d(x00), d(x10), t.y), lerp(d(x01), d(x11), t.y), t.z);
    let gy = lerp(e(x10) - e(x00), e(x11) - e(x01), t.z);
    let gz = y1 - y0;
    Some((value, Vec3::new(gx, gy, gz)))
}

/// The generated density at grid points, computed once each (the player touches a few hundred a
/// second), and the decoded edits of stored chunks.
#[derive(Default)]
pub struct GroundCache {
    params: Option<DensityParams>,
    generated: HashMap<IVec3, f32>,
    edited: HashMap<ChunkCoord, (u64, HashMap<u32, f32>)>,
}

/// Generated samples kept before the cache starts again (a few MiB).
const GENERATED_LIMIT: usize = 1 << 17;

impl GroundCache {
    /// A probe of this world: `params` and `store` are its generation and stored edits, and
    /// `unknown` says which samples to wait for (in a chunk not built yet, or edited on the GPU
    /// since their chunk's last copy reached the store).
    pub fn probe<'a>(&'a mut self, params: &DensityParams, store: &'a EditStore, unknown: &'a dyn Fn(IVec3) -> bool) -> GroundProbe<'a> {
        if self.params.as_ref() != Some(params) {
            *self = Self { params: Some(*params), ..Self::default() };
        }
        if self.generated.len() > GENERATED_LIMIT {
            self.generated.clear();
        }
        GroundProbe { cache: self, store, unknown }
    }
}

/// A [`DensityProbe`] of a world, borrowed for one frame (see [`GroundCache::probe`]).
pub struct GroundProbe<'a> {
    cache: &'a mut GroundCache,
    store: &'a EditStore,
    unknown: &'a dyn Fn(IVec3) -> bool,
}

impl DensityProbe for GroundProbe<'_> {
    fn sample(&mut self, p: IVec3) -> Option<f32> {
        // The chunk that owns the point as one of its own grid points (not an apron): every
        // edit of the point was written into it too, bit for bit.
        if (self.unknown)(p) {
            return None;
        }
        let (coord, index) = owner(p);
        let index = index as u32;
        let cache = &mut *self.cache;
        if let Some(patch) = self.store.get(coord) {
            let revision = self.store.revision(coord).unwrap_or(0);
            let fresh = cache.edited.get(&coord).is_some_and(|(r, _)| *r == revision);
            if !fresh {
                // A patch that does not decode was refused when the world was opened; here it
                // can only be read as no edits, never as a panic.
                let entries = patch.entries().unwrap_or_default();
                let values = entries.into_iter().map(|(i, bits)| (i, f32::from_bits(bits))).collect();
                cache.edited.insert(coord, (revision, values));
            }
            if let Some(&v) = cache.edited.get(&coord).and_then(|(_, values)| values.get(&index)) {
                return Some(v);
            }
        }
        let params = cache.params.as_ref()?;
        // The generator's own samples carry no material (as the density pass writes them).
        Some(*cache.generated.entry(p).or_insert_with(|| with_material(params.eval(p.as_vec3()), Material::Auto)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::brush::{Brush, BrushMode, BrushShape, Dab, apply_cpu};
    use crate::edit::store::ChunkPatch;
    use crate::world::chunk::sample_index;

    /// A plane at height 10.5: density is 10.5 - y.
    struct Plane;
    impl DensityProbe for Plane {
        fn sample(&mut self, p: IVec3) -> Option<f32> {
            Some(10.5 - p.y as f32)
        }
    }

    #[test]
    fn the_field_interpolates_the_samples_and_its_gradient_points_into_rock() {
        let (v, g) = field(&mut Plane, DVec3::new(3.3, 10.25, -7.8)).unwrap();
        assert!((v - 0.25).abs() < 1e-5, "{v}");
        assert!((g - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-5, "{g}");
    }

    #[test]
    fn the_probe_reads_the_generator_and_stored_edits_bit_for_bit() {
        let params = DensityParams::terrain(7);
        let coord = ChunkCoord::new(0, 0, 0);
        let generated = params.chunk_field(coord);
        let mut chunks = HashMap::from([(coord, generated.clone())]);
        let dig = Dab {
            brush: Brush { mode: BrushMode::Dig, shape: BrushShape::Sphere, radius: 6.0, strength: 1.0, falloff: 0.5 },
            centre: DVec3::new(16.0, 16.0, 16.0),
            amount: 40.0,
            plane: None,
            material: Material::Auto,
        };
        apply_cpu(&dig, &mut chunks);
        let edited = &chunks[&coord];
        let mut store = EditStore::default();
        store.insert(coord, ChunkPatch::diff(edited, &generated));
        let mut cache = GroundCache::default();
        let nothing_unknown = |_: IVec3| false;
        let mut probe = cache.probe(&params, &store, &nothing_unknown);
        for p in [IVec3::new(16, 16, 16), IVec3::new(0, 3, 31), IVec3::new(20, 12, 9)] {
            let local = (p + IVec3::ONE).as_uvec3();
            assert_eq!(probe.sample(p).map(f32::to_bits), Some(edited[sample_index(local.x, local.y, local.z)].to_bits()), "{p}");
        }
        assert!(probe.sample(IVec3::new(16, 16, 16)).unwrap() < 0.0, "the dug centre is air");
        // Outside the edited chunk: the generator itself.
        let far = IVec3::new(-40, 5, 70);
        assert_eq!(probe.sample(far), Some(with_material(params.eval(far.as_vec3()), Material::Auto)));
        // A chunk being waited for is not known.
        let waiting = |p: IVec3| owner(p).0 == coord;
        assert_eq!(cache.probe(&params, &store, &waiting).sample(IVec3::new(3, 3, 3)), None);
    }
}
