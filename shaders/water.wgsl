// Water pass: the sea, one quad at sea level as far as the fog reaches, drawn over the terrain
// with blending. The terrain's depth (read-only in this pass) gives the water's thickness along
// each view ray: shallow water shows the ground through a tint, deep water its own colour, and
// a band of foam marks the shore. Small moving waves bend the normal for the sky's reflection
// and the sun's glint.

@group(1) @binding(0) var scene_depth: texture_depth_2d;

struct WaterOut {
    @builtin(position) position: vec4<f32>,
    @location(0) relative: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> WaterOut {
    // Two triangles of a square centred under the camera, reaching the fog's end.
    let corner = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, -1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, 1.0),
    )[i];
    let r = frame.fog.y;
    let relative = vec3<f32>(corner.x * r, frame.water.x, corner.y * r);
    return WaterOut(frame.view_proj * vec4<f32>(relative, 1.0), relative);
}

// The height of the waves at world xz (wrapped), and its slope: a few travelling sines.
fn waves(p: vec2<f32>, t: f32) -> vec3<f32> {
    var h = 0.0;
    var slope = vec2<f32>(0.0);
    let dirs = array<vec3<f32>, 4>(
        vec3<f32>(0.8, 0.6, 0.37), vec3<f32>(-0.45, 0.9, 0.61),
        vec3<f32>(0.2, -1.0, 1.13), vec3<f32>(-0.95, -0.3, 1.71),
    );
    for (var k = 0u; k < 4u; k++) {
        let d = normalize(dirs[k].xy);
        let f = dirs[k].z;
        let a = 0.06 / f;
        let phase = dot(p, d) * f + t * sqrt(f) * 1.7;
        h += a * sin(phase);
        slope += d * (a * f * cos(phase));
    }
    return vec3<f32>(slope, h);
}

@fragment
fn fs_main(in: WaterOut) -> @location(0) vec4<f32> {
    let dist = length(in.relative);
    let view = in.relative / max(dist, 1e-4);
    // The terrain behind this pixel, from its depth (0: nothing but sky).
    let size = vec2<f32>(textureDimensions(scene_depth));
    let depth = textureLoad(scene_depth, vec2<i32>(in.position.xy), 0);
    var behind = 1.0e6;
    var ground = vec3<f32>(0.0);
    if depth > 0.0 {
        let ndc = vec2<f32>(in.position.x / size.x * 2.0 - 1.0, 1.0 - in.position.y / size.y * 2.0);
        let p = frame.inv_view_proj * vec4<f32>(ndc, depth, 1.0);
        ground = p.xyz / p.w;
        behind = length(ground);
    }
    let thickness = max(behind - dist, 0.0);
    // How far below the surface the ground lies (the ray's thickness times its steepness).
    let below = thickness * abs(view.y);

    let world = in.relative.xz + frame.water.zw;
    let wave = waves(world, frame.water.y) + waves(world * 2.7, frame.water.y * 1.3) * 0.35;
    // The waves calm down with distance, where they would only shimmer.
    let calm = 1.0 - smoothstep(40.0, 160.0, dist);
    var n = normalize(vec3<f32>(-wave.x * calm, 1.0, -wave.y * calm));
    let from_below = frame.water.x > 0.0;
    if from_below {
        n = -n;
    }
    let cos_view = max(dot(-view, n), 0.0);
    let fresnel = 0.02 + 0.98 * pow(1.0 - cos_view, 5.0);
    let reflected = sky_color(reflect(view, n));
    let glint = pow(max(dot(reflect(view, n), frame.sun_dir.xyz), 0.0), 180.0) * 3.0;
    let deep = vec3<f32>(0.015, 0.07, 0.10);
    let shallow = vec3<f32>(0.05, 0.22, 0.24);
    let body = mix(shallow, deep, 1.0 - exp(-below * 0.12));
    // Light is absorbed along the ray through the water: the ground fades into the body colour.
    let opacity = 1.0 - exp(-thickness * 0.09);
    var color = mix(body, reflected, fresnel) + vec3<f32>(1.0, 0.9, 0.75) * glint;
    var alpha = clamp(max(opacity, fresnel), 0.0, 1.0);
    // Foam where the ground comes within a few tenths of a voxel of the surface.
    let foam = (1.0 - smoothstep(0.0, 0.7, below)) * (0.6 + 0.4 * sin(world.x * 1.3 + world.y * 0.9 + frame.water.y * 1.1));
    color = mix(color, vec3<f32>(0.9, 0.93, 0.95), foam * 0.8);
    alpha = max(alpha, foam * 0.85);
    let fog = fog_amount(dist);
    color = mix(color, sky_color(view), fog);
    alpha = alpha * (1.0 - fog) + fog;
    // The brush preview on the ground under the water shows through it.
    let mark = select(0.0, brush_mark(ground, behind), depth > 0.0);
    return vec4<f32>(mix(color, frame.brush_style.rgb, mark), max(alpha, mark));
}
