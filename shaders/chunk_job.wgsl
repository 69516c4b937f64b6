// One chunk of a batch: its coordinate, and where its mesh goes in the pool (the placement is
// written by the CPU from the counts, before mc_emit runs). Mirrors ChunkJob in src/world/build.rs.
struct ChunkJob {
    coord: vec4<i32>,
    vertex_base: u32,
    index_base: u32,
    draw_slot: u32,
    flags: u32,
}
