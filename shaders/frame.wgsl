// Per-frame uniforms shared by the sky and terrain passes, and the sky colour both use (the
// terrain fades into it with distance). Mirrors FrameUniforms in src/render/renderer.rs.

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
}

@group(0) @binding(0) var<uniform> frame: Frame;

fn sky_color(dir: vec3<f32>) -> vec3<f32> {
    let up = clamp(dir.y, -1.0, 1.0);
    let t = pow(clamp(up, 0.0, 1.0), 0.5);
    var c = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, t);
    // Below the horizon: a slightly darker haze so the ground never shows a hard edge.
    c = mix(c, frame.sky_horizon.rgb * 0.85, clamp(-up * 4.0, 0.0, 1.0));
    let sun = max(dot(dir, frame.sun_dir.xyz), 0.0);
    c += vec3<f32>(1.0, 0.9, 0.7) * (pow(sun, 900.0) * 4.0 + pow(sun, 12.0) * 0.12);
    return c;
}
