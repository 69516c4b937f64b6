// Gradient noise: the GPU twin of core/src/density/noise.rs. Same hash, gradients, fade and operation
// order, so the CPU reference agrees to rounding.

fn hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    var h = (bitcast<u32>(x) * 0x8da6b343u) ^ (bitcast<u32>(y) * 0xd8163841u)
        ^ (bitcast<u32>(z) * 0xcb1ab31fu) ^ (seed * 0x9e3779b9u);
    h ^= h >> 16u;
    h *= 0x85ebca6bu;
    h ^= h >> 13u;
    h *= 0xc2b2ae35u;
    h ^= h >> 16u;
    return h;
}

fn fade(t: f32) -> f32 {
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    return a + t * (b - a);
}

fn grad3(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let hh = h & 15u;
    let u = select(y, x, hh < 8u);
    let v = select(select(z, x, hh == 12u || hh == 14u), y, hh < 4u);
    return select(-u, u, (hh & 1u) == 0u) + select(-v, v, (hh & 2u) == 0u);
}

fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let hh = h & 7u;
    let u = select(y, x, hh < 4u);
    let v = select(x, y, hh < 4u);
    return select(-u, u, (hh & 1u) == 0u) + select(-2.0 * v, 2.0 * v, (hh & 2u) == 0u);
}

// A noise input kept as its lattice cell and the position within it (see Lattice in noise.rs):
// exact however far from the origin.
struct Lattice2 {
    cell: vec2<i32>,
    frac: vec2<f32>,
}

struct Scaled {
    cell: i32,
    frac: f32,
}

// An anchor, a multiple of 2^ANCHOR_BITS, and its product with f as a cell and a fraction.
struct Anchored {
    anchor: i32,
    cell: i32,
    frac: f32,
}

// The anchor nearest x.
fn anchor_of(x: i32) -> i32 {
    return (x + (1i << (ANCHOR_BITS - 1u))) & ~((1i << ANCHOR_BITS) - 1i);
}

// x's anchor times f, summed from three exact f32 products (f · 1024 cut into 8-bit pieces):
// the twin of Anchored::of in noise.rs, operation for operation.
fn anchored(x: i32, f: f32) -> Anchored {
    let anchor = anchor_of(x);
    let n = f32(anchor >> ANCHOR_BITS);
    let g = f * f32(1u << ANCHOR_BITS);
    let g1 = bitcast<f32>(bitcast<u32>(g) & 0xffff0000u);
    let rest = g - g1;
    let g2 = bitcast<f32>(bitcast<u32>(rest) & 0xffff0000u);
    let g3 = rest - g2;
    let terms = array<f32, 3>(n * g1, n * g2, n * g3);
    var cell = 0i;
    var frac = 0.0;
    for (var k = 0u; k < 3u; k++) {
        let c = floor(terms[k]);
        cell += i32(c);
        frac += terms[k] - c;
    }
    return Anchored(anchor, cell, frac);
}

// x · f as a cell and a fraction, for an x whose anchor is a's: a's product plus (x - anchor) · f,
// as exact as at the origin. The twin of Anchored::scaled in noise.rs.
fn scaled_from(a: Anchored, x: i32, f: f32) -> Scaled {
    let t = f32(x - a.anchor) * f;
    let c = floor(t);
    let frac = a.frac + (t - c);
    let carry = floor(frac);
    return Scaled(a.cell + i32(c) + i32(carry), frac - carry);
}

// x · f as a cell and a fraction, exact however far x is from the origin (scaled_int in noise.rs).
fn scaled(x: i32, f: f32) -> Scaled {
    return scaled_from(anchored(x, f), x, f);
}

// x · f moved by offset (small), the fraction kept in [0, 1): one axis of a noise input.
fn shifted(x: Scaled, offset: f32) -> Scaled {
    let s = x.frac + offset;
    let c = floor(s);
    return Scaled(x.cell + i32(c), s - c);
}

fn lattice2(p: vec2<i32>, f: f32, offset: vec2<f32>) -> Lattice2 {
    let x = shifted(scaled(p.x, f), offset.x);
    let y = shifted(scaled(p.y, f), offset.y);
    return Lattice2(vec2<i32>(x.cell, y.cell), vec2<f32>(x.frac, y.frac));
}

// 3D gradient noise along the vertical line at one x and z (NoiseColumn in noise.rs, operation
// for operation): its value at a height is the blend of the two lattice layers around it, and
// samples above each other share layers.
struct NoiseColumn {
    cell: vec2<i32>,
    frac: vec2<f32>,
    fade: vec2<f32>,
    seed: u32,
}

// The noise input's x and z (times f, moved by offset): the line of a column of samples.
fn noise_column(x: i32, z: i32, f: f32, offset: vec2<f32>, seed: u32) -> NoiseColumn {
    let sx = shifted(scaled(x, f), offset.x);
    let sz = shifted(scaled(z, f), offset.y);
    let frac = vec2<f32>(sx.frac, sz.frac);
    return NoiseColumn(vec2<i32>(sx.cell, sz.cell), frac, vec2<f32>(fade(frac.x), fade(frac.y)), seed);
}

// The layer at lattice height y as (a, b): its part of the noise r above it is a + b · r. grad3
// is linear in its offset, so a corner's term splits into its x and z part and its y gradient.
fn column_layer(c: NoiseColumn, y: i32) -> vec2<f32> {
    let h00 = hash3(c.cell.x, y, c.cell.y, c.seed);
    let h10 = hash3(c.cell.x + 1, y, c.cell.y, c.seed);
    let h01 = hash3(c.cell.x, y, c.cell.y + 1, c.seed);
    let h11 = hash3(c.cell.x + 1, y, c.cell.y + 1, c.seed);
    let c00 = vec2<f32>(grad3(h00, c.frac.x, 0.0, c.frac.y), grad3(h00, 0.0, 1.0, 0.0));
    let c10 = vec2<f32>(grad3(h10, c.frac.x - 1.0, 0.0, c.frac.y), grad3(h10, 0.0, 1.0, 0.0));
    let c01 = vec2<f32>(grad3(h01, c.frac.x, 0.0, c.frac.y - 1.0), grad3(h01, 0.0, 1.0, 0.0));
    let c11 = vec2<f32>(grad3(h11, c.frac.x - 1.0, 0.0, c.frac.y - 1.0), grad3(h11, 0.0, 1.0, 0.0));
    let u = c.fade.x;
    let w = c.fade.y;
    return vec2<f32>(lerp(lerp(c00.x, c10.x, u), lerp(c01.x, c11.x, u), w),
        lerp(lerp(c00.y, c10.y, u), lerp(c01.y, c11.y, u), w));
}

// The noise at fy (in [0, 1)) between the layer lo and the one above it, hi.
fn column_between(lo: vec2<f32>, hi: vec2<f32>, fy: f32) -> f32 {
    return lerp(lo.x + lo.y * fy, hi.x + hi.y * (fy - 1.0), fade(fy));
}

fn perlin2(q: Lattice2, seed: u32) -> f32 {
    let i = q.cell;
    let f = q.frac;
    let u = fade(f.x);
    let v = fade(f.y);
    let g00 = grad2(hash3(i.x, i.y, 0, seed), f.x, f.y);
    let g10 = grad2(hash3(i.x + 1, i.y, 0, seed), f.x - 1.0, f.y);
    let g01 = grad2(hash3(i.x, i.y + 1, 0, seed), f.x, f.y - 1.0);
    let g11 = grad2(hash3(i.x + 1, i.y + 1, 0, seed), f.x - 1.0, f.y - 1.0);
    return 0.5 * lerp(lerp(g00, g10, u), lerp(g01, g11, u), v);
}

fn octave_offset(o: u32) -> vec3<f32> {
    return f32(o) * vec3<f32>(17.13, 31.71, 5.37);
}

// The fractal sum of 2D noise at the integer position p · frequency, each octave's input split
// exactly. (The 3D sums are taken a column at a time, in density.wgsl.)
fn fbm2(p: vec2<i32>, frequency: f32, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    var sum = 0.0;
    var amp = 1.0;
    var freq = 1.0;
    for (var o = 0u; o < octaves; o++) {
        sum += amp * perlin2(lattice2(p, frequency * freq, octave_offset(o).xy), seed + o);
        freq *= lacunarity;
        amp *= gain;
    }
    return sum;
}
