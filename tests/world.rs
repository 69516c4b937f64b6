//! The ring of resident chunks as the camera flies: the same world whichever way you arrive,
//! exactly one slab generated per chunk crossed, far teleports refilled nearest first; a world
//! destroyed by its host hands its GPU memory back at once.

mod common;

use glam::{DVec3, IVec3, Vec3};
use strata::density::params::DensityParams;
use strata::material::Material;
use strata::world::chunk::{CHUNK_CELLS, ChunkCoord};
use strata::world::ring::RingLayout;
use strata::world::{FIRST_BATCH, World};

const LAYOUT: RingLayout = RingLayout { radius: 2, below: 1, above: 1, coarse_levels: 0 };

fn centre_of(c: IVec3) -> DVec3 {
    (c.as_dvec3() + 0.5) * f64::from(CHUNK_CELLS)
}

#[test]
fn after_a_flight_the_resident_meshes_equal_a_fresh_start() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let mut flown = World::new(&gpu, params, LAYOUT);
    let mut at = IVec3::new(0, 0, 0);
    flown.build_all(&gpu, centre_of(at)).unwrap();
    // Along x, diagonally, up and down, and a jump of several chunks.
    for step in [IVec3::X, IVec3::X, IVec3::new(1, 0, 1), IVec3::Y, IVec3::NEG_Y, IVec3::new(-1, 0, 0), IVec3::new(3, 0, -2)] {
        at += step;
        flown.build_all(&gpu, centre_of(at)).unwrap();
    }
    let mut fresh = World::new(&gpu, params, LAYOUT);
    fresh.build_all(&gpu, centre_of(at)).unwrap();
    let (a, b) = (common::world_meshes(&gpu, &flown), common::world_meshes(&gpu, &fresh));
    assert_eq!(a.len(), LAYOUT.slot_count(), "every slot holds a built chunk");
    let mut keys_a: Vec<_> = a.keys().map(|c| c.0.to_array()).collect();
    let mut keys_b: Vec<_> = b.keys().map(|c| c.0.to_array()).collect();
    keys_a.sort();
    keys_b.sort();
    assert_eq!(keys_a, keys_b, "the same chunks are resident");
    let mut triangles = 0;
    for (coord, mesh) in &a {
        assert_eq!(mesh, &b[coord], "chunk {coord:?} differs after the flight");
        triangles += mesh.triangle_count();
    }
    assert!(triangles > 10_000);
}

#[test]
fn crossing_one_chunk_generates_exactly_one_slab() {
    let gpu = common::gpu();
    let mut world = World::new(&gpu, DensityParams::terrain(4), LAYOUT);
    world.build_all(&gpu, centre_of(IVec3::ZERO)).unwrap();
    let entered = |w: &World| w.stats.entered;
    assert_eq!(world.stats.entered, world.stats.generated + world.stats.skipped, "every chunk that entered was generated or skipped");
    assert_eq!(entered(&world), LAYOUT.slot_count() as u64);
    for (i, step) in [IVec3::X, IVec3::Z, IVec3::NEG_X].into_iter().enumerate() {
        let before = entered(&world);
        world.build_all(&gpu, centre_of(IVec3::X * (i as i32 + 1) + step - IVec3::X)).unwrap();
        assert_eq!(entered(&world) - before, LAYOUT.slab() as u64, "step {i}: one slab enters");
    }
}

#[test]
fn high_above_the_ground_the_ring_keeps_the_ground_in_view() {
    let gpu = common::gpu();
    let mut world = World::new(&gpu, DensityParams::terrain(4), LAYOUT);
    world.build_all(&gpu, DVec3::new(16.0, 2000.0, 16.0)).unwrap();
    assert!(world.triangles() > 1000, "the terrain under the camera is resident");
}

#[test]
fn sky_chunks_are_skipped_without_gpu_work_and_empty_chunks_hold_no_memory() {
    let gpu = common::gpu();
    let layout = RingLayout { radius: 1, below: 1, above: 8, coarse_levels: 0 };
    let mut world = World::new(&gpu, DensityParams::terrain(4), layout);
    world.build_all(&gpu, centre_of(IVec3::ZERO)).unwrap();
    assert!(world.stats.skipped >= 9 * 3, "high rows are known to be air: {:?}", world.stats);
    let empty = world.built().filter(|c| c.mesh.is_none()).count();
    let meshed = world.meshes().count();
    assert_eq!(empty + meshed, layout.slot_count());
    assert!(meshed > 0 && empty > meshed);
}

#[test]
fn a_far_teleport_refills_progressively_nearest_first() {
    let gpu = common::gpu();
    let mut world = World::new(&gpu, DensityParams::terrain(4), RingLayout { radius: 3, below: 1, above: 1, coarse_levels: 0 });
    world.build_all(&gpu, centre_of(IVec3::ZERO)).unwrap();
    let target = IVec3::new(5000, 0, -3000);
    world.budget.chunks = 4;
    let mut first_built = Vec::new();
    let mut updates = 0;
    for _ in 0..200 {
        updates += 1;
        world.update(&gpu, centre_of(target), Vec3::NEG_Z).unwrap();
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        let built: Vec<ChunkCoord> = world.meshes().map(|c| c.key.coord).filter(|c| (c.0 - target).abs().max_element() <= 3).collect();
        if !built.is_empty() && first_built.is_empty() {
            first_built = built;
        }
        if world.is_complete() {
            break;
        }
    }
    assert!(world.is_complete(), "the ring refills");
    assert!(!first_built.is_empty() && first_built.len() <= 8, "it refills a few chunks at a time: {}", first_built.len());
    assert!(updates >= 8, "progressively, over many frames ({updates})");
    for c in &first_built {
        assert!((c.0 - target).abs().max_element() <= 1, "the first chunks built are next to the camera: {c:?}");
    }
    assert!(world.built().all(|c| (c.key.coord.0 - target).abs().max_element() <= 3), "nothing from the old place is left");
}

#[test]
fn until_the_first_terrain_is_drawn_a_batch_takes_few_chunks_then_batches_grow() {
    let gpu = common::gpu();
    let mut world = World::new(&gpu, DensityParams::terrain(4), RingLayout { radius: 3, below: 1, above: 1, coarse_levels: 0 });
    world.budget.chunks = world.budget.max_chunks;
    // Per batch started: whether terrain was drawn when it was chosen, and its chunks.
    let mut batches = Vec::new();
    for _ in 0..200 {
        let sent = world.stats.generated;
        world.update(&gpu, centre_of(IVec3::ZERO), Vec3::NEG_Z).unwrap();
        // An update takes in the last batch, then chooses the next from what is drawn now.
        let drawn = world.meshes().next().is_some();
        gpu.wait().unwrap();
        if world.stats.generated > sent {
            batches.push((drawn, world.stats.generated - sent));
        }
        if world.is_complete() {
            break;
        }
    }
    assert!(world.is_complete(), "the ring fills");
    let first = FIRST_BATCH as u64;
    assert!(batches.iter().any(|&(drawn, _)| !drawn), "a batch went out before any terrain: {batches:?}");
    assert!(batches.iter().all(|&(drawn, n)| drawn || n <= first), "none before the first terrain is larger: {batches:?}");
    assert!(batches.iter().any(|&(drawn, n)| drawn && n > first), "later batches take the whole budget: {batches:?}");
}

#[test]
fn a_small_gpu_memory_world_builds_and_sculpts_the_same_terrain_in_under_half_the_memory() {
    use strata::edit::brush::{BrushMode, BrushShape};
    use strata::edit::script::ScriptedStroke;
    use strata::world::GpuMemory;
    let gpu = common::gpu();
    let params = DensityParams::terrain(9);
    let at = centre_of(IVec3::ZERO);
    // The largest brush, so its dab touches as many chunks as a dab can.
    let dig = ScriptedStroke {
        mode: BrushMode::Dig,
        shape: BrushShape::Cube,
        centre: [0.0, 10.0, 0.0],
        radius: 32.0,
        strength: 4.0,
        steps: 3,
        normal: None,
        material: Material::Auto,
        falloff: 0.5,
    };
    let mut worlds = [GpuMemory::Normal, GpuMemory::Small].map(|memory| {
        let mut w = World::with_memory(&gpu, params, LAYOUT, memory);
        w.build_all(&gpu, at).unwrap();
        w.apply_strokes(&gpu, std::slice::from_ref(&dig)).unwrap();
        w.build_all(&gpu, at).unwrap();
        w
    });
    let [normal, small] = &mut worlds;
    let fixed = |w: &World| w.memory().scratch + w.memory().density_cache;
    assert!(fixed(small) * 2 < fixed(normal), "small {} vs normal {} bytes", fixed(small), fixed(normal));
    assert!(fixed(small) < 40 << 20, "the small world's fixed buffers stay under 40 MiB ({} bytes)", fixed(small));
    let (a, b) = (common::world_meshes(&gpu, normal), common::world_meshes(&gpu, small));
    assert_eq!(a.len(), b.len());
    for (coord, mesh) in &a {
        assert_eq!(mesh.indices, b[coord].indices, "chunk {coord:?} meshes the same");
    }
}

#[test]
fn on_webgpu_default_limits_and_below_them_the_world_picks_its_memory_and_builds_the_same_terrain() {
    use strata::world::GpuMemory;
    let params = DensityParams::terrain(9);
    let at = centre_of(IVec3::ZERO);
    // Strata's own device asks for WebGPU's defaults, but for the largest buffer and storage
    // binding, which it takes as large as the adapter offers (the mesh pool grows there).
    let strata = common::gpu().device.limits();
    let roomy = wgpu::Limits {
        max_buffer_size: strata.max_buffer_size,
        max_storage_buffer_binding_size: strata.max_storage_buffer_binding_size,
        ..wgpu::Limits::default()
    };
    assert_eq!(strata, roomy, "Strata's device has WebGPU's default limits but for buffer sizes");
    assert!(strata.max_buffer_size >= wgpu::Limits::default().max_buffer_size);
    let default = strata::gpu::Gpu::headless_limited(true, wgpu::Limits::default()).expect("lavapipe grants the default limits");
    assert_eq!(default.device.limits(), wgpu::Limits::default());
    assert_eq!(GpuMemory::fitting(&default.device.limits()), GpuMemory::Normal);
    // Below the defaults (some native adapters): storage bindings of 32 MiB, buffers of 64.
    let below = wgpu::Limits { max_storage_buffer_binding_size: 32 << 20, max_buffer_size: 64 << 20, ..wgpu::Limits::default() };
    let low = strata::gpu::Gpu::headless_limited(true, below.clone()).expect("lavapipe grants lower limits");
    assert_eq!(low.device.limits(), below);
    assert_eq!(GpuMemory::shortfall(&below), None, "Strata runs there");
    assert_eq!(GpuMemory::fitting(&below), GpuMemory::Small, "in the memory that fits");
    let meshes = |gpu: &strata::gpu::Gpu| {
        let mut w = World::with_memory(gpu, params, LAYOUT, GpuMemory::fitting(&gpu.device.limits()));
        w.build_all(gpu, at).expect("the world builds");
        gpu.finish().expect("without a GPU error");
        common::world_meshes(gpu, &w)
    };
    let (a, b) = (meshes(&default), meshes(&low));
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len());
    for (coord, mesh) in &a {
        assert_eq!(mesh.indices, b[coord].indices, "chunk {coord:?} meshes the same");
    }
    // Further below, one sentence names what is missing.
    let tiny = wgpu::Limits { max_storage_buffer_binding_size: 8 << 20, ..wgpu::Limits::default() };
    let why = GpuMemory::shortfall(&tiny).expect("too little to run");
    assert!(why.contains("max_storage_buffer_binding_size") && why.contains("8 MiB"), "{why}");
    let narrow = wgpu::Limits { max_compute_workgroup_storage_size: 8192, ..wgpu::Limits::default() };
    let why = GpuMemory::shortfall(&narrow).expect("too little to run");
    assert!(why.contains("max_compute_workgroup_storage_size") && why.contains("8192"), "{why}");
}

#[test]
fn a_destroyed_world_hands_back_all_the_gpu_memory_it_counts_at_once() {
    let gpu = common::gpu();
    let allocated = || gpu.device.generate_allocator_report().expect("lavapipe reports its allocations").total_allocated_bytes;
    let mut world = World::new(&gpu, DensityParams::terrain(4), LAYOUT);
    world.build_all(&gpu, centre_of(IVec3::ZERO)).unwrap();
    let counted = world.memory().total();
    assert!(counted > 16 << 20, "the world holds its pool, scratch and density cache ({counted} bytes)");
    let held = allocated();
    world.destroy();
    gpu.wait().unwrap();
    let freed = held.saturating_sub(allocated());
    assert!(freed >= counted, "released {freed} of the {counted} bytes the world counts, before it is dropped");
}
