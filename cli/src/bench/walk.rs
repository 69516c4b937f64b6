//! `strata bench walk`: a headless walk over the default terrain, turning slowly, digging ahead
//! of the walker for half a second every three seconds; each frame updates the world, steps the
//! walker against the world's density probe and renders, timed until the GPU has finished it.

use super::{median, percentile};
use crate::cli::{BenchArgs, CliError};
use glam::{DVec3, Vec2, Vec3};
use std::time::Instant;
use strata::density::params::DensityParams;
use strata::edit::brush::{Brush, BrushMode, Dab};
use strata::gpu::Gpu;
use strata::material::Material;
use strata::motion::{EYE_HEIGHT, MotionInput, MotionMode, WorldMotion};
use strata::render::RenderTarget;
use strata::scene::{Scene, SceneOptions};

const FRAME_DT: f32 = 1.0 / 60.0;

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let frames = args.frames;
    let (width, height) = (640, 360);
    let options = SceneOptions { density: *density, ..SceneOptions::default() };
    let mut scene = Scene::new(&gpu, &options);
    let p = scene.camera.position;
    let ground = density.ground_level(p.x as f32, p.z as f32).map_or(p.y - EYE_HEIGHT, f64::from);
    scene.camera.position = DVec3::new(p.x, ground + 1.0 + EYE_HEIGHT, p.z);
    scene.camera.pitch = -0.25;
    scene.world.build_all(&gpu, scene.camera.position)?;
    let target = RenderTarget::new(&gpu, width, height);
    let mut motion = WorldMotion::new(24.0);
    motion.controller.set_mode(MotionMode::Walk);
    println!("bench walk: {frames} frames, ring radius {}, {width}x{height}, adapter {}", scene.world.layout.radius, gpu.info.name);

    let (mut frame_ms, mut step_us) = (Vec::new(), Vec::new());
    let (mut waiting, mut grounded, mut walked, mut dabs) = (0, 0, 0.0, 0);
    let mut last_ms = 16.0;
    for i in 0..frames {
        let t = Instant::now();
        scene.world.budget.adapt(last_ms);
        let camera = scene.camera;
        scene.world.update(&gpu, camera.position, camera.forward())?;
        // Dig for half a second every three, ahead of the walker and out of its reach (a dab
        // the body touches makes it wait for the dab's readback).
        let digging = i % 180 >= 150;
        if digging {
            if !scene.world.edits.is_stroking() {
                scene.world.edits.begin_stroke();
            }
            let ahead = camera.forward().with_y(0.0).normalize_or_zero().as_dvec3() * 12.0;
            let centre = camera.position - DVec3::Y * EYE_HEIGHT + ahead;
            let dab = Dab {
                brush: Brush { mode: BrushMode::Dig, radius: 4.0, ..Brush::default() },
                centre,
                amount: 1.5,
                plane: None,
                material: Material::Auto,
            };
            scene.world.dab(&gpu, &dab)?;
            dabs += 1;
        } else {
            scene.world.edits.end_stroke();
        }
        let input = MotionInput { movement: Vec3::Z, turn: Vec2::new(0.003, 0.0), jump: i % 240 == 120, ..MotionInput::default() };
        let before = scene.camera.position;
        let s = Instant::now();
        motion.step(&gpu, &mut scene.world, &mut scene.camera, &input, FRAME_DT);
        step_us.push(s.elapsed().as_secs_f64() * 1e6);
        walked += (scene.camera.position - before).with_y(0.0).length();
        waiting += usize::from(motion.controller.is_waiting());
        grounded += usize::from(motion.controller.is_grounded());
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        scene.render(&gpu, &mut encoder, &target);
        gpu.queue.submit([encoder.finish()]);
        gpu.finish()?;
        last_ms = (t.elapsed().as_secs_f64() * 1e3) as f32;
        frame_ms.push(f64::from(last_ms));
    }
    let (med, p95, p99) = (median(&frame_ms), percentile(&frame_ms, 0.95), percentile(&frame_ms, 0.99));
    let (step_med, step_p99) = (median(&step_us), percentile(&step_us, 0.99));
    println!("frame time: median {med:.1} ms, p95 {p95:.1} ms, p99 {p99:.1} ms (p99/median {:.2})", p99 / med);
    println!("walker step: median {step_med:.0} µs, p99 {step_p99:.0} µs (the density probe on the CPU, collisions included)");
    println!(
        "walked {walked:.0} voxels; on the ground {grounded} of {frames} frames; waited for ground {waiting} frames; {dabs} dabs dug ahead"
    );
    if args.json {
        let json = serde_json::json!({
            "adapter": gpu.info.name,
            "frames": frames,
            "frame_ms_median": med,
            "frame_ms_p95": p95,
            "frame_ms_p99": p99,
            "step_us_median": step_med,
            "step_us_p99": step_p99,
            "walked_voxels": walked,
            "grounded_frames": grounded,
            "waiting_frames": waiting,
            "dabs": dabs,
        });
        println!("{json}");
    }
    Ok(())
}
