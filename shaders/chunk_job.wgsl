// One chunk of a batch: its coordinate, and where its mesh goes in the pool (the placement is
// written by the CPU from the counts, before mc_emit runs). Mirrors ChunkJob in src/gpu/job.rs.
struct ChunkJob {
    coord: vec4<i32>,
    vertex_base: u32,
    index_base: u32,
    draw_slot: u32,
    // JOB_PLACED, JOB_MASKED, the seam mask (JOB_SEAMS_SHIFT) and the level (JOB_LEVEL_SHIFT).
    flags: u32,
}

// Whether this pipeline variant builds chunks with seams (src/gpu/runs.rs): without, job_seams is
// a constant 0, and the driver's compiler folds every seam fold below away.
override SEAMS: bool;

// The jobs this dispatch builds, one per workgroup row: the batch's chunks with seams, or those
// without (a ChunkRun's list).
@group(1) @binding(0) var<storage, read> run_jobs: array<u32>;

fn job_level(job: ChunkJob) -> u32 {
    return job.flags >> JOB_LEVEL_SHIFT;
}

fn job_seams(job: ChunkJob) -> u32 {
    return select(0u, (job.flags >> JOB_SEAMS_SHIFT) & ALL_SEAMS, SEAMS);
}

fn job_placed(job: ChunkJob) -> bool {
    return (job.flags & JOB_PLACED) != 0u;
}

fn job_masked(job: ChunkJob) -> bool {
    return (job.flags & JOB_MASKED) != 0u;
}

// A column mask (mc_common.wgsl: y 0..31 in x, y = 32 in bit 0 of y) with only point y's bit,
// set to `bit` (0 or 1): how the density pass and mc_count both build the solid masks.
fn mask_bit(y: u32, bit: u32) -> vec2<u32> {
    return select(vec2<u32>(bit << (y & 31u), 0u), vec2<u32>(0u, bit), y == 32u);
}

// Per axis, whether local point p lies on that axis's face in the seam mask (low or high).
// Straight-line vector code, like the rest of the seam helpers: they run for every sample read,
// and a software GPU executes both sides of every branch.
fn seam_faces(seams: u32, p: vec3<i32>) -> vec3<u32> {
    let bits = vec3<u32>(seams, seams >> 2u, seams >> 4u);
    let low = select(vec3<u32>(0u), bits & vec3<u32>(1u), p == vec3<i32>(0));
    let high = select(vec3<u32>(0u), (bits >> vec3<u32>(1u)) & vec3<u32>(1u), p == vec3<i32>(i32(CHUNK_CELLS)));
    return low | high;
}

// The grid point whose sample and position stand in for local point p of a chunk whose faces in
// `seams` border a chunk one level coarser: on such a face the points off the coarser lattice
// fold onto it, each coordinate of another axis within the chunk rounded down to even (the CPU
// twin is seam_point in core/src/world/chunk.rs). The masks are u32 vectors, not bool ones: with
// `&` and `|` on vec3<bool>, Chromium 156 lost the device on SwiftShader at pipeline creation.
fn seam_point(seams: u32, p: vec3<i32>) -> vec3<i32> {
    let f = seam_faces(seams, p);
    let inside = select(vec3<u32>(0u), vec3<u32>(1u), p >= vec3<i32>(0)) & select(vec3<u32>(0u), vec3<u32>(1u), p <= vec3<i32>(i32(CHUNK_CELLS)));
    let fold = vec3<u32>(f.y | f.z, f.x | f.z, f.x | f.y) & inside;
    return select(p, p & vec3<i32>(~1), fold != vec3<u32>(0u));
}

// Whether local point p is one of the coarser neighbour's samples on a seam face: its value must
// then be the coarser level's (on_seam_lattice in core/src/world/chunk.rs).
fn on_seam_lattice(seams: u32, p: vec3<i32>) -> bool {
    let inside = all(p >= vec3<i32>(0)) && all(p <= vec3<i32>(i32(CHUNK_CELLS)));
    return inside && any(seam_faces(seams, p) != vec3<u32>(0u)) && all(seam_point(seams, p) == p);
}
