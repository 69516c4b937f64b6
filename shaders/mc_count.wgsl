// Marching Cubes pass 1: per grid point, count the vertices it owns (crossed +x/+y/+z edges) and
// the indices of its cell's triangles, then scan them across the workgroup's block of points.
// Output: exclusive offsets within the block, and the block's totals (mc_blocks scans those).

@group(0) @binding(2) var<storage, read_write> local_offsets: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> block_sums: array<vec2<u32>>;

const ITEMS: u32 = SCAN_BLOCK / SCAN_THREADS;

var<workgroup> scan: array<vec2<u32>, SCAN_THREADS>;

@compute @workgroup_size(SCAN_THREADS)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let chunk = wid.y;
    let t = lid.x;
    let first = wid.x * SCAN_BLOCK + t * ITEMS;
    var counts: array<vec2<u32>, ITEMS>;
    var total = vec2<u32>(0u);
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        var c = vec2<u32>(0u);
        if i < POINTS_PER_CHUNK {
            let p = point_of(i);
            c = vec2<u32>(countOneBits(edge_mask(chunk, p)), 3u * case_triangles(cell_case(chunk, p)));
        }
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
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < POINTS_PER_CHUNK {
            local_offsets[chunk * POINTS_PER_CHUNK + i] = running;
        }
        running += counts[k];
    }
    if t == SCAN_THREADS - 1u {
        block_sums[chunk * (BLOCKS_PER_CHUNK + 1u) + wid.x] = scan[t];
    }
}
