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

@group(0) @binding(2) var<storage, read> local_offsets: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> block_sums: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> jobs: array<ChunkJob>;
@group(0) @binding(5) var<storage, read_write> vertices: array<MeshVertex>;
@group(0) @binding(6) var<storage, read_write> indices: array<u32>;
@group(0) @binding(7) var<storage, read_write> draws: array<DrawArgs>;

fn offsets(chunk: u32, i: u32) -> vec2<u32> {
    return local_offsets[chunk * POINTS_PER_CHUNK + i]
        + block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + i / SCAN_BLOCK];
}

fn gradient(chunk: u32, p: vec3<i32>) -> vec3<f32> {
    let dx = vec3<i32>(1, 0, 0);
    let dy = vec3<i32>(0, 1, 0);
    let dz = vec3<i32>(0, 0, 1);
    return vec3<f32>(
        sample_at(chunk, p + dx) - sample_at(chunk, p - dx),
        sample_at(chunk, p + dy) - sample_at(chunk, p - dy),
        sample_at(chunk, p + dz) - sample_at(chunk, p - dz),
    ) * 0.5;
}

fn edge_vertex(chunk: u32, p: vec3<i32>, axis: u32) -> MeshVertex {
    let q = p + axis_unit(axis);
    let d0 = sample_at(chunk, p);
    let d1 = sample_at(chunk, q);
    let t = d0 / (d0 - d1);
    var pos = vec3<f32>(p);
    pos[axis] += t;
    let g0 = gradient(chunk, p);
    let g = g0 + (gradient(chunk, q) - g0) * t;
    let len = length(g);
    let n = select(vec3<f32>(0.0, 1.0, 0.0), -g / len, len > 0.0);
    return MeshVertex(pos.x, pos.y, pos.z, pack4x8snorm(vec4<f32>(n, 0.0)));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let chunk = gid.y;
    if i >= POINTS_PER_CHUNK {
        return;
    }
    let job = jobs[chunk];
    if job.flags == 0u {
        return; // no triangles: nothing placed, nothing drawn
    }
    if i == 0u {
        let total = block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + BLOCKS_PER_CHUNK];
        draws[job.draw_slot] = DrawArgs(total.y, 1u, job.index_base, i32(job.vertex_base), 0u);
    }
    let p = point_of(i);
    let base = offsets(chunk, i);
    let mask = edge_mask(chunk, p);
    var v = job.vertex_base + base.x;
    for (var axis = 0u; axis < 3u; axis++) {
        if ((mask >> axis) & 1u) == 1u {
            vertices[v] = edge_vertex(chunk, p, axis);
            v++;
        }
    }
    let case_index = cell_case(chunk, p);
    let count = 3u * case_triangles(case_index);
    for (var k = 0u; k < count; k++) {
        let e = edge_start(case_edge(case_index, k));
        let owner = p + e.xyz;
        let axis = u32(e.w);
        let below = edge_mask(chunk, owner) & ((1u << axis) - 1u);
        indices[job.index_base + base.y + k] = offsets(chunk, point_index(owner)).x + countOneBits(below);
    }
}
