// mc_count's scan with subgroup operations, where the device has them (natively; naga 30 takes
// them without WGSL's `enable subgroups`, which it does not parse yet): each subgroup scans its
// own totals, then adds the sums of the subgroups ranked before it.
//
// WGSL promises no order between subgroup lanes and local indices, so the ranks come from the
// subgroups themselves: each takes the next block of ranks in the order it arrives, its lanes
// in lane order. Whatever the hardware's grouping and order, every rank is taken once and the
// scan runs in rank order, so the mesh is the same bit for bit.

var<workgroup> next_rank: atomic<u32>;
// Each subgroup's sum of totals at its first rank; zero elsewhere (workgroup memory starts
// zeroed).
var<workgroup> subgroup_sums: array<vec2<u32>, COUNT_THREADS>;

fn scan_counts(t: u32, total: vec2<u32>) -> vec2<u32> {
    let first = subgroupBroadcastFirst(t);
    let sum = subgroupAdd(total);
    var before = subgroupExclusiveAdd(total);
    if t == first {
        subgroup_sums[first] = sum;
    }
    workgroupBarrier();
    for (var r = 0u; r < first; r++) {
        before += subgroup_sums[r];
    }
    return before;
}

@compute @workgroup_size(COUNT_THREADS)
fn main(@builtin(workgroup_id) wid: vec3<u32>) {
    let lanes = subgroupAdd(1u);
    let lane = subgroupExclusiveAdd(1u);
    var first = 0u;
    if lane == 0u {
        first = atomicAdd(&next_rank, lanes);
    }
    count_chunk(run[wid.x], subgroupBroadcastFirst(first) + lane);
}
