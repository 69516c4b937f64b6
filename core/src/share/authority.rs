//! The authority: a shared world as its server keeps it. Edits are applied one at a time, in the
//! server's order, with the brush's CPU twin on the CPU reference density, and what is sent on
//! is the exact patches that result, never the commands: clients' GPUs may fuse and reassociate
//! floating point, so only data makes every client's density equal the server's bit for bit.
//!
//! Undo and redo are edits too, and exact: a stroke remembers each chunk's patch from before and
//! after it; undo puts the before back only where the chunk is still as the stroke left it, so
//! it never breaks someone else's later work.

use super::protocol::EditId;
use crate::density::params::DensityParams;
use crate::edit::brush::apply_cpu;
use crate::edit::script::ScriptedStroke;
use crate::edit::store::ChunkPatch;
use crate::world::chunk::ChunkCoord;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};

/// Generated chunks kept to apply strokes on (each 171 KB; regenerated when dropped).
pub const GENERATED_CACHE_CHUNKS: usize = 256;
/// Strokes whose before-and-after patches are kept, so their authors can undo them.
pub const UNDO_STROKES: usize = 512;

/// One change to a shared world, as clients send it and the edit log keeps it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Edit {
    Stroke(ScriptedStroke),
    /// Takes back the stroke with this id.
    Undo(EditId),
    /// Puts an undone stroke back.
    Redo(EditId),
}

/// What became of an edit.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Applied as revision `revision`; `chunks` are the chunks it changed, as they are now.
    Applied { revision: u64, chunks: Vec<(ChunkCoord, ChunkPatch)> },
    /// This id was applied before, as `revision`: nothing was done again.
    Duplicate { revision: u64 },
    /// Not applied, and why in one sentence.
    Refused(String),
}

/// A stroke's chunks from before and after it.
struct Undoable {
    before: Vec<(ChunkCoord, ChunkPatch)>,
    after: Vec<(ChunkCoord, ChunkPatch)>,
}

pub struct Authority {
    params: DensityParams,
    /// Every edited chunk: the revision of its last change and its patch.
    chunks: HashMap<ChunkCoord, (u64, ChunkPatch)>,
    revision: u64,
    /// Every edit id ever applied, with its revision (resends are recognised across restarts).
    applied: HashMap<EditId, u64>,
    undoable: HashMap<EditId, Undoable>,
    undo_order: VecDeque<EditId>,
    generated: HashMap<ChunkCoord, (Vec<f32>, u64)>,
    uses: u64,
}

impl std::fmt::Debug for Authority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Authority").field("revision", &self.revision).field("chunks", &self.chunks.len()).finish_non_exhaustive()
    }
}

impl Authority {
    /// A world at `revision` holding these chunks (`(coord, revision of its last change, patch)`)
    /// and having applied these edit ids.
    pub fn new(
        params: DensityParams,
        revision: u64,
        chunks: impl IntoIterator<Item = (ChunkCoord, u64, ChunkPatch)>,
        applied: impl IntoIterator<Item = (EditId, u64)>,
    ) -> Self {
        Self {
            params,
            chunks: chunks.into_iter().map(|(c, r, p)| (c, (r, p))).collect(),
            revision,
            applied: applied.into_iter().collect(),
            undoable: HashMap::new(),
            undo_order: VecDeque::new(),
            generated: HashMap::new(),
            uses: 0,
        }
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn params(&self) -> &DensityParams {
        &self.params
    }

    /// The chunk's patch, when it is edited.
    pub fn patch(&self, coord: ChunkCoord) -> Option<&ChunkPatch> {
        self.chunks.get(&coord).map(|(_, p)| p)
    }

    /// Every edited chunk, in coordinate order.
    pub fn chunks(&self) -> Vec<(ChunkCoord, &ChunkPatch)> {
        let mut all: Vec<_> = self.chunks.iter().map(|(&c, (_, p))| (c, p)).collect();
        all.sort_by_key(|(c, _)| c.0.to_array());
        all
    }

    /// The chunks changed after `revision`, in coordinate order (a reconnecting client's catch-up).
    pub fn changed_since(&self, revision: u64) -> Vec<(ChunkCoord, &ChunkPatch)> {
        let mut all: Vec<_> = self.chunks.iter().filter(|(_, (r, _))| *r > revision).map(|(&c, (_, p))| (c, p)).collect();
        all.sort_by_key(|(c, _)| c.0.to_array());
        all
    }

    /// Whether an edit with this id was applied, and as which revision.
    pub fn applied(&self, id: EditId) -> Option<u64> {
        self.applied.get(&id).copied()
    }

    /// Applies one edit as the next revision. The edit must be valid by the protocol's rules
    /// (`protocol::decode` checks strokes).
    pub fn apply(&mut self, id: EditId, edit: &Edit) -> Outcome {
        if let Some(&revision) = self.applied.get(&id) {
            return Outcome::Duplicate { revision };
        }
        let target = match edit {
            Edit::Stroke(stroke) => {
                let (before, after) = self.stroke(stroke);
                self.remember(id, Undoable { before, after: after.clone() });
                after
            }
            Edit::Undo(stroke) | Edit::Redo(stroke) => {
                let undo = matches!(edit, Edit::Undo(_));
                let Some(u) = self.undoable.get(stroke) else {
                    return Outcome::Refused(
                        "that stroke can no longer be undone or redone here (it is not among this world's recent strokes)".into(),
                    );
                };
                let (from, to) = if undo { (&u.after, &u.before) } else { (&u.before, &u.after) };
                if from.iter().any(|(c, p)| self.current(*c) != *p) {
                    let what = if undo { "undo" } else { "redo" };
                    return Outcome::Refused(format!("someone has edited there since, so this {what} would break their work"));
                }
                to.clone()
            }
        };
        self.revision += 1;
        let revision = self.revision;
        self.applied.insert(id, revision);
        let mut changed = Vec::new();
        for (coord, patch) in target {
            if self.current(coord) == patch {
                continue;
            }
            if patch.is_unchanged() {
                self.chunks.remove(&coord);
            } else {
                self.chunks.insert(coord, (revision, patch.clone()));
            }
            changed.push((coord, patch));
        }
        Outcome::Applied { revision, chunks: changed }
    }

    /// The chunk's patch now (unchanged when it is not edited).
    fn current(&self, coord: ChunkCoord) -> ChunkPatch {
        self.patch(coord).cloned().unwrap_or_else(ChunkPatch::unchanged)
    }

    /// A stroke's dabs on the CPU twin: the touched chunks' patches before and after.
    fn stroke(&mut self, stroke: &ScriptedStroke) -> (Vec<(ChunkCoord, ChunkPatch)>, Vec<(ChunkCoord, ChunkPatch)>) {
        let dabs = stroke.dabs();
        let coords = dabs.first().map(|d| d.chunks()).unwrap_or_default();
        let mut fields = HashMap::with_capacity(coords.len());
        for &c in &coords {
            let mut field = self.generated(c).to_vec();
            if let Some((_, patch)) = self.chunks.get(&c) {
                // Patches in the authority were made by it or checked when read from storage.
                let _ = patch.apply(&mut field);
            }
            fields.insert(c, field);
        }
        for dab in &dabs {
            apply_cpu(dab, &mut fields);
        }
        let mut before = Vec::with_capacity(coords.len());
        let mut after = Vec::with_capacity(coords.len());
        for c in coords {
            before.push((c, self.current(c)));
            after.push((c, ChunkPatch::diff(&fields[&c], self.generated(c))));
        }
        (before, after)
    }

    fn remember(&mut self, id: EditId, undoable: Undoable) {
        self.undoable.insert(id, undoable);
        self.undo_order.push_back(id);
        while self.undo_order.len() > UNDO_STROKES {
            if let Some(old) = self.undo_order.pop_front() {
                self.undoable.remove(&old);
            }
        }
    }

    /// The chunks a stroke needs whose generated density is not cached: a server generates them
    /// on all its cores ([`cache_generated`](Self::cache_generated)) before applying a batch.
    pub fn uncached(&self, edit: &Edit) -> Vec<ChunkCoord> {
        match edit {
            Edit::Stroke(stroke) => stroke
                .dabs()
                .first()
                .map(|d| d.chunks())
                .unwrap_or_default()
                .into_iter()
                .filter(|c| !self.generated.contains_key(c))
                .collect(),
            Edit::Undo(_) | Edit::Redo(_) => Vec::new(),
        }
    }

    /// Keeps a chunk's generated density (`params().chunk_field(coord)`) made elsewhere.
    pub fn cache_generated(&mut self, coord: ChunkCoord, field: Vec<f32>) {
        self.evict_for(coord);
        self.uses += 1;
        self.generated.insert(coord, (field, self.uses));
    }

    /// Makes room in the cache for `coord`.
    fn evict_for(&mut self, coord: ChunkCoord) {
        if !self.generated.contains_key(&coord) && self.generated.len() >= GENERATED_CACHE_CHUNKS {
            let oldest = self.generated.iter().min_by_key(|(_, (_, used))| *used).map(|(&c, _)| c);
            if let Some(oldest) = oldest {
                self.generated.remove(&oldest);
            }
        }
    }

    /// The chunk's generated density, from the bounded cache.
    fn generated(&mut self, coord: ChunkCoord) -> &[f32] {
        self.uses += 1;
        let uses = self.uses;
        self.evict_for(coord);
        let params = self.params;
        let entry = self.generated.entry(coord).or_insert_with(|| (params.chunk_field(coord), 0));
        entry.1 = uses;
        &entry.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::brush::{BrushMode, BrushShape};
    use crate::material::Material;

    fn stroke(mode: BrushMode, centre: [f64; 3]) -> Edit {
        Edit::Stroke(ScriptedStroke {
            mode,
            shape: BrushShape::Sphere,
            centre,
            radius: 6.0,
            strength: 2.0,
            steps: 2,
            normal: None,
            material: Material::Rock,
            falloff: 0.5,
        })
    }

    fn id(n: u8) -> EditId {
        EditId([n; 16])
    }

    fn world() -> Authority {
        Authority::new(DensityParams::terrain(3), 0, [], [])
    }

    #[test]
    fn strokes_change_the_chunks_they_touch_and_resends_apply_once() {
        let mut a = world();
        let Outcome::Applied { revision, chunks } = a.apply(id(1), &stroke(BrushMode::Dig, [31.0, 20.0, 5.0])) else { panic!() };
        assert_eq!(revision, 1);
        assert!(chunks.len() >= 2, "a dab across a chunk border changes both");
        assert_eq!(a.apply(id(1), &stroke(BrushMode::Dig, [31.0, 20.0, 5.0])), Outcome::Duplicate { revision: 1 });
        assert_eq!(a.revision(), 1);
        assert_eq!(a.changed_since(1), vec![]);
        assert_eq!(a.changed_since(0).len(), a.chunks().len());
    }

    #[test]
    fn chunks_generated_elsewhere_are_used_as_they_are() {
        let dig = stroke(BrushMode::Dig, [31.0, 20.0, 5.0]);
        let (mut a, mut b) = (world(), world());
        let needed = b.uncached(&dig);
        assert!(needed.len() >= 2);
        for c in needed {
            b.cache_generated(c, a.params().chunk_field(c));
        }
        assert_eq!(b.uncached(&dig), vec![]);
        assert_eq!(a.apply(id(1), &dig), b.apply(id(1), &dig));
    }

    #[test]
    fn the_same_edits_in_the_same_order_give_the_same_bits() {
        let edits = [
            stroke(BrushMode::Raise, [3.0, 10.0, 3.0]),
            stroke(BrushMode::Smooth, [5.0, 10.0, 2.0]),
            stroke(BrushMode::Paint, [4.0, 9.0, 4.0]),
        ];
        let run = || {
            let mut a = world();
            for (i, e) in edits.iter().enumerate() {
                a.apply(id(i as u8), e);
            }
            a.chunks().into_iter().map(|(c, p)| (c, p.clone())).collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
        assert!(!run().is_empty());
    }

    #[test]
    fn undo_restores_every_bit_and_refuses_to_break_a_later_stroke_by_someone_else() {
        let mut a = world();
        a.apply(id(1), &stroke(BrushMode::Dig, [0.0, 12.0, 0.0]));
        let after_first: Vec<_> = a.chunks().into_iter().map(|(c, p)| (c, p.clone())).collect();
        a.apply(id(2), &stroke(BrushMode::Raise, [40.0, 12.0, 40.0]));
        // Undoing the second (elsewhere) gives back the world after the first, bit for bit.
        assert!(matches!(a.apply(id(3), &Edit::Undo(id(2))), Outcome::Applied { .. }));
        assert_eq!(a.chunks().into_iter().map(|(c, p)| (c, p.clone())).collect::<Vec<_>>(), after_first);
        assert!(matches!(a.apply(id(4), &Edit::Redo(id(2))), Outcome::Applied { .. }));
        // A later stroke over the first one's chunks: undoing the first is refused, in one sentence.
        a.apply(id(5), &stroke(BrushMode::Raise, [2.0, 12.0, 0.0]));
        let Outcome::Refused(why) = a.apply(id(6), &Edit::Undo(id(1))) else { panic!("undo over another stroke") };
        assert!(why.contains("edited there since"), "{why}");
        assert!(matches!(a.apply(id(7), &Edit::Undo(id(99))), Outcome::Refused(_)));
        // Undoing everything, newest first, leaves no edited chunk.
        for (n, target) in [(8, 5), (9, 2), (10, 1)] {
            assert!(matches!(a.apply(id(n), &Edit::Undo(id(target))), Outcome::Applied { .. }), "undo {target}");
        }
        assert_eq!(a.chunks(), vec![]);
    }
}
