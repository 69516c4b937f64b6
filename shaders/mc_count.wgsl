// Marching Cubes pass 1: one workgroup per chunk classifies its columns of grid points and scans
// their counts. Each sample's sign is read once, into the column's solid mask; every edge and
// cell is then classified by bit operations on the masks, so no per-point record goes through
// memory. Output per column: a Column (masks, and its first vertex and index in the chunk's
// mesh); per chunk: its (vertices, indices) totals, which the CPU places the mesh from.
//
// The masks and counts wait for the next step in the chunk's own Columns, not in workgroup
// arrays: WebGPU zero-fills workgroup memory, and SwiftShader (a software GPU, and Chromium's
// WebGPU without one) compiles that fill as one store per word, 3.3k of them, which took 1.35 s
// of this pass's 1.45 s pipeline creation.

@group(0) @binding(1) var<storage, read_write> columns: array<Column>;
@group(0) @binding(2) var<storage, read_write> totals: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> jobs: array<ChunkJob>;
// Per column, its solid mask as the density pass wrote it (for JOB_MASKED chunks only).
@group(0) @binding(4) var<storage, read> solid_masks: array<vec2<u32>>;
@group(0) @binding(5) var<uniform> CASE_TABLE: array<vec4<u32>, CASE_VECTORS>;

// Each invocation classifies a run of consecutive columns, so its part of the scan is a sum.
const RUN: u32 = (COLUMNS_PER_CHUNK + COUNT_THREADS - 1u) / COUNT_THREADS;

// The solid points of column c, y = 0..=CHUNK_CELLS: the mask the density pass wrote where it
// wrote one (`masked`), else read from the samples. The reads are a loop that ends at once when
// masked: a software GPU then runs its body once, where a branch would cost it all of them.
fn solid_mask(chunk: u32, c: u32, masked: bool) -> vec2<u32> {
    let xz = column_xz(c);
    var m = vec2<u32>(0u);
    let reads = select(CHUNK_POINTS, 0u, masked);
    for (var y = 0u; y < reads; y++) {
        m |= mask_bit(y, u32(is_solid(sample_at(chunk, vec3<i32>(xz.x, i32(y), xz.y)))));
    }
    return select(m, solid_masks[chunk * COLUMNS_PER_CHUNK + c], masked);
}

// Classifies column c from the masks; returns its (vertices, indices).
fn classify(chunk: u32, c: u32) -> vec2<u32> {
    let xz = column_xz(c);
    let last = i32(CHUNK_CELLS);
    let at = chunk * COLUMNS_PER_CHUNK + c;
    let a = columns[at].solid;
    // Edges leave the chunk nowhere: a point on the far face owns no edge across it.
    let y_edges = vec2<u32>((a ^ next_y(a)).x, 0u);
    var x_edges = vec2<u32>(0u);
    var z_edges = vec2<u32>(0u);
    if xz.x < last {
        x_edges = a ^ columns[at + 1u].solid;
    }
    if xz.y < last {
        z_edges = a ^ columns[at + CHUNK_POINTS].solid;
    }
    var cells = 0u;
    var indices = 0u;
    if xz.x < last && xz.y < last {
        let b = columns[at + 1u].solid;
        let cc = columns[at + CHUNK_POINTS].solid;
        let d = columns[at + CHUNK_POINTS + 1u].solid;
        let all_solid = a & b & cc & d;
        let any_solid = a | b | cc | d;
        // A cell has triangles unless its eight corners agree.
        cells = ~((all_solid & next_y(all_solid)).x | ~(any_solid | next_y(any_solid)).x);
        for (var m = cells; m != 0u; m &= m - 1u) {
            indices += 3u * case_triangles(cell_case(a, b, cc, d, firstTrailingBit(m)));
        }
    }
    let n = vec2<u32>(ones(x_edges) + ones(y_edges) + ones(z_edges), indices);
    // Field by field: the neighbours' invocations still read this column's solid mask.
    columns[at].x_edges = x_edges;
    columns[at].y_edges = y_edges;
    columns[at].z_edges = z_edges;
    columns[at].cells = cells;
    columns[at].counts = n.x | (n.y << 16u);
    return n;
}

// Counts chunk `chunk` as the workgroup's invocation of rank t (0..COUNT_THREADS, each once),
// which takes the t-th run of columns; the ranks' order is the scan's (scan_counts, in
// mc_scan_workgroup.wgsl or mc_scan_subgroup.wgsl, whose entry points give the ranks).
fn count_chunk(chunk: u32, t: u32) {
    seams = job_seams(jobs[chunk]);
    let masked = job_masked(jobs[chunk]);
    let base = chunk * COLUMNS_PER_CHUNK;
    // Neighbouring invocations read neighbouring columns.
    for (var c = t; c < COLUMNS_PER_CHUNK; c += COUNT_THREADS) {
        columns[base + c].solid = solid_mask(chunk, c, masked);
    }
    storageBarrier();
    let first = t * RUN;
    let end = min(first + RUN, COLUMNS_PER_CHUNK);
    var total = vec2<u32>(0u);
    for (var c = first; c < end; c++) {
        total += classify(chunk, c);
    }
    var running = scan_counts(t, total);
    if t == COUNT_THREADS - 1u {
        totals[chunk] = running + total;
    }
    for (var c = first; c < end; c++) {
        let at = base + c;
        let counts = columns[at].counts;
        columns[at].first_vertex = running.x;
        columns[at].first_index = running.y;
        running += vec2<u32>(counts & 0xffffu, counts >> 16u);
    }
}
