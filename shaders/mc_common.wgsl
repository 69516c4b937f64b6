// Marching Cubes helpers shared by mc_count and mc_emit: case lookups (CASE_TABLE, each pass's
// uniform, filled from core/src/mesh/tables.rs by src/mesh/gpu.rs), sample access, and the
// column masks both passes read.
//
// The passes work on columns: the CHUNK_POINTS grid points (x, 0..=CHUNK_CELLS, z) of a chunk,
// column x + CHUNK_POINTS * z. A column's per-point facts are bit masks over y, 33 bits as a
// vec2<u32> (y 0..31 in x, y = 32 in bit 0 of y), so classifying a column is a few bit
// operations on its own mask and its +x, +z and +xz neighbours' masks.

@group(0) @binding(0) var<storage, read> density: array<f32>;

// The chunk's faces whose neighbour is one level coarser (a seam mask, set by each pass from its
// job). On such a face the points off the coarser lattice fold onto it (seam_point): the face's
// surface is then exactly the coarser chunk's, vertex for vertex, and the deformed last layer of
// cells stays closed, since Marching Cubes' result depends only on the samples and the cell
// topology.
var<private> seams: u32;

// What mc_count finds out about a column (COLUMN_BYTES in src/mesh/gpu.rs sizes it): which of its
// points are solid, which of their +x, +y, +z edges cross the surface, which of its cells
// (x, 0..CHUNK_CELLS, z) have triangles, how many vertices (bits 0..16) and indices (bits 16..32)
// it has, and where they start in the chunk's mesh. Vertices are in column order, then y, then
// axis; indices in the same order.
struct Column {
    solid: vec2<u32>,
    x_edges: vec2<u32>,
    y_edges: vec2<u32>,
    z_edges: vec2<u32>,
    cells: u32,
    first_vertex: u32,
    first_index: u32,
    counts: u32,
}

// Density at local grid point p of a chunk; the apron makes -1..=CHUNK_POINTS valid. Folded
// on seam faces; without seams seam_point is p itself, and cheaper than a branch to skip it.
fn sample_at(chunk: u32, p: vec3<i32>) -> f32 {
    let s = vec3<u32>(seam_point(seams, p) + vec3<i32>(1));
    return density[chunk * SAMPLES_PER_CHUNK + s.x + CHUNK_SAMPLES * (s.y + CHUNK_SAMPLES * s.z)];
}

fn is_solid(d: f32) -> bool {
    return d > 0.0;
}

// The (x, z) of column c.
fn column_xz(c: u32) -> vec2<i32> {
    return vec2<i32>(vec2<u32>(c % CHUNK_POINTS, c / CHUNK_POINTS));
}

// Bit y (0..=32) of a column mask.
fn bit_at(m: vec2<u32>, y: u32) -> u32 {
    return select((m.x >> y) & 1u, m.y & 1u, y == 32u);
}

// The mask of y + 1: bit y of the result is bit y + 1 of m.
fn next_y(m: vec2<u32>) -> vec2<u32> {
    return vec2<u32>((m.x >> 1u) | (m.y << 31u), m.y >> 1u);
}

fn ones(m: vec2<u32>) -> u32 {
    return countOneBits(m.x) + countOneBits(m.y);
}

// The bits of m below y (0..=32).
fn below(m: vec2<u32>, y: u32) -> vec2<u32> {
    return select(vec2<u32>(m.x & ((1u << y) - 1u), 0u), vec2<u32>(m.x, 0u), y == 32u);
}

// The Marching Cubes case of cell y of the column whose corner columns are a (x, z), b (x+1, z),
// c (x, z+1) and d (x+1, z+1): bit k is corner (k & 1, k >> 1 & 1, k >> 2 & 1).
fn cell_case(a: vec2<u32>, b: vec2<u32>, c: vec2<u32>, d: vec2<u32>, y: u32) -> u32 {
    let up = y + 1u;
    return bit_at(a, y) | (bit_at(b, y) << 1u) | (bit_at(a, up) << 2u) | (bit_at(b, up) << 3u)
        | (bit_at(c, y) << 4u) | (bit_at(d, y) << 5u) | (bit_at(c, up) << 6u) | (bit_at(d, up) << 7u);
}

fn case_word(case_index: u32, half: u32) -> u32 {
    let word = case_index * 2u + half;
    return CASE_TABLE[word / 4u][word % 4u];
}

fn case_triangles(case_index: u32) -> u32 {
    return case_word(case_index, 1u) >> 28u;
}

fn case_edge(case_index: u32, k: u32) -> u32 {
    return (case_word(case_index, k / 8u) >> ((k % 8u) * 4u)) & 15u;
}

fn axis_unit(axis: u32) -> vec3<i32> {
    return vec3<i32>(vec3<u32>(axis) == vec3<u32>(0u, 1u, 2u));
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
