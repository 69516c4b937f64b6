// Marching Cubes helpers shared by mc_count and mc_emit: the case table, sample access, and the
// per-point edge mask / per-cell case that both passes must compute identically.

// Per case two words of nibbles: its triangles' edges, then the triangle count in the last nibble.
@group(0) @binding(0) var<storage, read> case_table: array<u32>;
@group(0) @binding(1) var<storage, read> density: array<f32>;

// The chunk's faces whose neighbour is one level coarser (a seam mask, set by each pass from its
// job). On such a face the points off the coarser lattice fold onto it (seam_point): the face's
// surface is then exactly the coarser chunk's, vertex for vertex, and the deformed last layer of
// cells stays closed, since Marching Cubes' result depends only on the samples and the cell
// topology.
var<private> seams: u32;

// Density at local grid point p of a chunk; the apron makes -1..=CHUNK_POINTS valid.
fn sample_at(chunk: u32, p: vec3<i32>) -> f32 {
    var s = vec3<u32>(p + vec3<i32>(1));
    if seams != 0u {
        s = vec3<u32>(seam_point(seams, p) + vec3<i32>(1));
    }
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

// The corner bits (bit c: corner c solid) of the cell at p that lie on its x = p.x + dx face.
// The apron makes this valid for every grid point, including those on the chunk's far faces,
// whose cells lie outside the chunk. The dx = 1 face of one cell, shifted right by one, is the
// dx = 0 face of the next cell in x.
fn face_bits(chunk: u32, p: vec3<i32>, dx: i32) -> u32 {
    var bits = 0u;
    for (var c = 0u; c < 4u; c++) {
        let corner = vec3<i32>(dx, i32(c & 1u), i32(c >> 1u));
        if is_solid(sample_at(chunk, p + corner)) {
            bits |= 1u << (u32(dx) | ((c & 1u) << 1u) | ((c >> 1u) << 2u));
        }
    }
    return bits;
}

// Bits 0..3: which of the point's +x, +y, +z edges (inside the chunk) cross the surface.
fn edge_mask(bits: u32, p: vec3<i32>) -> u32 {
    let inside = vec3<bool>(p < vec3<i32>(i32(CHUNK_CELLS)));
    let x = select(0u, (bits ^ (bits >> 1u)) & 1u, inside.x);
    let y = select(0u, (bits ^ (bits >> 2u)) & 1u, inside.y);
    let z = select(0u, (bits ^ (bits >> 4u)) & 1u, inside.z);
    return x | (y << 1u) | (z << 2u);
}

// The Marching Cubes case of the cell at p; 0 (no triangles) where the cell is outside the chunk.
fn cell_case(bits: u32, p: vec3<i32>) -> u32 {
    return select(0u, bits, all(p < vec3<i32>(i32(CHUNK_CELLS))));
}

// What mc_count stores per point, three words: the vertex offset within its scan block with the
// edge mask and cell case (offset bits 0..12, mask 12..15, case 16..24); the index offset within
// the block; and, in the block's k-th slot, the k-th point of the block that has work, so that
// mc_emit visits only those.
const OFFSET_BITS: u32 = 0xfffu;
const INFO_WORDS: u32 = 3u;

fn case_word(case_index: u32, half: u32) -> u32 {
    return case_table[case_index * 2u + half];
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
