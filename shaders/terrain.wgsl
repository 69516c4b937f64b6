// Terrain pass: chunk meshes from the pool, textured by material and lit by the sun, faded into
// the sky with distance. Materials come from slope and height (material_weights, the twin of
// MaterialRules::weights in core/src/material/mod.rs) unless a vertex carries a painted one; the two
// strongest at each pixel are sampled triplanar from the generated texture array (only the
// projections that matter: one on flat ground) and blended by their height maps. Mirrors
// ChunkDraw in src/render/renderer.rs.

struct ChunkDraw {
    // xyz: the chunk origin relative to the camera; w: the chunk origin's world height.
    origin: vec4<f32>,
    // The chunk origin wrapped to the surface-detail period (xyz); voxels per cell at its level (w).
    wrapped: vec4<f32>,
    // The screen-door dither values this chunk keeps, [x, y): a chunk fading in keeps a growing
    // share and the mesh it replaces the rest, so a change of level dissolves instead of popping.
    dither: vec4<f32>,
}

@group(1) @binding(0) var<uniform> chunk: ChunkDraw;
@group(2) @binding(0) var material_textures: texture_2d_array<f32>;
@group(2) @binding(1) var material_sampler: sampler;

// Only what varies over a chunk is interpolated; the rest comes from `chunk` where a pixel
// needs it. A software GPU sets up and interpolates every output of every triangle, and the
// triangles, not the pixels, are most of its frame.
struct TerrainOut {
    @builtin(position) position: vec4<f32>,
    // The vertex relative to the chunk origin, in voxels.
    @location(0) local: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // The painted share of grass, rock, dirt, sand (xyzw) and snow (x); y: the automatic share;
    // z: the occlusion.
    @location(2) painted: vec4<f32>,
    @location(3) rest: vec3<f32>,
}

// Where a pixel lies: relative to the camera, wrapped to the surface-detail period (texture
// coordinates, exact anywhere), and its world height.
struct Place {
    relative: vec3<f32>,
    detail: vec3<f32>,
    height: f32,
}

fn place(in: TerrainOut) -> Place {
    return Place(chunk.origin.xyz + in.local, chunk.wrapped.xyz + in.local, chunk.origin.w + in.local.y);
}

@vertex
fn vs_main(@location(0) local: vec3<f32>, @location(1) packed: u32) -> TerrainOut {
    let position = local * chunk.wrapped.w;
    let fourth = packed >> 24u;
    let material = fourth & ((1u << MATERIAL_BITS) - 1u);
    let m = vec4<u32>(MATERIAL_GRASS, MATERIAL_ROCK, MATERIAL_DIRT, MATERIAL_SAND);
    var out: TerrainOut;
    out.position = frame.view_proj * vec4<f32>(chunk.origin.xyz + position, 1.0);
    out.local = position;
    out.normal = unpack4x8snorm(packed).xyz;
    out.painted = vec4<f32>(vec4<u32>(material) == m);
    out.rest = vec3<f32>(
        f32(material == MATERIAL_SNOW),
        f32(material == MATERIAL_AUTO || material > MATERIAL_SNOW),
        f32(fourth >> MATERIAL_BITS) / f32(OCCLUSION_LEVELS),
    );
    return out;
}

fn soft_step(edge: f32, width: f32, x: f32) -> f32 {
    let t = clamp((x - edge) / max(width, 1e-4) + 0.5, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// Layer `layer` takes share t of the point from the others.
fn take(w: ptr<function, array<f32, 5>>, layer: u32, t: f32) {
    for (var i = 0u; i < 5u; i++) {
        (*w)[i] = select((*w)[i] * (1.0 - t), (*w)[i] + (1.0 - (*w)[i]) * t, i == layer);
    }
}

// Grass, rock, dirt, sand, snow by slope (1 - normal.y) and world height.
fn material_weights(slope: f32, height: f32) -> array<f32, 5> {
    let a = frame.rules[0];
    let b = frame.rules[1];
    var w = array<f32, 5>(1.0, 0.0, 0.0, 0.0, 0.0);
    take(&w, 2u, soft_step(a.z, b.z, slope));
    take(&w, 3u, 1.0 - soft_step(b.w + a.x, b.y, height));
    take(&w, 1u, soft_step(a.w, b.z, slope));
    take(&w, 4u, soft_step(a.y, b.y, height) * (1.0 - soft_step(b.x, b.z, slope)));
    return w;
}

struct Surface {
    albedo: vec3<f32>,
    // The normal's tilt from the texture, in world space (added to the geometric normal).
    tilt: vec3<f32>,
    height: f32,
}

// One texture tile covers TEXTURE_VOXELS; the gradients are the pixel's footprint in world
// units (taken once, in uniform control flow, so that sampling may branch).
fn sample_layer(layer: u32, uv: vec2<f32>, gx: vec2<f32>, gy: vec2<f32>) -> vec4<f32> {
    let s = 1.0 / TEXTURE_VOXELS;
    return textureSampleGrad(material_textures, material_sampler, uv * s, layer, gx * s, gy * s);
}

// A material's surface, projected along the axes the normal faces (triplanar, weights tri).
fn surface(layer: u32, p: vec3<f32>, tri: vec3<f32>, n: vec3<f32>, dx: vec3<f32>, dy: vec3<f32>) -> Surface {
    var t = vec4<f32>(0.0);
    var tilt = vec3<f32>(0.0);
    if tri.x > 0.02 {
        let s = sample_layer(layer, p.zy, dx.zy, dy.zy);
        let tn = s.yz * 2.0 - 1.0;
        t += s * tri.x;
        tilt += vec3<f32>(0.0, tn.y, tn.x * sign(n.x)) * tri.x;
    }
    if tri.y > 0.02 {
        let s = sample_layer(layer, p.xz, dx.xz, dy.xz);
        let tn = s.yz * 2.0 - 1.0;
        t += s * tri.y;
        tilt += vec3<f32>(tn.x, 0.0, tn.y * sign(n.y)) * tri.y;
    }
    if tri.z > 0.02 {
        let s = sample_layer(layer, p.xy, dx.xy, dy.xy);
        let tn = s.yz * 2.0 - 1.0;
        t += s * tri.z;
        tilt += vec3<f32>(tn.x * sign(n.z), tn.y, 0.0) * tri.z;
    }
    t /= max(tri.x * f32(tri.x > 0.02) + tri.y * f32(tri.y > 0.02) + tri.z * f32(tri.z > 0.02), 1e-4);
    let dark = frame.palette[layer * 2u].rgb;
    let light = frame.palette[layer * 2u + 1u].rgb;
    return Surface(mix(dark, light, t.x), tilt, t.w);
}

struct Shaded {
    color: vec3<f32>,
    // The normal the light saw, bent by the textures.
    normal: vec3<f32>,
}

// The two materials sampled triplanar, blended by height (the higher texel wins near the
// border, as stones poke through grass), and lit.
fn textured_surface(in: TerrainOut, detail: vec3<f32>, n: vec3<f32>, dx: vec3<f32>, dy: vec3<f32>, first: u32, second: u32, share: f32) -> Shaded {
    var tri = pow(abs(n), vec3<f32>(4.0));
    tri /= tri.x + tri.y + tri.z;
    let a = surface(first, detail, tri, n, dx, dy);
    var s = a;
    if share > 0.01 {
        let b = surface(second, detail, tri, n, dx, dy);
        let ha = a.height + (1.0 - share);
        let hb = b.height + share;
        let top = max(ha, hb) - 0.25;
        let ka = max(ha - top, 0.0);
        let kb = max(hb - top, 0.0);
        let k = kb / max(ka + kb, 1e-4);
        s = Surface(mix(a.albedo, b.albedo, k), mix(a.tilt, b.tilt, k), mix(a.height, b.height, k));
    }
    let bumped = normalize(n + s.tilt * 0.6);
    return Shaded(light(s.albedo, bumped, in.rest.z, s.height), bumped);
}

// The sun, a hemisphere ambient (sky from above, warm bounce from below) and occlusion from the
// ground's curvature (0.5: flat) and the texture's own crevices (`height`).
fn light(albedo: vec3<f32>, n: vec3<f32>, curvature: f32, height: f32) -> vec3<f32> {
    let occlusion = clamp(1.35 - curvature * 0.9, 0.45, 1.2) * (0.75 + 0.25 * height);
    let sun = max(dot(n, frame.sun_dir.xyz), 0.0);
    let ambient = mix(vec3<f32>(0.10, 0.08, 0.06), vec3<f32>(0.26, 0.32, 0.42), n.y * 0.5 + 0.5) * occlusion;
    return albedo * (vec3<f32>(1.3, 1.17, 1.0) * sun * min(occlusion, 1.0) + ambient);
}

// A material's colour half way between its dark and its light one.
fn mid_color(layer: u32) -> vec3<f32> {
    return mix(frame.palette[layer * 2u].rgb, frame.palette[layer * 2u + 1u].rgb, 0.5);
}

// A chunk drawn whole: no pixel is discarded, so the GPU may test depth before shading.
@fragment
fn fs_main(in: TerrainOut) -> @location(0) vec4<f32> {
    return shade(in);
}

// A chunk fading in or out keeps its share of the pixels (interleaved gradient noise: a dither
// value per pixel, the same for every chunk) and drops the rest before shading them. Apart from
// fs_main because a shader that may discard loses the early depth test.
@fragment
fn fs_fading(in: TerrainOut) -> @location(0) vec4<f32> {
    let d = fract(52.9829189 * fract(dot(in.position.xy, vec2<f32>(0.06711056, 0.00583715))));
    if d < chunk.dither.x || d >= chunk.dither.y {
        discard;
    }
    return shade(in);
}

fn shade(in: TerrainOut) -> vec4<f32> {
    let at = place(in);
    let dx = dpdx(at.detail);
    let dy = dpdy(at.detail);
    let n = normalize(in.normal);
    // Large-scale variation (a coarse mip of the dirt layer, 8 tiles across) moves the
    // thresholds, so that no border between materials runs along a contour line.
    let textured = frame.view.z > 0.5;
    var patchy = 0.0;
    if textured {
        patchy = textureSampleLevel(material_textures, material_sampler, at.detail.xz / (TEXTURE_VOXELS * 8.0), 2u, 4.0).x - 0.5;
    }
    let chosen = material_weights(1.0 - n.y + patchy * 0.1, at.height + patchy * 8.0);
    var w = array<f32, 5>(in.painted.x, in.painted.y, in.painted.z, in.painted.w, in.rest.x);
    // The two strongest materials here.
    var first = 0u;
    var second = 1u;
    for (var i = 0u; i < 5u; i++) {
        w[i] += chosen[i] * in.rest.y;
    }
    if w[1] > w[0] {
        first = 1u;
        second = 0u;
    }
    for (var i = 2u; i < 5u; i++) {
        if w[i] > w[first] {
            second = first;
            first = i;
        } else if w[i] > w[second] {
            second = i;
        }
    }
    let share = w[second] / max(w[first] + w[second], 1e-4);
    let view = u32(frame.view.x);
    var lit: vec3<f32>;
    if view == VIEW_MATERIALS {
        // The strongest material, flat: no texture is sampled (the cheapest shading there is).
        lit = frame.palette[first * 2u + 1u].rgb * (0.35 + 0.65 * max(dot(n, frame.sun_dir.xyz), 0.0));
    } else if textured {
        let g = textured_surface(in, at.detail, n, dx, dy, first, second, share);
        lit = select(g.color, g.normal * 0.5 + 0.5, view == VIEW_NORMALS);
    } else {
        // No texture sampled: the two materials' middle colours, lit the same way.
        let albedo = mix(mid_color(first), mid_color(second), share);
        lit = select(light(albedo, n, in.rest.z, 0.5), n * 0.5 + 0.5, view == VIEW_NORMALS);
    }
    if frame.view.y > 0.5 {
        // Chunk borders: thin lines where the world position crosses a multiple of the chunk.
        let cell = abs(fract(at.detail / f32(CHUNK_CELLS) + 0.5) - 0.5) * f32(CHUNK_CELLS);
        let line = (abs(dx) + abs(dy)) * 1.5;
        if any((cell < line) & (abs(n) < vec3<f32>(0.9))) {
            lit = mix(lit, vec3<f32>(1.0, 0.9, 0.2), 0.7);
        }
    }
    let dist = length(at.relative);
    let color = mix(lit, sky_color(at.relative / max(dist, 1e-4)), fog_amount(dist));
    // The brush preview is drawn over the fog: it must show wherever the cursor points.
    return vec4<f32>(mix(color, frame.brush_style.rgb, brush_mark(at.relative, dist)), 1.0);
}
