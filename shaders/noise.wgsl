// Gradient noise: the GPU twin of src/density/noise.rs. Same hash, gradients, fade and operation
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
struct Lattice3 {
    cell: vec3<i32>,
    frac: vec3<f32>,
}

struct Lattice2 {
    cell: vec2<i32>,
    frac: vec2<f32>,
}

struct Scaled {
    cell: i32,
    frac: f32,
}

// x · f as a cell and a fraction: x = anchor + l, the anchor the nearest multiple of 1024, whose
// product with f is summed from three exact f32 products (f · 1024 cut into 8-bit pieces), and
// l · f as at the origin. Within 512 of the origin the anchor is 0 and only l · f is left: the
// same numbers, sooner. The twin of scaled_int in noise.rs, operation for operation.
fn scaled(x: i32, f: f32) -> Scaled {
    let half = 1i << (ANCHOR_BITS - 1u);
    let anchor = (x + half) & ~((1i << ANCHOR_BITS) - 1i);
    let l = f32(x - anchor);
    if anchor == 0 {
        let t = l * f;
        let c = floor(t);
        return Scaled(i32(c), t - c);
    }
    let n = f32(anchor >> ANCHOR_BITS);
    let g = f * f32(1u << ANCHOR_BITS);
    let g1 = bitcast<f32>(bitcast<u32>(g) & 0xffff0000u);
    let rest = g - g1;
    let g2 = bitcast<f32>(bitcast<u32>(rest) & 0xffff0000u);
    let g3 = rest - g2;
    let terms = array<f32, 4>(n * g1, n * g2, n * g3, l * f);
    var cell = 0i;
    var frac = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let c = floor(terms[k]);
        cell += i32(c);
        frac += terms[k] - c;
    }
    let c = floor(frac);
    return Scaled(cell + i32(c), frac - c);
}

fn lattice3(x: Scaled, y: Scaled, z: Scaled, offset: vec3<f32>) -> Lattice3 {
    let s = vec3<f32>(x.frac, y.frac, z.frac) + offset;
    let c = floor(s);
    return Lattice3(vec3<i32>(x.cell, y.cell, z.cell) + vec3<i32>(c), s - c);
}

fn lattice2(p: vec2<i32>, f: f32, offset: vec2<f32>) -> Lattice2 {
    let x = scaled(p.x, f);
    let y = scaled(p.y, f);
    let s = vec2<f32>(x.frac, y.frac) + offset;
    let c = floor(s);
    return Lattice2(vec2<i32>(x.cell, y.cell) + vec2<i32>(c), s - c);
}

fn perlin3(q: Lattice3, seed: u32) -> f32 {
    let i = q.cell;
    let f = q.frac;
    let u = fade(f.x);
    let v = fade(f.y);
    let w = fade(f.z);
    let g000 = grad3(hash3(i.x, i.y, i.z, seed), f.x, f.y, f.z);
    let g100 = grad3(hash3(i.x + 1, i.y, i.z, seed), f.x - 1.0, f.y, f.z);
    let g010 = grad3(hash3(i.x, i.y + 1, i.z, seed), f.x, f.y - 1.0, f.z);
    let g110 = grad3(hash3(i.x + 1, i.y + 1, i.z, seed), f.x - 1.0, f.y - 1.0, f.z);
    let g001 = grad3(hash3(i.x, i.y, i.z + 1, seed), f.x, f.y, f.z - 1.0);
    let g101 = grad3(hash3(i.x + 1, i.y, i.z + 1, seed), f.x - 1.0, f.y, f.z - 1.0);
    let g011 = grad3(hash3(i.x, i.y + 1, i.z + 1, seed), f.x, f.y - 1.0, f.z - 1.0);
    let g111 = grad3(hash3(i.x + 1, i.y + 1, i.z + 1, seed), f.x - 1.0, f.y - 1.0, f.z - 1.0);
    let x00 = lerp(g000, g100, u);
    let x10 = lerp(g010, g110, u);
    let x01 = lerp(g001, g101, u);
    let x11 = lerp(g011, g111, u);
    return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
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

// Fractal sums at the integer position p · frequency, each octave's input split exactly.
fn fbm3(p: vec3<i32>, frequency: f32, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    var sum = 0.0;
    var amp = 1.0;
    var freq = 1.0;
    // Tested after each octave (there is at least one, DensityParams::check): a test before it
    // would cost a software GPU, which runs masked lanes through the body, one octave more.
    var o = 0u;
    loop {
        let f = frequency * freq;
        sum += amp * perlin3(lattice3(scaled(p.x, f), scaled(p.y, f), scaled(p.z, f), octave_offset(o)), seed + o);
        freq *= lacunarity;
        amp *= gain;
        continuing {
            o++;
            break if o >= octaves;
        }
    }
    return sum;
}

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
