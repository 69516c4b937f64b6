//! One dab of the brush: checked, the chunks it touches made resident in the cache (their prior
//! density kept for undo on first touch), then `brush.wgsl` and `brush_store.wgsl` run over them.

use super::readback::Purpose;
use super::stroke::OpenStroke;
use super::{EditError, Editor};
use crate::gpu::{Gpu, bind_buffers};
use strata_core::edit::brush::{BRUSH_WORKGROUP, Dab, Plane, RADIUS_RANGE};
use strata_core::edit::store::ChunkPatch;
use strata_core::world::chunk::ChunkCoord;

impl Editor {
    /// Applies one dab to the GPU density; returns the chunks it wrote (to re-mesh). Outside a
    /// stroke it cannot be undone.
    pub fn dab(&mut self, gpu: &Gpu, dab: &Dab) -> Result<Vec<ChunkCoord>, EditError> {
        check(dab)?;
        // Undo and redo asked for before this dab go first.
        if !self.undoing.is_empty() || !self.requests.is_empty() || self.redoing.is_some() {
            return Err(EditError::Undoing);
        }
        let mut stroke = self.stroke.take();
        let result = self.apply_dab(gpu, dab, stroke.as_mut());
        self.stroke = stroke;
        result
    }

    /// A dab, its prior density kept for `stroke`'s undo.
    pub(super) fn apply_dab(&mut self, gpu: &Gpu, dab: &Dab, stroke: Option<&mut OpenStroke>) -> Result<Vec<ChunkCoord>, EditError> {
        self.slots.next_tick();
        let chunks = dab.chunks();
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("dab") });
        let pristine: Vec<bool> = chunks.iter().map(|&c| !self.has_edits(c)).collect();
        let table = self.resident(gpu, &mut encoder, &chunks)?;
        // The prior density of chunks this stroke writes for the first time: nothing to read
        // back for those without edits.
        let mut snapshot = None;
        if let Some(s) = stroke {
            let mut read = Vec::new();
            for ((&c, &slot), &pristine) in chunks.iter().zip(&table).zip(&pristine) {
                if !s.saved.insert(c) {
                    continue;
                }
                if pristine { s.before.push((c, ChunkPatch::unchanged())) } else { read.push((c, slot)) }
            }
            s.dabs.push(*dab);
            if !read.is_empty() {
                s.waiting += 1;
                snapshot = Some((read, s.id));
            }
        }
        let staging = snapshot.as_ref().map(|(read, _)| self.copy_out(gpu, &mut encoder, read, false));
        let uniform = dab.uniform();
        gpu.queue.write_buffer(&self.dab, 0, bytemuck::bytes_of(&uniform));
        gpu.queue.write_buffer(&self.table, 0, bytemuck::cast_slice(&table));
        let groups = uniform.box_size[3].div_ceil(BRUSH_WORKGROUP);
        let p = self.passes(gpu);
        let passes = [(&p.brush, "brush", &self.cache, &self.box_out), (&p.brush_store, "brush store", &self.box_out, &self.cache)];
        for (pipeline, label, input, output) in passes {
            let bind = bind_buffers(&gpu.device, label, &pipeline.get_bind_group_layout(0), &[&self.dab, &self.table, input, output]);
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: None });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(groups, 1, 1);
        }
        gpu.queue.submit([encoder.finish()]);
        if let (Some((read, id)), Some(staging)) = (snapshot, staging) {
            self.readbacks.start(read.into_iter().map(|(c, _)| c).collect(), staging, Purpose::Snapshot(id));
        }
        let written = dab.sample_box();
        chunks.iter().for_each(|&c| self.slots.mark_dirty(c, written));
        Ok(chunks)
    }
}

/// A dab the passes can run: finite, within the radius range and the world limit.
fn check(dab: &Dab) -> Result<(), EditError> {
    let r = dab.brush.radius;
    if !RADIUS_RANGE.contains(&r) {
        return Err(EditError::BadDab(format!("a radius from {} to {} voxels, not {r}", RADIUS_RANGE.start(), RADIUS_RANGE.end())));
    }
    if !dab.amount.is_finite() || dab.amount < 0.0 {
        return Err(EditError::BadDab(format!("a finite, non-negative amount, not {}", dab.amount)));
    }
    let limit = strata_core::world::chunk::WORLD_LIMIT;
    if !dab.centre.is_finite() || dab.centre.abs().max_element() > limit {
        return Err(EditError::BadDab(format!("a centre within ±{limit} voxels, not {}", dab.centre)));
    }
    let far = |p: &Plane| {
        let d = (p.point - dab.centre).length();
        !d.is_finite() || d > 1.0e6
    };
    if let Some(p) = dab.plane
        && (!p.normal.is_finite() || p.normal.length_squared() < 1e-12 || far(&p))
    {
        return Err(EditError::BadDab("a flatten plane with a non-zero normal through a point within 10⁶ voxels".into()));
    }
    Ok(())
}
