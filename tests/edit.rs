//! Sculpting on lavapipe: the GPU brush against the CPU reference, what each mode does to the
//! terrain, seams at a corner of eight chunks, undo and redo bit for bit, far coordinates, and
//! edits surviving flights far away and back.

mod common;

use common::{Rng, surface};

use glam::{DVec3, IVec3, Vec3};
use std::collections::HashMap;
use strata::density::params::DensityParams;
use strata::edit::Editor;
use strata::edit::brush::{Brush, BrushMode, BrushShape, Dab, Plane, apply_cpu};
use strata::edit::script::{ScriptedStroke, settle};
use strata::export::ExportMesh;
use strata::gpu::Gpu;
use strata::material::{Material, material_of, with_material};
use strata::render::RenderTarget;
use strata::render::pick::Picker;
use strata::scene::{Scene, SceneOptions};
use strata::world::World;
use strata::world::chunk::{CHUNK_CELLS, ChunkCoord, WORLD_LIMIT, sample_index};
use strata::world::ring::RingLayout;

const LAYOUT: RingLayout = RingLayout { radius: 1, below: 1, above: 1, coarse_levels: 0 };

/// A dab of `mode` (paint lays down rock).
fn dab(mode: BrushMode, shape: BrushShape, centre: DVec3, radius: f32, amount: f32) -> Dab {
    Dab { brush: Brush { mode, shape, radius, ..Brush::default() }, centre, amount, plane: None, material: Material::Rock }
}

fn world_at(gpu: &Gpu, params: DensityParams, at: DVec3) -> World {
    let mut world = World::new(gpu, params, LAYOUT);
    world.build_all(gpu, at).expect("the world builds");
    world
}

fn density_of(gpu: &Gpu, editor: &mut Editor, coords: &[ChunkCoord]) -> HashMap<ChunkCoord, Vec<f32>> {
    coords.iter().map(|&c| (c, editor.density(gpu, c).expect("density reads back"))).collect()
}

fn bits(d: &HashMap<ChunkCoord, Vec<f32>>) -> HashMap<ChunkCoord, Vec<u32>> {
    d.iter().map(|(c, v)| (*c, v.iter().map(|f| f.to_bits()).collect())).collect()
}

/// Every world sample of the chunks once (from its owner chunk): position and density.
fn owned_samples(d: &HashMap<ChunkCoord, Vec<f32>>) -> impl Iterator<Item = (IVec3, f32)> + '_ {
    d.iter().flat_map(|(c, s)| {
        (1..=CHUNK_CELLS).flat_map(move |z| {
            (1..=CHUNK_CELLS).flat_map(move |y| {
                (1..=CHUNK_CELLS)
                    .map(move |x| (c.0 * CHUNK_CELLS as i32 - 1 + IVec3::new(x as i32, y as i32, z as i32), s[sample_index(x, y, z)]))
            })
        })
    })
}

#[test]
fn the_gpu_brush_equals_the_cpu_reference_for_every_mode_and_shape() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    // Near a chunk border in x and z, so every dab spans several chunks.
    let centre = surface(&params, 31.6, -32.3) + DVec3::new(0.0, 0.37, 0.0);
    let tilted = Plane { point: centre, normal: Vec3::new(0.3, 1.0, -0.2).normalize() };
    let mut compared = 0;
    for mode in BrushMode::ALL {
        for shape in BrushShape::ALL {
            let mut editor = Editor::new(&gpu, &params);
            let mut d = Dab { plane: (mode == BrushMode::Flatten).then_some(tilted), ..dab(mode, shape, centre, 7.5, 1.5) };
            // A harder and a softer edge than the default.
            d.brush.falloff = if shape == BrushShape::Cube { 0.2 } else { 0.8 };
            let chunks = d.chunks();
            let mut expected = density_of(&gpu, &mut editor, &chunks);
            let before = expected.clone();
            for _ in 0..3 {
                editor.dab(&gpu, &d).expect("dab applies");
                apply_cpu(&d, &mut expected);
            }
            let got = density_of(&gpu, &mut editor, &chunks);
            let (mut changed, mut other_material) = (0, 0);
            for c in &chunks {
                for ((g, e), b) in got[c].iter().zip(&expected[c]).zip(&before[c]) {
                    assert!((g - e).abs() <= 2e-4 * (1.0 + e.abs()), "{mode:?} {shape:?} chunk {c:?}: GPU {g} vs CPU {e}");
                    changed += usize::from(g != b);
                    other_material += usize::from(material_of(*g) != material_of(*e));
                    if mode == BrushMode::Paint {
                        assert_eq!(*g, with_material(*b, material_of(*g)), "paint changes the material, never the density");
                    } else {
                        assert_eq!(material_of(*g), material_of(*b), "{mode:?} keeps each sample's material");
                    }
                }
            }
            assert!(changed > 500, "{mode:?} {shape:?} changed only {changed} samples");
            // A sample whose dither threshold ties with its coverage may round either way.
            assert!(other_material <= 2, "{mode:?} {shape:?}: {other_material} samples differ in material");
            compared += 1;
        }
    }
    assert_eq!(compared, 10);
}

#[test]
fn raise_grows_the_volume_dig_shrinks_it_and_smooth_lowers_roughness() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let centre = surface(&params, 10.0, 20.0);
    let solid = |d: &HashMap<ChunkCoord, Vec<f32>>| owned_samples(d).filter(|(_, v)| *v > 0.0).count();
    for (mode, grows) in [(BrushMode::Raise, true), (BrushMode::Dig, false)] {
        let mut editor = Editor::new(&gpu, &params);
        let d = dab(mode, BrushShape::Sphere, centre, 6.0, 2.0);
        let before = solid(&density_of(&gpu, &mut editor, &d.chunks()));
        for _ in 0..4 {
            editor.dab(&gpu, &d).expect("dab applies");
        }
        let after = solid(&density_of(&gpu, &mut editor, &d.chunks()));
        assert_eq!(after > before + 100, grows, "{mode:?}: {before} -> {after} solid samples");
        assert_eq!(after + 100 < before, !grows, "{mode:?}: {before} -> {after} solid samples");
    }
    // Roughness: the squared discrete Laplacian summed over the inner half of the brush, after
    // roughening the surface with small raises and digs.
    let mut editor = Editor::new(&gpu, &params);
    for (i, o) in [(-3.0, 0.0), (3.0, 1.0), (0.0, -3.0), (1.0, 3.0)].into_iter().enumerate() {
        let mode = if i % 2 == 0 { BrushMode::Raise } else { BrushMode::Dig };
        editor.dab(&gpu, &dab(mode, BrushShape::Cube, centre + DVec3::new(o.0, 0.0, o.1), 2.0, 3.0)).expect("dab applies");
    }
    let smooth = dab(BrushMode::Smooth, BrushShape::Sphere, centre, 8.0, 2.0);
    let roughness = |d: &HashMap<ChunkCoord, Vec<f32>>| {
        let at: HashMap<IVec3, f32> = owned_samples(d).collect();
        let mut sum = 0.0;
        for (&p, &v) in &at {
            if p.as_dvec3().distance(centre) > 4.0 {
                continue;
            }
            let n: f32 = [IVec3::X, IVec3::Y, IVec3::Z].iter().map(|&a| at[&(p + a)] + at[&(p - a)]).sum();
            sum += f64::from(n - 6.0 * v).powi(2);
        }
        sum
    };
    let before = roughness(&density_of(&gpu, &mut editor, &smooth.chunks()));
    for _ in 0..5 {
        editor.dab(&gpu, &smooth).expect("dab applies");
    }
    let after = roughness(&density_of(&gpu, &mut editor, &smooth.chunks()));
    assert!(after < before * 0.5, "roughness {before:.1} -> {after:.1}");
}

#[test]
fn a_dig_at_a_corner_of_eight_chunks_leaves_no_crack() {
    let gpu = common::gpu();
    let params = DensityParams::parse("plane:height=0.5", 1).expect("preset");
    let corner = DVec3::ZERO;
    let mut world = world_at(&gpu, params, corner);
    let before = common::world_meshes(&gpu, &world);
    for mode in [BrushMode::Dig, BrushMode::Smooth, BrushMode::Dig] {
        world.dab(&gpu, &dab(mode, BrushShape::Sphere, corner + DVec3::new(0.0, 0.3, 0.0), 8.0, 3.0)).expect("dab applies");
    }
    world.build_all(&gpu, corner).expect("re-meshes");
    let after = common::world_meshes(&gpu, &world);
    let coords: Vec<ChunkCoord> = ChunkCoord::all_in(IVec3::splat(-1), IVec3::ZERO).collect();
    assert!(coords.iter().all(|c| before[c] != after[c]), "the dig changes all eight chunks");
    let mut compared = 0;
    for a in &coords {
        for b in &coords {
            let d = b.0 - a.0;
            let Some(axis) = (0..3).find(|&k| d[k] == 1 && d.abs().element_sum() == 1) else { continue };
            let plane = b.origin()[axis];
            let (va, vb) = (common::on_plane(*a, &after[a], axis, plane), common::on_plane(*b, &after[b], axis, plane));
            assert_eq!(va, vb, "chunks {a:?} and {b:?} disagree on their shared face");
            compared += va.len();
        }
    }
    assert!(compared > 20, "{compared} shared-face vertices compared");
    // Welded, the crater is closed everywhere but at the region's outer faces.
    let welded = ExportMesh::weld(&coords.iter().map(|c| (*c, after[c].clone())).collect::<Vec<_>>());
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for t in welded.indices.chunks(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    for ((a, b), n) in uses {
        let (pa, pb) = (welded.origin + welded.positions[a as usize].as_dvec3(), welded.origin + welded.positions[b as usize].as_dvec3());
        let outside = (0..3).any(|k| (pa[k] == -32.0 && pb[k] == -32.0) || (pa[k] == 32.0 && pb[k] == 32.0));
        assert!(n == 2 || (n == 1 && outside), "edge {pa}-{pb} is used {n} times: a crack");
    }
}

#[test]
fn undo_restores_the_density_bit_for_bit_and_redo_reapplies_it() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let at = surface(&params, 31.0, 31.0);
    let mut world = world_at(&gpu, params, at);
    let original_meshes = common::world_meshes(&gpu, &world);
    let strokes = [
        ScriptedStroke {
            mode: BrushMode::Dig,
            shape: BrushShape::Sphere,
            centre: at.to_array(),
            radius: 7.0,
            strength: 2.0,
            steps: 3,
            normal: None,
            material: Material::Auto,
            falloff: 0.5,
        },
        ScriptedStroke {
            mode: BrushMode::Smooth,
            shape: BrushShape::Cube,
            centre: (at + 3.0).to_array(),
            radius: 9.0,
            strength: 1.0,
            steps: 4,
            normal: None,
            material: Material::Auto,
            falloff: 0.5,
        },
        ScriptedStroke {
            mode: BrushMode::Raise,
            shape: BrushShape::Sphere,
            centre: (at - 4.0).to_array(),
            radius: 5.0,
            strength: 3.0,
            steps: 2,
            normal: None,
            material: Material::Auto,
            falloff: 0.5,
        },
        ScriptedStroke {
            mode: BrushMode::Flatten,
            shape: BrushShape::Sphere,
            centre: at.to_array(),
            radius: 6.0,
            strength: 1.0,
            steps: 2,
            normal: Some([0.2, 1.0, 0.0]),
            material: Material::Auto,
            falloff: 0.5,
        },
        ScriptedStroke {
            mode: BrushMode::Paint,
            shape: BrushShape::Sphere,
            centre: (at + 1.0).to_array(),
            radius: 8.0,
            strength: 1.5,
            steps: 2,
            normal: None,
            material: Material::Rock,
            falloff: 0.5,
        },
        ScriptedStroke {
            mode: BrushMode::Paint,
            shape: BrushShape::Cube,
            centre: (at - 2.0).to_array(),
            radius: 4.0,
            strength: 0.5,
            steps: 1,
            normal: None,
            material: Material::Snow,
            falloff: 0.5,
        },
    ];
    let touched: Vec<ChunkCoord> = {
        let mut t: Vec<ChunkCoord> = strokes.iter().flat_map(|s| s.dabs()[0].chunks()).collect();
        t.sort_by_key(|c| c.0.to_array());
        t.dedup();
        t
    };
    let before = bits(&density_of(&gpu, &mut world.edits, &touched));
    // The density after each stroke: later strokes overlap earlier ones, so their prior density
    // is itself edited.
    let mut states = vec![before.clone()];
    for stroke in &strokes {
        world.apply_strokes(&gpu, std::slice::from_ref(stroke)).expect("stroke applies");
        states.push(bits(&density_of(&gpu, &mut world.edits, &touched)));
    }
    world.build_all(&gpu, at).expect("re-meshes");
    let after = bits(&density_of(&gpu, &mut world.edits, &touched));
    let edited_meshes = common::world_meshes(&gpu, &world);
    assert_ne!(before, after);
    assert_eq!(world.edits.stats().undo_steps, strokes.len());
    for n in (0..strokes.len()).rev() {
        world.edits.undo();
        world.build_all(&gpu, at).expect("re-meshes");
        assert!(bits(&density_of(&gpu, &mut world.edits, &touched)) == states[n], "undo back to {n} strokes restores every bit");
    }
    assert!(common::world_meshes(&gpu, &world) == original_meshes, "and the original meshes");
    for _ in &strokes {
        world.edits.redo();
    }
    world.build_all(&gpu, at).expect("re-meshes");
    assert!(bits(&density_of(&gpu, &mut world.edits, &touched)) == after, "redo reapplies every bit");
    assert!(common::world_meshes(&gpu, &world) == edited_meshes, "and the edited meshes");
    // Undo one, then a new stroke: the undone one can no longer be redone.
    world.edits.undo();
    world.apply_strokes(&gpu, &strokes[..1]).expect("stroke applies");
    world.build_all(&gpu, at).expect("settles");
    assert_eq!((world.edits.stats().undo_steps, world.edits.stats().redo_steps), (strokes.len(), 0));
}

#[test]
fn a_stroke_a_million_voxels_out_equals_one_at_the_origin() {
    let gpu = common::gpu();
    let params = DensityParams::parse("plane:height=0.5", 1).expect("preset");
    // 1 000 000 voxels is 31 250 chunks.
    let far = IVec3::new(31_250, 0, 0);
    let mut results = Vec::new();
    for offset in [IVec3::ZERO, far] {
        let mut editor = Editor::new(&gpu, &params);
        let base = (offset * CHUNK_CELLS as i32).as_dvec3();
        for (mode, p) in [
            (BrushMode::Dig, DVec3::new(0.37, 0.5, 0.2)),
            (BrushMode::Smooth, DVec3::new(5.1, 0.0, -3.3)),
            (BrushMode::Raise, DVec3::new(-9.4, 1.0, 30.7)),
        ] {
            editor.dab(&gpu, &dab(mode, BrushShape::Sphere, base + p, 6.0, 2.0)).expect("dab applies");
        }
        let coords: Vec<ChunkCoord> =
            ChunkCoord::all_in(IVec3::new(-2, -1, -2), IVec3::new(1, 0, 2)).map(|c| ChunkCoord(c.0 + offset)).collect();
        let d = density_of(&gpu, &mut editor, &coords);
        results.push(coords.iter().map(|c| d[c].iter().map(|v| v.to_bits()).collect::<Vec<u32>>()).collect::<Vec<_>>());
    }
    assert!(results[0] == results[1], "the far edit differs from the one at the origin");
    let plain = DensityParams::parse("plane:height=0.5", 1).expect("preset").chunk_field(ChunkCoord::new(0, 0, 0));
    assert!(results[0][13] != plain.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "the edit reached the chunk at the origin");
}

#[test]
fn a_hole_survives_flying_fifty_chunks_away_and_back() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let home = surface(&params, 16.0, 16.0);
    let mut world = world_at(&gpu, params, home);
    let hole = dab(BrushMode::Dig, BrushShape::Sphere, home, 9.0, 4.0);
    world.edits.begin_stroke();
    world.dab(&gpu, &hole).expect("dab applies");
    world.edits.end_stroke();
    world.build_all(&gpu, home).expect("re-meshes");
    let dug = bits(&density_of(&gpu, &mut world.edits, &hole.chunks()));
    let dug_meshes = common::world_meshes(&gpu, &world);
    for step in 1..=10 {
        world.build_all(&gpu, home + DVec3::new(160.0 * f64::from(step), 0.0, 0.0)).expect("flies");
    }
    assert!(world.edits.store().len() >= hole.chunks().len() / 2, "the edited chunks were saved when they left");
    assert_eq!(world.edits.stats().resident_chunks, 0, "and left the GPU");
    world.build_all(&gpu, home).expect("flies back");
    assert!(common::world_meshes(&gpu, &world) == dug_meshes, "the hole is meshed as before");
    assert!(bits(&density_of(&gpu, &mut world.edits, &hole.chunks())) == dug, "its density is byte for byte what it was");
}

#[test]
fn random_strokes_between_random_far_flights_never_lose_an_edit() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(11);
    let mut rng = Rng::new(0x9e37_79b9_7f4a_7c15);
    let mut camera = surface(&params, 0.0, 0.0);
    let mut world = world_at(&gpu, params, camera);
    let mut model: HashMap<ChunkCoord, Vec<u32>> = HashMap::new();
    let (mut strokes, mut flights) = (0, 0);
    for step in 0..24 {
        if rng.next().is_multiple_of(3) {
            // Far away, or back to one of the places edited before.
            let home = rng.next().is_multiple_of(2);
            camera =
                if home { surface(&params, 0.0, 0.0) } else { surface(&params, rng.range(-3000.0, 3000.0), rng.range(-3000.0, 3000.0)) };
            world.build_all(&gpu, camera).expect("flies");
            flights += 1;
        } else {
            let centre = surface(&params, camera.x + rng.range(-40.0, 40.0), camera.z + rng.range(-40.0, 40.0));
            let stroke = rng.stroke(centre);
            world.apply_strokes(&gpu, std::slice::from_ref(&stroke)).expect("stroke applies");
            world.build_all(&gpu, camera).expect("re-meshes");
            let touched = stroke.dabs()[0].chunks();
            model.extend(bits(&density_of(&gpu, &mut world.edits, &touched)));
            strokes += 1;
        }
        settle(&gpu, &mut world.edits).expect("settles");
        for (c, expected) in &model {
            let got: Vec<u32> = world.edits.density(&gpu, *c).expect("reads").iter().map(|v| v.to_bits()).collect();
            assert!(&got == expected, "step {step}: chunk {c:?} lost its edit");
        }
    }
    assert!(strokes >= 8 && flights >= 4, "{strokes} strokes, {flights} flights");
    assert!(!world.edits.store().is_empty());
}

#[test]
fn picking_finds_the_surface_under_the_cursor() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(7);
    let layout = RingLayout { radius: 3, below: 2, above: 1, coarse_levels: 0 };
    let mut scene = Scene::new(&gpu, &SceneOptions { density: params, layout: Some(layout), ..SceneOptions::default() });
    scene.camera.pitch = -0.9;
    scene.world.build_all(&gpu, scene.camera.position).expect("the world builds");
    let target = RenderTarget::new(&gpu, 320, 180);
    let mut picker = Picker::new(&gpu);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    scene.render(&gpu, &mut encoder, &target);
    assert!(picker.request(&gpu, &mut encoder, &target, &scene.camera, [160, 90]));
    gpu.queue.submit([encoder.finish()]);
    picker.submitted();
    gpu.finish().expect("GPU finishes");
    let hit = picker.poll().expect("the pick arrived").expect("the centre of the view is on the terrain");
    // March the centre ray through the CPU density to its first crossing.
    let ray = scene.camera.forward().as_dvec3();
    let crossing = (1..20_000)
        .map(|i| f64::from(i) * 0.02)
        .find(|&t| params.eval((scene.camera.position + ray * t).as_vec3()) > 0.0)
        .expect("the ray meets the ground");
    let expected = scene.camera.position + ray * crossing;
    assert!(hit.position.distance(expected) < 0.5, "picked {} but the surface is at {expected}", hit.position);
    let e = 0.5;
    let p = expected.as_vec3();
    let gradient = Vec3::new(
        params.eval(p + Vec3::X * e) - params.eval(p - Vec3::X * e),
        params.eval(p + Vec3::Y * e) - params.eval(p - Vec3::Y * e),
        params.eval(p + Vec3::Z * e) - params.eval(p - Vec3::Z * e),
    );
    // Density grows into the ground, so the outward normal is against its gradient.
    let outward = -gradient.normalize();
    assert!(hit.normal.dot(outward) > 0.8, "picked normal {} vs the surface's {outward}", hit.normal);
    // The sky gives no hit.
    scene.camera.pitch = 1.2;
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    scene.render(&gpu, &mut encoder, &target);
    picker.request(&gpu, &mut encoder, &target, &scene.camera, [160, 10]);
    gpu.queue.submit([encoder.finish()]);
    picker.submitted();
    gpu.finish().expect("GPU finishes");
    assert_eq!(picker.poll(), Some(None));
}

#[test]
fn bad_dabs_are_refused_in_one_sentence_and_change_nothing() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let mut editor = Editor::new(&gpu, &params);
    let good = dab(BrushMode::Dig, BrushShape::Sphere, DVec3::new(0.0, 10.0, 0.0), 4.0, 1.0);
    for bad in [
        Dab { brush: Brush { radius: 0.5, ..good.brush }, ..good },
        Dab { brush: Brush { radius: f32::NAN, ..good.brush }, ..good },
        Dab { amount: f32::INFINITY, ..good },
        Dab { centre: DVec3::new(f64::NAN, 0.0, 0.0), ..good },
        Dab { centre: DVec3::new(3.0e9, 0.0, 0.0), ..good },
        // Beyond the one world limit (the camera, the command line and files stop there too).
        Dab { centre: DVec3::new(0.0, 0.0, -(WORLD_LIMIT + 1.0)), ..good },
        Dab { plane: Some(Plane { point: DVec3::ZERO, normal: Vec3::ZERO }), ..good },
        Dab { plane: Some(Plane { point: DVec3::new(1.0e300, 0.0, 0.0), normal: Vec3::Y }), ..good },
    ] {
        let e = editor.dab(&gpu, &bad).expect_err("refused").to_string();
        assert!(e.starts_with("a brush stroke needs") && !e.contains('\n'), "{e}");
    }
    assert_eq!(editor.stats().resident_chunks, 0, "nothing was loaded");
    assert!(!editor.has_edits(ChunkCoord::new(0, 0, 0)));
}

#[test]
fn a_dab_above_the_ring_is_kept_and_meshed_once_its_chunk_enters() {
    let gpu = common::gpu();
    let params = DensityParams::parse("plane:height=0.5", 1).expect("preset");
    let layout = RingLayout { radius: 1, below: 1, above: 3, coarse_levels: 0 };
    let mut world = World::new(&gpu, params, layout);
    world.build_all(&gpu, DVec3::splat(16.0)).expect("the world builds");
    // A solid ball in the sky, in chunk (0, 4, 0): above the ring's top row (3).
    let sky = ChunkCoord::new(0, 4, 0);
    let ball = dab(BrushMode::Raise, BrushShape::Sphere, DVec3::new(16.0, 150.0, 16.0), 8.0, 200.0);
    assert_eq!(ball.chunks(), vec![sky]);
    world.dab(&gpu, &ball).expect("dab applies");
    world.build_all(&gpu, DVec3::splat(16.0)).expect("settles");
    assert!(world.built().all(|c| c.key.coord != sky), "the chunk is not in the ring yet");
    assert!(world.edits.has_edits(sky));
    // Fly up: the ring keeps the ground and now reaches the ball, which was never generated sky.
    world.build_all(&gpu, DVec3::new(16.0, 150.0, 16.0)).expect("flies up");
    let shown = world.meshes().find(|c| c.key.coord == sky).map(|c| c.triangles());
    assert!(shown.is_some_and(|t| t > 100), "the ball is meshed: {shown:?} triangles");
}

#[test]
fn a_stroke_over_more_chunks_than_the_cache_holds_is_saved_and_undone_exactly() {
    let gpu = common::gpu();
    let params = DensityParams::parse("plane:height=0.5", 1).expect("preset");
    let mut editor = Editor::new(&gpu, &params);
    // One stroke of 96 dabs, each writing 8 chunks: 384 chunk edits, more than the 320 slots.
    let dabs: Vec<Dab> = (0..96)
        .map(|i| dab(BrushMode::Dig, BrushShape::Cube, DVec3::new(f64::from(i % 12) * 64.0, 0.0, f64::from(i / 12) * 64.0), 6.0, 3.0))
        .collect();
    let chunks: Vec<ChunkCoord> = {
        let mut c: Vec<ChunkCoord> = dabs.iter().flat_map(Dab::chunks).collect();
        c.sort_by_key(|c| c.0.to_array());
        c.dedup();
        c
    };
    assert!(chunks.len() > strata::edit::cache::CACHE_SLOTS as usize);
    editor.begin_stroke();
    for d in &dabs {
        strata::edit::script::dab_waiting(&gpu, &mut editor, d).expect("dab applies");
    }
    editor.end_stroke();
    settle(&gpu, &mut editor).expect("settles");
    assert!(editor.store().len() > chunks.len() - strata::edit::cache::CACHE_SLOTS as usize, "edits were saved to make room");
    let generated = DensityParams::parse("plane:height=0.5", 1).expect("preset");
    let mut fresh = Editor::new(&gpu, &generated);
    let sample = [chunks[0], chunks[chunks.len() / 2], chunks[chunks.len() - 1]];
    let mut dug = Vec::new();
    for &c in &sample {
        let edited = editor.density(&gpu, c).expect("reads");
        assert!(edited != fresh.density(&gpu, c).expect("reads"), "chunk {c:?} is dug");
        dug.push(edited.iter().map(|v| v.to_bits()).collect::<Vec<u32>>());
    }
    assert_eq!(editor.stats().undo_steps, 1);
    editor.undo();
    settle(&gpu, &mut editor).expect("the undo lands");
    for &c in &chunks {
        let (a, b) = (editor.density(&gpu, c).expect("reads"), fresh.density(&gpu, c).expect("reads"));
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "chunk {c:?} is back to generated");
    }
    // The redo too needs more slots than there are: it goes on as saves free them.
    editor.redo();
    settle(&gpu, &mut editor).expect("the redo lands");
    for (&c, bits) in sample.iter().zip(&dug) {
        let again: Vec<u32> = editor.density(&gpu, c).expect("reads").iter().map(|v| v.to_bits()).collect();
        assert!(&again == bits, "chunk {c:?} is dug again, bit for bit");
    }
    assert_eq!((editor.stats().undo_steps, editor.stats().redo_steps), (1, 0));
}

#[test]
fn undo_during_a_drag_undoes_the_drag_so_far_and_the_brush_goes_on() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let centre = surface(&params, 8.0, 8.0);
    let first = dab(BrushMode::Dig, BrushShape::Sphere, centre, 6.0, 3.0);
    let second = dab(BrushMode::Raise, BrushShape::Sphere, centre + DVec3::new(4.0, 0.0, 0.0), 6.0, 2.0);
    let mut dragged = Editor::new(&gpu, &params);
    dragged.begin_stroke();
    dragged.dab(&gpu, &first).expect("dab applies");
    dragged.undo();
    assert!(matches!(dragged.dab(&gpu, &second), Err(strata::edit::EditError::Undoing)), "the brush waits for the undo");
    strata::edit::script::dab_waiting(&gpu, &mut dragged, &second).expect("then goes on");
    dragged.end_stroke();
    settle(&gpu, &mut dragged).expect("settles");
    // Only the second dab remains: the same as applying it alone.
    let mut alone = Editor::new(&gpu, &params);
    alone.dab(&gpu, &second).expect("dab applies");
    let chunks: Vec<ChunkCoord> = {
        let mut c = first.chunks();
        c.extend(second.chunks());
        c.sort_by_key(|c| c.0.to_array());
        c.dedup();
        c
    };
    assert!(bits(&density_of(&gpu, &mut dragged, &chunks)) == bits(&density_of(&gpu, &mut alone, &chunks)));
    // The rest of the drag is a new stroke: undoable, and what was undone can no longer be redone.
    assert_eq!((dragged.stats().undo_steps, dragged.stats().redo_steps), (1, 0));
}

#[test]
fn an_adopted_patch_replaces_local_edits_bit_for_bit_even_with_their_save_on_its_way() {
    use strata::edit::store::ChunkPatch;
    use strata_core::share::authority::{Authority, Edit, Outcome};
    use strata_core::share::protocol::EditId;
    let gpu = common::gpu();
    let params = DensityParams::terrain(6);
    let centre = surface(&params, 31.5, 2.0);
    // The server's truth: a dig here, applied by the CPU authority.
    let dig = ScriptedStroke {
        mode: BrushMode::Dig,
        shape: BrushShape::Sphere,
        centre: centre.to_array(),
        radius: 6.0,
        strength: 2.0,
        steps: 2,
        normal: None,
        material: Material::Auto,
        falloff: 0.5,
    };
    let mut server = Authority::new(params, 0, [], []);
    let Outcome::Applied { touched, .. } = server.apply(EditId([1; 16]), &Edit::Stroke(dig)) else { panic!("applies") };
    let patches: Vec<(ChunkCoord, ChunkPatch)> = server.settle().into_iter().map(|(c, _, p)| (c, p)).collect();
    assert!(touched.len() >= 2);
    // This client raised the ground there meanwhile (its own stroke, shown at once), and a save
    // of that is on its way back from the GPU when the server's patches arrive.
    let mut editor = Editor::new(&gpu, &params);
    editor.dab(&gpu, &dab(BrushMode::Raise, BrushShape::Sphere, centre, 8.0, 3.0)).expect("dab applies");
    let _ticket = editor.flush(&gpu);
    editor.adopt(patches.clone());
    settle(&gpu, &mut editor).expect("settles");
    for (coord, patch) in &patches {
        assert_eq!(editor.store().get(*coord), Some(patch), "the store holds the server's patch for {coord:?}");
        let density = editor.density(&gpu, *coord).expect("reads back");
        for (i, bits) in patch.entries().expect("decodes") {
            assert_eq!(density[i as usize].to_bits(), bits, "sample {i} of {coord:?} is the server's, bit for bit");
        }
    }
    // Chunks the local stroke touched but the server's did not keep the local edit.
    assert_eq!(editor.stats().undo_steps, 0, "local undo is the server's now");
}
