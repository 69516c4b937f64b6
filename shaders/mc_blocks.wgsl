// Marching Cubes pass 2: per chunk, turn its block totals into exclusive block offsets (in place;
// the block's count of points with work stays in z) and write the chunk's vertex and index totals
// after them and into `totals` for the CPU, which places the chunk's mesh in the pool from them.

@group(0) @binding(0) var<storage, read_write> block_sums: array<vec4<u32>>;
@group(0) @binding(1) var<storage, read_write> totals: array<vec2<u32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let chunk = gid.x;
    if chunk >= arrayLength(&totals) {
        return;
    }
    let base = chunk * (BLOCKS_PER_CHUNK + 1u);
    var running = vec2<u32>(0u);
    for (var b = 0u; b < BLOCKS_PER_CHUNK; b++) {
        let s = block_sums[base + b];
        block_sums[base + b] = vec4<u32>(running, s.z, 0u);
        running += s.xy;
    }
    block_sums[base + BLOCKS_PER_CHUNK] = vec4<u32>(running, 0u, 0u);
    totals[chunk] = running;
}
