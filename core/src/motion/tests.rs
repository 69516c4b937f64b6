//! The controller against real terrain (the CPU twin), headless and deterministic.

use super::probe::{GroundCache, field};
use super::*;
use crate::density::params::DensityParams;
use crate::edit::brush::{Brush, BrushMode, BrushShape, Dab, apply_cpu};
use crate::edit::store::{ChunkPatch, EditStore};
use crate::material::Material;
use crate::world::chunk::ChunkCoord;
use std::collections::HashMap;

const DT: f32 = 1.0 / 60.0;

/// A walker standing somewhere on a world: its camera, controller and the world's probe state.
struct Walker {
    camera: Camera,
    controller: Controller,
    params: DensityParams,
    store: EditStore,
    cache: GroundCache,
}

impl Walker {
    /// Dropped from a little above the ground at (x, z).
    fn at(params: DensityParams, x: f64, z: f64) -> Self {
        let ground = params.ground_level(x as f32, z as f32).expect("ground in range");
        let camera = Camera { position: DVec3::new(x, f64::from(ground) + 2.0 + EYE_HEIGHT, z), ..Camera::default() };
        let mut controller = Controller::new(24.0);
        controller.set_mode(MotionMode::Walk);
        Self { camera, controller, params, store: EditStore::default(), cache: GroundCache::default() }
    }

    fn feet(&self) -> DVec3 {
        self.camera.position - DVec3::Y * EYE_HEIGHT
    }

    fn step(&mut self, input: &MotionInput, unknown: &dyn Fn(glam::IVec3) -> bool) {
        let mut probe = self.cache.probe(&self.params, &self.store, unknown);
        self.controller.step(&mut self.camera, input, DT, &mut probe);
    }

    /// Walks `frames` frames of `input(frame)`, checking after each that the body is out of the rock.
    fn walk(&mut self, frames: usize, input: impl Fn(usize) -> MotionInput) {
        for f in 0..frames {
            self.step(&input(f), &|_| false);
            self.assert_in_air(f);
        }
    }

    /// The capsule's axis, from just above the feet to the head, is all air, and no sphere of
    /// the body is more than a tenth of a voxel into the rock where it is tested.
    fn assert_in_air(&mut self, frame: usize) {
        let feet = self.feet();
        let mut probe = self.cache.probe(&self.params, &self.store, &|_| false);
        for i in 0..=32 {
            let p = feet + DVec3::Y * (0.05 + (BODY_HEIGHT - 0.1) * f64::from(i) / 32.0);
            let (density, _) = field(&mut probe, p).unwrap();
            assert!(density <= 0.0, "frame {frame}: the body's axis is in rock {} above the feet at {p} (density {density})", p.y - feet.y);
        }
        // Each sphere of the body, a tenth of a voxel in from its surface, is air too.
        for h in sphere_heights() {
            for u in surface_directions() {
                let p = feet + DVec3::Y * h + u * (BODY_RADIUS - 0.1);
                let (density, _) = field(&mut probe, p).unwrap();
                assert!(density <= 0.0, "frame {frame}: the sphere at {h} is in rock at {p} (density {density})");
            }
        }
    }

    /// Digs a sphere into the stored edits, as a stroke that has reached the store.
    fn dig(&mut self, centre: DVec3, radius: f32, amount: f32) {
        let dab = Dab {
            brush: Brush { mode: BrushMode::Dig, shape: BrushShape::Sphere, radius, strength: 1.0, falloff: 0.3 },
            centre,
            amount,
            plane: None,
            material: Material::Auto,
        };
        let mut chunks: HashMap<ChunkCoord, Vec<f32>> = HashMap::new();
        for c in dab.chunks() {
            let generated = self.params.chunk_field(c);
            let mut current = generated.clone();
            if let Some(p) = self.store.get(c) {
                p.apply(&mut current).unwrap();
            }
            chunks.insert(c, current);
        }
        apply_cpu(&dab, &mut chunks);
        for (c, edited) in chunks {
            self.store.insert(c, ChunkPatch::diff(&edited, &self.params.chunk_field(c)));
        }
    }
}

fn forward() -> MotionInput {
    MotionInput { movement: Vec3::Z, ..MotionInput::default() }
}

#[test]
fn flying_moves_along_the_view_and_stops_at_the_world_limit() {
    let mut camera = Camera { yaw: 0.0, pitch: 0.0, ..Camera::default() };
    let mut c = Controller::new(10.0);
    let start = camera.position;
    c.step(&mut camera, &forward(), 0.5, &mut NoGround);
    assert!((camera.position - (start + DVec3::new(0.0, 0.0, -5.0))).length() < 1e-5, "{}", camera.position);
    camera.position = DVec3::new(WORLD_LIMIT - 1.0, 0.0, 0.0);
    camera.yaw = std::f32::consts::FRAC_PI_2;
    c.step(&mut camera, &MotionInput { fast: true, ..forward() }, 1.0, &mut NoGround);
    assert_eq!(camera.position.x, WORLD_LIMIT);
}

/// A probe that knows nothing (flying never asks it).
struct NoGround;
impl DensityProbe for NoGround {
    fn sample(&mut self, _: glam::IVec3) -> Option<f32> {
        None
    }
}

#[test]
fn a_walker_falls_onto_the_ground_and_stands_on_it() {
    let mut w = Walker::at(DensityParams::terrain(7), 40.0, -25.0);
    let start = w.feet();
    w.walk(120, |_| MotionInput::default());
    assert!(w.controller.is_grounded(), "standing after two seconds");
    assert!(w.feet().y < start.y - 1.0, "it fell: {} → {}", start.y, w.feet().y);
    // Standing still stays still.
    let standing = w.feet();
    w.walk(60, |_| MotionInput::default());
    assert!((w.feet() - standing).length() < 0.05, "{standing} → {}", w.feet());
}

#[test]
fn walking_over_hills_for_thousands_of_frames_never_ends_in_rock() {
    for (seed, x, z, yaw) in [(7, 40.0, -25.0, 1.85f32), (3, -300.0, 120.0, 0.4), (11, 900.0, 900.0, -2.2)] {
        let mut w = Walker::at(DensityParams::terrain(seed), x, z);
        w.camera.yaw = yaw;
        let (mut path, mut last) = (0.0, w.feet());
        let mut grounded = 0;
        for f in 0..3000 {
            // Forward, turning slowly, running now and then, jumping every few seconds.
            let input = MotionInput {
                movement: Vec3::new(0.3 * ((f / 400) % 2) as f32, 0.0, 1.0),
                turn: Vec2::new(0.002, 0.0),
                fast: (f / 700) % 2 == 1,
                jump: f % 240 == 100,
                ..MotionInput::default()
            };
            w.step(&input, &|_| false);
            w.assert_in_air(f);
            grounded += usize::from(w.controller.is_grounded());
            path += (w.feet() - last).with_y(0.0).length();
            last = w.feet();
        }
        // 50 s at 7 voxels a second, a third of it running: 450 voxels on the level.
        assert!(path > 300.0, "seed {seed}: it walked only {path} voxels");
        assert!(grounded > 2000, "seed {seed}: on the ground {grounded} of 3000 frames");
    }
}

#[test]
fn chunk_borders_and_eight_chunk_corners_hold_the_walker() {
    // Walk through (0, ·, 0) and (32, ·, 32) where 4 columns of chunks meet; the ground there
    // crosses y = 0 or 32 on some seeds, where 8 chunks meet.
    for seed in [1, 2, 5, 9] {
        let mut w = Walker::at(DensityParams::terrain(seed), -10.0, -10.0);
        // Yaw so that forward is +x +z: the diagonal through the corners.
        w.camera.yaw = 3.0 * std::f32::consts::FRAC_PI_4;
        w.walk(900, |_| forward());
        assert!(w.feet().x > 32.0 && w.feet().z > 32.0, "seed {seed}: it crossed the corners ({})", w.feet());
    }
}

#[test]
fn digging_under_the_feet_drops_the_walker_into_the_pit_and_it_climbs_out() {
    let mut w = Walker::at(DensityParams::terrain(7), 40.0, -25.0);
    w.walk(120, |_| MotionInput::default());
    let standing = w.feet();
    w.dig(standing, 5.0, 40.0);
    w.walk(180, |_| MotionInput::default());
    assert!(w.controller.is_grounded());
    let bottom = w.feet();
    assert!(bottom.y < standing.y - 2.5, "it fell into the pit: {} → {}", standing.y, bottom.y);
    // And climbs out: walking, jumping where the wall stops it.
    let mut last = w.feet();
    for f in 0..600 {
        let blocked = (w.feet() - last).with_y(0.0).length() < 0.3 * WALK_SPEED * f64::from(DT);
        last = w.feet();
        w.step(&MotionInput { jump: blocked, ..forward() }, &|_| false);
        w.assert_in_air(f);
    }
    assert!(w.feet().y > standing.y - 0.5, "out of the pit, from {bottom} to {}", w.feet());
}

#[test]
fn the_walker_waits_for_ground_it_does_not_know_yet_and_then_goes_on() {
    let mut w = Walker::at(DensityParams::terrain(7), 40.0, -25.0);
    let start = w.camera.position;
    for _ in 0..100 {
        w.step(&forward(), &|_| true);
        assert!(w.controller.is_waiting());
    }
    assert_eq!(w.camera.position, start, "nothing moves while the ground is unknown");
    w.walk(120, |_| forward());
    assert!(!w.controller.is_waiting());
    assert!((w.camera.position - start).with_y(0.0).length() > 5.0, "then it walks");
}

#[test]
fn the_same_walk_twice_ends_in_the_same_place() {
    let run = || {
        let mut w = Walker::at(DensityParams::terrain(4), 100.0, 50.0);
        w.walk(600, |f| MotionInput { turn: Vec2::new(0.004, 0.0), jump: f % 90 == 0, ..forward() });
        w.camera.position
    };
    assert_eq!(run(), run());
}

#[test]
fn a_wall_stops_the_walker_and_it_slides_along() {
    // A plane world with a wall: density is a floor at y = 0 united with a wall at x > 10.
    struct Room;
    impl DensityProbe for Room {
        fn sample(&mut self, p: glam::IVec3) -> Option<f32> {
            Some((-(p.y as f32) + 0.5).max(p.x as f32 - 10.5))
        }
    }
    let mut camera = Camera { position: DVec3::new(0.0, 1.0 + EYE_HEIGHT, 0.0), yaw: 1.2, ..Camera::default() };
    let mut c = Controller::new(10.0);
    c.set_mode(MotionMode::Walk);
    for _ in 0..300 {
        c.step(&mut camera, &forward(), DT, &mut Room);
    }
    let feet = camera.position - DVec3::Y * EYE_HEIGHT;
    assert!(feet.x < 10.5 - BODY_RADIUS + 0.1, "stopped by the wall: {feet}");
    // Forward is (0.93, 0, -0.36): along the wall, the walker keeps the -z part of its speed.
    assert!(feet.z < -0.3 * WALK_SPEED * 5.0, "slid along it: {feet}");
    assert!((feet.y - 0.5).abs() < 0.1, "on the floor: {feet}");
}

#[test]
fn small_ledges_are_stepped_onto_and_high_ones_need_a_jump() {
    // Terraces: the floor rises by `rise` every 6 voxels along -z.
    struct Terraces(f32);
    impl DensityProbe for Terraces {
        fn sample(&mut self, p: glam::IVec3) -> Option<f32> {
            let terrace = (-(p.z as f32) / 6.0).floor().max(0.0);
            Some(terrace * self.0 + 0.5 - p.y as f32)
        }
    }
    let climb = |rise: f32, jump: bool| {
        let mut camera = Camera { position: DVec3::new(0.5, 1.0 + EYE_HEIGHT, 2.0), yaw: 0.0, ..Camera::default() };
        let mut c = Controller::new(10.0);
        c.set_mode(MotionMode::Walk);
        let mut last = camera.position;
        for _ in 0..240 {
            // Jumping as a person does: when the walk is stopped.
            let blocked = (last - camera.position).length() < 0.3 * WALK_SPEED * f64::from(DT);
            last = camera.position;
            c.step(&mut camera, &MotionInput { jump: jump && blocked, ..forward() }, DT, &mut Terraces(rise));
        }
        camera.position.y - EYE_HEIGHT
    };
    assert!(climb(1.0, false) > 4.0, "one-voxel steps are walked up");
    assert!(climb(2.5, false) < 1.0, "two-and-a-half-voxel ledges stop a walker");
    assert!(climb(2.5, true) > 5.0, "and are jumped up");
}
