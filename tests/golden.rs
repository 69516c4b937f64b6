//! Golden images on lavapipe: fixed seeds, cameras and sizes rendered headless and compared
//! with the references in `tests/golden/` by the mean and the 99th percentile of the per-pixel
//! difference (a perceptual tolerance for a software rasteriser's rounding, strict enough to catch
//! a changed material, light or sea). On failure `target/golden/NAME-actual.png` and
//! `NAME-difference.png` are written for a person to open. `STRATA_BLESS=1` rewrites the
//! references on purpose and then fails each test: a run that blesses has compared nothing, so
//! it must never pass (nor may a CI run with the variable left set). Look at the new references,
//! then run again without it.

mod common;

use glam::DVec3;
use std::path::{Path, PathBuf};
use strata::density::params::DensityParams;
use strata::edit::brush::{BrushMode, BrushShape};
use strata::edit::script::ScriptedStroke;
use strata::material::Material;
use strata::render::Camera;
use strata::scene::{Scene, SceneOptions};
use strata::world::ring::RingLayout;

const WIDTH: u32 = 480;
const HEIGHT: u32 = 270;
/// Mean and 99th-percentile limits of the per-pixel difference (largest channel, 0–255).
const MEAN_LIMIT: f64 = 1.5;
const P99_LIMIT: u8 = 24;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Per pixel, the largest channel difference.
fn differences(a: &[u8], b: &[u8]) -> Vec<u8> {
    a.chunks(4).zip(b.chunks(4)).map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0)).collect()
}

/// The mean and the 99th percentile of per-pixel differences.
fn statistics(diff: &[u8]) -> (f64, u8) {
    let mean = diff.iter().map(|&d| f64::from(d)).sum::<f64>() / diff.len() as f64;
    let mut sorted = diff.to_vec();
    sorted.sort_unstable();
    (mean, sorted[sorted.len() * 99 / 100])
}

/// Rewrites `name`'s reference with `rgba`, checks that it reads back as the frame, and fails
/// saying how far the new reference is from the old one.
fn bless(name: &str, reference: &Path, rgba: &[u8]) -> ! {
    let old = image::open(reference).ok().map(|i| i.to_rgba8()).filter(|i| i.dimensions() == (WIDTH, HEIGHT));
    image::save_buffer(reference, rgba, WIDTH, HEIGHT, image::ColorType::Rgba8).expect("the reference is written");
    let written = image::open(reference).expect("the new reference reads back").to_rgba8();
    assert!(written.as_raw() == rgba, "{name}: the written reference does not read back as the rendered frame");
    let change = old.map_or("no usable reference before".into(), |o| {
        let (mean, p99) = statistics(&differences(rgba, o.as_raw()));
        format!("from the old one: mean {mean:.3}, 99th percentile {p99}")
    });
    panic!("{name}: blessed {} ({change}); look at it, then run again without STRATA_BLESS to compare", reference.display());
}

fn check(name: &str, rgba: &[u8]) {
    let reference = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("STRATA_BLESS").is_some() {
        bless(name, &reference, rgba);
    }
    let want = image::open(&reference)
        .unwrap_or_else(|e| panic!("{} cannot be read ({e}); render it with STRATA_BLESS=1", reference.display()))
        .to_rgba8();
    assert_eq!(want.dimensions(), (WIDTH, HEIGHT), "{name}: the reference has another size");
    let diff = differences(rgba, want.as_raw());
    let (mean, p99) = statistics(&diff);
    eprintln!("{name}: mean difference {mean:.3}, 99th percentile {p99}");
    if mean > MEAN_LIMIT || p99 > P99_LIMIT {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden");
        std::fs::create_dir_all(&out).expect("target/golden is made");
        image::save_buffer(out.join(format!("{name}-actual.png")), rgba, WIDTH, HEIGHT, image::ColorType::Rgba8).expect("written");
        let heat: Vec<u8> = diff.iter().flat_map(|&d| [d.saturating_mul(4), 0, 0, 255]).collect();
        image::save_buffer(out.join(format!("{name}-difference.png")), &heat, WIDTH, HEIGHT, image::ColorType::Rgba8).expect("written");
        panic!(
            "{name} differs from its reference: mean {mean:.3} (limit {MEAN_LIMIT}), 99th percentile {p99} (limit {P99_LIMIT}); see {}",
            out.display()
        );
    }
}

fn render(options: SceneOptions, camera: Camera, strokes: &[ScriptedStroke]) -> Vec<u8> {
    let gpu = common::gpu();
    let mut scene = Scene::new(&gpu, &SceneOptions { camera: Some(camera), ..options });
    scene.world.apply_strokes(&gpu, strokes).expect("strokes apply");
    scene.render_headless(&gpu, WIDTH, HEIGHT).expect("the frame renders")
}

#[test]
fn seed_7_shows_hills_cliffs_beaches_snow_and_the_sea() {
    let options =
        SceneOptions { layout: Some(RingLayout { radius: 6, coarse_levels: 0, ..RingLayout::default() }), ..SceneOptions::default() };
    let camera = strata::scene::start_camera(&options.density, 0.0, 0.0);
    check("seed7", &render(options, camera, &[]));
}

#[test]
fn a_shore_up_close_shows_sand_foam_and_the_ground_through_the_water() {
    let options = SceneOptions {
        density: DensityParams::terrain(7),
        layout: Some(RingLayout { radius: 3, coarse_levels: 0, ..RingLayout::default() }),
        ..SceneOptions::default()
    };
    let camera =
        Camera { position: DVec3::new(70.0, 18.0, 55.0), yaw: 120f32.to_radians(), pitch: -25f32.to_radians(), ..Camera::default() };
    check("shore", &render(options, camera, &[]));
}

#[test]
fn rock_painted_onto_grass_shows_as_rock() {
    let density = DensityParams::parse("plane:height=0.5", 3).expect("preset");
    let options =
        SceneOptions { density, layout: Some(RingLayout { radius: 2, below: 1, above: 1, coarse_levels: 0 }), ..SceneOptions::default() };
    let camera = Camera { position: DVec3::new(0.0, 24.0, 40.0), yaw: 0.0, pitch: -0.5, ..Camera::default() };
    let paint = |material, centre: [f64; 3], shape| ScriptedStroke {
        mode: BrushMode::Paint,
        shape,
        centre,
        radius: 9.0,
        strength: 2.0,
        steps: 1,
        normal: None,
        material,
        falloff: 0.5,
    };
    let strokes = [
        paint(Material::Rock, [-10.0, 0.5, 10.0], BrushShape::Sphere),
        paint(Material::Snow, [10.0, 0.5, 10.0], BrushShape::Cube),
        paint(Material::Sand, [0.0, 0.5, -6.0], BrushShape::Sphere),
    ];
    check("paint", &render(options, camera, &strokes));
}
