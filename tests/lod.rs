//! Levels of detail: the nested shells meshed and welded stay closed across every level change
//! (seams fold the finer chunk's face onto the coarser lattice), at the origin and far from it,
//! and the GPU meshes a coarse, seamed chunk exactly as the CPU reference does.

mod common;

use common::{assert_same_mesh, gpu, gpu_meshes};
use glam::{DVec3, IVec3};
use std::collections::HashMap;
use strata::density::params::DensityParams;
use strata::export::ExportMesh;
use strata::mesh::Mesh;
use strata::mesh::cpu::mesh_chunk_at;
use strata::world::build::{ChunkBuild, DensitySource};
use strata::world::chunk::{CHUNK_CELLS, ChunkCoord, ChunkKey};
use strata::world::ring::{RingLayout, Shells};

/// Three levels: a full-detail box of 6³ chunks inside two coarser shells.
const LAYOUT: RingLayout = RingLayout { radius: 3, below: 3, above: 2, coarse_levels: 2 };

/// Every chunk the shells draw, with its seams, meshed on the CPU (empty ones left out).
fn cpu_shells(params: &DensityParams, shells: &Shells) -> Vec<(ChunkKey, Mesh)> {
    let mut columns = Default::default();
    shells
        .chunks()
        .filter(|&k| shells.shows(k) && !params.surely_empty(k, &mut columns))
        .map(|key| (key, mesh_chunk_at(&params.chunk_field(ChunkBuild { key, seams: shells.seams(key) }), key.level, shells.seams(key))))
        .filter(|(_, m)| m.triangle_count() > 0)
        .collect()
}

/// Asserts the welded shells are closed except where the terrain leaves the coarsest box.
fn assert_closed_but_for_the_outer_box(params: &DensityParams, centre: ChunkCoord) -> usize {
    let shells = LAYOUT.shells(centre);
    let chunks = cpu_shells(params, &shells);
    let levels: std::collections::HashSet<u32> = chunks.iter().map(|(k, _)| k.level).collect();
    assert_eq!(levels.len(), 3, "the surface crosses all three levels: {levels:?}");
    let mesh = ExportMesh::weld(&chunks);
    let cracks = mesh.open_edges_inside(&shells);
    assert!(cracks.is_empty(), "{} open edges inside the shells (a crack), the first at {:?}", cracks.len(), cracks.first());
    mesh.indices.len() / 3
}

#[test]
fn terrain_across_three_levels_welds_without_a_crack_at_the_origin_and_at_a_million() {
    let runs = [(1, ChunkCoord::new(0, 0, 0)), (42, ChunkCoord::new(0, 0, 0)), (7, ChunkCoord::new(31_250, 0, -31_250))];
    std::thread::scope(|scope| {
        for (seed, centre) in runs {
            scope.spawn(move || {
                let params = DensityParams::terrain(seed);
                let mut columns = Default::default();
                let ground = params.ground_range(ChunkKey::from(centre), &mut columns).expect("terrain").1;
                let centre = ChunkCoord(centre.0.with_y((ground / 32.0).floor() as i32));
                let triangles = assert_closed_but_for_the_outer_box(&params, centre);
                assert!(triangles > 10_000, "seed {seed} at {centre:?}: {triangles} triangles");
            });
        }
    });
}

#[test]
fn a_sphere_across_three_levels_is_closed_and_keeps_its_area_at_every_level() {
    // Centred off the lattice near the full-detail box's corner, so that each level has a part.
    let centre = ChunkCoord::new(0, 0, 0);
    let shells = LAYOUT.shells(centre);
    let (_, hi) = shells.bounds(0);
    let corner = (hi + IVec3::ONE).as_dvec3() * 32.0;
    let (r, c) = (150.0, corner + DVec3::new(0.37, -0.21, 0.13));
    let params = DensityParams::parse(&format!("sphere:radius={r},x={},y={},z={}", c.x, c.y, c.z), 0).expect("a valid sphere");
    let chunks = cpu_shells(&params, &shells);
    let mut area_by_level: HashMap<u32, f64> = HashMap::new();
    for (k, m) in &chunks {
        let s = f64::from(k.spacing());
        let p = |i: u32| m.vertices[i as usize].position().as_dvec3() * s;
        let area: f64 = m.indices.chunks_exact(3).map(|t| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).length() / 2.0).sum();
        *area_by_level.entry(k.level).or_default() += area;
    }
    assert_eq!(area_by_level.len(), 3, "the sphere crosses every level: {area_by_level:?}");
    let mesh = ExportMesh::weld(&chunks);
    assert_eq!((mesh.open_edges().len(), mesh.doubled_edges()), (0, 0), "the sphere is closed across the level changes");
    let area: f64 = area_by_level.values().sum();
    let exact = 4.0 * std::f64::consts::PI * r * r;
    assert!((area / exact - 1.0).abs() < 0.01, "area {area:.0} vs {exact:.0}");
    // Each level on its own: the part of the exact sphere inside its chunks, by sampling.
    for (&level, &got) in &area_by_level {
        let part = sphere_area_in(&chunks, level, c, r);
        assert!((got / part - 1.0).abs() < 0.01, "level {level}: area {got:.0} vs {part:.0}");
    }
}

/// The exact sphere's area inside the given level's chunks (by a fine Fibonacci sampling).
fn sphere_area_in(chunks: &[(ChunkKey, Mesh)], level: u32, c: DVec3, r: f64) -> f64 {
    let boxes: Vec<(DVec3, DVec3)> =
        chunks.iter().filter(|(k, _)| k.level == level).map(|(k, _)| (k.origin(), k.origin() + DVec3::splat(k.size()))).collect();
    let n = 400_000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let inside = (0..n)
        .filter(|&i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let rad = (1.0 - y * y).sqrt();
            let p = c + DVec3::new(rad * (golden * i as f64).cos(), y, rad * (golden * i as f64).sin()) * r;
            boxes.iter().any(|(lo, hi)| p.cmpge(*lo).all() && p.cmplt(*hi).all())
        })
        .count();
    4.0 * std::f64::consts::PI * r * r * inside as f64 / n as f64
}

#[test]
fn the_gpu_meshes_coarse_seamed_chunks_exactly_as_the_cpu_does() {
    let gpu = gpu();
    let params = DensityParams::terrain(7);
    let shells = LAYOUT.shells(ChunkCoord::new(0, 1, 0));
    let mut columns = Default::default();
    // Seamed chunks of levels 0 and 1 with ground, and level-2 chunks without seams: four of
    // each, in one batch, so both pipeline variants (src/gpu/runs.rs) build it, each from its list.
    let mut builds: Vec<ChunkBuild> = Vec::new();
    for (level, seamed) in [(0, true), (1, true), (2, false)] {
        builds.extend(
            shells
                .chunks()
                .filter(|&k| {
                    k.level == level && shells.shows(k) && (shells.seams(k) != 0) == seamed && !params.surely_empty(k, &mut columns)
                })
                .map(|key| ChunkBuild { key, seams: shells.seams(key) })
                .filter(|&b| mesh_chunk_at(&params.chunk_field(b), b.key.level, b.seams).triangle_count() > 0)
                .take(4),
        );
    }
    assert_eq!(builds.len(), 12);
    let meshes = gpu_meshes(&gpu, &builds, DensitySource::Generate(&params));
    for (b, m) in builds.iter().zip(&meshes) {
        let cpu = mesh_chunk_at(&params.chunk_field(*b), b.key.level, b.seams);
        assert_same_mesh(m, &cpu, 2e-4, &format!("{b:?}"));
    }
}

/// The highest ground in the origin's chunk column (voxels).
fn highest_ground_at_the_origin(params: &DensityParams) -> f64 {
    let mut columns = Default::default();
    f64::from(params.ground_range(ChunkKey::from(ChunkCoord::new(0, 0, 0)), &mut columns).expect("terrain").1)
}

/// A scene with three levels (full detail to ±96 voxels, then 192, then 384) at `camera`.
fn lod_scene(gpu: &strata::gpu::Gpu, camera: strata::render::Camera) -> strata::scene::Scene {
    let options = strata::scene::SceneOptions {
        density: DensityParams::terrain(7),
        layout: Some(LAYOUT),
        camera: Some(camera),
        ..Default::default()
    };
    let mut scene = strata::scene::Scene::new(gpu, &options);
    // No fog or sea between the camera and what it looks at.
    let look = &mut scene.renderer.look;
    (look.sea_level, look.fog_start, look.fog_end) = (None, 1e4, 2e4);
    scene
}

#[test]
fn a_crater_dug_nearby_is_still_there_from_far_away() {
    use strata::edit::brush::{BrushMode, BrushShape};
    use strata::edit::script::ScriptedStroke;
    use strata::render::Camera;
    let gpu = gpu();
    let params = DensityParams::terrain(7);
    // A spot on dry land.
    let (x, z, ground) = (0..40)
        .map(|i| (f64::from(i) * 16.0, 0.0))
        .find_map(|(x, z)| params.ground_level(x as f32, z as f32).filter(|&g| g > 20).map(|g| (x, z, f64::from(g))))
        .expect("dry land near the origin");
    let crater = ScriptedStroke {
        mode: BrushMode::Dig,
        shape: BrushShape::Sphere,
        centre: [x, ground, z],
        radius: 28.0,
        strength: 6.0,
        steps: 12,
        normal: None,
        material: Default::default(),
        falloff: 0.5,
    };
    let near = Camera { position: DVec3::new(x, ground + 40.0, z + 60.0), yaw: 0.0, pitch: -0.5, ..Camera::default() };
    let mut dug = lod_scene(&gpu, near);
    dug.world.build_all(&gpu, near.position).expect("builds");
    dug.world.apply_strokes(&gpu, &[crater]).expect("the crater is dug");
    dug.world.build_all(&gpu, near.position).expect("builds");
    // Far enough that the crater's space is drawn by level 2.
    let far = Camera { position: DVec3::new(x, ground + 100.0, z + 270.0), yaw: 0.0, pitch: -0.35, ..Camera::default() };
    dug.camera = far;
    let with = dug.render_headless(&gpu, 320, 180).expect("renders");
    let shells = dug.world.shells().expect("placed").clone();
    let owner = shells.owner(IVec3::new(x as i32, ground as i32, z as i32)).expect("in the shells");
    assert_eq!(owner.level, 2, "the crater is seen from level 2");
    let mut plain = lod_scene(&gpu, far);
    let without = plain.render_headless(&gpu, 320, 180).expect("renders");
    let changed = with.chunks(4).zip(without.chunks(4)).filter(|(a, b)| (0..3).any(|c| a[c].abs_diff(b[c]) > 24)).count();
    assert!(changed > 150, "the crater shows from far away: {changed} pixels differ");
    // And the coarse chunk itself holds it: fewer solid samples, a different mesh.
    let triangles = |s: &strata::scene::Scene| s.world.meshes().find(|m| m.key == owner).map(|m| m.triangles());
    assert_ne!(triangles(&dug), triangles(&plain), "the level-2 chunk was built with the crater");
}

#[test]
fn a_change_of_level_dissolves_with_every_pixel_covered_by_one_of_the_two() {
    use strata::world::{Dither, World};
    let gpu = gpu();
    let params = DensityParams::terrain(7);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.fade_seconds = 1.0;
    let settle = |world: &mut World, at: DVec3| {
        for _ in 0..400 {
            world.update(&gpu, at, glam::Vec3::NEG_Z).expect("updates");
            gpu.wait().expect("the GPU answers");
            if world.queued() == 0 && !world.edits.is_busy() {
                break;
            }
        }
        assert_eq!(world.queued(), 0, "everything asked for is built");
    };
    let ground = highest_ground_at_the_origin(&params);
    let start = DVec3::new(16.0, ground, 16.0);
    settle(&mut world, start);
    world.set_clock(10.0);
    settle(&mut world, start);
    let whole = |world: &World| world.drawn().all(|(_, d)| d == Dither::ALL) && world.drawn().count() > 0;
    assert!(whole(&world), "a settled world draws chunks, every one whole");
    // Fly far enough that finer chunks take over coarse ones and the other way round.
    let there = start + DVec3::new(300.0, 0.0, 0.0);
    world.set_clock(20.0);
    settle(&mut world, there);
    world.set_clock(20.4);
    world.update(&gpu, there, glam::Vec3::NEG_Z).expect("updates");
    let drawn: Vec<(ChunkKey, Dither)> = world.drawn().map(|(m, d)| (m.key, d)).collect();
    let fading_in: Vec<&(ChunkKey, Dither)> = drawn.iter().filter(|(_, d)| d.0[0] == 0.0 && d.0[1] < 1.0).collect();
    let fading_out: Vec<&(ChunkKey, Dither)> = drawn.iter().filter(|(_, d)| d.0[0] > 0.0).collect();
    assert!(!fading_in.is_empty() && !fading_out.is_empty(), "levels change: {} in, {} out", fading_in.len(), fading_out.len());
    let overlap = |a: ChunkKey, b: ChunkKey| {
        let (a0, b0) = (a.origin(), b.origin());
        a0.cmplt(b0 + DVec3::splat(b.size())).all() && b0.cmplt(a0 + DVec3::splat(a.size())).all()
    };
    for (key, d) in &fading_in {
        // A chunk fades in only over the meshes it replaces, and on this flight none of those is
        // empty (185 chunks fade in over 196 meshes, each over 1 to 36 of them): one over nothing
        // would pass the check below without checking anything.
        let under: Vec<_> = fading_out.iter().filter(|(old, _)| overlap(*old, *key)).collect();
        assert!(!under.is_empty(), "{key:?} fades in over no mesh fading out");
        // Every pixel the new chunk leaves out is kept by the old mesh over the same space.
        let covered = under.iter().all(|(_, out)| out.0[0] <= d.0[1]);
        assert!(covered, "{key:?} fades in at {:?} over older meshes fading out later", d.0);
    }
    // After the fade, only whole chunks remain.
    world.set_clock(21.5);
    world.update(&gpu, there, glam::Vec3::NEG_Z).expect("updates");
    assert!(whole(&world), "the fade has ended: chunks are drawn, every one whole");
    assert!(world.is_complete());
}

#[test]
fn a_fresh_view_fills_coarsest_first_with_no_seams_and_ends_as_a_world_built_without_stand_ins() {
    use strata::world::World;
    let gpu = gpu();
    let params = DensityParams::terrain(7);
    let ground = highest_ground_at_the_origin(&params);
    let at = DVec3::new(16.0, ground + 20.0, 16.0);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.fade_seconds = 1.0;
    world.budget.chunks = 8;
    let coarsest = LAYOUT.coarse_levels;
    let (mut first, mut before_detail) = (None, None);
    for frame in 0..3000 {
        world.set_clock(f64::from(frame) * 0.1);
        world.update(&gpu, at, glam::Vec3::NEG_Z).expect("updates");
        gpu.wait().expect("the GPU answers");
        let drawn: Vec<ChunkKey> = world.meshes().map(|m| m.key).collect();
        if first.is_none() && !drawn.is_empty() {
            first = Some(world.meshes().map(|m| (m.key, m.seams)).collect::<Vec<_>>());
        }
        if drawn.is_empty() {
            assert!(!world.is_covered(), "a view with nothing drawn is not covered");
        }
        if before_detail.is_none() && drawn.iter().any(|k| k.level == 0) {
            assert!(world.is_covered(), "the world says the whole view is drawn");
            before_detail = Some(drawn);
        }
        if world.is_complete() {
            break;
        }
    }
    assert!(world.is_complete(), "the view fills");
    let first = first.expect("meshes were drawn");
    assert!(first.iter().all(|(k, _)| k.level == coarsest), "the first meshes are the coarsest level's: {first:?}");
    // So the passes' variants for seams, made at their first use, are not compiled before them.
    assert!(first.iter().all(|&(_, seams)| seams == 0), "the first meshes have no seams: {first:?}");
    // When the first full-detail chunk arrives, every column of the view is drawn already.
    let before_detail = before_detail.expect("full detail arrives");
    let (lo, hi) = world.shells().expect("a ring").bounds(coarsest);
    let size = CHUNK_CELLS as i32 * (1 << coarsest);
    for x in (lo.x * size..(hi.x + 1) * size).step_by(16) {
        for z in (lo.z * size..(hi.z + 1) * size).step_by(16) {
            let column = |k: &ChunkKey| {
                let (o, s) = (k.origin(), k.size());
                (o.x..o.x + s).contains(&f64::from(x)) && (o.z..o.z + s).contains(&f64::from(z))
            };
            assert!(before_detail.iter().any(column), "column ({x}, {z}) is drawn before full detail arrives");
        }
    }
    // Settled, it draws exactly what a world built without stand-ins does.
    let mut plain = World::new(&gpu, params, LAYOUT);
    plain.build_all(&gpu, at).expect("builds");
    let meshes = |w: &World| {
        let mut m: Vec<(ChunkKey, u32)> = w.drawn().map(|(c, _)| (c.key, c.triangles())).collect();
        m.sort_by_key(|(k, _)| (k.level, k.coord.0.to_array()));
        m
    };
    assert_eq!(meshes(&world), meshes(&plain));
}

/// Flies the lod test's world along +x from a settled view, `step` voxels a frame with `chunks`
/// per batch, calling `each` after every frame.
fn fly(chunks: usize, step: f64, mut each: impl FnMut(&strata::gpu::Gpu, &mut strata::world::World, DVec3)) -> strata::world::World {
    let gpu = gpu();
    let params = DensityParams::terrain(7);
    let ground = highest_ground_at_the_origin(&params);
    let start = DVec3::new(16.0, ground + 20.0, 16.0);
    let mut world = strata::world::World::new(&gpu, params, LAYOUT);
    world.build_all(&gpu, start).expect("builds");
    world.budget.chunks = chunks;
    for frame in 0..90 {
        let at = start + DVec3::new(f64::from(frame) * step, 0.0, 0.0);
        world.update(&gpu, at, glam::Vec3::X).expect("updates");
        gpu.wait().expect("the GPU answers");
        each(&gpu, &mut world, at);
    }
    world
}

#[test]
fn a_flight_across_levels_draws_no_crack_in_any_frame() {
    use strata::edit::brush::{Brush, BrushMode, Dab};
    // A crossing every eight frames; a move of the boxes takes five to twelve frames to build
    // (the largest, where level 1's box moves too, with an edit beside it).
    let (mut frames, mut swaps, mut last, mut dug) = (Vec::new(), 0, None, Vec::new());
    let params = DensityParams::terrain(7);
    let world = fly(24, 4.0, |gpu, world, at| {
        // While a move waits for its swap, dig across the face between the drawn full-detail
        // box's last two chunks: the move changes the seams of one and not the other, and the
        // edit's meshes must still be drawn together.
        let ring = world.shells().cloned();
        if world.drawn_shells() != ring.as_ref() && !dug.contains(&ring) {
            let face = f64::from(world.drawn_shells().expect("a ring").bounds(0).1.x * CHUNK_CELLS as i32);
            let centre = common::surface(&params, face, at.z + 8.0);
            let dab = Dab {
                brush: Brush { mode: BrushMode::Dig, radius: 6.0, ..Brush::default() },
                centre,
                amount: 4.0,
                plane: None,
                material: Default::default(),
            };
            world.dab(gpu, &dab).expect("the dab applies");
            dug.push(ring);
        }
        let shells = world.drawn_shells().expect("a ring").clone();
        let mesh = ExportMesh::weld(&world.resident_meshes(gpu).expect("meshes read back"));
        frames.push(mesh.open_edges_inside(&shells).len());
        swaps += usize::from(last.as_ref().is_some_and(|l| *l != shells));
        last = Some(shells);
    });
    let cracked: Vec<(usize, &usize)> = frames.iter().enumerate().filter(|&(_, &n)| n > 0).collect();
    assert!(cracked.is_empty(), "frames with open edges inside the drawn shells (frame, edges): {cracked:?}");
    // The drawn view moved on with the ring, each time whole: it did not stay where it was.
    assert!(world.stats.crossings >= 10 && swaps >= 5, "{} crossings, {swaps} swaps", world.stats.crossings);
    assert!(dug.len() >= 4, "{} edits made while a move waited", dug.len());
    assert_eq!(world.stats.let_go, 0, "every move was waited for");
    assert_eq!(world.drawn_shells(), world.shells(), "the last move is drawn");
}

#[test]
fn a_flight_faster_than_the_builds_never_leaves_the_camera_outside_the_drawn_detail() {
    // Twice as fast with a third of the batch: the builds fall behind.
    let mut behind = 0;
    fly(6, 8.0, |_, world, at| {
        let (lo, hi) = world.drawn_shells().expect("a ring").bounds(0);
        let c = ChunkCoord::containing(at).0;
        assert!(c.cmpge(lo).all() && c.cmple(hi).all(), "the camera's chunk {c} is outside the drawn full-detail box {lo}..{hi}");
        behind = behind.max(world.queued());
    });
    assert!(behind > 200, "the builds fell behind: at most {behind} chunks queued");
}
