//! `strata bench world`: saving and opening worlds. Radius-8 dabs at chunk corners edit 100 and
//! 1000 chunks through the GPU brush; each world is saved (flushed, encoded, written atomically
//! with fsync) and opened (read, every byte checked) five times, medians reported, with the file
//! bytes per edited chunk. Then a drag and a flight are timed frame by frame with an autosave
//! started every 20 frames, against the same frames without it.

use super::{median, percentile};
use crate::cli::{BenchArgs, CliError};
use glam::DVec3;
use std::time::Instant;
use strata::density::params::DensityParams;
use strata::edit::brush::{BRUSH_RATE, Brush, BrushMode, BrushShape, Dab};
use strata::edit::script::flush_all;
use strata::edit::store::EditStore;
use strata::gpu::Gpu;
use strata::material::Material;
use strata::render::RenderTarget;
use strata::save::file::{self, FileSave};
use strata::save::saver::{Saver, StartWrite};
use strata::save::{SavedMarks, Snapshot};
use strata::scene::{Scene, SceneOptions};
use strata::world::chunk::CHUNK_CELLS;

const RADIUS: f32 = 8.0;
const REPEATS: usize = 5;
const FRAMES: usize = 120;
const AUTOSAVE_EVERY: usize = 20;

fn dig(centre: DVec3, amount: f32) -> Dab {
    Dab {
        brush: Brush { mode: BrushMode::Dig, shape: BrushShape::Sphere, radius: RADIUS, ..Brush::default() },
        centre,
        amount,
        plane: None,
        material: Material::Auto,
    }
}

/// A corner where 8 chunks meet, `i` steps of two chunks along a grid, on the ground.
fn corner(density: &DensityParams, i: usize) -> DVec3 {
    let cells = f64::from(CHUNK_CELLS);
    let side = 16;
    let (x, z) = (((i % side) as f64 - 8.0) * 2.0 * cells, ((i / side) as f64 - 8.0) * 2.0 * cells);
    let ground = f64::from(density.ground_level(x as f32, z as f32).unwrap_or(0));
    DVec3::new(x, (ground / cells).round() * cells, z)
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let dir = std::env::temp_dir().join(format!("strata-bench-world-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Write { path: dir.display().to_string(), reason: e.to_string() })?;
    println!("bench world: radius-{RADIUS} dabs at chunk corners, saves to {} (fsync), adapter {}", dir.display(), gpu.info.name);
    let mut scene = Scene::new(&gpu, &SceneOptions { density: *density, ..SceneOptions::default() });
    let mut sizes = Vec::new();
    let mut dabs = 0;
    for target in [100, 1000] {
        while scene.world.edits.store().len() < target {
            strata::edit::script::dab_waiting(&gpu, &mut scene.world.edits, &dig(corner(density, dabs), 2.0))?;
            dabs += 1;
            flush_all(&gpu, &mut scene.world.edits)?;
        }
        let store = scene.world.edits.store();
        let path = dir.join(format!("w{target}.strata"));
        let (mut save_ms, mut load_ms, mut bytes) = (Vec::new(), Vec::new(), 0);
        for _ in 0..REPEATS {
            let t = Instant::now();
            let encoded = Snapshot::new(density, store, strata::save::format::CameraPose::of(&scene.camera), Brush::default()).encode()?;
            file::write_atomic(&path, &encoded)?;
            save_ms.push(t.elapsed().as_secs_f64() * 1e3);
            bytes = encoded.len();
            let t = Instant::now();
            let opened = file::read(&path)?;
            let _store = EditStore::from_chunks(opened.chunks);
            load_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let chunks = store.len();
        println!(
            "{chunks} edited chunks: save median {:.1} ms, open median {:.1} ms, {bytes} bytes ({:.0} bytes per chunk)",
            median(&save_ms),
            median(&load_ms),
            bytes as f64 / chunks as f64
        );
        sizes.push(serde_json::json!({
            "chunks": chunks, "bytes": bytes, "bytes_per_chunk": bytes as f64 / chunks as f64,
            "save_ms_median": median(&save_ms), "open_ms_median": median(&load_ms),
        }));
    }
    // One dab's chunks alone, for the size per touched chunk.
    let mut one = Scene::new(&gpu, &SceneOptions { density: *density, ..SceneOptions::default() });
    let d = dig(corner(density, 0), 2.0);
    one.world.dab(&gpu, &d)?;
    flush_all(&gpu, &mut one.world.edits)?;
    let one_bytes = one.world.edits.store().bytes();
    let per_touched = one_bytes as f64 / d.chunks().len() as f64;
    println!("one radius-{RADIUS} dab: {} chunks touched, {per_touched:.0} bytes of patch per chunk", d.chunks().len());

    // Frames with and without autosaves: a drag at the first corner, then a flight.
    let (width, height) = (640, 360);
    let render_target = RenderTarget::new(&gpu, width, height);
    let home = corner(density, 0);
    scene.camera.position = home + DVec3::new(-30.0, 28.0, 30.0);
    scene.camera.yaw = 45f32.to_radians();
    scene.camera.pitch = -32f32.to_radians();
    scene.world.build_all(&gpu, scene.camera.position)?;
    let path = dir.join("autosave.strata");
    let mut saver: Saver<FileSave> = Saver::new(SavedMarks::default());
    let mut autosaves = 0;
    let mut run_frames = |scene: &mut Scene, autosave: bool, flying: bool| -> Result<Vec<f64>, CliError> {
        let mut times = Vec::with_capacity(FRAMES);
        scene.world.edits.begin_stroke();
        for f in 0..FRAMES {
            let t = Instant::now();
            if flying {
                scene.camera.position.x += 2.0 * f64::from(CHUNK_CELLS) / 60.0;
            } else {
                let along = (f as f64 / FRAMES as f64 * std::f64::consts::TAU).sin() * 12.0;
                scene.world.dab(&gpu, &dig(home + DVec3::new(along, 0.0, 0.0), BRUSH_RATE / 60.0))?;
            }
            if autosave && f % AUTOSAVE_EVERY == 0 {
                let (camera, brush) = (scene.camera, Brush::default());
                let target = path.clone();
                let start: StartWrite<FileSave> = Box::new(move |world, _| {
                    let s = Snapshot::of(world, &camera, &brush);
                    let bytes = s.encode().map_err(|e| e.to_string())?;
                    Ok((FileSave::start(target, bytes), s.revisions))
                });
                autosaves += usize::from(saver.request(&mut scene.world, &gpu, start));
            }
            if let Some(Err(reason)) = saver.update(&scene.world) {
                return Err(CliError::Write { path: path.display().to_string(), reason });
            }
            let (position, forward) = (scene.camera.position, scene.camera.forward());
            scene.world.update(&gpu, position, forward)?;
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            scene.render(&gpu, &mut encoder, &render_target);
            gpu.queue.submit([encoder.finish()]);
            gpu.wait()?;
            gpu.errors.check()?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        scene.world.edits.end_stroke();
        Ok(times)
    };
    let mut phases = Vec::new();
    for (name, flying) in [("drag", false), ("flight", true)] {
        // Each run starts from the same place with the ring built, so the two are alike.
        let start = scene.camera.position;
        scene.world.build_all(&gpu, start)?;
        let plain = run_frames(&mut scene, false, flying)?;
        scene.camera.position = start;
        scene.world.build_all(&gpu, start)?;
        let saving = run_frames(&mut scene, true, flying)?;
        scene.camera.position = start;
        let (m, worst) = (median(&plain), saving.iter().copied().fold(0.0, f64::max));
        println!(
            "{name}: {FRAMES} frames, median {m:.1} ms without autosave; with one every {AUTOSAVE_EVERY} frames median {:.1} ms, p99 {:.1} ms, worst {worst:.1} ms ({:.2}× the median without)",
            median(&saving),
            percentile(&saving, 0.99),
            worst / m
        );
        phases.push(serde_json::json!({
            "phase": name, "frames": FRAMES, "median_ms": m, "median_ms_autosaving": median(&saving),
            "p99_ms_autosaving": percentile(&saving, 0.99), "worst_ms_autosaving": worst, "worst_over_median": worst / m,
        }));
    }
    println!("{autosaves} autosaves started during the timed frames");
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        let json = serde_json::json!({
            "adapter": gpu.info.name,
            "worlds": sizes,
            "one_dab_chunks": d.chunks().len(),
            "one_dab_bytes_per_chunk": per_touched,
            "autosave_frames": phases,
            "autosaves": autosaves,
        });
        println!("{json}");
    }
    Ok(())
}
