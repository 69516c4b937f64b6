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

@group(0) @binding(2) var<storage, read> point_info: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> block_sums: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> jobs: array<ChunkJob>;
@group(0) @binding(5) var<storage, read_write> vertices: array<MeshVertex>;
@group(0) @binding(6) var<storage, read_write> indices: array<u32>;
@group(0) @binding(7) var<storage, read_write> draws: array<DrawArgs>;

// The first vertex and first index of point i within the chunk's mesh.
fn offsets(chunk: u32, i: u32, info: vec2<u32>) -> vec2<u32> {
    return vec2<u32>(info.x & OFFSET_BITS, info.y) + block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + i / SCAN_BLOCK];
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

fn point_has_work(info: vec2<u32>) -> bool {
    return (info.x >> 12u) != 0u; // an edge mask or a case with triangles
}

fn emit_point(chunk: u32, i: u32, job: ChunkJob) {
    let info = point_info[chunk * POINTS_PER_CHUNK + i];
    let mask = (info.x >> 12u) & 7u;
    let case_index = (info.x >> 16u) & 255u;
    let count = 3u * case_triangles(case_index);
    let p = point_of(i);
    let base = offsets(chunk, i, info);
    var v = job.vertex_base + base.x;
    for (var axis = 0u; axis < 3u; axis++) {
        if ((mask >> axis) & 1u) == 1u {
            vertices[v] = edge_vertex(chunk, p, axis);
            v++;
        }
    }
    for (var k = 0u; k < count; k++) {
        let e = edge_start(case_edge(case_index, k));
        let owner = point_index(p + e.xyz);
        let owner_info = point_info[chunk * POINTS_PER_CHUNK + owner];
        let below = (owner_info.x >> 12u) & ((1u << u32(e.w)) - 1u);
        indices[job.index_base + base.y + k] = offsets(chunk, owner, owner_info).x + countOneBits(below);
    }
}

// The block's points that have work, gathered so that invocations run full (the output offsets
// come from the scan, so the order they are gathered in does not change the mesh).
var<workgroup> busy: array<u32, SCAN_BLOCK>;
var<workgroup> busy_count: atomic<u32>;

// One workgroup per scan block of points.
@compute @workgroup_size(SCAN_THREADS)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let chunk = wid.y;
    let job = jobs[chunk];
    if lid.x == 0u {
        atomicStore(&busy_count, 0u);
    }
    workgroupBarrier();
    let last = min((wid.x + 1u) * SCAN_BLOCK, POINTS_PER_CHUNK);
    if job.flags != 0u {
        if wid.x == 0u && lid.x == 0u {
            let total = block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + BLOCKS_PER_CHUNK];
            draws[job.draw_slot] = DrawArgs(total.y, 1u, job.index_base, i32(job.vertex_base), 0u);
        }
        for (var i = wid.x * SCAN_BLOCK + lid.x; i < last; i += SCAN_THREADS) {
            if point_has_work(point_info[chunk * POINTS_PER_CHUNK + i]) {
                busy[atomicAdd(&busy_count, 1u)] = i;
            }
        }
    }
    workgroupBarrier();
    let n = atomicLoad(&busy_count);
    for (var j = lid.x; j < n; j += SCAN_THREADS) {
        emit_point(chunk, busy[j], job);
    }
}
