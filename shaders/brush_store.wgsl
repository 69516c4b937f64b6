// Brush store pass: each new sample of the dab's box into every chunk that holds it — its
// owner, and the neighbours whose apron reaches it (up to eight at a corner).

@group(0) @binding(2) var<storage, read> box_out: array<f32>;
@group(0) @binding(3) var<storage, read_write> cache: array<f32>;

@compute @workgroup_size(BRUSH_WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= dab.box_size.w {
        return;
    }
    let p = dab.box_lo.xyz + vec3<i32>(box_local(i));
    let cells = i32(CHUNK_CELLS);
    let owner = floor_div(p, cells);
    let r = p - owner * cells;
    // Per axis: the chunk below holds local 0 and 1 in its upper apron, the one above local
    // CELLS - 1 in its lower apron.
    let lo = owner - vec3<i32>(r <= vec3<i32>(1));
    let hi = owner + vec3<i32>(r == vec3<i32>(cells - 1));
    let v = box_out[i];
    for (var z = lo.z; z <= hi.z; z++) {
        for (var y = lo.y; y <= hi.y; y++) {
            for (var x = lo.x; x <= hi.x; x++) {
                cache[cache_index(vec3<i32>(x, y, z), p)] = v;
            }
        }
    }
}
