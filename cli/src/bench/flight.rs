//! `strata bench flight`: a headless flight along a fixed path at a fixed simulated speed over
//! the default ring, each frame generating within the adaptive budget and rendering, timed from
//! the start of its work until the GPU has finished it.

use super::{median, percentile};
use crate::cli::{BenchArgs, CliError};
use glam::DVec3;
use std::time::Instant;
use strata::density::params::DensityParams;
use strata::gpu::Gpu;
use strata::render::Camera;
use strata::render::RenderTarget;
use strata::scene::{Scene, SceneOptions};
use strata::world::chunk::CHUNK_CELLS;

/// Simulated speed: chunks per second.
const SPEED_CHUNKS: f64 = 2.0;
const FRAME_DT: f64 = 1.0 / 60.0;

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let frames = args.frames;
    let (width, height) = (640, 360);
    let options = SceneOptions { density: *density, ..SceneOptions::default() };
    let t = Instant::now();
    let mut scene = Scene::new(&gpu, &options);
    let pipeline_create_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    scene.world.build_all(&gpu, scene.camera.position)?;
    let initial_fill_ms = t.elapsed().as_secs_f64() * 1e3;
    let target = RenderTarget::new(&gpu, width, height);
    println!(
        "bench flight: {frames} frames at {SPEED_CHUNKS} chunks/s ({:.0} voxels/s), ring radius {} ({} slots), {width}x{height}, adapter {}",
        SPEED_CHUNKS * f64::from(CHUNK_CELLS),
        options.layout.radius,
        options.layout.slot_count(),
        gpu.info.name
    );

    let render = |scene: &mut Scene| -> Result<(), CliError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        scene.render(&gpu, &mut encoder, &target);
        gpu.queue.submit([encoder.finish()]);
        gpu.wait()?;
        Ok(gpu.errors.check()?)
    };
    // The render alone, standing still: the frame time generation is budgeted against. Also
    // without the sea, and with the terrain in its materials' plain colours (no texture sampled,
    // what a slow GPU falls back to), to price the shading in the same run.
    let still = |scene: &mut Scene, textured: bool, sea: Option<f32>| -> Result<f64, CliError> {
        let look = scene.renderer.look;
        (scene.renderer.look.textured, scene.renderer.look.sea_level) = (textured, sea);
        let mut times = Vec::new();
        for _ in 0..20 {
            let t = Instant::now();
            render(scene)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        scene.renderer.look = look;
        Ok(median(&times))
    };
    let sea = scene.renderer.look.sea_level;
    let flat_ms = still(&mut scene, false, None)?;
    let unwatered_ms = still(&mut scene, true, None)?;
    let render_ms = still(&mut scene, true, sea)?;
    // Generation may add a quarter to a frame.
    scene.world.budget.headroom = 1.25;

    let start = scene.camera.position;
    let (stats0, mut last_ms) = (scene.world.stats, render_ms as f32);
    let (mut frame_ms, mut generated_per_frame, mut peak_memory, mut peak_queue) = (Vec::new(), Vec::new(), 0u64, 0usize);
    for i in 0..frames {
        let distance = SPEED_CHUNKS * f64::from(CHUNK_CELLS) * FRAME_DT * (i + 1) as f64;
        // Straight along +x at the start height, looking ahead and a little to the side.
        let camera = Camera { position: start + DVec3::new(distance, 0.0, 0.0), yaw: 1.2, pitch: -0.2, ..scene.camera };
        scene.camera = camera;
        let before = scene.world.stats.generated;
        let t = Instant::now();
        scene.world.budget.adapt(last_ms);
        scene.world.update(&gpu, camera.position, camera.forward())?;
        render(&mut scene)?;
        last_ms = (t.elapsed().as_secs_f64() * 1e3) as f32;
        frame_ms.push(f64::from(last_ms));
        generated_per_frame.push((scene.world.stats.generated - before) as f64);
        peak_memory = peak_memory.max(scene.world.memory().total());
        peak_queue = peak_queue.max(scene.world.queued());
    }
    let stats = scene.world.stats;
    let crossings = stats.crossings - stats0.crossings;
    let entered = stats.entered - stats0.entered;
    let (med, p95, p99) = (median(&frame_ms), percentile(&frame_ms, 0.95), percentile(&frame_ms, 0.99));
    let stall_frames = frame_ms.iter().filter(|&&m| m > 2.0 * med).count();
    let memory_mib = peak_memory as f64 / f64::from(1 << 20);
    let per_crossing = entered as f64 / crossings.max(1) as f64;
    let slab = options.layout.slab();
    println!("pipeline creation {pipeline_create_ms:.1} ms, initial fill {initial_fill_ms:.0} ms, render alone {render_ms:.1} ms/frame");
    println!(
        "render alone: textured with the sea {render_ms:.1} ms, without the sea {unwatered_ms:.1} ms, plain colours {flat_ms:.1} ms (the textures cost {:+.0} %, the sea {:+.0} %)",
        100.0 * (unwatered_ms / flat_ms - 1.0),
        100.0 * (render_ms / unwatered_ms - 1.0)
    );
    println!("frame time: median {med:.1} ms, p95 {p95:.1} ms, p99 {p99:.1} ms (p99/median {:.2})", p99 / med);
    println!("stall frames (> 2x median): {stall_frames} of {frames} ({:.2}%)", 100.0 * stall_frames as f64 / frames as f64);
    println!(
        "chunks: {entered} entered over {crossings} crossings = {per_crossing:.1} per crossing (one slab is {slab}); {} generated on the GPU, {} skipped as sky; at most {} generated in a frame, peak queue {peak_queue}, {} left",
        stats.generated - stats0.generated,
        stats.skipped - stats0.skipped,
        generated_per_frame.iter().copied().fold(0.0, f64::max),
        scene.world.queued()
    );
    println!("GPU memory (world): peak {memory_mib:.1} MiB");
    if args.json {
        let json = serde_json::json!({
            "adapter": gpu.info.name,
            "frames": frames,
            "resolution": [width, height],
            "ring_radius": options.layout.radius,
            "slots": options.layout.slot_count(),
            "speed_chunks_per_s": SPEED_CHUNKS,
            "pipeline_create_ms": pipeline_create_ms,
            "initial_fill_ms": initial_fill_ms,
            "render_only_ms": render_ms,
            "render_only_no_sea_ms": unwatered_ms,
            "render_only_plain_ms": flat_ms,
            "frame_ms_median": med,
            "frame_ms_p95": p95,
            "frame_ms_p99": p99,
            "stall_frames": stall_frames,
            "chunks_entered": entered,
        "chunks_generated": stats.generated - stats0.generated,
            "chunks_skipped": stats.skipped - stats0.skipped,
            "crossings": crossings,
            "chunks_per_crossing": per_crossing,
            "slab_chunks": slab,
            "queue_at_end": scene.world.queued(),
            "gpu_memory_mib": memory_mib,
        });
        println!("{json}");
    }
    Ok(())
}
