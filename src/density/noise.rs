//! Gradient noise, the CPU twin of `shaders/noise.wgsl`.
//!
//! Every operation here mirrors the WGSL line for line (same integer hash, same gradient
//! selection, same fade curve, same order of float operations) so that the CPU reference and the
//! GPU agree to rounding. Change one, change the other; `tests/terrain.rs` checks they agree.

use glam::{Vec2, Vec3};

/// Integer hash of a lattice point (a murmur3 finaliser over a multiplicative mix).
pub fn hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ seed.wrapping_mul(0x9e37_79b9);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    h
}

/// Quintic fade curve: zero first and second derivatives at the lattice.
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

/// Dot product with one of the 12 cube-edge gradients (improved Perlin noise).
fn grad3(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let hh = h & 15;
    let u = if hh < 8 { x } else { y };
    let v = if hh < 4 {
        y
    } else if hh == 12 || hh == 14 {
        x
    } else {
        z
    };
    (if hh & 1 == 0 { u } else { -u }) + (if hh & 2 == 0 { v } else { -v })
}

/// Dot product with one of 8 gradients (classic 2D Perlin).
fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let hh = h & 7;
    let u = if hh < 4 { x } else { y };
    let v = if hh < 4 { y } else { x };
    (if hh & 1 == 0 { u } else { -u }) + (if hh & 2 == 0 { 2.0 * v } else { -2.0 * v })
}

/// 3D gradient noise in roughly [-1, 1].
pub fn perlin3(p: Vec3, seed: u32) -> f32 {
    let pf = p.floor();
    let (ix, iy, iz) = (pf.x as i32, pf.y as i32, pf.z as i32);
    let f = p - pf;
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let g = |dx: i32, dy: i32, dz: i32| grad3(hash3(ix + dx, iy + dy, iz + dz, seed), f.x - dx as f32, f.y - dy as f32, f.z - dz as f32);
    let x00 = lerp(g(0, 0, 0), g(1, 0, 0), u);
    let x10 = lerp(g(0, 1, 0), g(1, 1, 0), u);
    let x01 = lerp(g(0, 0, 1), g(1, 0, 1), u);
    let x11 = lerp(g(0, 1, 1), g(1, 1, 1), u);
    lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
}

/// 2D gradient noise in roughly [-1, 1].
pub fn perlin2(p: Vec2, seed: u32) -> f32 {
    let pf = p.floor();
    let (ix, iy) = (pf.x as i32, pf.y as i32);
    let f = p - pf;
    let (u, v) = (fade(f.x), fade(f.y));
    let g = |dx: i32, dy: i32| grad2(hash3(ix + dx, iy + dy, 0, seed), f.x - dx as f32, f.y - dy as f32);
    0.5 * lerp(lerp(g(0, 0), g(1, 0), u), lerp(g(0, 1), g(1, 1), u), v)
}

/// Offset applied to octave `o` so that octaves do not share a lattice origin.
fn octave_offset(o: u32) -> Vec3 {
    o as f32 * Vec3::new(17.13, 31.71, 5.37)
}

/// Fractal sum of `octaves` layers of 3D noise.
pub fn fbm3(p: Vec3, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut freq) = (0.0, 1.0, 1.0);
    for o in 0..octaves {
        sum += amp * perlin3(p * freq + octave_offset(o), seed.wrapping_add(o));
        freq *= lacunarity;
        amp *= gain;
    }
    sum
}

/// Fractal sum of `octaves` layers of 2D noise.
pub fn fbm2(p: Vec2, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut freq) = (0.0, 1.0, 1.0);
    for o in 0..octaves {
        sum += amp * perlin2(p * freq + octave_offset(o).truncate(), seed.wrapping_add(o));
        freq *= lacunarity;
        amp *= gain;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_zero_on_the_lattice_and_bounded_between() {
        assert_eq!(perlin3(Vec3::new(3.0, -7.0, 11.0), 1), 0.0);
        let mut max = 0.0f32;
        for i in 0..5000 {
            let p = Vec3::new(i as f32 * 0.173, i as f32 * 0.057, i as f32 * -0.311);
            max = max.max(perlin3(p, 9).abs()).max(perlin2(p.truncate(), 9).abs());
        }
        assert!(max > 0.3 && max <= 1.5, "noise amplitude {max}");
    }

    #[test]
    fn seeds_give_different_fields() {
        let p = Vec3::new(0.4, 1.7, -2.2);
        assert_ne!(perlin3(p, 1), perlin3(p, 2));
        assert_eq!(perlin3(p, 5), perlin3(p, 5));
    }
}
