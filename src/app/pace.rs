//! The app's pace: it asks for its next frame only while something changes (the world builds or
//! dissolves, the camera moves, a key or button is held, the host or the storage waits on it, a
//! readback is on its way), so an idle view draws nothing, whatever the GPU, until input, a
//! host's command or something landing between frames (`save::lock::Waker`) wakes it.

use super::{Close, StrataApp};
use crate::render::Camera;
use crate::save::StorageStatus;
use eframe::egui;
use glam::DVec3;

/// How long after the camera stops the app wakes once more: the browser's storage writes a
/// moved camera five seconds after it moved (`CAMERA_SECONDS`).
const CAMERA_SETTLES_SECONDS: f64 = 5.5;

/// How often unsaved edits wake the app, so that the storage's autosave comes when it is due.
const UNSAVED_WAKE_SECONDS: f64 = 0.5;

/// Where the camera is and looks: position, yaw and pitch.
type Pose = (DVec3, f32, f32);

fn pose_of(camera: &Camera) -> Pose {
    (camera.position, camera.yaw, camera.pitch)
}

/// What the pace remembers between frames.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Pace {
    /// The last frame asked for this one: its duration is a frame's cost, not time spent idle.
    pub awake: bool,
    /// The camera as the last frame left it, and when it last moved.
    pose: Pose,
    moved_at: f64,
    /// What the last pick was taken for: a new one only when the cursor, the camera or the
    /// drawn terrain changed, so that a still cursor does not keep the app awake.
    picked_for: Option<PickedFor>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct PickedFor {
    pixel: [u32; 2],
    pose: Pose,
    triangles: u64,
}

impl Pace {
    /// The pace of an app whose camera starts at `camera`.
    pub fn new(camera: &Camera) -> Self {
        Self { awake: true, pose: pose_of(camera), moved_at: f64::NEG_INFINITY, picked_for: None }
    }

    /// Whether a pick at `pixel` would see something the last one did not (and if so, notes it).
    pub fn pick_anew(&mut self, pixel: [u32; 2], camera: &Camera, triangles: u64) -> bool {
        let now = Some(PickedFor { pixel, pose: pose_of(camera), triangles });
        now != std::mem::replace(&mut self.picked_for, now)
    }
}

impl StrataApp {
    /// Whether the next frame has work to do.
    fn busy(&self, ui: &egui::Ui, storage: &StorageStatus, moved: bool) -> bool {
        let held = ui.input(|i| !i.keys_down.is_empty() || i.pointer.any_down() || i.any_touches());
        let host = !(self.inbox.is_empty()
            && self.scripts.is_empty()
            && self.applied.is_empty()
            && self.capture_next.is_empty()
            && self.captures.is_empty()
            && self.saves.is_empty()
            && self.screenshots.is_empty());
        let minimap = self.controls.view.minimap && self.minimap.filling().is_some();
        self.loading
            || moved
            || held
            || host
            || minimap
            || !self.scene.world.is_still()
            || self.picker.is_busy()
            || storage.saving
            || self.motion.controller.is_waiting()
            || self.close == Close::Saving
    }

    /// Ends the frame: asks for the next one now while busy, else later where a timer of the
    /// storage's is due (unsaved edits, a camera that just stopped), else not at all.
    pub(super) fn pace(&mut self, ui: &egui::Ui, storage: &StorageStatus) {
        let now = ui.input(|i| i.time);
        let pose = pose_of(&self.scene.camera);
        let moved = pose != self.pace.pose;
        if moved {
            (self.pace.pose, self.pace.moved_at) = (pose, now);
        }
        let busy = self.busy(ui, storage, moved);
        self.pace.awake = busy;
        if busy {
            ui.ctx().request_repaint();
            return;
        }
        // Storage that saves by itself may have a timer running: unsaved edits, a moved camera.
        let autosaves = self.storage.autosaves();
        let settles = CAMERA_SETTLES_SECONDS - (now - self.pace.moved_at);
        let wake = [(autosaves && !storage.saved).then_some(UNSAVED_WAKE_SECONDS), (autosaves && settles > 0.0).then_some(settles)];
        if let Some(after) = wake.into_iter().flatten().reduce(f64::min) {
            ui.ctx().request_repaint_after(std::time::Duration::from_secs_f64(after));
        }
    }
}
