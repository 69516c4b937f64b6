// Density pass: one invocation per column of samples of every chunk in the run (apron
// included), so the 2D heightmap is evaluated once per column; chunk i writes the density slot
// its job names (coord.w): a batch's own buffer, or the editor's density cache. The GPU twin of
// DensityParams::fill_chunk in core/src/density/params.rs, at the job's level. Positive is solid.

struct DensityParams {
    kind: u32,
    seed: u32,
    octaves: u32,
    height_octaves: u32,
    frequency: f32,
    lacunarity: f32,
    gain: f32,
    detail_amplitude: f32,
    surface_level: f32,
    height_amplitude: f32,
    height_frequency: f32,
    mountains: f32,
    cave_amount: f32,
    cave_frequency: f32,
    shape: vec2<f32>,
    center: vec3<f32>,
    detail_reach: f32,
    // By level, four a vector: how many of the detail's octaves it sums (detail_octaves).
    detail_octaves: array<vec4<u32>, 4>,
}

@group(0) @binding(0) var<uniform> params: DensityParams;
@group(0) @binding(1) var<storage, read> jobs: array<ChunkJob>;
@group(0) @binding(2) var<storage, read_write> density: array<f32>;

const TAU: f32 = 6.283185307179586;

fn column_height(xz: vec2<i32>) -> f32 {
    let h = fbm2(xz, params.height_frequency, params.height_octaves, params.lacunarity, params.gain,
        params.seed ^ HEIGHT_SEED);
    let lift = max(h, 0.0);
    return params.surface_level + params.height_amplitude * (h + params.mountains * lift * lift);
}

// The 3D noises of one column of samples, filled by add_noise_pair before the samples are put
// together: each sample's detail sum, the sum of its two cave noises' squares, and in a chunk
// with seams, the detail sum as its coarser neighbour takes it (fewer octaves, or as many).
const DETAIL_NOISE: u32 = 0u;
const CAVE_NOISE: u32 = CHUNK_SAMPLES;
const COARSER_DETAIL: u32 = 2 * CHUNK_SAMPLES;
var<private> sampled_noise: array<f32, 3 * CHUNK_SAMPLES>;

// How many of the detail's octaves a level sums (DensityParams::detail_octaves in params.rs).
fn detail_octaves(level: u32) -> u32 {
    return params.detail_octaves[level / 4u][level % 4u];
}

// One 3D noise as a column takes it: frequency, offset, seed, and the weight of its value in the
// sum it adds to.
struct Noise {
    f: f32,
    offset: vec3<f32>,
    seed: u32,
    weight: f32,
}

// Of two noise lines, a if `first`, else b.
fn pick_line(first: bool, a: NoiseColumn, b: NoiseColumn) -> NoiseColumn {
    return NoiseColumn(select(b.cell, a.cell, first), select(b.frac, a.frac, first), select(b.fade, a.fade, first),
        select(b.seed, a.seed, first));
}

// Adds two noises at every sample of the column from base (y spacing apart) to sampled_noise
// from `first`: (sum + weight_a · a) + weight_b · b, or with `squares` (0 + a · a) + b · b, as
// the CPU's sums go; the new sums also go to sampled_noise from `also` (which may be `first`).
// Samples run up in groups that share both noises' lattice cells and the anchor of y · f; each
// noise holds the two layers around its cell, and where a group starts, the held layers catch up
// one layer a step: mostly one step, the noise whose cell moved up by one keeping its upper
// layer as its lower. The same numbers as perlin3 in noise.rs at each sample, for a fraction of
// the hashes; two noises a pass halve the sums' trips through memory.
// A group, and each step, ends alike in every column of a chunk, so a software GPU's lanes
// leave the loops together.
fn add_noise_pair(first: u32, also: u32, base: vec3<i32>, spacing: i32, a: Noise, b: Noise, squares: bool) {
    let line_a = noise_column(base.x, base.z, a.f, a.offset.xz, a.seed);
    let line_b = noise_column(base.x, base.z, b.f, b.offset.xz, b.seed);
    // The cells whose layers (lo, hi) each noise holds: none yet, so far below any cell that
    // the first catch-up takes two steps.
    var held = vec2<i32>(-0x7fffffff);
    var lo_a = vec2<f32>(0.0);
    var hi_a = vec2<f32>(0.0);
    var lo_b = vec2<f32>(0.0);
    var hi_b = vec2<f32>(0.0);
    var y = 0u;
    var height = base.y;
    loop {
        let anchor_a = anchored(height, a.f);
        let anchor_b = anchored(height, b.f);
        var at_a = shifted(scaled_from(anchor_a, height, a.f), a.offset.y);
        var at_b = shifted(scaled_from(anchor_b, height, b.f), b.offset.y);
        let cells = vec2<i32>(at_a.cell, at_b.cell);
        // A step moves a's held cell towards its own if it is behind, else b's: to the cell
        // just below if it is further than that (its upper layer is then the new lower), else
        // onto it. (A group that starts for a new anchor alone takes one step that moves none.)
        loop {
            let behind = held != cells;
            let take_a = behind.x;
            let take_b = behind.y && !behind.x;
            let now = select(held.y, held.x, take_a);
            let to = max(now + 1, select(cells.y, cells.x, take_a) - 1);
            let layer = column_layer(pick_line(take_a, line_a, line_b), to + 1);
            lo_a = select(lo_a, hi_a, take_a);
            hi_a = select(hi_a, layer, take_a);
            lo_b = select(lo_b, hi_b, take_b);
            hi_b = select(hi_b, layer, take_b);
            held = select(held, vec2<i32>(to, held.y), take_a);
            held = select(held, vec2<i32>(held.x, to), take_b);
            continuing {
                break if all(held == cells);
            }
        }
        loop {
            let va = column_between(lo_a, hi_a, at_a.frac);
            let vb = column_between(lo_b, hi_b, at_b.frac);
            let w = select(vec2<f32>(a.weight, b.weight), vec2<f32>(va, vb), squares);
            let sum = (sampled_noise[first + y] + w.x * va) + w.y * vb;
            sampled_noise[first + y] = sum;
            sampled_noise[also + y] = sum;
            y++;
            height = base.y + i32(y) * spacing;
            at_a = shifted(scaled_from(anchor_a, height, a.f), a.offset.y);
            at_b = shifted(scaled_from(anchor_b, height, b.f), b.offset.y);
            continuing {
                // Both anchors are the one nearest y: a change of one is a change of both.
                break if y >= CHUNK_SAMPLES || any(vec2<i32>(at_a.cell, at_b.cell) != cells)
                    || anchor_of(height) != anchor_a.anchor;
            }
        }
        continuing {
            break if y >= CHUNK_SAMPLES;
        }
    }
}

// Octave o of the detail (fbm3 in noise.rs), its frequency and weight as the CPU's sum reaches
// them.
fn octave(o: u32, freq: f32, amp: f32) -> Noise {
    return Noise(params.frequency * freq, octave_offset(o), params.seed + o, amp);
}

// Of two noises, a if `first`, else b.
fn pick_noise(first: bool, a: Noise, b: Noise) -> Noise {
    return Noise(select(b.f, a.f, first), select(b.offset, a.offset, first), select(b.seed, a.seed, first),
        select(b.weight, a.weight, first));
}

// Fills sampled_noise for the column from base: the detail's fractal sum of `octaves` (fbm3 in
// noise.rs) two octaves a pass, and in a chunk with seams, its first `coarser` octaves kept
// apart on the way (the sum is the same sequence of additions either way, as on the CPU); where
// caves are carved, then the two cave noises. One loop with one call of add_noise_pair: a
// software GPU inlines every call, and three calls made this pipeline's compile three times as
// long. The octaves pair up below `coarser` and from it on; a pair's second past the end of its
// run is the first again, weighing nothing. The counts are uniform over the chunk: a software
// GPU's lanes leave the loop together.
fn fill_column_noise(base: vec3<i32>, spacing: i32, carves: bool, octaves: u32, coarser: u32, seamed: bool) {
    let lower = (coarser + 1u) / 2u;
    let detail = lower + (max(octaves, coarser) - coarser + 1u) / 2u;
    let f = params.cave_frequency;
    let cave_a = Noise(f, vec3<f32>(0.0), params.seed ^ CAVE_SEED_A, 1.0);
    let cave_b = Noise(f, vec3<f32>(0.0), params.seed ^ CAVE_SEED_B, 1.0);
    // The frequency factor and weight the CPU's sum reaches the pair's first octave with.
    var freq = 1.0;
    var amp = 1.0;
    for (var pair = 0u; pair < detail + u32(carves); pair++) {
        let upper = pair >= lower;
        let o = select(2u * pair, coarser + 2u * (pair - lower), upper);
        let more = o + 1u < select(coarser, octaves, upper);
        let a = octave(o, freq, amp);
        freq *= params.lacunarity;
        amp *= params.gain;
        let b = pick_noise(more, octave(o + 1u, freq, amp), Noise(a.f, a.offset, a.seed, 0.0));
        freq = select(freq, freq * params.lacunarity, more);
        amp = select(amp, amp * params.gain, more);
        let caves = pair == detail;
        // The last pair below `coarser` also leaves the sum so far as the coarser level's.
        let kept = select(DETAIL_NOISE, COARSER_DETAIL, seamed && pair + 1u == lower);
        add_noise_pair(select(DETAIL_NOISE, CAVE_NOISE, caves), select(kept, CAVE_NOISE, caves), base, spacing,
            pick_noise(caves, cave_a, a), pick_noise(caves, cave_b, b), caves);
    }
}

// The terrain at ip, sample y of its column; caves: whether tunnels are carved here (only the
// levels below CAVE_LEVELS carve them); coarser: whether it takes the coarser level's detail.
fn terrain(ip: vec3<i32>, y: u32, height: f32, caves: bool, coarser: bool) -> f32 {
    let p = vec3<f32>(ip);
    var d = height - p.y;
    // Far above or below the surface the detail cannot change the sign: it is left out.
    if abs(d) <= params.detail_reach {
        d += params.detail_amplitude * sampled_noise[select(DETAIL_NOISE, COARSER_DETAIL, coarser) + y];
    }
    if caves && params.cave_amount > 0.0 {
        // Caves fade out towards the heightmap surface, so they only rarely break through.
        let roof = max(p.y - height + CAVE_ROOF, 0.0);
        let deepest = -0.07 * params.cave_amount / params.cave_frequency;
        // The tunnel term is never below `deepest`: where `d` is lower it cannot win the min.
        if d > deepest + roof {
            let tunnel = (sqrt(sampled_noise[CAVE_NOISE + y]) - 0.07 * params.cave_amount) / params.cave_frequency;
            d = min(d, tunnel + roof);
        }
    }
    return d;
}

// The preset shapes' density at ip.
fn shape_density(ip: vec3<i32>) -> f32 {
    let p = vec3<f32>(ip);
    let c = params.center;
    switch params.kind {
        case DENSITY_SPHERE: {
            return params.shape.x - length(p - c);
        }
        case DENSITY_TORUS: {
            let q = p - c;
            return params.shape.y - length(vec2<f32>(length(q.xz) - params.shape.x, q.y));
        }
        case DENSITY_GYROID: {
            let s = TAU / params.shape.x;
            let q = p * s;
            let g = sin(q.x) * cos(q.y) + sin(q.y) * cos(q.z) + sin(q.z) * cos(q.x);
            return (params.shape.y - abs(g)) / s;
        }
        case DENSITY_PLANE, default: {
            return params.shape.x - p.y;
        }
    }
}

// Writes sample y of the column from `first` and returns its bit in the column's solid mask
// (mc_common.wgsl): samples 1..=CHUNK_POINTS are the Marching Cubes points 0..=CHUNK_CELLS, bit
// 32 is bit 0 of the mask's y, and the apron's samples have no bit.
fn store_sample(first: u32, y: u32, d: f32) -> vec2<u32> {
    // Generated samples carry no painted material.
    let v = with_material(d, MATERIAL_AUTO);
    density[first + CHUNK_SAMPLES * y] = v;
    let point = y - 1u;
    return mask_bit(point, u32(v > 0.0 && point <= CHUNK_CELLS));
}

// Fills sample column `column` of batch chunk `chunk`; returns its solid mask.
fn generate(column: u32, chunk: u32) -> vec2<u32> {
    let x = column % CHUNK_SAMPLES;
    let z = column / CHUNK_SAMPLES;
    // Level L samples every 2^L voxels: the same density at the same points at every level.
    let level = job_level(jobs[chunk]);
    let seams = job_seams(jobs[chunk]);
    let spacing = 1 << level;
    let base = (jobs[chunk].coord.xyz * i32(CHUNK_CELLS) - vec3<i32>(1) + vec3<i32>(vec3<u32>(x, 0u, z))) * spacing;
    let first = u32(jobs[chunk].coord.w) * SAMPLES_PER_CHUNK + x + CHUNK_SAMPLES * CHUNK_SAMPLES * z;
    var solid = vec2<u32>(0u);
    // One loop per kind, not a choice per sample: a software GPU runs every side of a branch,
    // so a choice inside the loop would cost the terrain every preset's arithmetic too.
    if params.kind == DENSITY_TERRAIN {
        let height = column_height(base.xz);
        // Where no sample carves caves, their noise is not taken.
        let carves = level < CAVE_LEVELS && params.cave_amount > 0.0;
        let octaves = detail_octaves(level);
        let seamed = seams != 0u;
        fill_column_noise(base, spacing, carves, octaves, select(octaves, detail_octaves(level + 1u), seamed), seamed);
        for (var y = 0u; y < CHUNK_SAMPLES; y++) {
            let p = base + vec3<i32>(0, i32(y) * spacing, 0);
            // A sample the coarser neighbour shares takes that level's density.
            let coarser = on_seam_lattice(seams, vec3<i32>(vec3<u32>(x, y, z)) - vec3<i32>(1));
            let caves = level + u32(coarser) < CAVE_LEVELS;
            solid |= store_sample(first, y, terrain(p, y, height, caves, coarser));
        }
    } else {
        for (var y = 0u; y < CHUNK_SAMPLES; y++) {
            solid |= store_sample(first, y, shape_density(base + vec3<i32>(0, i32(y) * spacing, 0)));
        }
    }
    return solid;
}

@compute @workgroup_size(DENSITY_WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x < CHUNK_SAMPLES * CHUNK_SAMPLES {
        generate(gid.x, run_jobs[gid.y]);
    }
}

// The batch builder's entry point: also the solid mask of each Marching Cubes column, so that
// mc_count classifies generated chunks without reading their samples again.
@group(0) @binding(3) var<storage, read_write> solid_masks: array<vec2<u32>>;

@compute @workgroup_size(DENSITY_WORKGROUP)
fn main_with_masks(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x < CHUNK_SAMPLES * CHUNK_SAMPLES {
        let chunk = run_jobs[gid.y];
        let solid = generate(gid.x, chunk);
        // Sample column (x, z) is Marching Cubes column (x - 1, z - 1); the apron's have none.
        let point = vec2<u32>(gid.x % CHUNK_SAMPLES, gid.x / CHUNK_SAMPLES) - vec2<u32>(1u);
        if all(point <= vec2<u32>(CHUNK_CELLS)) {
            let slot = u32(jobs[chunk].coord.w);
            solid_masks[slot * COLUMNS_PER_CHUNK + point.x + CHUNK_POINTS * point.y] = solid;
        }
    }
}
