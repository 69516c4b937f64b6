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

// Whether local point p lies on one of the faces in the seam mask.
fn on_seam_face(seams: u32, p: vec3<i32>) -> bool {
    let last = i32(CHUNK_CELLS);
    var on = false;
    for (var axis = 0u; axis < 3u; axis++) {
        on = on || (p[axis] == 0 && ((seams >> (2u * axis)) & 1u) == 1u);
        on = on || (p[axis] == last && ((seams >> (2u * axis + 1u)) & 1u) == 1u);
    }
    return on;
}

// The grid point whose sample and position stand in for local point p of a chunk whose faces in
// `seams` border a chunk one level coarser: on such a face the points off the coarser lattice
// fold onto it (the CPU twin is seam_point in src/world/chunk.rs).
fn seam_point(seams: u32, p: vec3<i32>) -> vec3<i32> {
    var q = p;
    let last = i32(CHUNK_CELLS);
    for (var axis = 0u; axis < 3u; axis++) {
        if on_seam_face(seams & (3u << (2u * axis)), p) {
            for (var other = 0u; other < 3u; other++) {
                if other != axis && p[other] >= 0 && p[other] <= last {
                    q[other] = p[other] & ~1;
                }
            }
        }
    }
    return q;
}

// Whether local point p is one of the coarser neighbour's samples on a seam face: its value must
// then be the coarser level's (on_seam_lattice in src/world/chunk.rs).
fn on_seam_lattice(seams: u32, p: vec3<i32>) -> bool {
    let inside = all(p >= vec3<i32>(0)) && all(p <= vec3<i32>(i32(CHUNK_CELLS)));
    return inside && on_seam_face(seams, p) && all(seam_point(seams, p) == p);
}
