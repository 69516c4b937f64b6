// mc_count's scan without subgroup operations: Hillis-Steele over workgroup memory, each
// invocation's rank its local index.

var<workgroup> scan: array<vec2<u32>, COUNT_THREADS>;

// The sum of the totals of the ranks below t.
fn scan_counts(t: u32, total: vec2<u32>) -> vec2<u32> {
    scan[t] = total;
    workgroupBarrier();
    for (var d = 1u; d < COUNT_THREADS; d *= 2u) {
        var v = scan[t];
        if t >= d {
            v += scan[t - d];
        }
        workgroupBarrier();
        scan[t] = v;
        workgroupBarrier();
    }
    return scan[t] - total;
}

@compute @workgroup_size(COUNT_THREADS)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    count_chunk(run_jobs[wid.x], lid.x);
}
