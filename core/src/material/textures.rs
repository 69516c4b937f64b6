//! The materials' textures, generated at start-up (nothing to download): per material one
//! tileable RGBA8 layer — detail brightness, the tangent-space normal's x and y, and height —
//! with its mip chain. The renderer maps each material's brightness through two colours
//! ([`PALETTE`]), projects the layers triplanar from world position, and blends materials by
//! height so that grass gives way to rock between the stones.

use super::Material;
use glam::{Vec2, Vec3};

/// Texels along each side of a layer's largest mip.
pub const TEXTURE_SIZE: u32 = 256;
/// World voxels one texture tile covers (a divisor of the renderer's surface-detail period, so
/// that the wrapped coordinates tile seamlessly).
pub const TEXTURE_VOXELS: f32 = 16.0;

/// Dark and light colour (linear RGB) of each of [`Material::PAINTED`]: a texel's brightness
/// picks between them.
pub const PALETTE: [[Vec3; 2]; 5] = [
    [Vec3::new(0.045, 0.10, 0.018), Vec3::new(0.20, 0.34, 0.06)],
    [Vec3::new(0.07, 0.06, 0.05), Vec3::new(0.36, 0.32, 0.27)],
    [Vec3::new(0.09, 0.06, 0.035), Vec3::new(0.28, 0.20, 0.12)],
    [Vec3::new(0.42, 0.34, 0.21), Vec3::new(0.80, 0.70, 0.50)],
    [Vec3::new(0.62, 0.68, 0.78), Vec3::new(0.96, 0.97, 1.0)],
];

/// One material's layer, largest mip first; each mip is `size²` RGBA8 texels.
pub struct Layer {
    pub mips: Vec<Vec<[u8; 4]>>,
}

/// Every material's layer, in the order of [`Material::PAINTED`]: generated once per process
/// (they are the same every time, and take a few hundred milliseconds), then shared by every
/// renderer — each scene, each embedded instance, each test.
pub fn layers() -> &'static [Layer] {
    static LAYERS: std::sync::OnceLock<Vec<Layer>> = std::sync::OnceLock::new();
    LAYERS.get_or_init(|| Material::PAINTED.iter().map(|&m| layer(m)).collect())
}

/// How many mips a layer has (down to 1×1).
pub fn mip_count() -> u32 {
    TEXTURE_SIZE.ilog2() + 1
}

fn layer(material: Material) -> Layer {
    let n = TEXTURE_SIZE as usize;
    // Height and brightness of every texel; the normal comes from the height's slope.
    let mut height = vec![0.0f32; n * n];
    let mut light = vec![0.0f32; n * n];
    let seed = material as u32 * 7919;
    for y in 0..n {
        for x in 0..n {
            let uv = Vec2::new(x as f32, y as f32) / n as f32;
            let (h, l) = texel(material, uv, seed);
            height[y * n + x] = h;
            light[y * n + x] = l;
        }
    }
    let bump = match material {
        Material::Rock => 5.0,
        Material::Dirt | Material::Grass => 3.0,
        Material::Sand => 1.5,
        _ => 1.0,
    };
    let at = |x: usize, y: usize| height[(y % n) * n + (x % n)];
    let mut top = Vec::with_capacity(n * n);
    for y in 0..n {
        for x in 0..n {
            let dx = (at(x + 1, y) - at(x + n - 1, y)) * bump;
            let dy = (at(x, y + 1) - at(x, y + n - 1)) * bump;
            let normal = Vec3::new(-dx, -dy, 1.0).normalize();
            let unorm = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            top.push([unorm(light[y * n + x]), unorm(normal.x * 0.5 + 0.5), unorm(normal.y * 0.5 + 0.5), unorm(at(x, y))]);
        }
    }
    let mut mips = vec![top];
    while mips.last().map_or(0, Vec::len) > 1 {
        mips.push(downsample(mips.last().map_or(&[][..], Vec::as_slice)));
    }
    Layer { mips }
}

/// The next mip: each texel the mean of four (the layer tiles, so the size stays a power of 2).
fn downsample(mip: &[[u8; 4]]) -> Vec<[u8; 4]> {
    let n = (mip.len() as f64).sqrt() as usize;
    let h = n / 2;
    let mut out = Vec::with_capacity(h * h);
    for y in 0..h {
        for x in 0..h {
            let texels =
                [mip[2 * y * n + 2 * x], mip[2 * y * n + 2 * x + 1], mip[(2 * y + 1) * n + 2 * x], mip[(2 * y + 1) * n + 2 * x + 1]];
            out.push(std::array::from_fn(|c| ((texels.iter().map(|t| u32::from(t[c])).sum::<u32>() + 2) / 4) as u8));
        }
    }
    out
}

/// Height and brightness (both 0..1) of a material at `uv` in its tile.
fn texel(material: Material, uv: Vec2, seed: u32) -> (f32, f32) {
    let fbm = |period: u32, octaves: u32, s: u32| fbm(uv, period, octaves, seed ^ s);
    match material {
        Material::Grass => {
            // Tufts: fine blades over clumps, darker between them.
            let clumps = fbm(6, 3, 1);
            let blades = value_noise(uv, 64, seed ^ 2) * 0.6 + value_noise(uv, 128, seed ^ 3) * 0.4;
            let h = clumps * 0.45 + blades * 0.55;
            (h, (0.25 + 0.75 * h * (0.6 + 0.6 * clumps)).min(1.0))
        }
        Material::Rock => {
            // Weathered stone: layered, lumpy, split by a few fine cracks.
            let (f1, f2) = voronoi(uv, 5, seed ^ 4);
            let crack = ((f2 - f1) * 10.0).min(1.0);
            let lumps = fbm(8, 4, 5);
            let grain = value_noise(uv, 96, seed ^ 12);
            let layers = (uv.y * std::f32::consts::TAU * 4.0 + lumps * 5.0).sin() * 0.5 + 0.5;
            let h = lumps * 0.65 + layers * 0.2 + crack * 0.1 + grain * 0.05;
            (h, (0.1 + 0.55 * lumps + 0.15 * layers + 0.2 * grain) * (0.75 + 0.25 * crack))
        }
        Material::Dirt => {
            // Soil with pebbles.
            let soil = fbm(10, 4, 6);
            let (f1, _) = voronoi(uv, 14, seed ^ 7);
            let pebble = (1.0 - f1 * 3.2).clamp(0.0, 1.0);
            let h = soil * 0.6 + pebble * 0.5;
            (h.min(1.0), (0.25 + 0.55 * soil + 0.35 * pebble).min(1.0))
        }
        Material::Sand => {
            // Wind ripples over fine grain.
            let warp = fbm(4, 3, 8);
            let ripples = ((uv.x + uv.y * 0.3) * std::f32::consts::TAU * 9.0 + warp * 6.0).sin() * 0.5 + 0.5;
            let grain = value_noise(uv, 128, seed ^ 9);
            // Ripples only in the light, not the height: the height blend would draw them as
            // stripes of sand across the grass.
            let h = warp * 0.6 + grain * 0.4;
            (h, 0.5 + 0.25 * warp + 0.12 * ripples + 0.13 * grain)
        }
        Material::Snow | Material::Auto => {
            // Soft drifts with a little sparkle.
            let drift = fbm(4, 4, 10);
            let sparkle = value_noise(uv, 128, seed ^ 11);
            (drift, 0.6 + 0.3 * drift + 0.1 * sparkle)
        }
    }
}

/// A lattice hash in 0..1.
fn hash(x: u32, y: u32, seed: u32) -> f32 {
    let mut h = x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    (h >> 8) as f32 / (1 << 24) as f32
}

/// Smooth value noise with `period` lattice cells across the tile (so it tiles).
fn value_noise(uv: Vec2, period: u32, seed: u32) -> f32 {
    let p = uv * period as f32;
    let i = p.floor();
    let f = p - i;
    let s = f * f * (Vec2::splat(3.0) - 2.0 * f);
    let (x0, y0) = ((i.x as i64).rem_euclid(i64::from(period)) as u32, (i.y as i64).rem_euclid(i64::from(period)) as u32);
    let (x1, y1) = ((x0 + 1) % period, (y0 + 1) % period);
    let a = hash(x0, y0, seed) + (hash(x1, y0, seed) - hash(x0, y0, seed)) * s.x;
    let b = hash(x0, y1, seed) + (hash(x1, y1, seed) - hash(x0, y1, seed)) * s.x;
    a + (b - a) * s.y
}

/// Octaves of tiling value noise, each twice the frequency and half the weight; 0..1.
fn fbm(uv: Vec2, period: u32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut weight, mut total) = (0.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += value_noise(uv, period << o, seed.wrapping_add(o)) * weight;
        total += weight;
        weight *= 0.5;
    }
    sum / total
}

/// Distances to the nearest and second-nearest of one random point per cell (`period` cells
/// across, tiling), in cell units.
fn voronoi(uv: Vec2, period: u32, seed: u32) -> (f32, f32) {
    let p = uv * period as f32;
    let cell = p.floor();
    let (mut f1, mut f2) = (f32::MAX, f32::MAX);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let c = cell + Vec2::new(dx as f32, dy as f32);
            let (wx, wy) = ((c.x as i64).rem_euclid(i64::from(period)) as u32, (c.y as i64).rem_euclid(i64::from(period)) as u32);
            let point = c + Vec2::new(hash(wx, wy, seed), hash(wx, wy, seed ^ 0x5bd1));
            let d = point.distance(p);
            if d < f1 {
                f2 = f1;
                f1 = d;
            } else if d < f2 {
                f2 = d;
            }
        }
    }
    (f1, f2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layer_tiles_has_a_full_mip_chain_and_is_not_flat() {
        let layers = layers();
        assert_eq!(layers.len(), Material::PAINTED.len());
        let n = TEXTURE_SIZE as usize;
        for (layer, m) in layers.iter().zip(Material::PAINTED) {
            assert_eq!(layer.mips.len() as u32, mip_count());
            assert_eq!(layer.mips.last().map(Vec::len), Some(1));
            let top = &layer.mips[0];
            // Across the tile's edge the texels change no more than inside it: it tiles.
            let step = |a: [u8; 4], b: [u8; 4]| (i32::from(a[3]) - i32::from(b[3])).abs();
            let inside: i32 = (0..n).map(|y| step(top[y * n + n / 2], top[y * n + n / 2 + 1])).max().unwrap_or(0);
            let across: i32 = (0..n).map(|y| step(top[y * n + n - 1], top[y * n])).max().unwrap_or(0);
            assert!(across <= inside.max(8) * 2, "{m:?}: {across} across the edge vs {inside} inside");
            let heights: Vec<u8> = top.iter().map(|t| t[3]).collect();
            let (lo, hi) = (heights.iter().min().copied().unwrap_or(0), heights.iter().max().copied().unwrap_or(0));
            assert!(hi - lo > 60, "{m:?} has relief ({lo}..{hi})");
        }
    }
}
