// Terrain pass: chunk meshes from the pool, lit by the sun, coloured by height and slope with
// banded rock strata on steep faces, and faded into the sky with distance. Mirrors ChunkDraw in
// src/render/renderer.rs.

struct ChunkDraw {
    // xyz: the chunk origin relative to the camera; w: the chunk origin's world height.
    origin: vec4<f32>,
    // The chunk origin wrapped to the surface-detail period (xyz).
    wrapped: vec4<f32>,
}

@group(1) @binding(0) var<uniform> chunk: ChunkDraw;

struct TerrainOut {
    @builtin(position) position: vec4<f32>,
    @location(0) relative: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) height: f32,
    @location(3) detail: vec3<f32>,
}

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec4<f32>) -> TerrainOut {
    let relative = chunk.origin.xyz + position;
    var out: TerrainOut;
    out.position = frame.view_proj * vec4<f32>(relative, 1.0);
    out.relative = relative;
    out.normal = normal.xyz;
    out.height = chunk.origin.w + position.y;
    out.detail = chunk.wrapped.xyz + position;
    return out;
}

// Height and slope bands: sand low down, grass, dry grass higher up, layered rock on steep faces,
// snow on high flat ground; a little noise so that no band is a flat colour.
fn ground_color(n: vec3<f32>, height: f32, detail: vec3<f32>) -> vec3<f32> {
    let blotch = perlin3(detail * 0.045, 17u);
    let grain = perlin3(detail * 0.35, 23u);
    let grass = mix(vec3<f32>(0.15, 0.29, 0.07), vec3<f32>(0.24, 0.34, 0.09), blotch * 0.5 + 0.5);
    let dry = vec3<f32>(0.36, 0.34, 0.15);
    let sand = vec3<f32>(0.64, 0.57, 0.40);
    let snow = vec3<f32>(0.90, 0.92, 0.96);
    // Strata: rock bands by height, bent a little by noise.
    let band = sin(height * 0.55 + blotch * 4.0) * 0.5 + 0.5;
    let rock = mix(vec3<f32>(0.33, 0.28, 0.24), vec3<f32>(0.50, 0.44, 0.37), band) * (0.9 + 0.2 * grain);
    let slope = 1.0 - n.y;
    var c = mix(grass, dry, smoothstep(30.0, 75.0, height + blotch * 12.0));
    c = mix(sand, c, smoothstep(-14.0, -6.0, height + blotch * 4.0));
    c = mix(c, rock, smoothstep(0.26, 0.42, slope + grain * 0.05));
    let snowy = smoothstep(95.0, 115.0, height + blotch * 15.0) * (1.0 - smoothstep(0.25, 0.4, slope));
    return mix(c, snow, snowy) * (0.93 + 0.14 * grain);
}

// How strongly the brush preview marks this point: a bright rim where the brush's surface meets
// the terrain, a light tint inside.
fn brush_mark(relative: vec3<f32>, dist: f32) -> f32 {
    let r = frame.brush.w;
    if r <= 0.0 {
        return 0.0;
    }
    let q = relative - frame.brush.xyz;
    var d = length(q);
    if frame.brush_style.w > 0.5 {
        d = max(abs(q.x), max(abs(q.y), abs(q.z)));
    }
    let width = max(0.3, dist * 0.004);
    let rim = 1.0 - smoothstep(0.0, width, abs(d - r));
    return max(rim * 0.85, select(0.0, 0.2, d < r));
}

@fragment
fn fs_main(in: TerrainOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let sun = max(dot(n, frame.sun_dir.xyz), 0.0);
    // Hemisphere ambient: sky from above, warm bounce from below.
    let ambient = mix(vec3<f32>(0.11, 0.09, 0.07), vec3<f32>(0.30, 0.36, 0.45), n.y * 0.5 + 0.5);
    let lit = ground_color(n, in.height, in.detail) * (vec3<f32>(1.25, 1.12, 0.95) * sun + ambient);
    let dist = length(in.relative);
    let fog = smoothstep(frame.fog.x, frame.fog.y, dist);
    let color = mix(lit, sky_color(in.relative / max(dist, 1e-4)), fog);
    // The brush preview is drawn over the fog: it must show wherever the cursor points.
    return vec4<f32>(mix(color, frame.brush_style.rgb, brush_mark(in.relative, dist)), 1.0);
}
