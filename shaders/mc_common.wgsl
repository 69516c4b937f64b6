// Marching Cubes helpers shared by mc_count and mc_emit: the case table, sample access, and the
// per-point edge mask / per-cell case that both passes must compute identically.

struct CaseTable {
    // Two cases per vec4: per case two words of nibbles, edges 0..15 and the triangle count last.
    cases: array<vec4<u32>, 128>,
}

@group(0) @binding(0) var<uniform> table: CaseTable;
@group(0) @binding(1) var<storage, read> density: array<f32>;

// Density at local grid point p of a chunk; the apron makes -1..=CHUNK_POINTS valid.
fn sample_at(chunk: u32, p: vec3<i32>) -> f32 {
    let s = vec3<u32>(p + vec3<i32>(1));
    return density[chunk * SAMPLES_PER_CHUNK + s.x + CHUNK_SAMPLES * (s.y + CHUNK_SAMPLES * s.z)];
}

fn is_solid(d: f32) -> bool {
    return d > 0.0;
}

fn point_of(i: u32) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(i % CHUNK_POINTS, (i / CHUNK_POINTS) % CHUNK_POINTS,
        i / (CHUNK_POINTS * CHUNK_POINTS)));
}

fn point_index(p: vec3<i32>) -> u32 {
    let q = vec3<u32>(p);
    return q.x + CHUNK_POINTS * (q.y + CHUNK_POINTS * q.z);
}

fn axis_unit(axis: u32) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(axis) == vec3<u32>(0u, 1u, 2u));
}

// Bits 0..3: which of the point's +x, +y, +z edges cross the surface.
fn edge_mask(chunk: u32, p: vec3<i32>) -> u32 {
    let inside = is_solid(sample_at(chunk, p));
    var mask = 0u;
    for (var axis = 0u; axis < 3u; axis++) {
        if p[axis] < i32(CHUNK_CELLS) && is_solid(sample_at(chunk, p + axis_unit(axis))) != inside {
            mask |= 1u << axis;
        }
    }
    return mask;
}

fn cell_case(chunk: u32, p: vec3<i32>) -> u32 {
    if any(p >= vec3<i32>(i32(CHUNK_CELLS))) {
        return 0u;
    }
    var case_index = 0u;
    for (var c = 0u; c < 8u; c++) {
        let corner = vec3<i32>(vec3<u32>(c & 1u, (c >> 1u) & 1u, (c >> 2u) & 1u));
        if is_solid(sample_at(chunk, p + corner)) {
            case_index |= 1u << c;
        }
    }
    return case_index;
}

fn case_word(case_index: u32, half: u32) -> u32 {
    let v = table.cases[case_index / 2u];
    return v[(case_index % 2u) * 2u + half];
}

fn case_triangles(case_index: u32) -> u32 {
    return case_word(case_index, 1u) >> 28u;
}

fn case_edge(case_index: u32, k: u32) -> u32 {
    return (case_word(case_index, k / 8u) >> ((k % 8u) * 4u)) & 15u;
}

// Start offset (xyz) and axis (w) of cube edge e: the grid point that owns its vertex.
fn edge_start(e: u32) -> vec4<i32> {
    let axis = e >> 2u;
    let b0 = i32(e & 1u);
    let b1 = i32((e >> 1u) & 1u);
    switch axis {
        case 0u: { return vec4<i32>(0, b0, b1, 0); }
        case 1u: { return vec4<i32>(b0, 0, b1, 1); }
        default: { return vec4<i32>(b0, b1, 0, 2); }
    }
}
