//! How the camera moves: plain logic from input, a time step and a density probe to a new pose,
//! used by the app, the benchmarks and the tests alike. It flies, or it walks: a capsule with
//! gravity that collides with the density field itself (no mesh collider), slides along walls
//! and steep slopes, steps up small ledges and jumps. Where the probe does not know the ground
//! yet, the walker waits rather than guess.

pub mod probe;

use crate::camera::Camera;
use crate::world::chunk::WORLD_LIMIT;
use glam::{DVec3, Vec2, Vec3};
use probe::{DensityProbe, field};

/// Flying through everything, or walking on the ground.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MotionMode {
    #[default]
    Fly,
    Walk,
}

/// One frame's input, from whatever device gave it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionInput {
    /// -1 to 1 each: right, up (fly only), forward.
    pub movement: Vec3,
    /// Turn in radians: yaw (right positive), pitch (up positive).
    pub turn: Vec2,
    /// A move in the view's plane in voxels, applied once (two fingers gliding).
    pub glide: Vec2,
    pub fast: bool,
    /// Jump (walk only; when standing on something).
    pub jump: bool,
}

/// The walker's body, in voxels: a capsule from the feet up, the eye near its top.
pub const BODY_RADIUS: f64 = 0.7;
pub const BODY_HEIGHT: f64 = 3.4;
pub const EYE_HEIGHT: f64 = 3.0;
/// Ledges up to this high are stepped onto without a jump.
pub const STEP_HEIGHT: f64 = 1.1;
pub const WALK_SPEED: f64 = 7.0;
/// Shift multiplies the walking speed by this (and flying's by 4).
pub const RUN_FACTOR: f64 = 2.5;
pub const GRAVITY: f64 = 30.0;
/// A jump's starting speed: about 2.8 voxels up.
pub const JUMP_SPEED: f64 = 13.0;
const FALL_LIMIT: f64 = 80.0;
/// Ground whose normal is at least this upright is stood on; steeper, the walker slides.
const WALKABLE: f32 = 0.6;
/// The longest move in one collision step, well under the body's radius, so nothing is passed
/// through.
const SUBSTEP_DISTANCE: f64 = 0.2;
/// How quickly the walker turns its motion in the air (per second): enough to get onto a
/// ledge after a jump from against it.
const AIR_CONTROL: f64 = 10.0;

/// Moves a [`Camera`]; remembers the walker's velocity and footing between frames.
#[derive(Clone, Debug, Default)]
pub struct Controller {
    pub mode: MotionMode,
    /// Fly speed in voxels per second.
    pub fly_speed: f32,
    velocity: DVec3,
    grounded: bool,
    waiting: bool,
}

impl Controller {
    pub fn new(fly_speed: f32) -> Self {
        Self { fly_speed, ..Self::default() }
    }

    /// Standing on walkable ground.
    pub fn is_grounded(&self) -> bool {
        self.grounded
    }

    /// The last step waited for ground the probe does not know yet.
    pub fn is_waiting(&self) -> bool {
        self.waiting
    }

    /// Switches between flying and walking; a walker starts falling from where the camera is.
    pub fn set_mode(&mut self, mode: MotionMode) {
        if mode != self.mode {
            *self = Self { mode, fly_speed: self.fly_speed, ..Self::default() };
        }
    }

    /// One frame: turns the camera, then flies it or walks it `dt` seconds against `probe`.
    pub fn step(&mut self, camera: &mut Camera, input: &MotionInput, dt: f32, probe: &mut impl DensityProbe) {
        camera.yaw += input.turn.x;
        camera.pitch += input.turn.y;
        camera.clamp_pitch();
        match self.mode {
            MotionMode::Fly => self.fly(camera, input, dt),
            MotionMode::Walk => self.walk(camera, input, f64::from(dt), probe),
        }
        camera.position = camera.position.clamp(DVec3::splat(-WORLD_LIMIT), DVec3::splat(WORLD_LIMIT));
    }

    fn fly(&mut self, camera: &mut Camera, input: &MotionInput, dt: f32) {
        let m = input.movement;
        let dir = camera.forward() * m.z + camera.right() * m.x + Vec3::Y * m.y;
        let speed = self.fly_speed * if input.fast { 4.0 } else { 1.0 };
        camera.position += (dir.normalize_or_zero() * speed * dt).as_dvec3();
        camera.position += glide_move(camera, input.glide, self.fly_speed).as_dvec3();
    }

    fn walk(&mut self, camera: &mut Camera, input: &MotionInput, dt: f64, probe: &mut impl DensityProbe) {
        let feet = camera.position - DVec3::Y * EYE_HEIGHT;
        let level = level_forward(camera);
        let wish = (camera.right() * input.movement.x + level * input.movement.z).clamp_length_max(1.0).as_dvec3()
            * WALK_SPEED
            * if input.fast { RUN_FACTOR } else { 1.0 };
        let glide = glide_move(camera, input.glide, WALK_SPEED as f32).as_dvec3();
        let before = (self.velocity, self.grounded);
        match self.walk_from(feet, wish, glide, input.jump, dt, probe) {
            Some(feet) => {
                camera.position = feet + DVec3::Y * EYE_HEIGHT;
                self.waiting = false;
            }
            None => {
                (self.velocity, self.grounded) = before;
                self.waiting = true;
            }
        }
    }

    /// The walk's whole frame, in sub-steps short enough never to pass through anything; `None`
    /// if the probe did not know the ground somewhere on the way (nothing moves then).
    fn walk_from(
        &mut self,
        mut feet: DVec3,
        wish: DVec3,
        glide: DVec3,
        jump: bool,
        dt: f64,
        probe: &mut impl DensityProbe,
    ) -> Option<DVec3> {
        if jump && self.grounded {
            self.velocity.y = JUMP_SPEED;
            self.grounded = false;
        }
        let fastest = wish.length().max(self.velocity.length()).max(glide.length() / dt.max(1e-3)) + GRAVITY * dt;
        let steps = ((fastest * dt / SUBSTEP_DISTANCE).ceil() as usize).clamp(1, 400);
        let h = dt / steps as f64;
        for _ in 0..steps {
            if self.grounded {
                // On the ground the feet follow it (pushed up, settled down): no vertical speed.
                self.velocity = DVec3::new(wish.x, 0.0, wish.z);
            } else {
                let steer = (AIR_CONTROL * h).min(1.0);
                self.velocity.x += (wish.x - self.velocity.x) * steer;
                self.velocity.z += (wish.z - self.velocity.z) * steer;
                self.velocity.y = (self.velocity.y - GRAVITY * h).max(-FALL_LIMIT);
            }
            feet = self.move_body(feet, self.velocity * h + glide / steps as f64, probe)?;
        }
        Some(feet)
    }

    /// Moves the body by `delta`, out of anything it ran into, stepping up ledges and keeping
    /// to the ground on the way down a slope.
    fn move_body(&mut self, feet: DVec3, delta: DVec3, probe: &mut impl DensityProbe) -> Option<DVec3> {
        let was_grounded = self.grounded;
        let (moved, mut contact) = resolve(feet + delta, probe)?;
        let mut end = moved;
        // Progress along the move, on the level.
        let wanted = delta.with_y(0.0).length();
        let along = delta.with_y(0.0).normalize_or_zero();
        let flat = |p: DVec3| (p - feet).dot(along);
        // Blocked while walking: try the same move a step higher, and keep it if it went further.
        if was_grounded && wanted > 1e-9 && flat(moved) < 0.5 * wanted {
            let (lifted, _) = resolve(feet + DVec3::Y * STEP_HEIGHT, probe)?;
            if lifted.y - feet.y > 0.5 * STEP_HEIGHT {
                let (stepped, _) = resolve(lifted + delta.with_y(0.0), probe)?;
                if let Some((landed, ground)) = settle(stepped, STEP_HEIGHT + 0.05, probe)?
                    && flat(landed) > flat(moved) + 1e-6
                {
                    (end, contact) = (landed, Contact { ground: Some(ground), wall: None });
                }
            }
        }
        // Walking down a slope or off a small ledge keeps the feet on the ground.
        if was_grounded
            && self.velocity.y <= 0.0
            && contact.ground.is_none()
            && let Some((settled, ground)) = settle(end, STEP_HEIGHT, probe)?
        {
            (end, contact.ground) = (settled, Some(ground));
        }
        self.grounded = contact.ground.is_some();
        // Landing ends a fall; motion into a wall stops (a steep slope stops it sideways, as it
        // pushes).
        if self.grounded {
            self.velocity.y = self.velocity.y.max(0.0);
        }
        if let Some(n) = contact.wall.map(steep_push_direction) {
            let n = n.as_dvec3();
            self.velocity -= n * self.velocity.dot(n).min(0.0);
        }
        Some(end)
    }
}

/// The view's forward direction on the level.
fn level_forward(camera: &Camera) -> Vec3 {
    Vec3::new(camera.forward().x, 0.0, camera.forward().z).normalize_or_zero()
}

/// A two-finger glide (pixels, up is forward) as a move on the level, at `speed`.
fn glide_move(camera: &Camera, glide: Vec2, speed: f32) -> Vec3 {
    (camera.right() * glide.x - level_forward(camera) * glide.y) * 0.01 * speed
}

/// What the body touched in one resolution: walkable ground under it, and anything else.
#[derive(Clone, Copy, Debug, Default)]
struct Contact {
    ground: Option<Vec3>,
    wall: Option<Vec3>,
}

/// Lowers the body by up to `depth` onto walkable ground: the feet and the ground's normal, or
/// `None` inside if nothing walkable is that close below.
fn settle(feet: DVec3, depth: f64, probe: &mut impl DensityProbe) -> Option<Option<(DVec3, Vec3)>> {
    let mut dropped = 0.0;
    while dropped < depth {
        dropped = (dropped + SUBSTEP_DISTANCE).min(depth);
        let (lowered, contact) = resolve(feet - DVec3::Y * dropped, probe)?;
        if let Some(n) = contact.ground {
            return Some(Some((lowered, n)));
        }
    }
    Some(None)
}

/// Pushes the body out of the rock, sphere by sphere from the feet up, a few rounds. Walkable
/// ground under the lowest sphere pushes the feet straight up (so standing on a slope does not
/// slide); anything else pushes along its normal.
fn resolve(mut feet: DVec3, probe: &mut impl DensityProbe) -> Option<(DVec3, Contact)> {
    let mut contact = Contact::default();
    for _ in 0..4 {
        let mut moved = false;
        for (k, height) in sphere_heights().enumerate() {
            let centre = feet + DVec3::Y * height;
            let Some(normal) = touching(probe, centre)? else { continue };
            let push = if k == 0 && walkable(normal) {
                contact.ground = Some(normal);
                Vec3::Y
            } else {
                contact.wall = Some(normal);
                steep_push_direction(normal)
            };
            feet += push.as_dvec3() * push_out(probe, centre, push.as_dvec3())?;
            moved = true;
        }
        if !moved {
            break;
        }
    }
    Some((lift_feet(feet, probe)?, contact))
}

/// The points of a sphere that are tested against the rock: its centre, and its surface along
/// the axes and the diagonals.
fn surface_directions() -> impl Iterator<Item = DVec3> {
    let d = 1.0 / 3f64.sqrt();
    let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
    let diagonals = (0..8).map(move |i| DVec3::new(sign(i & 1), sign(i & 2), sign(i & 4)) * d);
    axes.into_iter().chain(diagonals)
}

fn sign(bit: usize) -> f64 {
    if bit == 0 { -1.0 } else { 1.0 }
}

/// Whether a body sphere at `centre` is in the rock, and if so the way out: the surface's
/// normal at its deepest tested point (so a floor and a wall it touches at once are told apart).
fn touching(probe: &mut impl DensityProbe, centre: DVec3) -> Option<Option<Vec3>> {
    let mut deepest: Option<(f32, Vec3, DVec3)> = None;
    for u in std::iter::once(DVec3::ZERO).chain(surface_directions()) {
        let (density, gradient) = field(probe, centre + u * BODY_RADIUS)?;
        if density > 0.0 && deepest.is_none_or(|d| density > d.0) {
            deepest = Some((density, gradient, u));
        }
    }
    Some(deepest.map(|(_, gradient, u)| {
        let out = -gradient.normalize_or_zero();
        if out == Vec3::ZERO { -u.as_vec3() } else { out }
    }))
}

/// How far the sphere at `centre` must move along `push` until none of its tested points is in
/// the rock (by bisection, to a hundredth of a voxel; at most two radii per call).
fn push_out(probe: &mut impl DensityProbe, centre: DVec3, push: DVec3) -> Option<f64> {
    let mut clear = |t: f64| -> Option<bool> {
        let c = centre + push * t;
        if field(probe, c)?.0 > 0.0 {
            return Some(false);
        }
        for u in surface_directions() {
            if field(probe, c + u * BODY_RADIUS)?.0 > 0.0 {
                return Some(false);
            }
        }
        Some(true)
    };
    let (mut lo, mut hi) = (0.0, 2.0 * BODY_RADIUS);
    if !clear(hi)? {
        return Some(hi);
    }
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if clear(mid)? { hi = mid } else { lo = mid }
    }
    Some(hi)
}

/// How far above the feet the body's lowest point is kept out of the rock.
const FEET_CLEARANCE: f64 = 0.05;

/// Raises the feet, by bisection, until the body's lowest point is in air: the spheres'
/// distance estimate is good to a few hundredths of a voxel, this makes the footing exact. Feet
/// deeper than a radius are left to the spheres.
fn lift_feet(feet: DVec3, probe: &mut impl DensityProbe) -> Option<DVec3> {
    let mut rock = |lift: f64| field(probe, feet + DVec3::Y * (lift + FEET_CLEARANCE)).map(|(v, _)| v > 0.0);
    if !rock(0.0)? || rock(BODY_RADIUS)? {
        return Some(feet);
    }
    let (mut lo, mut hi) = (0.0, BODY_RADIUS);
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        if rock(mid)? { lo = mid } else { hi = mid }
    }
    Some(feet + DVec3::Y * hi)
}

/// The way a surface too steep to stand on pushes the body: along its normal, flattened where
/// that would lift the body (kept while the normal is mostly up, so the push stays bounded).
fn steep_push_direction(normal: Vec3) -> Vec3 {
    let side = normal.with_y(0.0);
    if normal.y > 0.0 && side.length() > 0.3 { side.normalize() } else { normal }
}

fn walkable(normal: Vec3) -> bool {
    normal.y >= WALKABLE
}

/// The heights above the feet of the spheres that make up the capsule, bottom first, no
/// further apart than their radius.
pub fn sphere_heights() -> impl Iterator<Item = f64> {
    let span = BODY_HEIGHT - 2.0 * BODY_RADIUS;
    let n = (span / BODY_RADIUS).ceil() as usize;
    (0..=n).map(move |i| BODY_RADIUS + span * i as f64 / n as f64)
}

#[cfg(test)]
mod tests;
