//! `strata bench flight`: a headless flight along a fixed path at a fixed simulated speed, each
//! frame generating within the adaptive budget and rendering, timed from the start of its work
//! until the GPU has finished it. It flies three times in one run: with the levels of detail (the
//! default view, to the horizon, at the standard and the fine quality) and without them (the
//! full-detail radius-8 ring alone), so they compare as ratios on one machine.

use super::{median, percentile};
use crate::cli::{BenchArgs, CliError};
use glam::DVec3;
use std::time::Instant;
use strata::density::params::DensityParams;
use strata::export::ExportMesh;
use strata::gpu::Gpu;
use strata::render::Camera;
use strata::render::RenderTarget;
use strata::scene::{Scene, SceneOptions};
use strata::world::chunk::CHUNK_CELLS;
use strata::world::ring::RingLayout;
use strata::world::{FINE_BINDING, Quality};

/// Simulated speed: full-detail chunks per second.
const SPEED_CHUNKS: f64 = 2.0;
const FRAME_DT: f64 = 1.0 / 60.0;

/// What one flight measured.
struct Flight {
    name: &'static str,
    layout: RingLayout,
    view_distance: f32,
    pipeline_create_ms: f64,
    initial_fill_ms: f64,
    /// The fill as the app shows it (coarsest first, stand-ins dissolving out): until the whole
    /// view is drawn, and until every chunk is built and every fade done (ms).
    shown_fill_ms: (f64, f64),
    /// Pixels a cell of each coarse level spans where that level begins, on a 1920×1080 view.
    cell_px: Vec<f64>,
    resident_triangles: u64,
    resident_chunks: usize,
    /// Open edges inside the drawn world after the fill and after the flight (cracks).
    cracks: (usize, usize),
    /// Frames checked for cracks during the flight, and the most open edges one of them drew.
    cracks_flying: (usize, usize),
    render_ms: f64,
    unwatered_ms: f64,
    flat_ms: f64,
    frame_ms: Vec<f64>,
    generated_per_frame: Vec<f64>,
    peak_memory: u64,
    peak_queue: usize,
    entered: u64,
    crossings: u64,
    generated: u64,
    skipped: u64,
    /// Moves drawn whole (swapped in together), and waits for one let go.
    swaps: u64,
    let_go: u64,
    queue_at_end: usize,
}

/// Fills a new scene's view as the app does, the fade at the app's: milliseconds until the
/// whole view is drawn (coarse), and until it is complete.
fn fill_as_shown(gpu: &Gpu, options: &SceneOptions) -> Result<(f64, f64), CliError> {
    let mut scene = Scene::new(gpu, options);
    scene.world.fade_seconds = strata::app::LEVEL_FADE_SECONDS;
    let (position, forward) = (scene.camera.position, scene.camera.forward());
    let t = Instant::now();
    let mut covered = None;
    while !scene.world.is_complete() {
        if t.elapsed().as_secs() > 600 {
            return Err(CliError::Bench("the view did not fill within 10 minutes".into()));
        }
        scene.world.set_clock(t.elapsed().as_secs_f64());
        scene.world.budget.chunks = scene.world.budget.max_chunks;
        scene.world.update(gpu, position, forward)?;
        gpu.wait()?;
        if covered.is_none() && scene.world.is_covered() {
            covered = Some(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let complete = t.elapsed().as_secs_f64() * 1e3;
    Ok((covered.unwrap_or(complete), complete))
}

/// Pixels a cell of each coarse level spans on a 1920×1080 view, at the camera's field of view,
/// where the level begins: the nearest horizontal distance from the camera to the finer box.
fn projected_cells(scene: &Scene) -> Vec<f64> {
    let Some(shells) = scene.world.shells() else { return Vec::new() };
    let p = scene.camera.position;
    let focal = 540.0 / (f64::from(scene.camera.fov_y) / 2.0).tan();
    (1..shells.levels())
        .map(|level| {
            let (lo, hi) = shells.bounds(level - 1);
            let size = f64::from(CHUNK_CELLS << (level - 1));
            let (x0, x1, z0, z1) = (f64::from(lo.x) * size, f64::from(hi.x + 1) * size, f64::from(lo.z) * size, f64::from(hi.z + 1) * size);
            let nearest = (p.x - x0).min(x1 - p.x).min(p.z - z0).min(z1 - p.z).max(1.0);
            f64::from(1u32 << level) / nearest * focal
        })
        .collect()
}

/// Cracks in what the world draws now: welded, its open edges inside the coarsest box of the
/// shells the drawn meshes tile.
fn cracks(gpu: &Gpu, scene: &Scene) -> Result<usize, CliError> {
    let mesh = ExportMesh::weld(&scene.world.resident_meshes(gpu)?);
    Ok(scene.world.drawn_shells().map_or(0, |s| mesh.open_edges_inside(s).len()))
}

/// Every how many frames the flight welds what is drawn and counts its cracks (a weld of the
/// default view takes seconds, outside the timed frame). Level-0 crossings come every 30
/// frames, so the checks fall at six phases of them.
const CRACK_CHECK_FRAMES: usize = 25;

fn fly(gpu: &Gpu, density: &DensityParams, name: &'static str, layout: RingLayout, frames: usize) -> Result<Flight, CliError> {
    let (width, height) = (640, 360);
    let options = SceneOptions { density: *density, layout: Some(layout), ..SceneOptions::default() };
    let t = Instant::now();
    let mut scene = Scene::new(gpu, &options);
    let pipeline_create_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    scene.world.build_all(gpu, scene.camera.position)?;
    let initial_fill_ms = t.elapsed().as_secs_f64() * 1e3;
    let shown_fill_ms = fill_as_shown(gpu, &options)?;
    let cell_px = projected_cells(&scene);
    let resident_triangles = scene.world.triangles();
    let resident_chunks = scene.world.meshes().count();
    let cracks_filled = cracks(gpu, &scene)?;
    let target = RenderTarget::new(gpu, width, height);

    let render = |scene: &mut Scene| -> Result<(), CliError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        scene.render(gpu, &mut encoder, &target);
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
    let mut cracks_flying = (0, 0);
    for i in 0..frames {
        let distance = SPEED_CHUNKS * f64::from(CHUNK_CELLS) * FRAME_DT * (i + 1) as f64;
        // Straight along +x at the start height, looking ahead and a little to the side.
        let camera = Camera { position: start + DVec3::new(distance, 0.0, 0.0), yaw: 1.2, pitch: -0.2, ..scene.camera };
        scene.camera = camera;
        let before = scene.world.stats.generated;
        let t = Instant::now();
        scene.world.budget.adapt(last_ms);
        scene.world.update(gpu, camera.position, camera.forward())?;
        render(&mut scene)?;
        last_ms = (t.elapsed().as_secs_f64() * 1e3) as f32;
        frame_ms.push(f64::from(last_ms));
        generated_per_frame.push((scene.world.stats.generated - before) as f64);
        peak_memory = peak_memory.max(scene.world.memory().total());
        peak_queue = peak_queue.max(scene.world.queued());
        if i % CRACK_CHECK_FRAMES == CRACK_CHECK_FRAMES - 1 {
            cracks_flying = (cracks_flying.0 + 1, cracks_flying.1.max(cracks(gpu, &scene)?));
        }
    }
    let queue_at_end = scene.world.queued();
    let stats = scene.world.stats;
    // Where the flight ended, once everything it asked for is built.
    scene.world.build_all(gpu, scene.camera.position)?;
    let cracks_flown = cracks(gpu, &scene)?;
    Ok(Flight {
        name,
        layout,
        view_distance: scene.world.reach(),
        pipeline_create_ms,
        initial_fill_ms,
        shown_fill_ms,
        cell_px,
        resident_triangles,
        resident_chunks,
        cracks: (cracks_filled, cracks_flown),
        cracks_flying,
        render_ms,
        unwatered_ms,
        flat_ms,
        frame_ms,
        generated_per_frame,
        peak_memory,
        peak_queue,
        entered: stats.entered - stats0.entered,
        crossings: stats.crossings - stats0.crossings,
        generated: stats.generated - stats0.generated,
        skipped: stats.skipped - stats0.skipped,
        swaps: stats.swaps - stats0.swaps,
        let_go: stats.let_go - stats0.let_go,
        queue_at_end,
    })
}

impl Flight {
    fn mib(&self) -> f64 {
        self.peak_memory as f64 / f64::from(1 << 20)
    }

    fn print(&self) {
        let f = &self.frame_ms;
        let (med, p95, p99) = (median(f), percentile(f, 0.95), percentile(f, 0.99));
        let stalls = f.iter().filter(|&&m| m > 2.0 * med).count();
        let l = self.layout;
        println!(
            "{}: radius {} with {} coarse levels ({} slots), view distance {:.0} voxels",
            self.name,
            l.radius,
            l.coarse_levels,
            l.slot_count(),
            self.view_distance
        );
        println!(
            "  pipeline creation {:.1} ms, fill to the horizon {:.0} ms: {} chunks with {} triangles resident, {} cracks (open edges inside the view; {} after the flight)",
            self.pipeline_create_ms, self.initial_fill_ms, self.resident_chunks, self.resident_triangles, self.cracks.0, self.cracks.1
        );
        println!(
            "  while flying: at most {} cracks in the {} frames checked (one in {CRACK_CHECK_FRAMES}); {} moves drawn whole, {} waits for one let go",
            self.cracks_flying.1, self.cracks_flying.0, self.swaps, self.let_go
        );
        println!(
            "  filled as the app shows it (coarsest first, levels dissolving in): the whole view drawn at {:.0} ms, complete at {:.0} ms",
            self.shown_fill_ms.0, self.shown_fill_ms.1
        );
        if !self.cell_px.is_empty() {
            let cells: Vec<String> = self.cell_px.iter().enumerate().map(|(l, px)| format!("level {} {px:.1} px", l + 1)).collect();
            println!("  a coarse cell where its level begins (1920x1080, the camera's 60 degrees): {}", cells.join(", "));
        }
        println!(
            "  render alone: textured with the sea {:.1} ms, without the sea {:.1} ms, plain colours {:.1} ms",
            self.render_ms, self.unwatered_ms, self.flat_ms
        );
        println!(
            "  frame time: median {med:.1} ms, p95 {p95:.1} ms, p99 {p99:.1} ms (p99/median {:.2}); {stalls} stall frames (> 2x median) of {}",
            p99 / med,
            f.len()
        );
        println!(
            "  chunks: {} entered over {} crossings; {} generated on the GPU, {} skipped (empty or buried); at most {} generated in a frame, peak queue {}, {} left at the end",
            self.entered,
            self.crossings,
            self.generated,
            self.skipped,
            self.generated_per_frame.iter().copied().fold(0.0, f64::max),
            self.peak_queue,
            self.queue_at_end
        );
        println!("  GPU memory (world): peak {:.1} MiB", self.mib());
    }

    fn json(&self) -> serde_json::Value {
        let f = &self.frame_ms;
        serde_json::json!({
            "radius": self.layout.radius,
            "coarse_levels": self.layout.coarse_levels,
            "slots": self.layout.slot_count(),
            "view_distance": self.view_distance,
            "pipeline_create_ms": self.pipeline_create_ms,
            "initial_fill_ms": self.initial_fill_ms,
            "whole_view_drawn_ms": self.shown_fill_ms.0,
            "shown_fill_complete_ms": self.shown_fill_ms.1,
            "coarse_cell_px_1080p": self.cell_px,
            "resident_chunks": self.resident_chunks,
            "resident_triangles": self.resident_triangles,
            "cracks_after_fill": self.cracks.0,
            "cracks_after_flight": self.cracks.1,
            "frames_checked_for_cracks": self.cracks_flying.0,
            "cracks_while_flying_max": self.cracks_flying.1,
            "moves_swapped_whole": self.swaps,
            "swap_waits_let_go": self.let_go,
            "render_only_ms": self.render_ms,
            "render_only_no_sea_ms": self.unwatered_ms,
            "render_only_plain_ms": self.flat_ms,
            "frame_ms_median": median(f),
            "frame_ms_p95": percentile(f, 0.95),
            "frame_ms_p99": percentile(f, 0.99),
            "chunks_entered": self.entered,
            "chunks_generated": self.generated,
            "chunks_skipped": self.skipped,
            "crossings": self.crossings,
            "queue_at_end": self.queue_at_end,
            "gpu_memory_mib": self.mib(),
        })
    }
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let auto = Quality::for_adapter(&gpu.info, "", &gpu.device.limits());
    println!(
        "bench flight: {} frames at {SPEED_CHUNKS} chunks/s ({:.0} voxels/s), 640x360, adapter {} (quality=auto picks {} here)",
        args.frames,
        SPEED_CHUNKS * f64::from(CHUNK_CELLS),
        gpu.info.name,
        auto.name()
    );
    let on = fly(&gpu, density, "levels on, standard quality", Quality::Standard.layout(), args.frames)?;
    on.print();
    let fine = if Quality::Fine.fits(&gpu.device.limits()) {
        let fine = fly(&gpu, density, "levels on, fine quality", Quality::Fine.layout(), args.frames)?;
        fine.print();
        Some(fine)
    } else {
        println!(
            "levels on, fine quality: not flown, its meshes need a {} MiB storage binding and this device binds {} MiB",
            FINE_BINDING >> 20,
            strata::gpu::binding_room(&gpu.device.limits()) >> 20
        );
        None
    };
    let off = fly(&gpu, density, "levels off", RingLayout { radius: 8, below: 3, above: 3, coarse_levels: 0 }, args.frames)?;
    off.print();
    let ratio = |a: f64, b: f64| a / b.max(1e-9);
    println!(
        "levels on / off: view distance {:.1}x, resident triangles {:.2}x, GPU memory {:.2}x, fill time {:.2}x, median frame {:.2}x",
        ratio(f64::from(on.view_distance), f64::from(off.view_distance)),
        ratio(on.resident_triangles as f64, off.resident_triangles as f64),
        ratio(on.mib(), off.mib()),
        ratio(on.initial_fill_ms, off.initial_fill_ms),
        ratio(median(&on.frame_ms), median(&off.frame_ms)),
    );
    let largest = |f: &Flight| f.cell_px.iter().copied().fold(0.0, f64::max);
    if let Some(fine) = &fine {
        println!(
            "fine / standard: largest coarse cell {:.1} / {:.1} px, view distance {:.2}x, resident triangles {:.2}x, GPU memory {:.2}x, fill time {:.2}x, median frame {:.2}x",
            largest(fine),
            largest(&on),
            ratio(f64::from(fine.view_distance), f64::from(on.view_distance)),
            ratio(fine.resident_triangles as f64, on.resident_triangles as f64),
            ratio(fine.mib(), on.mib()),
            ratio(fine.initial_fill_ms, on.initial_fill_ms),
            ratio(median(&fine.frame_ms), median(&on.frame_ms)),
        );
    }
    if args.json {
        let json = serde_json::json!({
            "adapter": gpu.info.name,
            "auto_quality": auto.name(),
            "frames": args.frames,
            "resolution": [640, 360],
            "speed_chunks_per_s": SPEED_CHUNKS,
            "levels_on": on.json(),
            "fine": fine.as_ref().map(Flight::json),
            "levels_off": off.json(),
        });
        println!("{json}");
    }
    Ok(())
}
