// Per-frame uniforms shared by the sky, terrain and water passes, and the sky colour all of them
// use (the terrain and the sea fade into it with distance). Mirrors FrameUniforms in
// src/render/renderer.rs.

struct Frame {
    // Camera-relative: the camera sits at the origin, so far worlds keep f32 precision.
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    sun_dir: vec4<f32>,
    sky_zenith: vec4<f32>,
    sky_horizon: vec4<f32>,
    // x: fog start, y: fog end (distance from the camera).
    fog: vec4<f32>,
    // The brush preview: centre relative to the camera, radius (0: none).
    brush: vec4<f32>,
    // Its colour; w: 1 for a cube, 0 for a sphere.
    brush_style: vec4<f32>,
    // The automatic material choice (MaterialRules): beach, snow line, dirt slope, cliff slope;
    // snow slope, height blend, slope blend, sea level (world height).
    rules: array<vec4<f32>, 2>,
    // Per material of MATERIAL_GRASS..=MATERIAL_SNOW: its dark and its light colour.
    palette: array<vec4<f32>, 10>,
    // x: the sea's height relative to the camera; y: seconds, for the waves; zw: the camera's
    // x and z wrapped to the surface-detail period.
    water: vec4<f32>,
    // x: what the terrain shows (VIEW_SHADED, VIEW_NORMALS, VIEW_MATERIALS); y: 1 to mark chunk
    // borders; z: 1 for textured shading, 0 for the materials' plain colours (a slow GPU).
    view: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;

fn sky_color(dir: vec3<f32>) -> vec3<f32> {
    let up = clamp(dir.y, -1.0, 1.0);
    let t = pow(clamp(up, 0.0, 1.0), 0.5);
    var c = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, t);
    // Below the horizon: a slightly darker haze so the ground never shows a hard edge.
    c = mix(c, frame.sky_horizon.rgb * 0.85, clamp(-up * 4.0, 0.0, 1.0));
    // The sun: a disc with a soft rim, and a wide glow that warms the haze around it.
    let sun = max(dot(dir, frame.sun_dir.xyz), 0.0);
    let disc = smoothstep(0.99965, 0.99985, sun);
    c += vec3<f32>(1.0, 0.82, 0.55) * (pow(sun, 12.0) * 0.18 + pow(sun, 200.0) * 0.35);
    return mix(c, vec3<f32>(1.6, 1.5, 1.3), disc);
}

// The fog's share of a point `dist` away: the sky's colour takes over by the fog's end.
fn fog_amount(dist: f32) -> f32 {
    return smoothstep(frame.fog.x, frame.fog.y, dist);
}

// How strongly the brush preview marks a terrain point (camera-relative, `dist` away): a bright
// rim where the brush's surface meets the terrain, a light tint inside. The terrain pass draws
// it, and the water pass again over the ground it covers.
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
