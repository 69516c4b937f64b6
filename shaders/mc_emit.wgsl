// Marching Cubes pass 3: each grid point writes the vertices of its crossed edges and its cell's
// triangles at the offsets the scan gave it, inside the chunk's place in the pool; the first
// point writes the chunk's indirect draw arguments. Same order as src/mesh/cpu.rs.

struct MeshVertex {
    x: f32,
    y: f32,
    z: f32,
    normal: u32,
}

struct DrawArgs {
    index_count: u32,
    instance_count: u32,
    first_index: u32,
    base_vertex: i32,
    first_instance: u32,
}

@group(0) @binding(2) var<storage, read> point_info: array<u32>;
@group(0) @binding(3) var<storage, read> block_sums: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> jobs: array<ChunkJob>;
@group(0) @binding(5) var<storage, read_write> vertices: array<MeshVertex>;
@group(0) @binding(6) var<storage, read_write> indices: array<u32>;
@group(0) @binding(7) var<storage, read_write> draws: array<DrawArgs>;

// A chunk's scanned block sums: BLOCKS_PER_CHUNK block offsets, then the chunk's totals.
fn block_sum(chunk: u32, block: u32) -> vec4<u32> {
    return block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + block];
}

// The first vertex of point i within the chunk's mesh, given its packed info word.
fn first_vertex(chunk: u32, i: u32, packed: u32) -> u32 {
    return (packed & OFFSET_BITS) + block_sum(chunk, i / SCAN_BLOCK).x;
}

// The density's gradient (xyz) and Laplacian (w) at p, by central differences (as
// derivatives in src/mesh/cpu.rs).
fn derivatives(chunk: u32, p: vec3<i32>) -> vec4<f32> {
    let dx = vec3<i32>(1, 0, 0);
    let dy = vec3<i32>(0, 1, 0);
    let dz = vec3<i32>(0, 0, 1);
    let x0 = sample_at(chunk, p - dx);
    let x1 = sample_at(chunk, p + dx);
    let y0 = sample_at(chunk, p - dy);
    let y1 = sample_at(chunk, p + dy);
    let z0 = sample_at(chunk, p - dz);
    let z1 = sample_at(chunk, p + dz);
    let sum = (x0 + x1) + (y0 + y1) + (z0 + z1);
    return vec4<f32>((x1 - x0) * 0.5, (y1 - y0) * 0.5, (z1 - z0) * 0.5, sum - 6.0 * sample_at(chunk, p));
}

// spacing: voxels per cell, so that the occlusion sees the curvature in voxels at every level.
fn edge_vertex(chunk: u32, p: vec3<i32>, axis: u32, spacing: f32) -> MeshVertex {
    let q = p + axis_unit(axis);
    let d0 = sample_at(chunk, p);
    let d1 = sample_at(chunk, q);
    // In steps of 1/VERTEX_STEPS, so that the position is exact in every level's local frame:
    // a seam vertex then lands on the same bits as the coarser neighbour's.
    let t = floor(d0 / (d0 - d1) * VERTEX_STEPS + 0.5) / VERTEX_STEPS;
    // On a seam both ends may have folded onto the coarser lattice.
    let a = seam_point(seams, p);
    let b = seam_point(seams, q);
    let pos = vec3<f32>(a) + t * vec3<f32>(b - a);
    let g0 = derivatives(chunk, a);
    let g = g0 + (derivatives(chunk, b) - g0) * t;
    let len = length(g.xyz);
    let n = select(vec3<f32>(0.0, 1.0, 0.0), -g.xyz / len, len > 0.0);
    // The fourth byte: the solid end's material, and the occlusion from the curvature.
    let material = material_of(select(d1, d0, is_solid(d0)));
    let occlusion = clamp(0.5 + OCCLUSION_SCALE * (g.w / spacing) / max(len, 1e-3), 0.0, 1.0);
    let fourth = material | (u32(round(occlusion * f32(OCCLUSION_LEVELS))) << MATERIAL_BITS);
    return MeshVertex(pos.x, pos.y, pos.z, (pack4x8snorm(vec4<f32>(n, 0.0)) & 0xffffffu) | (fourth << 24u));
}

fn emit_point(chunk: u32, i: u32, job: ChunkJob) {
    let at = INFO_WORDS * (chunk * POINTS_PER_CHUNK + i);
    let packed = point_info[at];
    let mask = (packed >> 12u) & 7u;
    let case_index = (packed >> 16u) & 255u;
    let count = 3u * case_triangles(case_index);
    let p = point_of(i);
    var v = job.vertex_base + first_vertex(chunk, i, packed);
    for (var axis = 0u; axis < 3u; axis++) {
        if ((mask >> axis) & 1u) == 1u {
            vertices[v] = edge_vertex(chunk, p, axis, f32(1u << job_level(job)));
            v++;
        }
    }
    let first_index = job.index_base + point_info[at + 1u] + block_sum(chunk, i / SCAN_BLOCK).y;
    for (var k = 0u; k < count; k++) {
        let e = edge_start(case_edge(case_index, k));
        let owner = point_index(p + e.xyz);
        let owner_packed = point_info[INFO_WORDS * (chunk * POINTS_PER_CHUNK + owner)];
        let below = (owner_packed >> 12u) & ((1u << u32(e.w)) - 1u);
        indices[first_index + k] = first_vertex(chunk, owner, owner_packed) + countOneBits(below);
    }
}

// One workgroup per scan block, its invocations sharing out the block's points that have work
// (mc_count listed them), so that no invocation idles on empty space.
@compute @workgroup_size(SCAN_THREADS)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let chunk = wid.y;
    let job = jobs[chunk];
    seams = job_seams(job);
    if !job_placed(job) {
        return; // no triangles: nothing placed, nothing drawn
    }
    let block = block_sum(chunk, wid.x);
    if wid.x == 0u && lid.x == 0u {
        let total = block_sum(chunk, BLOCKS_PER_CHUNK);
        draws[job.draw_slot] = DrawArgs(total.y, 1u, job.index_base, i32(job.vertex_base), 0u);
    }
    let list = chunk * POINTS_PER_CHUNK + wid.x * SCAN_BLOCK;
    for (var j = lid.x; j < block.z; j += SCAN_THREADS) {
        emit_point(chunk, point_info[INFO_WORDS * (list + j) + 2u], job);
    }
}
