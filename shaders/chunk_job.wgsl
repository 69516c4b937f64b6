// One chunk of a batch: its coordinate, and where its mesh goes in the pool (the placement is
// written by the CPU from the counts, before mc_emit runs). Mirrors ChunkJob in src/world/build.rs.
struct ChunkJob {
    coord: vec4<i32>,
    vertex_base: u32,
    index_base: u32,
    draw_slot: u32,
    // JOB_PLACED, the seam mask (JOB_SEAMS_SHIFT) and the level (JOB_LEVEL_SHIFT).
    flags: u32,
}

fn job_level(job: ChunkJob) -> u32 {
    return job.flags >> JOB_LEVEL_SHIFT;
}

fn job_seams(job: ChunkJob) -> u32 {
    return (job.flags >> JOB_SEAMS_SHIFT) & ALL_SEAMS;
}

fn job_placed(job: ChunkJob) -> bool {
    return (job.flags & JOB_PLACED) != 0u;
}
