// Density patch pass: after the density pass has generated chunks (into density cache slots or a
// batch), writes back the samples that differ — an edited chunk restored from the edit store, an
// undo's prior density, or the edits under a coarse chunk's samples. Each entry is (index, f32 bits).

@group(0) @binding(0) var<storage, read> entries: array<vec2<u32>>;
@group(0) @binding(1) var<storage, read_write> cache: array<f32>;

@compute @workgroup_size(BRUSH_WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= arrayLength(&entries) {
        return;
    }
    let e = entries[gid.x];
    cache[e.x] = bitcast<f32>(e.y);
}
