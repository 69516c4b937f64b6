//! `strata bench edit`: radius-8 strokes at a corner where 8 chunks meet, over the default ring.
//! Each is timed from the dab until its re-meshed chunks are ready to draw (brush passes, counts,
//! placement and emit all finished on the GPU); then a drag is timed frame by frame with the
//! render, as a person sculpting sees it.

use super::{median, percentile};
use crate::cli::{BenchArgs, CliError};
use glam::DVec3;
use std::time::Instant;
use strata::density::params::DensityParams;
use strata::edit::brush::{BRUSH_RATE, Brush, BrushMode, BrushShape, Dab};
use strata::gpu::Gpu;
use strata::material::Material;
use strata::render::RenderTarget;
use strata::scene::{Scene, SceneOptions};
use strata::world::chunk::CHUNK_CELLS;

const RADIUS: f32 = 8.0;
const STROKES: usize = 40;
const DRAG_FRAMES: usize = 90;
const FRAME_DT: f32 = 1.0 / 60.0;

/// The chunk corner near the origin closest to the terrain surface.
fn corner_on_surface(density: &DensityParams) -> DVec3 {
    let cells = f64::from(CHUNK_CELLS);
    let mut best = (f64::INFINITY, DVec3::ZERO);
    for i in -3..=3 {
        for j in -3..=3 {
            let (x, z) = (f64::from(i) * cells, f64::from(j) * cells);
            let Some(ground) = density.ground_level(x as f32, z as f32) else { continue };
            let y = (f64::from(ground) / cells).round() * cells;
            let off = (f64::from(ground) - y).abs();
            if off < best.0 {
                best = (off, DVec3::new(x, y, z));
            }
        }
    }
    best.1
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let (width, height) = (640, 360);
    let corner = corner_on_surface(density);
    let options = SceneOptions { density: *density, ..SceneOptions::default() };
    let t = Instant::now();
    let mut scene = Scene::new(&gpu, &options);
    let pipeline_create_ms = t.elapsed().as_secs_f64() * 1e3;
    // Look at the corner from above and to the side.
    scene.camera.position = corner + DVec3::new(-30.0, 28.0, 30.0);
    scene.camera.yaw = 45f32.to_radians();
    scene.camera.pitch = -32f32.to_radians();
    scene.world.build_all(&gpu, scene.camera.position)?;
    let (position, forward) = (scene.camera.position, scene.camera.forward());
    println!(
        "bench edit: {STROKES} radius-{RADIUS} strokes at the chunk corner {corner} (8 chunks), then a {DRAG_FRAMES}-frame drag at {width}x{height}; ring radius {}, adapter {}",
        scene.world.layout.radius, gpu.info.name
    );
    let brush = |mode| Brush { mode, shape: BrushShape::Sphere, radius: RADIUS, ..Brush::default() };
    let mut edit_ms = Vec::new();
    let mut brush_ms = Vec::new();
    let mut touched = 0;
    for i in 0..STROKES + 3 {
        // Dig and raise in turn so the ground stays near the corner.
        let mode = if i % 2 == 0 { BrushMode::Dig } else { BrushMode::Raise };
        let dab = Dab { brush: brush(mode), centre: corner, amount: 2.0, plane: None, material: Material::Auto };
        let t = Instant::now();
        scene.world.edits.begin_stroke();
        scene.world.dab(&gpu, &dab)?;
        scene.world.edits.end_stroke();
        gpu.wait()?;
        let brushed = t.elapsed().as_secs_f64() * 1e3;
        while !scene.world.is_complete() {
            scene.world.update(&gpu, position, forward)?;
            gpu.wait()?;
        }
        // Waited for: the emit the last update submitted.
        gpu.wait()?;
        gpu.errors.check()?;
        // The first strokes warm up (first-use allocations); they are not counted.
        if i >= 3 {
            edit_ms.push(t.elapsed().as_secs_f64() * 1e3);
            brush_ms.push(brushed);
        }
        touched = dab.chunks().len();
        strata::edit::script::settle(&gpu, &mut scene.world.edits)?;
    }
    let target = RenderTarget::new(&gpu, width, height);
    let frame = |scene: &mut Scene, dab: Option<Dab>| -> Result<f64, CliError> {
        let t = Instant::now();
        if let Some(d) = dab {
            scene.world.dab(&gpu, &d)?;
        }
        scene.world.update(&gpu, position, forward)?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        scene.render(&gpu, &mut encoder, &target);
        gpu.queue.submit([encoder.finish()]);
        gpu.wait()?;
        gpu.errors.check()?;
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let still: Vec<f64> = (0..20).map(|_| frame(&mut scene, None)).collect::<Result<_, _>>()?;
    let mut dragging = Vec::new();
    let mut behind = 0;
    scene.world.edits.begin_stroke();
    for f in 0..DRAG_FRAMES {
        // Along the chunk border in x and back, digging at the default rate.
        let along = (f as f64 / DRAG_FRAMES as f64 * std::f64::consts::TAU).sin() * 12.0;
        let dab = Dab {
            brush: brush(BrushMode::Dig),
            centre: corner + DVec3::new(along, 0.0, 0.0),
            amount: BRUSH_RATE * FRAME_DT,
            plane: None,
            material: Material::Auto,
        };
        dragging.push(frame(&mut scene, Some(dab))?);
        // Visible in the next frame: every chunk the dab touched went into this frame's batch.
        behind += usize::from(scene.world.remesh_waiting() > 0);
    }
    scene.world.edits.end_stroke();
    let (med, p95) = (median(&edit_ms), percentile(&edit_ms, 0.95));
    let (drag_med, still_med) = (median(&dragging), median(&still));
    println!("pipeline creation (world, editor and renderer) {pipeline_create_ms:.1} ms");
    println!(
        "stroke to re-meshed chunks ready: median {med:.2} ms, p95 {p95:.2} ms, brush passes alone median {:.2} ms; {touched} chunks touched",
        median(&brush_ms)
    );
    println!(
        "frame while dragging: median {drag_med:.1} ms vs {still_med:.1} ms standing still ({:+.1} ms); {behind} of {DRAG_FRAMES} frames left a touched chunk waiting for a later batch",
        drag_med - still_med
    );
    if args.json {
        let json = serde_json::json!({
            "adapter": gpu.info.name,
            "radius": RADIUS,
            "strokes": STROKES,
            "chunks_touched": touched,
            "pipeline_create_ms": pipeline_create_ms,
            "edit_ms_median": med,
            "edit_ms_p95": p95,
            "brush_ms_median": median(&brush_ms),
            "frame_ms_median_while_editing": drag_med,
            "frame_ms_median_still": still_med,
            "drag_frames": DRAG_FRAMES,
            "drag_frames_behind": behind,
        });
        println!("{json}");
    }
    Ok(())
}
