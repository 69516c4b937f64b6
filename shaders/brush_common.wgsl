// Shared by the brush passes: the dab, and where a world sample lives in the density cache.
// Mirrors DabUniform in core/src/edit/brush.rs.

struct Dab {
    box_lo: vec4<i32>,
    box_size: vec4<u32>,
    table_lo: vec4<i32>,
    table_size: vec4<u32>,
    // Relative to box_lo; w: the radius.
    centre: vec4<f32>,
    // Flatten's plane normal; w: its offset from box_lo along the normal.
    plane: vec4<f32>,
    mode: u32,
    shape: u32,
    amount: f32,
    limit: f32,
    // What paint lays down.
    material: u32,
    // The outer share of the radius over which the brush fades.
    falloff: f32,
}

@group(0) @binding(0) var<uniform> dab: Dab;
// The cache slot of each chunk of the dab's chunk box, x fastest.
@group(0) @binding(1) var<storage, read> table: array<u32>;

fn floor_div(a: vec3<i32>, b: i32) -> vec3<i32> {
    let q = a / b;
    return select(q, q - vec3<i32>(1), (q * b != a) & (a < vec3<i32>(0)));
}

// The box sample with flat index i, relative to box_lo.
fn box_local(i: u32) -> vec3<u32> {
    let s = dab.box_size;
    return vec3<u32>(i % s.x, (i / s.x) % s.y, i / (s.x * s.y));
}

// Where sample p (world) sits in chunk c's samples (one-sample apron), as a cache index.
fn cache_index(c: vec3<i32>, p: vec3<i32>) -> u32 {
    let t = vec3<u32>(c - dab.table_lo.xyz);
    let slot = table[t.x + dab.table_size.x * (t.y + dab.table_size.y * t.z)];
    let l = vec3<u32>(p - c * i32(CHUNK_CELLS) + vec3<i32>(1));
    return slot * SAMPLES_PER_CHUNK + l.x + CHUNK_SAMPLES * (l.y + CHUNK_SAMPLES * l.z);
}
