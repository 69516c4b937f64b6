// Marching Cubes pass 1: per grid point, count the vertices it owns (crossed +x/+y/+z edges) and
// the indices of its cell's triangles, then scan them across the workgroup's block of points.
// Output per point: its offsets within the block with its edge mask and cell case (so mc_emit
// reads no density to place triangles), the block's list of points that have work, and per block
// its totals (mc_blocks scans those).

@group(0) @binding(2) var<storage, read_write> point_info: array<u32>;
@group(0) @binding(3) var<storage, read_write> block_sums: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> jobs: array<ChunkJob>;

const ITEMS: u32 = SCAN_BLOCK / SCAN_THREADS;

// Per invocation: vertices, indices, points with work.
var<workgroup> scan: array<vec4<u32>, SCAN_THREADS>;

@compute @workgroup_size(SCAN_THREADS)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let chunk = wid.y;
    seams = job_seams(jobs[chunk]);
    let t = lid.x;
    // Each invocation owns a run of consecutive points, so its part of the scan is a plain sum.
    let first = wid.x * SCAN_BLOCK + t * ITEMS;
    var packed: array<u32, ITEMS>;
    var counts: array<vec4<u32>, ITEMS>;
    var total = vec4<u32>(0u);
    // Along a run of points in x, each cell's far face is the next cell's near face: read it once.
    var near_face = 0u;
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        var c = vec4<u32>(0u);
        var info = 0u;
        if i < POINTS_PER_CHUNK {
            let p = point_of(i);
            if k == 0u || p.x == 0 {
                near_face = face_bits(chunk, p, 0);
            }
            let far_face = face_bits(chunk, p, 1);
            let bits = near_face | far_face;
            near_face = far_face >> 1u;
            let mask = edge_mask(bits, p);
            let case_index = cell_case(bits, p);
            info = (mask << 12u) | (case_index << 16u);
            let vertices = countOneBits(mask);
            let indices = 3u * case_triangles(case_index);
            // Work for mc_emit: a vertex to place or triangles to index (buried cells have neither).
            c = vec4<u32>(vertices, indices, u32(vertices + indices != 0u), 0u);
        }
        packed[k] = info;
        counts[k] = c;
        total += c;
    }
    scan[t] = total;
    workgroupBarrier();
    for (var d = 1u; d < SCAN_THREADS; d *= 2u) {
        var v = scan[t];
        if t >= d {
            v += scan[t - d];
        }
        workgroupBarrier();
        scan[t] = v;
        workgroupBarrier();
    }
    var running = scan[t] - total;
    let list = chunk * POINTS_PER_CHUNK + wid.x * SCAN_BLOCK;
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < POINTS_PER_CHUNK {
            let at = INFO_WORDS * (chunk * POINTS_PER_CHUNK + i);
            point_info[at] = running.x | packed[k];
            point_info[at + 1u] = running.y;
            if counts[k].z != 0u {
                point_info[INFO_WORDS * (list + running.z) + 2u] = i;
            }
        }
        running += counts[k];
    }
    if t == SCAN_THREADS - 1u {
        block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + wid.x] = scan[t];
    }
}
