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

fn perlin3(p: vec3<f32>, seed: u32) -> f32 {
    let pf = floor(p);
    let i = vec3<i32>(pf);
    let f = p - pf;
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

fn perlin2(p: vec2<f32>, seed: u32) -> f32 {
    let pf = floor(p);
    let i = vec2<i32>(pf);
    let f = p - pf;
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

fn fbm3(p: vec3<f32>, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    var sum = 0.0;
    var amp = 1.0;
    var freq = 1.0;
    for (var o = 0u; o < octaves; o++) {
        sum += amp * perlin3(p * freq + octave_offset(o), seed + o);
        freq *= lacunarity;
        amp *= gain;
    }
    return sum;
}

fn fbm2(p: vec2<f32>, octaves: u32, lacunarity: f32, gain: f32, seed: u32) -> f32 {
    var sum = 0.0;
    var amp = 1.0;
    var freq = 1.0;
    for (var o = 0u; o < octaves; o++) {
        sum += amp * perlin2(p * freq + octave_offset(o).xy, seed + o);
        freq *= lacunarity;
        amp *= gain;
    }
    return sum;
}
