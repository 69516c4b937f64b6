//! Walking in a world on lavapipe: the walker waits for ground that is not built, stands on
//! what is, and falls into a pit dug on the GPU under its feet once the edit has been read back
//! into the store (the probe never guesses at density the GPU holds).

mod common;

use glam::DVec3;
use strata::density::params::DensityParams;
use strata::edit::brush::{Brush, BrushMode, Dab};
use strata::gpu::Gpu;
use strata::material::Material;
use strata::motion::{EYE_HEIGHT, MotionInput, MotionMode, WorldMotion};
use strata::render::Camera;
use strata::world::World;
use strata::world::ring::RingLayout;

const DT: f32 = 1.0 / 60.0;

/// One frame as the app runs it: the world follows the camera, then the walker moves.
fn frame(gpu: &Gpu, world: &mut World, motion: &mut WorldMotion, camera: &mut Camera) {
    world.update(gpu, camera.position, camera.forward()).expect("the world updates");
    gpu.wait().expect("the GPU finishes");
    motion.step(gpu, world, camera, &MotionInput::default(), DT);
}

#[test]
fn a_walker_waits_for_the_ground_stands_on_it_and_falls_into_a_pit_dug_under_it() {
    let gpu = common::gpu();
    let params = DensityParams::terrain(7);
    let ground = f64::from(params.ground_level(40.0, -25.0).expect("ground"));
    let mut camera = Camera { position: DVec3::new(40.0, ground + 2.0 + EYE_HEIGHT, -25.0), ..Camera::default() };
    let mut world = World::new(&gpu, params, RingLayout { radius: 1, below: 1, above: 1, coarse_levels: 0 });
    let mut motion = WorldMotion::new(24.0);
    motion.controller.set_mode(MotionMode::Walk);

    // Nothing is built yet: the walker waits where it is.
    let start = camera.position;
    motion.step(&gpu, &mut world, &mut camera, &MotionInput::default(), DT);
    assert!(motion.controller.is_waiting());
    assert_eq!(camera.position, start);

    world.build_all(&gpu, camera.position).expect("the world builds");
    for _ in 0..120 {
        frame(&gpu, &mut world, &mut motion, &mut camera);
    }
    assert!(motion.controller.is_grounded(), "standing on the built ground");
    let standing = camera.position.y - EYE_HEIGHT;
    assert!((standing - ground).abs() < 1.5, "on the surface: feet at {standing}, ground at {ground}");

    let dig = Dab {
        brush: Brush { mode: BrushMode::Dig, radius: 5.0, ..Brush::default() },
        centre: camera.position - DVec3::Y * EYE_HEIGHT,
        amount: 40.0,
        plane: None,
        material: Material::Auto,
    };
    world.edits.begin_stroke();
    world.dab(&gpu, &dig).expect("the dab applies");
    world.edits.end_stroke();
    // The dug chunks are on the GPU only: the walker waits for their copy, then falls.
    let mut waited = 0;
    for _ in 0..240 {
        let before = camera.position;
        frame(&gpu, &mut world, &mut motion, &mut camera);
        if motion.controller.is_waiting() {
            waited += 1;
            assert_eq!(camera.position, before, "nothing moves while waiting");
        }
    }
    assert!(waited >= 1, "the walker waited for the edit to reach the store");
    assert!(!world.edits.has_unflushed(), "its wait read the edit back");
    let bottom = camera.position.y - EYE_HEIGHT;
    assert!(bottom < standing - 2.5, "it fell into the pit: feet {standing} → {bottom}");
    assert!(motion.controller.is_grounded(), "and stands on its floor");
}
