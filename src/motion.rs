//! How the camera moves through a [`World`]: the controller and its density probe are plain
//! logic (`strata_core::motion`); here the probe reads the world's GPU-side state.

pub use strata_core::motion::*;

use crate::edit::FlushTicket;
use crate::gpu::Gpu;
use crate::world::World;
use glam::IVec3;
use strata_core::camera::Camera;
use strata_core::edit::brush::owner;
use strata_core::motion::probe::GroundCache;

/// The controller moving a camera through a [`World`]: its probe reads the world's generation
/// and stored edits, waits for chunks not built yet and for samples edited on the GPU since
/// their chunk's last copy, and asks for that copy (a flush) when it waits on one, so the wait
/// is a few frames.
pub struct WorldMotion {
    pub controller: Controller,
    ground: GroundCache,
    flush: Option<FlushTicket>,
}

impl WorldMotion {
    pub fn new(fly_speed: f32) -> Self {
        Self { controller: Controller::new(fly_speed), ground: GroundCache::default(), flush: None }
    }

    pub fn step(&mut self, gpu: &Gpu, world: &mut World, camera: &mut Camera, input: &MotionInput, dt: f32) {
        let unknown = |p: IVec3| !world.is_built(owner(p).0) || world.edits.is_pending_at(p);
        let mut probe = self.ground.probe(world.params(), world.edits.store(), &unknown);
        self.controller.step(camera, input, dt, &mut probe);
        let flushing = self.flush.is_some_and(|t| world.flushed(t) == Ok(false));
        if self.controller.is_waiting() && world.edits.has_unflushed() && !flushing {
            self.flush = Some(world.flush(gpu));
        }
    }
}
