// Pick pass: copies the depth of the (up to) 3×3 texels around the cursor into a small buffer
// to read back. (WebGPU copies depth textures only whole, so a 9-invocation pass does it.)

struct PickRegion {
    origin: vec2<u32>,
    extent: vec2<u32>,
}

@group(0) @binding(0) var depth: texture_depth_2d;
@group(0) @binding(1) var<uniform> region: PickRegion;
@group(0) @binding(2) var<storage, read_write> depths: array<f32, 9>;

@compute @workgroup_size(9)
fn main(@builtin(local_invocation_index) i: u32) {
    let d = vec2<u32>(i % 3u, i / 3u);
    var value = 0.0;
    if all(d < region.extent) {
        value = textureLoad(depth, region.origin + d, 0);
    }
    depths[i] = value;
}
