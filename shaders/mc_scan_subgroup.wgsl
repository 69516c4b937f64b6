// mc_count's scan with subgroup operations, where the device has them (natively; naga 30 takes
// them without WGSL's `enable subgroups`, which it does not parse yet): each subgroup scans its
// own totals, then adds the sums of the subgroups ranked before it.
//
// WGSL promises no order between subgroup lanes and local indices, so the ranks come from the
// subgroups themselves: each takes the next block of ranks in the order it arrives, its lanes
// in lane order. Whatever the hardware's grouping and order, every rank is taken once and the
// scan runs in rank order, so the mesh is the same bit for bit.

// Ranks taken (low 16 bits) and subgroups arrived (the bits above), in one atomic so that a
// subgroup's block of ranks and its place among the subgroups come in the same order.
var<workgroup> arrivals: atomic<u32>;
// Each subgroup's sum of totals, in arrival order.
var<workgroup> subgroup_sums: array<vec2<u32>, COUNT_THREADS>;
// This invocation's subgroup's place in arrival order.
var<private> subgroup_place: u32;

fn scan_counts(t: u32, total: vec2<u32>) -> vec2<u32> {
    let sum = subgroupAdd(total);
    var before = subgroupExclusiveAdd(total);
    if subgroupExclusiveAdd(1u) == 0u {
        subgroup_sums[subgroup_place] = sum;
    }
    workgroupBarrier();
    for (var s = 0u; s < subgroup_place; s++) {
        before += subgroup_sums[s];
    }
    return before;
}

@compute @workgroup_size(COUNT_THREADS)
fn main(@builtin(workgroup_id) wid: vec3<u32>) {
    let lanes = subgroupAdd(1u);
    let lane = subgroupExclusiveAdd(1u);
    var arrived = 0u;
    if lane == 0u {
        arrived = atomicAdd(&arrivals, lanes | (1u << 16u));
    }
    arrived = subgroupBroadcastFirst(arrived);
    subgroup_place = arrived >> 16u;
    count_chunk(run_jobs[wid.x], (arrived & 0xffffu) + lane);
}
