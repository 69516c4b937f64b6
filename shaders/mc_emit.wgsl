// Marching Cubes pass 2: one invocation per column writes the vertices of its points' crossed
// edges and its cells' triangles at the offsets mc_count gave it, inside the chunk's place in the
// pool, so each invocation's writes are one run and a workgroup's runs are contiguous; the first
// column writes the chunk's indirect draw arguments. Same order as core/src/mesh/cpu.rs.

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

// With run_jobs (chunk_job.wgsl), eight storage buffers: WebGPU's default limit per stage.
@group(0) @binding(1) var<storage, read> columns: array<Column>;
@group(0) @binding(2) var<storage, read> totals: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> jobs: array<ChunkJob>;
@group(0) @binding(4) var<storage, read_write> vertices: array<MeshVertex>;
@group(0) @binding(5) var<storage, read_write> indices: array<u32>;
@group(0) @binding(6) var<storage, read_write> draws: array<DrawArgs>;
@group(0) @binding(7) var<uniform> CASE_TABLE: array<vec4<u32>, CASE_VECTORS>;

// The density's gradient (xyz) and Laplacian (w) at p, whose own sample is `centre`, by
// central differences (as derivatives in core/src/mesh/cpu.rs).
fn derivatives(chunk: u32, p: vec3<i32>, centre: f32) -> vec4<f32> {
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
    return vec4<f32>((x1 - x0) * 0.5, (y1 - y0) * 0.5, (z1 - z0) * 0.5, sum - 6.0 * centre);
}

// A grid point that owns crossed edges: where it stands in (on a seam, folded), its sample and
// its derivatives, shared by all of its edges' vertices.
struct EdgeOrigin {
    at: vec3<i32>,
    sample: f32,
    derivatives: vec4<f32>,
}

fn edge_origin(chunk: u32, p: vec3<i32>) -> EdgeOrigin {
    let a = seam_point(seams, p);
    let d = sample_at(chunk, a);
    return EdgeOrigin(a, d, derivatives(chunk, a, d));
}

// The vertex on `axis`'s edge out of the grid point p that s describes. spacing: voxels per
// cell, so that the occlusion sees the curvature in voxels at every level.
fn edge_vertex(chunk: u32, p: vec3<i32>, s: EdgeOrigin, axis: u32, spacing: f32) -> MeshVertex {
    // On a seam both ends may have folded onto the coarser lattice.
    let b = seam_point(seams, p + axis_unit(axis));
    let d0 = s.sample;
    let d1 = sample_at(chunk, b);
    // In steps of 1/VERTEX_STEPS, so that the position is exact in every level's local frame:
    // a seam vertex then lands on the same bits as the coarser neighbour's.
    let t = floor(d0 / (d0 - d1) * VERTEX_STEPS + 0.5) / VERTEX_STEPS;
    let pos = vec3<f32>(s.at) + t * vec3<f32>(b - s.at);
    let g0 = s.derivatives;
    let g = g0 + (derivatives(chunk, b, d1) - g0) * t;
    let len = length(g.xyz);
    let n = select(vec3<f32>(0.0, 1.0, 0.0), -g.xyz / len, len > 0.0);
    // The fourth byte: the solid end's material, and the occlusion from the curvature.
    let material = material_of(select(d1, d0, is_solid(d0)));
    let occlusion = clamp(0.5 + OCCLUSION_SCALE * (g.w / spacing) / max(len, 1e-3), 0.0, 1.0);
    let fourth = material | (u32(round(occlusion * f32(OCCLUSION_LEVELS))) << MATERIAL_BITS);
    return MeshVertex(pos.x, pos.y, pos.z, (pack4x8snorm(vec4<f32>(n, 0.0)) & 0xffffffu) | (fourth << 24u));
}

// The index of the vertex on `axis`'s edge out of point y of column o, within the chunk's mesh.
fn vertex_index(o: Column, y: u32, axis: u32) -> u32 {
    var i = o.first_vertex + ones(below(o.x_edges, y)) + ones(below(o.y_edges, y)) + ones(below(o.z_edges, y));
    if axis > 0u {
        i += bit_at(o.x_edges, y);
    }
    if axis > 1u {
        i += bit_at(o.y_edges, y);
    }
    return i;
}

// Of column i, what a cell of the column before it needs: its edge masks and first vertex.
// (Its solid mask follows from that column's edges, in main.)
fn corner_edges(i: u32) -> Column {
    var o: Column;
    o.x_edges = columns[i].x_edges;
    o.y_edges = columns[i].y_edges;
    o.z_edges = columns[i].z_edges;
    o.first_vertex = columns[i].first_vertex;
    return o;
}

fn pick2(dx: bool, dz: bool, a: vec2<u32>, b: vec2<u32>, c: vec2<u32>, d: vec2<u32>) -> vec2<u32> {
    return select(select(a, b, dx), select(c, d, dx), dz);
}

// Of the four columns a cell's corners lie in (a at x, z; b at x + 1; c at z + 1; d at both),
// the edge masks and first vertex of corner column (x + dx, z + dz), chosen without leaving
// registers.
fn corner_column(dx: bool, dz: bool, a: Column, b: Column, c: Column, d: Column) -> Column {
    var o: Column;
    o.x_edges = pick2(dx, dz, a.x_edges, b.x_edges, c.x_edges, d.x_edges);
    o.y_edges = pick2(dx, dz, a.y_edges, b.y_edges, c.y_edges, d.y_edges);
    o.z_edges = pick2(dx, dz, a.z_edges, b.z_edges, c.z_edges, d.z_edges);
    o.first_vertex = select(select(a.first_vertex, b.first_vertex, dx), select(c.first_vertex, d.first_vertex, dx), dz);
    return o;
}

@compute @workgroup_size(EMIT_THREADS)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let chunk = run_jobs[wid.y];
    let job = jobs[chunk];
    seams = job_seams(job);
    let c = gid.x;
    if !job_placed(job) || c >= COLUMNS_PER_CHUNK {
        return; // no triangles: nothing placed, nothing drawn
    }
    if c == 0u {
        draws[job.draw_slot] = DrawArgs(totals[chunk].y, 1u, job.index_base, i32(job.vertex_base), 0u);
    }
    let base = chunk * COLUMNS_PER_CHUNK;
    let a = columns[base + c];
    let points = a.x_edges | a.y_edges | a.z_edges;
    if all(points == vec2<u32>(0u)) && a.cells == 0u {
        return;
    }
    // The other columns a cell's corners lie in (only read where the column has cells).
    var b: Column;
    var cc: Column;
    var d: Column;
    if a.cells != 0u {
        b = corner_edges(base + c + 1u);
        cc = corner_edges(base + c + CHUNK_POINTS);
        d = corner_edges(base + c + CHUNK_POINTS + 1u);
    }
    let xz = column_xz(c);
    let spacing = f32(1u << job_level(job));
    // Vertices, then indices, each its own loop over its own bits: a software GPU runs every
    // branch, so one loop over both would build an edge origin for each cell and a triangle for
    // each point too.
    var v = job.vertex_base + a.first_vertex;
    var work = points;
    while any(work != vec2<u32>(0u)) {
        let y = select(32u, firstTrailingBit(work.x), work.x != 0u);
        work = select(vec2<u32>(0u, 0u), vec2<u32>(work.x & (work.x - 1u), work.y), work.x != 0u);
        let p = vec3<i32>(xz.x, i32(y), xz.y);
        let start = edge_origin(chunk, p);
        // The point's crossed edges, bit k for axis k: a loop over the set ones, not over all
        // three axes.
        var edges = bit_at(a.x_edges, y) | (bit_at(a.y_edges, y) << 1u) | (bit_at(a.z_edges, y) << 2u);
        while edges != 0u {
            vertices[v] = edge_vertex(chunk, p, start, firstTrailingBit(edges), spacing);
            v++;
            edges &= edges - 1u;
        }
    }
    let solid_b = a.solid ^ a.x_edges;
    let solid_c = a.solid ^ a.z_edges;
    let solid_d = solid_b ^ b.z_edges;
    var index = job.index_base + a.first_index;
    for (var cells = a.cells; cells != 0u; cells &= cells - 1u) {
        let y = firstTrailingBit(cells);
        let case_index = cell_case(a.solid, solid_b, solid_c, solid_d, y);
        let count = 3u * case_triangles(case_index);
        for (var k = 0u; k < count; k++) {
            let e = edge_start(case_edge(case_index, k));
            let owner = corner_column(e.x == 1, e.z == 1, a, b, cc, d);
            indices[index] = vertex_index(owner, y + u32(e.y), u32(e.w));
            index++;
        }
    }
}
