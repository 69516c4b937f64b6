//! Headless frames through the same renderer the window uses: the sky has the colours its
//! formula gives, the default view shows terrain below it, and the terrain pass chooses materials
//! by the CPU's rules.

mod common;

use glam::{DVec3, Vec3, Vec4};
use strata::gpu::{bind_buffers, compute_pipeline_in, storage_buffer};
use strata::material::MaterialRules;
use strata::render::Camera;
use strata::render::renderer::{FrameUniforms, Look, TERRAIN};
use strata::scene::{Scene, SceneOptions};
use strata::world::ring::RingLayout;

/// The CPU twin of `sky_color` in shaders/frame.wgsl.
fn sky_color(look: &Look, dir: Vec3) -> Vec3 {
    let up = dir.y.clamp(-1.0, 1.0);
    let t = up.clamp(0.0, 1.0).sqrt();
    let mut c = look.sky_horizon.lerp(look.sky_zenith, t);
    c = c.lerp(look.sky_horizon * 0.85, (-up * 4.0).clamp(0.0, 1.0));
    let sun = dir.dot(look.sun_dir).max(0.0);
    let t = ((sun - 0.99965) / (0.99985 - 0.99965)).clamp(0.0, 1.0);
    let disc = t * t * (3.0 - 2.0 * t);
    c += Vec3::new(1.0, 0.82, 0.55) * (sun.powf(12.0) * 0.18 + sun.powf(200.0) * 0.35);
    c.lerp(Vec3::new(1.6, 1.5, 1.3), disc)
}

fn srgb(linear: f32) -> f32 {
    let l = linear.clamp(0.0, 1.0);
    255.0 * if l <= 0.003_130_8 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 }
}

fn render(options: SceneOptions, width: u32, height: u32) -> (Scene, Vec<u8>) {
    let gpu = common::gpu();
    let mut scene = Scene::new(&gpu, &options);
    let rgba = scene.render_headless(&gpu, width, height).expect("frame renders");
    assert_eq!(rgba.len(), (width * height * 4) as usize, "rows are unpadded on readback");
    (scene, rgba)
}

fn pixel(rgba: &[u8], width: u32, x: u32, y: u32) -> Vec3 {
    let i = ((y * width + x) * 4) as usize;
    Vec3::new(f32::from(rgba[i]), f32::from(rgba[i + 1]), f32::from(rgba[i + 2]))
}

#[test]
fn the_sky_has_its_gradient_from_horizon_to_zenith() {
    // High above the terrain, looking up: nothing but sky. An odd width exercises row padding.
    let camera = Camera { position: DVec3::new(0.0, 5000.0, 0.0), yaw: 2.5, pitch: 0.35, ..Camera::default() };
    let (w, h) = (161, 120);
    let (scene, rgba) = render(
        SceneOptions {
            layout: Some(RingLayout { radius: 0, below: 0, above: 0, coarse_levels: 0 }),
            camera: Some(camera),
            ..Default::default()
        },
        w,
        h,
    );
    let inverse = camera.view_proj(w as f32 / h as f32).inverse();
    let mut checked = 0;
    for (x, y) in [(80, 0), (80, 60), (10, 110), (150, 30), (80, 119)] {
        let ndc = Vec4::new((x as f32 + 0.5) / w as f32 * 2.0 - 1.0, 1.0 - (y as f32 + 0.5) / h as f32 * 2.0, 1.0, 1.0);
        let p = inverse * ndc;
        let dir = (p.truncate() / p.w).normalize();
        let want = sky_color(&scene.renderer.look, dir).to_array().map(srgb);
        let got = pixel(&rgba, w, x, y);
        let diff = (got - Vec3::from_array(want)).abs().max_element();
        assert!(diff <= 3.0, "pixel ({x},{y}) looking {dir:?}: got {got:?}, the sky formula gives {want:?}");
        checked += 1;
    }
    let (top, bottom) = (pixel(&rgba, w, 80, 0), pixel(&rgba, w, 80, 119));
    assert!(top.z > top.x + 40.0, "the zenith is a deep blue: {top:?}");
    assert!(bottom.x > top.x + 30.0, "the horizon is paler than the zenith: {bottom:?} vs {top:?}");
    assert_eq!(checked, 5);
}

#[test]
fn a_fading_chunk_keeps_its_share_of_the_pixels_and_the_one_it_replaces_keeps_the_rest() {
    use strata::render::RenderTarget;
    use strata::world::Dither;
    let (w, h) = (320, 180);
    let gpu = common::gpu();
    let mut scene =
        Scene::new(&gpu, &SceneOptions { layout: Some(RingLayout { radius: 4, ..RingLayout::default() }), ..Default::default() });
    scene.world.build_all(&gpu, scene.camera.position).expect("the world builds");
    scene.renderer.look.sea_level = None;
    let target = RenderTarget::new(&gpu, w, h);
    // Every drawn chunk with the same dither, as a change of level draws the two meshes over
    // one space: the new one fading in, the old one fading out.
    let mut frame = |dither: Option<Dither>| {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let (world, camera) = (&scene.world, scene.camera);
        let chunks = world.meshes().filter(|_| dither.is_some()).map(|m| (m, dither.unwrap_or(Dither::ALL)));
        scene.renderer.render(&gpu, &mut encoder, &target, &camera, chunks, &world.pool);
        gpu.queue.submit([encoder.finish()]);
        target.read_rgba(&gpu).expect("the frame reads back")
    };
    let (sky, whole) = (frame(None), frame(Some(Dither::ALL)));
    let (fading_in, fading_out) = (frame(Some(Dither::fading_in(0.4))), frame(Some(Dither::fading_out(0.4))));
    fn px(image: &[u8], i: usize) -> &[u8] {
        &image[i * 4..i * 4 + 3]
    }
    let terrain: Vec<usize> = (0..(w * h) as usize).filter(|&i| px(&whole, i) != px(&sky, i)).collect();
    assert!(terrain.len() > (w * h / 4) as usize, "the view shows terrain: {} pixels", terrain.len());
    // Each terrain pixel is drawn, exactly as whole, by one of the two and left to the sky by
    // the other: the fading pipeline discards, and only what its dither gives the other chunk.
    let kept_by = |image: &[u8]| terrain.iter().filter(|&&i| px(image, i) == px(&whole, i)).count();
    let by_neither = terrain.iter().filter(|&&i| px(&fading_in, i) != px(&whole, i) && px(&fading_out, i) != px(&whole, i)).count();
    assert_eq!(by_neither, 0, "every pixel is covered by one of the two");
    assert_eq!(kept_by(&fading_in) + kept_by(&fading_out), terrain.len(), "and by only one");
    let share = kept_by(&fading_in) as f64 / terrain.len() as f64;
    assert!((0.3..0.5).contains(&share), "the chunk fading in keeps about 40 % of its pixels: {share:.3}");
}

#[test]
fn the_default_view_shows_lit_terrain_under_the_sky() {
    let (w, h) = (320, 180);
    let (scene, rgba) =
        render(SceneOptions { layout: Some(RingLayout { radius: 4, ..RingLayout::default() }), ..Default::default() }, w, h);
    assert!(scene.last_frame.chunks_drawn > 10 && scene.last_frame.triangles_drawn > 50_000, "{:?}", scene.last_frame);
    assert!(scene.last_frame.chunks_culled > 0, "chunks behind the camera are culled");
    let sky = pixel(&rgba, w, w / 2, 2);
    assert!(sky.z > sky.x + 20.0, "the top of the frame is sky: {sky:?}");
    // The bottom row is ground and sea, not the sky the formula gives there, and shaded (not
    // one flat colour).
    let inverse = scene.camera.view_proj(w as f32 / h as f32).inverse();
    let y = h - 10;
    let ground: Vec<Vec3> = (0..w).step_by(8).map(|x| pixel(&rgba, w, x, y)).collect();
    let from_sky = (0..w).step_by(8).zip(&ground).map(|(x, got)| {
        let ndc = Vec4::new((x as f32 + 0.5) / w as f32 * 2.0 - 1.0, 1.0 - (y as f32 + 0.5) / h as f32 * 2.0, 1.0, 1.0);
        let p = inverse * ndc;
        let sky = Vec3::from_array(sky_color(&scene.renderer.look, (p.truncate() / p.w).normalize()).to_array().map(srgb));
        (*got - sky).abs().max_element()
    });
    let mean_from_sky = from_sky.sum::<f32>() / ground.len() as f32;
    assert!(mean_from_sky > 40.0, "the bottom of the frame is not sky: {mean_from_sky} from the sky's colour");
    let mean = ground.iter().copied().sum::<Vec3>() / ground.len() as f32;
    let spread = ground.iter().map(|c| (c.y - mean.y).abs()).sum::<f32>() / ground.len() as f32;
    assert!(spread > 2.0, "the terrain is lit and shaded, not flat: spread {spread}");
}

#[test]
fn a_frame_far_from_the_origin_matches_the_same_world_at_the_origin() {
    // The same sphere and camera, shifted by a million voxels: f32 world positions would jitter
    // and crack there; camera-relative drawing of chunk-local meshes must not.
    let frame = |offset: f64| {
        let density = strata::density::params::DensityParams::parse(&format!("sphere:radius=40,x={offset}"), 0).unwrap();
        let camera = Camera { position: DVec3::new(offset + 23.7, 31.3, 75.1), yaw: -0.3, pitch: -0.35, ..Camera::default() };
        let options = SceneOptions {
            density,
            layout: Some(RingLayout { radius: 3, below: 2, above: 1, coarse_levels: 0 }),
            camera: Some(camera),
            ..SceneOptions::default()
        };
        render(options, 256, 160).1
    };
    // A multiple of the surface-detail period (2048), so the two worlds are the same.
    let (near, far) = (frame(0.0), frame(489.0 * 2048.0));
    let diff: Vec<u32> = near.iter().zip(&far).map(|(a, b)| u32::from(a.abs_diff(*b))).collect();
    let mean = diff.iter().sum::<u32>() as f64 / diff.len() as f64;
    let worst = diff.iter().copied().max().unwrap_or(0);
    let sphere_pixels = near.chunks(4).filter(|p| p[1] > p[2]).count();
    assert!(sphere_pixels > 2000, "the sphere fills part of the frame ({sphere_pixels} pixels)");
    eprintln!("far vs near frame: mean difference {mean:.4}, worst {worst}");
    assert!(mean < 0.05 && worst <= 4, "frames differ: mean {mean:.3}, worst {worst}");
}

#[test]
fn chunks_beyond_the_fog_are_left_out_without_changing_the_frame() {
    // A low camera over the default terrain: the ring's corners lie wholly in the fog.
    let gpu = common::gpu();
    let options = SceneOptions { layout: Some(RingLayout { radius: 5, below: 1, above: 1, coarse_levels: 0 }), ..SceneOptions::default() };
    let mut scene = Scene::new(&gpu, &options);
    scene.camera.pitch = -0.05;
    let culled = scene.render_headless(&gpu, 320, 180).expect("frame renders");
    let with_fog_culling = scene.last_frame;
    scene.renderer.look.cull_fogged = false;
    let drawn = scene.render_headless(&gpu, 320, 180).expect("frame renders");
    let all = scene.last_frame;
    assert!(
        all.chunks_drawn > with_fog_culling.chunks_drawn,
        "some chunks lie beyond the fog ({} vs {})",
        all.chunks_drawn,
        with_fog_culling.chunks_drawn
    );
    let worst = culled.iter().zip(&drawn).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
    assert!(worst <= 1, "leaving them out changes no pixel by more than 1 ({worst})");
}

/// A compute entry point added to the terrain pass's own source: `material_weights` of each
/// (slope, height), as the fragment shader calls it.
const MATERIAL_PROBE: &str = "
@group(0) @binding(1) var<storage, read> probes: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read_write> probed: array<array<f32, 5>>;

@compute @workgroup_size(64)
fn probe_materials(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < arrayLength(&probes) {
        probed[id.x] = material_weights(probes[id.x].x, probes[id.x].y);
    }
}
";

/// `material_weights` in shaders/terrain.wgsl at each (slope, height), on lavapipe, with the
/// frame's rules packed as the renderer packs them.
fn shader_material_weights(rules: &MaterialRules, sea_level: f32, probes: &[[f32; 2]]) -> Vec<[f32; 5]> {
    use wgpu::util::DeviceExt;
    let gpu = common::gpu();
    let source = TERRAIN.source() + MATERIAL_PROBE;
    let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("material probe"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = compute_pipeline_in(&gpu.device, &module, "material probe", "probe_materials", &[]);
    let frame = FrameUniforms { rules: FrameUniforms::pack_rules(rules, Some(sea_level)), ..bytemuck::Zeroable::zeroed() };
    let frame = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("frame"),
        contents: bytemuck::bytes_of(&frame),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let input = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("probes"),
        contents: bytemuck::cast_slice(probes),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let output = storage_buffer(&gpu.device, "probed", (probes.len() * 5 * 4) as u64, wgpu::BufferUsages::COPY_SRC);
    let group = bind_buffers(&gpu.device, "material probe", &pipeline.get_bind_group_layout(0), &[&frame, &input, &output]);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups((probes.len() as u32).div_ceil(64), 1, 1);
    }
    gpu.queue.submit([encoder.finish()]);
    let weights = strata::gpu::readback::read_pod::<f32>(&gpu, &output, 0, probes.len() as u64 * 5).expect("the weights read back");
    gpu.errors.check().expect("no GPU errors");
    weights.chunks(5).map(|w| std::array::from_fn(|i| w[i])).collect()
}

#[test]
fn the_terrain_shader_chooses_materials_by_the_cpu_s_rules() {
    // The shipped rules, and rules whose every value differs from the others and from the
    // defaults, so that a parameter read in another's place, or a changed order of blends, shows.
    let distinct = MaterialRules {
        beach: 3.5,
        snow_line: 41.0,
        dirt_slope: 0.14,
        cliff_slope: 0.47,
        snow_slope: 0.26,
        height_blend: 9.0,
        slope_blend: 0.13,
    };
    let sea_level = -6.0;
    // Slopes from below flat to overhanging, heights from the sea floor to above the snow line,
    // each step a fraction of a blend's width, so every blend is crossed in many places.
    let probes: Vec<[f32; 2]> =
        (0..=440).flat_map(|s| (0..=760).map(move |h| [-0.2 + s as f32 * 0.005, -70.0 + h as f32 * 0.25])).collect();
    for rules in [MaterialRules::default(), distinct] {
        let gpu = shader_material_weights(&rules, sea_level, &probes);
        assert_eq!(gpu.len(), probes.len());
        let mut worst = 0.0f32;
        for (&[slope, height], shader) in probes.iter().zip(&gpu) {
            let cpu = rules.weights(slope, height, sea_level);
            let d = cpu.iter().zip(shader).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
            // Rounding alone (the GPU's division and fused multiply-adds) gave at most 3e-8 on lavapipe.
            assert!(d <= 1e-6, "{rules:?} at slope {slope}, height {height}: the shader gives {shader:?}, the CPU {cpu:?}");
            worst = worst.max(d);
        }
        eprintln!("{} probes: the shader's weights are within {worst:e} of the CPU's", probes.len());
    }
}
