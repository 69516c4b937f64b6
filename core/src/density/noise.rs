//! Gradient noise, the CPU twin of `shaders/noise.wgsl`.
//!
//! Every operation here mirrors the WGSL line for line (same integer hash, same gradient
//! selection, same fade curve, same order of float operations) so that the CPU reference and the
//! GPU agree to rounding. Change one, change the other; `tests/terrain.rs` checks they agree.

use glam::{IVec2, IVec3, Vec2, Vec3};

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

/// `grad3(h, 0, 1, 0)` for each `h & 15`, the gradient's y (bit for bit: a test checks).
const GRAD3_Y: [f32; 16] = [1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 0.0, -0.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0];

/// The gradient [`grad3`] takes the dot product with, for hash `h`.
fn grad3_vector(h: u32) -> IVec3 {
    IVec3::new(grad3(h, 1.0, 0.0, 0.0) as i32, grad3(h, 0.0, 1.0, 0.0) as i32, grad3(h, 0.0, 0.0, 1.0) as i32)
}

/// Bounds on [`perlin3`] over the box of lattice coordinates `lo..=hi` (position × frequency,
/// continuous), by interval arithmetic through the same blend: per lattice cell the box meets,
/// each corner's linear gradient term takes its exact range there, and the fade weights theirs
/// (the fade rises on [0, 1]). A blend `a + t (b - a)` with t in [0, 1] rises with a and b, so
/// it is least at the ends' least values and one of t's two extremes. The smaller the box, the
/// tighter the bound.
pub fn perlin3_range(lo: glam::DVec3, hi: glam::DVec3, seed: u32) -> (f64, f64) {
    type Range = (f64, f64);
    let blend = |a: Range, b: Range, t: Range| -> Range {
        let at = |t: f64, a: f64, b: f64| a + t * (b - a);
        (at(t.0, a.0, b.0).min(at(t.1, a.0, b.0)), at(t.0, a.1, b.1).max(at(t.1, a.1, b.1)))
    };
    let fade = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (first, last) = (lo.floor().as_ivec3(), hi.floor().as_ivec3());
    let mut range = (f64::INFINITY, f64::NEG_INFINITY);
    for z in first.z..=last.z {
        for y in first.y..=last.y {
            for x in first.x..=last.x {
                let cell = IVec3::new(x, y, z);
                let base = cell.as_dvec3();
                let (a, b) = ((lo - base).max(glam::DVec3::ZERO), (hi - base).min(glam::DVec3::ONE));
                let term = |corner: i32| -> Range {
                    let o = IVec3::new(corner & 1, corner >> 1 & 1, corner >> 2 & 1);
                    let c = cell + o;
                    let g = grad3_vector(hash3(c.x, c.y, c.z, seed)).as_dvec3();
                    // g · (f - o) over f in [a, b]: each axis at whichever end its sign favours.
                    let (from, to) = (g * (a - o.as_dvec3()), g * (b - o.as_dvec3()));
                    (from.min(to).element_sum(), from.max(to).element_sum())
                };
                let (u, v, w) = ((fade(a.x), fade(b.x)), (fade(a.y), fade(b.y)), (fade(a.z), fade(b.z)));
                let face = |dz: i32| blend(blend(term(4 * dz), term(4 * dz + 1), u), blend(term(4 * dz + 2), term(4 * dz + 3), u), v);
                let cell_range = blend(face(0), face(1), w);
                range = (range.0.min(cell_range.0), range.1.max(cell_range.1));
            }
        }
    }
    range
}

/// Dot product with one of 8 gradients (classic 2D Perlin).
fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let hh = h & 7;
    let u = if hh < 4 { x } else { y };
    let v = if hh < 4 { y } else { x };
    (if hh & 1 == 0 { u } else { -u }) + (if hh & 2 == 0 { 2.0 * v } else { -2.0 * v })
}

/// A noise input: the lattice cell and the position within it. Kept apart so that the input
/// stays exact however far from the origin it is: an f32 product of position and frequency
/// would step by a quarter of a cell at x = 10⁷ on the finest octave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice<V, I> {
    pub cell: I,
    pub frac: V,
}

pub type Lattice3 = Lattice<Vec3, IVec3>;
pub type Lattice2 = Lattice<Vec2, IVec2>;

/// Positions are split at anchors, multiples of 2^ANCHOR_BITS, so anchor / 2^ANCHOR_BITS is
/// an exact integer.
pub const ANCHOR_BITS: u32 = 10;

/// An anchor, a multiple of 2^ANCHOR_BITS, and its product with a frequency as a lattice cell
/// and a fraction: the part of `x · f` that is far from the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchored {
    pub anchor: i32,
    cell: i32,
    frac: f32,
}

impl Anchored {
    /// The anchor nearest `x` (the twin of `anchor_of` in noise.wgsl).
    pub fn anchor_of(x: i32) -> i32 {
        (x + (1 << (ANCHOR_BITS - 1))) & !((1 << ANCHOR_BITS) - 1)
    }

    /// `x`'s anchor times `f`, summed from three products that are each exact in f32 (f · 1024
    /// cut into 8-bit pieces, times an integer of at most 15 bits).
    pub fn of(x: i32, f: f32) -> Self {
        let anchor = Self::anchor_of(x);
        if anchor == 0 {
            // The sum below, without its zero products (the GPU takes it anyway: no branch).
            return Self { anchor, cell: 0, frac: 0.0 };
        }
        let n = (anchor >> ANCHOR_BITS) as f32;
        let g = f * (1 << ANCHOR_BITS) as f32;
        let g1 = f32::from_bits(g.to_bits() & 0xffff_0000);
        let rest = g - g1;
        let g2 = f32::from_bits(rest.to_bits() & 0xffff_0000);
        let g3 = rest - g2;
        let (mut cell, mut frac) = (0i32, 0.0f32);
        for t in [n * g1, n * g2, n * g3] {
            let c = t.floor();
            cell = cell.wrapping_add(c as i32);
            frac += t - c;
        }
        Self { anchor, cell, frac }
    }

    /// `x · f` for an `x` with this anchor: its product plus `(x - anchor) · f`, as exact as at
    /// the origin. The cell wraps like the hash does.
    pub fn scaled(&self, x: i32, f: f32) -> (i32, f32) {
        let t = (x - self.anchor) as f32 * f;
        let c = t.floor();
        if self.anchor == 0 {
            // What the sum below gives with no anchor product, one floor sooner (floor is a
            // libm call on baseline x86-64; the GPU takes the sum: no branch).
            return (c as i32, t - c);
        }
        let frac = self.frac + (t - c);
        let carry = frac.floor();
        (self.cell.wrapping_add(c as i32).wrapping_add(carry as i32), frac - carry)
    }
}

/// `x · f` for an integer `x` as a lattice cell and a fraction in [0, 1), the twin of `scaled`
/// in noise.wgsl: x = anchor + l with the anchor the nearest multiple of 1024 (see
/// [`Anchored`]). Within 512 of the origin the anchor is 0 and its product too.
pub fn scaled_int(x: i32, f: f32) -> (i32, f32) {
    Anchored::of(x, f).scaled(x, f)
}

/// `x · f` split as [`scaled_int`] does, for any `x` (its fraction is added after: an integer
/// `x` gives exactly what the GPU computes).
pub fn scaled(x: f32, f: f32) -> (i32, f32) {
    let i = x.floor();
    let (cell, frac) = scaled_int(i as i32, f);
    let frac = frac + (x - i) * f;
    let c = frac.floor();
    (cell.wrapping_add(c as i32), frac - c)
}

impl Lattice3 {
    /// The noise input `p · f`.
    pub fn of(p: Vec3, f: f32) -> Self {
        let [(x, fx), (y, fy), (z, fz)] = [scaled(p.x, f), scaled(p.y, f), scaled(p.z, f)];
        Self { cell: IVec3::new(x, y, z), frac: Vec3::new(fx, fy, fz) }
    }

    /// Moved by `offset` (small), the fraction kept in [0, 1).
    pub fn shifted(self, offset: Vec3) -> Self {
        let s = self.frac + offset;
        let c = s.floor();
        Self { cell: self.cell + IVec3::new(c.x as i32, c.y as i32, c.z as i32), frac: s - c }
    }
}

impl Lattice2 {
    pub fn of(p: Vec2, f: f32) -> Self {
        let [(x, fx), (y, fy)] = [scaled(p.x, f), scaled(p.y, f)];
        Self { cell: IVec2::new(x, y), frac: Vec2::new(fx, fy) }
    }

    pub fn shifted(self, offset: Vec2) -> Self {
        let s = self.frac + offset;
        let c = s.floor();
        Self { cell: self.cell + IVec2::new(c.x as i32, c.y as i32), frac: s - c }
    }
}

/// 3D gradient noise in roughly [-1, 1]: the trilinear blend of the cell's eight corner
/// gradients, taken as the blend of its two lattice layers (see [`NoiseColumn`]).
pub fn perlin3(q: Lattice3, seed: u32) -> f32 {
    let column = NoiseColumn::new(IVec2::new(q.cell.x, q.cell.z), Vec2::new(q.frac.x, q.frac.z), seed);
    column.between(column.layer(q.cell.y), column.layer(q.cell.y.wrapping_add(1)), q.frac.y)
}

/// One lattice layer of the noise along a vertical line: its four corners blended at the
/// line's x and z, so that the layer's part of the noise at height `r` above it (lattice units)
/// is `a + b · r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    pub a: f32,
    pub b: f32,
}

/// 3D gradient noise along the vertical line at one x and z: [`perlin3`] there is the blend of
/// the two [`Layer`]s around the height, and samples above each other share layers, so the
/// GPU's density pass hashes each layer once per column of samples (`NoiseColumn` in
/// noise.wgsl, operation for operation).
#[derive(Clone, Copy, Debug)]
pub struct NoiseColumn {
    cell: IVec2,
    frac: Vec2,
    fade: Vec2,
    seed: u32,
}

impl NoiseColumn {
    /// The line through the lattice cell column `cell` (x, z) at `frac` (x, z) within it.
    pub fn new(cell: IVec2, frac: Vec2, seed: u32) -> Self {
        Self { cell, frac, fade: Vec2::new(fade(frac.x), fade(frac.y)), seed }
    }

    /// The layer at lattice height `y`. grad3 is linear in its offset, so a corner's term
    /// splits into its x and z part and its y gradient.
    #[inline]
    pub fn layer(&self, y: i32) -> Layer {
        let corner = |dx: i32, dz: i32| {
            let h = hash3(self.cell.x.wrapping_add(dx), y, self.cell.y.wrapping_add(dz), self.seed);
            (grad3(h, self.frac.x - dx as f32, 0.0, self.frac.y - dz as f32), GRAD3_Y[(h & 15) as usize])
        };
        let (c00, c10, c01, c11) = (corner(0, 0), corner(1, 0), corner(0, 1), corner(1, 1));
        let (u, w) = (self.fade.x, self.fade.y);
        Layer { a: lerp(lerp(c00.0, c10.0, u), lerp(c01.0, c11.0, u), w), b: lerp(lerp(c00.1, c10.1, u), lerp(c01.1, c11.1, u), w) }
    }

    /// The noise at `fy` (in [0, 1)) between the layer `lo` and the one above it, `hi`.
    pub fn between(&self, lo: Layer, hi: Layer, fy: f32) -> f32 {
        lerp(lo.a + lo.b * fy, hi.a + hi.b * (fy - 1.0), fade(fy))
    }
}

/// 2D gradient noise in roughly [-1, 1].
pub fn perlin2(q: Lattice2, seed: u32) -> f32 {
    let (i, f) = (q.cell, q.frac);
    let (u, v) = (fade(f.x), fade(f.y));
    let g = |dx: i32, dy: i32| grad2(hash3(i.x.wrapping_add(dx), i.y.wrapping_add(dy), 0, seed), f.x - dx as f32, f.y - dy as f32);
    0.5 * lerp(lerp(g(0, 0), g(1, 0), u), lerp(g(0, 1), g(1, 1), u), v)
}

/// Offset applied to octave `o` so that octaves do not share a lattice origin.
fn octave_offset(o: u32) -> Vec3 {
    o as f32 * Vec3::new(17.13, 31.71, 5.37)
}

/// Fractal sum of `octaves` layers of 3D noise at `p · frequency`, each octave's input split
/// exactly (see [`Lattice`]).
pub fn fbm3(p: Vec3, frequency: f32, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut freq) = (0.0, 1.0, 1.0);
    for o in 0..octaves {
        sum += amp * perlin3(Lattice3::of(p, frequency * freq).shifted(octave_offset(o)), seed.wrapping_add(o));
        freq *= lacunarity;
        amp *= gain;
    }
    sum
}

/// Fractal sum of `octaves` layers of 2D noise at `p · frequency`.
pub fn fbm2(p: Vec2, frequency: f32, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut freq) = (0.0, 1.0, 1.0);
    for o in 0..octaves {
        sum += amp * perlin2(Lattice2::of(p, frequency * freq).shifted(octave_offset(o).truncate()), seed.wrapping_add(o));
        freq *= lacunarity;
        amp *= gain;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(p: Vec3) -> Lattice3 {
        Lattice3::of(p, 1.0)
    }

    #[test]
    fn the_noise_stays_within_its_range_over_a_box() {
        for h in 0..16 {
            let g = grad3_vector(h).as_vec3();
            assert_eq!(grad3(h, 0.3, -0.7, 0.11), g.dot(Vec3::new(0.3, -0.7, 0.11)), "gradient {h}");
        }
        let mut tight = 0;
        for i in 0..200 {
            let lo = glam::DVec3::new(f64::from(i) * 0.37 - 40.0, f64::from(i % 7) * 1.3 - 4.0, f64::from(i % 11) * -0.9);
            // Boxes across lattice cells and within one, up to about 2 cells wide.
            let hi = lo + glam::DVec3::new(0.05, 0.2, 1.3) * f64::from(i % 5 + 1) * 0.4;
            let (least, most) = perlin3_range(lo, hi, 99);
            tight += usize::from(least > 0.0 || most < 0.0);
            for k in 0..400 {
                let t = glam::DVec3::new(f64::from(k % 7) / 6.0, f64::from(k / 7 % 8) / 7.0, f64::from(k / 56) / 7.0);
                let p = (lo + (hi - lo) * t).as_vec3();
                let v = f64::from(perlin3(at(p), 99));
                assert!(v >= least - 1e-5 && v <= most + 1e-5, "{v} outside {least}..{most} at {p}");
            }
        }
        assert!(tight > 5, "some boxes keep one sign ({tight} of 200)");
        // Boxes 0.04 of a cell wide mostly keep one sign: the bound is tight when they are small.
        let small = (0..200)
            .filter(|&i| {
                let lo = glam::DVec3::new(f64::from(i) * 0.173, f64::from(i % 13) * 0.29, f64::from(i % 17) * -0.31);
                let (least, most) = perlin3_range(lo, lo + 0.04, 5);
                least > 0.0 || most < 0.0
            })
            .count();
        assert!(small > 120, "small boxes keep one sign ({small} of 200)");
    }

    #[test]
    fn the_gradient_table_holds_each_gradients_y() {
        for h in 0..16 {
            assert_eq!(GRAD3_Y[h as usize].to_bits(), grad3(h, 0.0, 1.0, 0.0).to_bits(), "gradient {h}");
        }
    }

    #[test]
    fn the_layered_noise_is_the_trilinear_blend_of_its_corner_gradients() {
        // The definition: the fade-weighted trilinear blend of the eight corners' gradient terms.
        let trilinear = |q: Lattice3, seed: u32| {
            let (i, f) = (q.cell, q.frac);
            let g = |d: IVec3| grad3(hash3(i.x + d.x, i.y + d.y, i.z + d.z, seed), f.x - d.x as f32, f.y - d.y as f32, f.z - d.z as f32);
            let edge = |y: i32, z: i32| lerp(g(IVec3::new(0, y, z)), g(IVec3::new(1, y, z)), fade(f.x));
            let face = |z: i32| lerp(edge(0, z), edge(1, z), fade(f.y));
            lerp(face(0), face(1), fade(f.z))
        };
        for k in 0..4000 {
            let p = Vec3::new(k as f32 * 0.173 - 300.0, (k % 97) as f32 * 0.61 - 20.0, k as f32 * -0.311 + 7e4);
            let q = Lattice3::of(p, 0.37);
            let (layered, direct) = (perlin3(q, 11), trilinear(q, 11));
            assert!((layered - direct).abs() <= 2e-6, "{p}: layered {layered} vs trilinear {direct}");
        }
        // One column's layers serve every height in it, as the GPU's density pass shares them.
        let q = Lattice3::of(Vec3::new(5.3, 0.0, -8.9), 1.0);
        let column = NoiseColumn::new(IVec2::new(q.cell.x, q.cell.z), Vec2::new(q.frac.x, q.frac.z), 3);
        let (lo, hi) = (column.layer(2), column.layer(3));
        for k in 0..10 {
            let fy = k as f32 / 10.0;
            let at = Lattice3 { cell: IVec3::new(q.cell.x, 2, q.cell.z), frac: Vec3::new(q.frac.x, fy, q.frac.z) };
            assert_eq!(column.between(lo, hi, fy), perlin3(at, 3), "height {fy}");
        }
    }

    #[test]
    fn noise_is_zero_on_the_lattice_and_bounded_between() {
        assert_eq!(perlin3(at(Vec3::new(3.0, -7.0, 11.0)), 1), 0.0);
        let mut max = 0.0f32;
        for i in 0..5000 {
            let p = Vec3::new(i as f32 * 0.173, i as f32 * 0.057, i as f32 * -0.311);
            max = max.max(perlin3(at(p), 9).abs()).max(perlin2(Lattice2::of(p.truncate(), 1.0), 9).abs());
        }
        assert!(max > 0.3 && max <= 1.5, "noise amplitude {max}");
    }

    #[test]
    fn seeds_give_different_fields() {
        let p = at(Vec3::new(0.4, 1.7, -2.2));
        assert_ne!(perlin3(p, 1), perlin3(p, 2));
        assert_eq!(perlin3(p, 5), perlin3(p, 5));
    }

    #[test]
    fn a_scaled_position_is_exact_however_far_it_is() {
        // Against f64, which holds x · f exactly enough at these sizes.
        for f in [0.0123f32, 0.05, 0.37, 1.6, 6.4] {
            for x in [0, 1, -1, 511, 512, -512, -513, 1023, 1024, -1025, 123_457, -999_999, 9_999_999, -10_000_000] {
                let (cell, frac) = scaled_int(x, f);
                let exact = f64::from(x) * f64::from(f);
                let error = (f64::from(cell) + f64::from(frac) - exact).abs();
                assert!((0.0..1.0).contains(&frac), "{x} · {f}: fraction {frac}");
                // Near the origin the error is l · f's rounding; far away it is no larger.
                assert!(error <= 512.0 * f64::from(f) * 1.2e-7 + 5e-7, "{x} · {f}: off by {error}");
            }
        }
    }

    #[test]
    fn a_fractional_position_splits_like_its_integer_part_plus_the_rest() {
        assert_eq!(scaled(-4096.0, 0.05), scaled_int(-4096, 0.05));
        let (cell, frac) = scaled(2.5, 0.5);
        assert_eq!((cell, frac), (1, 0.25));
    }
}
