//! Worlds that last, on lavapipe: a flush puts every edit into the store without evicting it,
//! a saved and reopened world is the same density, meshes and frame, and random strokes,
//! flights and saves and loads at random points never lose a bit, and closing the window writes
//! what is unsaved, its autosaves offered on the next start and never lost.

mod common;

use common::{Rng, surface};

use glam::DVec3;
use std::collections::HashMap;
use strata::density::params::DensityParams;
use strata::edit::brush::{Brush, BrushMode, BrushShape, Dab};
use strata::edit::script::{ScriptedStroke, flush_all, settle};
use strata::gpu::Gpu;
use strata::material::Material;
use strata::render::Camera;
use strata::save::file::{Autosaves, DiskStorage};
use strata::save::format::{self, WorldFile};
use strata::save::{SaveContext, SavedMarks, Snapshot, WorldRequest, WorldStorage};
use strata::scene::{Scene, SceneOptions};
use strata::world::World;
use strata::world::chunk::ChunkCoord;
use strata::world::ring::RingLayout;

const LAYOUT: RingLayout = RingLayout { radius: 1, below: 1, above: 1, coarse_levels: 0 };

fn stroke(mode: BrushMode, centre: DVec3, radius: f32, steps: u32) -> ScriptedStroke {
    ScriptedStroke {
        mode,
        shape: BrushShape::Sphere,
        centre: centre.to_array(),
        radius,
        strength: 2.0,
        steps,
        normal: None,
        material: Material::Auto,
        falloff: 0.5,
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|f| f.to_bits()).collect()
}

/// Flushes the world's edits into its store, waits, and writes the world file's bytes.
fn save(gpu: &Gpu, world: &mut World, camera: &Camera) -> Vec<u8> {
    flush_all(gpu, &mut world.edits).expect("the flush lands");
    Snapshot::of(world, camera, &Brush::default()).encode().expect("encodes")
}

fn open(bytes: &[u8]) -> WorldFile {
    format::decode(bytes).expect("the saved world opens")
}

#[test]
fn a_flush_puts_every_edit_in_the_store_and_keeps_the_chunks_resident() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let at = surface(&params, 31.0, 31.0);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.build_all(&gpu, at).expect("builds");
    world.apply_strokes(&gpu, &[stroke(BrushMode::Dig, at, 8.0, 3)]).expect("stroke applies");
    let touched =
        Dab { brush: Brush { radius: 8.0, ..Brush::default() }, centre: at, amount: 1.0, plane: None, material: Material::Auto }.chunks();
    settle(&gpu, &mut world.edits).expect("settles");
    assert!(world.edits.store().is_empty() && world.edits.has_unflushed(), "the edits are only on the GPU");
    let resident = world.edits.stats().resident_chunks;
    let ticket = world.flush(&gpu);
    assert_eq!(world.flushed(ticket), Ok(false), "the copies are on their way");
    // A dab between the flush and its landing keeps its chunks dirty: it is newer than the copy.
    world
        .dab(
            &gpu,
            &Dab {
                brush: Brush { mode: BrushMode::Raise, radius: 3.0, ..Brush::default() },
                centre: at,
                amount: 1.0,
                plane: None,
                material: Material::Auto,
            },
        )
        .expect("dab applies");
    settle(&gpu, &mut world.edits).expect("settles");
    assert_eq!(world.flushed(ticket), Ok(true));
    assert_eq!(world.edits.stats().resident_chunks, resident, "nothing was evicted");
    assert!(touched.iter().all(|c| world.edits.store().contains(*c)), "every touched chunk is in the store");
    assert!(world.edits.has_unflushed(), "the dab after the flush is not in the store yet");
    // The store's patch of each chunk is exactly its density at the flush: a fresh world made
    // from the store alone reads the same bits (the later dab aside, flushed again first).
    let ticket = world.flush(&gpu);
    settle(&gpu, &mut world.edits).expect("settles");
    assert_eq!(world.flushed(ticket), Ok(true));
    assert!(!world.edits.has_unflushed());
    let bytes = save(&gpu, &mut world, &Camera::default());
    let mut reopened = World::new(&gpu, params, LAYOUT);
    strata::save::open(&mut reopened, &gpu, open(&bytes));
    for c in touched {
        let (a, b) = (world.edits.density(&gpu, c).expect("reads"), reopened.edits.density(&gpu, c).expect("reads"));
        assert!(bits(&a) == bits(&b), "chunk {c:?} reopens bit for bit");
    }
}

#[test]
fn a_saved_world_reopens_with_the_same_density_meshes_and_frame() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(7);
    let layout = RingLayout { radius: 2, below: 1, above: 1, coarse_levels: 0 };
    let mut scene = Scene::new(&gpu, &SceneOptions { density: params, layout: Some(layout), ..Default::default() });
    scene.camera.pitch = -0.6;
    let ground = surface(&params, scene.camera.position.x + 30.0, scene.camera.position.z - 40.0);
    let strokes = [
        stroke(BrushMode::Dig, ground, 12.0, 4),
        stroke(BrushMode::Raise, ground + DVec3::new(20.0, 0.0, 5.0), 6.0, 3),
        stroke(BrushMode::Smooth, ground + DVec3::new(8.0, 0.0, 0.0), 9.0, 2),
        ScriptedStroke { material: Material::Snow, ..stroke(BrushMode::Paint, ground + DVec3::new(-6.0, 0.0, 3.0), 10.0, 1) },
    ];
    scene.world.apply_strokes(&gpu, &strokes).expect("strokes apply");
    let frame = scene.render_headless(&gpu, 320, 180).expect("renders");
    let meshes = common::world_meshes(&gpu, &scene.world);
    let camera = scene.camera;
    let bytes = save(&gpu, &mut scene.world, &camera);
    let file = open(&bytes);
    assert!(file.chunks.len() >= 4, "{} edited chunks saved", file.chunks.len());
    let coords: Vec<ChunkCoord> = file.chunks.iter().map(|(c, _)| *c).collect();
    let density: HashMap<ChunkCoord, Vec<u32>> =
        coords.iter().map(|&c| (c, bits(&scene.world.edits.density(&gpu, c).expect("reads")))).collect();
    let mut reopened = Scene::new(
        &gpu,
        &SceneOptions { density: DensityParams::terrain(1), layout: Some(layout), world: Some(file), ..SceneOptions::default() },
    );
    assert_eq!(reopened.camera, camera, "the camera comes back");
    assert_eq!(*reopened.world.params(), params, "the generation parameters come back");
    let again = reopened.render_headless(&gpu, 320, 180).expect("renders");
    for &c in &coords {
        assert!(bits(&reopened.world.edits.density(&gpu, c).expect("reads")) == density[&c], "chunk {c:?} density");
    }
    assert!(common::world_meshes(&gpu, &reopened.world) == meshes, "the same meshes");
    let differing = frame.chunks(4).zip(again.chunks(4)).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "the same frame ({differing} pixels differ)");
    // Saving the reopened world gives the same bytes: nothing was lost or added.
    assert!(save(&gpu, &mut reopened.world, &camera) == bytes, "a reopened world saves to the same bytes");
}

#[test]
fn random_strokes_flights_saves_and_loads_never_lose_a_bit() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(11);
    let mut rng = Rng::new(0x51a7_a5a7_e5ed_0001);
    let mut camera = surface(&params, 0.0, 0.0);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.build_all(&gpu, camera).expect("builds");
    let mut model: HashMap<ChunkCoord, Vec<u32>> = HashMap::new();
    let (mut strokes, mut flights, mut reloads) = (0, 0, 0);
    for step in 0..30 {
        match rng.next() % 5 {
            0 => {
                // Far away (beyond what the cache holds) or back home.
                let home = rng.next().is_multiple_of(2);
                camera = if home {
                    surface(&params, 0.0, 0.0)
                } else {
                    surface(&params, rng.range(-4000.0, 4000.0), rng.range(-4000.0, 4000.0))
                };
                world.build_all(&gpu, camera).expect("flies");
                flights += 1;
            }
            1 => {
                // Save, then carry on in a world opened from the file.
                let bytes = save(&gpu, &mut world, &Camera { position: camera, ..Camera::default() });
                let file = open(&bytes);
                world = World::new(&gpu, DensityParams::terrain(99), LAYOUT);
                strata::save::open(&mut world, &gpu, file);
                assert!(SavedMarks::all_saved(world.edits.store()).is_saved(world.edits.store()));
                world.build_all(&gpu, camera).expect("builds");
                reloads += 1;
            }
            _ => {
                let centre = surface(&params, camera.x + rng.range(-40.0, 40.0), camera.z + rng.range(-40.0, 40.0));
                let s = rng.stroke(centre);
                world.apply_strokes(&gpu, std::slice::from_ref(&s)).expect("stroke applies");
                world.build_all(&gpu, camera).expect("re-meshes");
                for c in s.dabs()[0].chunks() {
                    model.insert(c, bits(&world.edits.density(&gpu, c).expect("reads")));
                }
                strokes += 1;
            }
        }
        settle(&gpu, &mut world.edits).expect("settles");
        for (c, expected) in &model {
            let got = bits(&world.edits.density(&gpu, *c).expect("reads"));
            assert!(&got == expected, "step {step}: chunk {c:?} lost its edit");
        }
    }
    assert!(strokes >= 8 && flights >= 3 && reloads >= 3, "{strokes} strokes, {flights} flights, {reloads} reloads");
}

#[test]
fn new_parameters_need_a_new_world_once_there_are_edits() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(4);
    let at = surface(&params, 8.0, 8.0);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.build_all(&gpu, at).expect("builds");
    let triangles = world.triangles();
    // Without edits, new parameters regenerate every chunk through every pass.
    let other = DensityParams::terrain(5);
    world.set_params(&gpu, other).expect("no edits yet");
    world.build_all(&gpu, at).expect("builds");
    assert_eq!(*world.params(), other);
    assert_ne!(world.triangles(), triangles, "the other seed is another terrain");
    let mut fresh = World::new(&gpu, other, LAYOUT);
    fresh.build_all(&gpu, at).expect("builds");
    assert!(common::world_meshes(&gpu, &world) == common::world_meshes(&gpu, &fresh), "the same as a world made with them");
    let c = ChunkCoord::containing(at);
    let generated = other.chunk_field(c);
    let cached = world.edits.density(&gpu, c).expect("reads");
    assert!(cached.iter().zip(&generated).all(|(a, b)| (a - b).abs() < 1e-3), "the editor's density pass uses them too");
    // With edits, the world refuses: they belong to the parameters they were made on.
    let at = surface(&other, 8.0, 8.0);
    world.apply_strokes(&gpu, &[stroke(BrushMode::Dig, at, 6.0, 2)]).expect("stroke applies");
    let e = world.set_params(&gpu, params).expect_err("refused").to_string();
    assert!(e.contains("starts a new world"), "{e}");
    assert_eq!(*world.params(), other);
    assert!(world.edits.is_edited());
}

/// Drives the window's storage frame by frame as the app does when its window is asked to
/// close, until it may close (or a write fails), the GPU settling between frames.
fn close(gpu: &Gpu, world: &mut World, storage: &mut DiskStorage, now: f64) -> Result<(), String> {
    let (camera, brush) = (Camera::default(), Brush::default());
    for _ in 0..500 {
        settle(gpu, &mut world.edits).expect("settles");
        let mut cx = SaveContext { world: &mut *world, gpu, camera: &camera, brush: &brush, now, stroking: false };
        storage.update(&mut cx);
        if storage.closing(&mut cx)? {
            return Ok(());
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("the window never got to close");
}

/// The edited chunks of a store (or a file), bit for bit.
fn patches(chunks: impl IntoIterator<Item = (ChunkCoord, Vec<u8>)>) -> Vec<(ChunkCoord, Vec<u8>)> {
    let mut p: Vec<_> = chunks.into_iter().collect();
    p.sort_by_key(|(c, _)| (c.0.x, c.0.y, c.0.z));
    p
}

fn store_patches(world: &World) -> Vec<(ChunkCoord, Vec<u8>)> {
    patches(world.edits.store().iter().map(|(c, p)| (c, p.as_bytes().to_vec())))
}

fn file_patches(path: &std::path::Path) -> Vec<(ChunkCoord, Vec<u8>)> {
    let file = strata::save::file::read(path).expect("the world file opens");
    patches(file.chunks.iter().map(|(c, p)| (*c, p.as_bytes().to_vec())))
}

#[test]
fn closing_the_window_keeps_every_edit_and_the_next_start_offers_what_was_never_saved() {
    let gpu = common::gpu();
    let dir = std::env::temp_dir().join(format!("strata-close-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let data = dir.join("data");
    let session = |s: &str| Autosaves::new(data.clone(), s.into());
    let params = DensityParams::terrain(6);
    let at = surface(&params, 20.0, 20.0);
    let mut world = World::new(&gpu, params, LAYOUT);
    world.build_all(&gpu, at).expect("builds");
    world.apply_strokes(&gpu, &[stroke(BrushMode::Dig, at, 7.0, 3)]).expect("stroke applies");
    // The edits are still only on the GPU: closing flushes them and writes the world's file.
    let cave = dir.join("cave.strata");
    let mut titled = DiskStorage::new(Some(cave.clone()), SavedMarks::default(), session("1-1"));
    close(&gpu, &mut world, &mut titled, 0.0).expect("closes");
    assert!(!store_patches(&world).is_empty());
    assert_eq!(file_patches(&cave), store_patches(&world), "the file holds every edit");

    // Untitled: closing keeps the world as the session's autosave, which the next start offers.
    world.apply_strokes(&gpu, &[stroke(BrushMode::Raise, at, 5.0, 2)]).expect("stroke applies");
    let mut untitled = DiskStorage::new(None, SavedMarks::default(), session("1-1"));
    close(&gpu, &mut world, &mut untitled, 0.0).expect("closes");
    let kept = session("1-1").path(None);
    assert_eq!(file_patches(&kept), store_patches(&world));
    let mut next = DiskStorage::new(None, SavedMarks::default(), session("2-2"));
    let mut fresh = World::new(&gpu, params, LAYOUT);
    let offers = next.status(&fresh).offers;
    assert_eq!(offers.len(), 1, "{offers:?}");
    assert!(offers[0].sentence.contains("never saved"), "{}", offers[0].sentence);
    let (label, recover) = offers[0].choices[0].clone();
    assert_eq!((label.as_str(), &recover), ("Open it", &WorldRequest::Recover(kept.display().to_string())));
    let (camera, brush) = (Camera::default(), Brush::default());
    let mut cx = SaveContext { world: &mut fresh, gpu: &gpu, camera: &camera, brush: &brush, now: 0.0, stroking: false };
    assert!(next.request(recover, &mut cx).is_some(), "the autosave opens");
    assert_eq!(store_patches(&fresh), store_patches(&world), "every edit came back");
    assert!(next.status(&fresh).offers.is_empty() && !next.status(&fresh).saved, "recovered, and not saved anywhere yet");
    // This session's own autosave goes under its own name, and the one it recovered stays.
    let own = session("2-2").path(None);
    assert_ne!(own, kept);
    close(&gpu, &mut fresh, &mut next, 100.0).expect("closes");
    assert_eq!(file_patches(&own), store_patches(&world));
    assert!(kept.exists(), "an autosave goes only once the world's file holds it");
    // A Save as that cannot land deletes nothing: the autosaves are all there is of the edits.
    let mut cx = SaveContext { world: &mut fresh, gpu: &gpu, camera: &camera, brush: &brush, now: 100.0, stroking: false };
    next.request(WorldRequest::SaveAs("/proc/strata/found".into()), &mut cx);
    assert!(close(&gpu, &mut fresh, &mut next, 100.0).is_err(), "the save fails");
    assert!(own.exists() && kept.exists(), "a failed save keeps every autosave");
    // Once the world is saved to a file, the autosaves it was made of are redundant.
    let mut cx = SaveContext { world: &mut fresh, gpu: &gpu, camera: &camera, brush: &brush, now: 100.0, stroking: false };
    next.request(WorldRequest::SaveAs(dir.join("found").display().to_string()), &mut cx);
    close(&gpu, &mut fresh, &mut next, 100.0).expect("closes");
    assert_eq!(file_patches(&dir.join("found.strata")), store_patches(&world));
    assert!(!own.exists() && !kept.exists(), "saved, the autosaves go");

    // An autosave newer than its world is offered, is never deleted by a save, and set aside
    // keeps its bytes.
    let left = dir.join("cave.autosave-3-3.strata");
    std::fs::copy(&cave, &left).expect("copies");
    let file = strata::save::file::read(&cave).expect("opens");
    let mut opened = DiskStorage::new(Some(cave.clone()), SavedMarks::of_file(&file), session("4-4"));
    assert_eq!(opened.status(&world).offers.len(), 1);
    world.apply_strokes(&gpu, &[stroke(BrushMode::Dig, at, 4.0, 2)]).expect("stroke applies");
    close(&gpu, &mut world, &mut opened, 0.0).expect("closes");
    assert_eq!(file_patches(&cave), store_patches(&world));
    assert!(left.exists(), "the autosave another session left is still there");
    let bytes = std::fs::read(&left).expect("reads");
    let mut cx = SaveContext { world: &mut world, gpu: &gpu, camera: &camera, brush: &brush, now: 0.0, stroking: false };
    opened.request(WorldRequest::SetAside(left.display().to_string()), &mut cx);
    let aside = dir.join("cave.recovered-3-3.strata");
    assert_eq!(std::fs::read(&aside).expect("kept aside"), bytes);
    let status = opened.status(&world);
    assert!(status.offers.is_empty() && status.notice.is_some_and(|n| n.contains("cave.recovered-3-3.strata")));

    // A world file another window wrote since this one opened it is not overwritten: closing
    // keeps this window's edits in its autosave instead.
    let mut this =
        DiskStorage::new(Some(cave.clone()), SavedMarks::of_file(&strata::save::file::read(&cave).expect("opens")), session("6-6"));
    std::thread::sleep(std::time::Duration::from_millis(20));
    let theirs = std::fs::read(&cave).expect("reads");
    std::fs::write(&cave, &theirs).expect("another window saves");
    world.apply_strokes(&gpu, &[stroke(BrushMode::Raise, at, 4.0, 2)]).expect("stroke applies");
    let mut cx = SaveContext { world: &mut world, gpu: &gpu, camera: &camera, brush: &brush, now: 0.0, stroking: false };
    this.request(WorldRequest::Save, &mut cx);
    let e = this.status(&world).error.expect("refused");
    assert!(e.contains("was not overwritten"), "{e}");
    close(&gpu, &mut world, &mut this, 0.0).expect("closes");
    assert_eq!(std::fs::read(&cave).expect("reads"), theirs, "their save stays");
    assert_eq!(file_patches(&session("6-6").path(Some(&cave))), store_patches(&world), "this window's edits are in its autosave");

    // A save that cannot land keeps the window open and says why.
    let mut nowhere = DiskStorage::new(Some("/proc/strata/cave.strata".into()), SavedMarks::default(), session("5-5"));
    let e = close(&gpu, &mut world, &mut nowhere, 0.0).expect_err("cannot write there");
    assert!(e.contains("cannot be saved"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
