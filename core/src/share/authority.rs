//! The authority: a shared world as its server keeps it. Edits are applied one at a time, in the
//! server's order, with the brush's CPU twin on the CPU reference density, and what is sent on
//! is the exact patches that result, never the commands: clients' GPUs may fuse and reassociate
//! floating point, so only data makes every client's density equal the server's bit for bit.
//!
//! The chunks being sculpted stay in memory as edited density, so a stroke costs its own box of
//! samples; their patches are made once per batch ([`Authority::settle`]), however many strokes
//! the batch laid on them. Undo and redo are edits too, and exact: a stroke keeps the bits of each
//! sample it changed, before and after; undo puts the befores back only where every one of those
//! samples is still as the stroke left it, so it never breaks someone else's later work.

use super::protocol::EditId;
use crate::density::params::DensityParams;
use crate::edit::brush::apply_cpu;
use crate::edit::script::ScriptedStroke;
use crate::edit::store::ChunkPatch;
use crate::world::chunk::{CHUNK_SAMPLES, ChunkCoord, sample_index};
use glam::IVec3;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, VecDeque};

/// Chunks whose generated density is kept (171 KB each; made again when dropped), and as many
/// again of edited density.
pub const CACHED_CHUNKS: usize = 384;
/// Strokes whose changed samples are kept, so their authors can undo them.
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
    /// Applied as revision `revision`, changing these chunks (their patches come from `settle`).
    Applied { revision: u64, touched: Vec<ChunkCoord> },
    /// This id was applied before, as `revision`: nothing was done again.
    Duplicate { revision: u64 },
    /// Not applied, and why in one sentence.
    Refused(String),
}

/// The samples a stroke changed in one chunk: index, bits before, bits after.
type Changes = Vec<(ChunkCoord, Vec<(u32, u32, u32)>)>;

/// Chunk fields by coordinate, the least recently used dropped first (never a pinned one).
#[derive(Default)]
struct FieldCache {
    fields: HashMap<ChunkCoord, (Vec<f32>, u64)>,
    uses: u64,
}

impl FieldCache {
    fn contains(&self, c: ChunkCoord) -> bool {
        self.fields.contains_key(&c)
    }

    fn take(&mut self, c: ChunkCoord) -> Option<Vec<f32>> {
        self.fields.remove(&c).map(|(f, _)| f)
    }

    fn get(&mut self, c: ChunkCoord) -> Option<&[f32]> {
        self.uses += 1;
        let uses = self.uses;
        self.fields.get_mut(&c).map(|(f, used)| {
            *used = uses;
            f.as_slice()
        })
    }

    fn put(&mut self, c: ChunkCoord, field: Vec<f32>, pinned: impl Fn(ChunkCoord) -> bool) {
        if self.fields.len() >= CACHED_CHUNKS && !self.fields.contains_key(&c) {
            let oldest = self.fields.iter().filter(|(k, _)| !pinned(**k)).min_by_key(|(_, (_, used))| *used).map(|(&k, _)| k);
            if let Some(oldest) = oldest {
                self.fields.remove(&oldest);
            }
        }
        self.uses += 1;
        self.fields.insert(c, (field, self.uses));
    }
}

pub struct Authority {
    params: DensityParams,
    /// Every edited chunk as of the last settle: the revision of its last change and its patch.
    patches: HashMap<ChunkCoord, (u64, ChunkPatch)>,
    revision: u64,
    /// Every edit id ever applied, with its revision (resends are recognised across restarts).
    applied: HashMap<EditId, u64>,
    undoable: HashMap<EditId, Changes>,
    undo_order: VecDeque<EditId>,
    generated: FieldCache,
    /// Edited density of the chunks being sculpted (generated + patch + unsettled strokes).
    edited: FieldCache,
    /// Chunks changed since the last settle, with the revision of their last change.
    dirty: BTreeMap<[i32; 3], u64>,
}

impl std::fmt::Debug for Authority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Authority").field("revision", &self.revision).field("chunks", &self.patches.len()).finish_non_exhaustive()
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
            patches: chunks.into_iter().map(|(c, r, p)| (c, (r, p))).collect(),
            revision,
            applied: applied.into_iter().collect(),
            undoable: HashMap::new(),
            undo_order: VecDeque::new(),
            generated: FieldCache::default(),
            edited: FieldCache::default(),
            dirty: BTreeMap::new(),
        }
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn params(&self) -> &DensityParams {
        &self.params
    }

    /// The chunk's patch, when it is edited.
    pub fn patch(&mut self, coord: ChunkCoord) -> Option<&ChunkPatch> {
        self.settle();
        self.patches.get(&coord).map(|(_, p)| p)
    }

    /// Every edited chunk, in coordinate order.
    pub fn chunks(&mut self) -> Vec<(ChunkCoord, &ChunkPatch)> {
        self.changed_since(0)
    }

    /// The chunks changed after `revision` (all edited chunks for 0), in coordinate order: a
    /// reconnecting client's catch-up.
    pub fn changed_since(&mut self, revision: u64) -> Vec<(ChunkCoord, &ChunkPatch)> {
        self.settle();
        let mut all: Vec<_> = self.patches.iter().filter(|(_, (r, _))| revision == 0 || *r > revision).map(|(&c, (_, p))| (c, p)).collect();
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
        let changes = match edit {
            Edit::Stroke(stroke) => {
                let changes = self.stroke(stroke);
                self.remember(id, changes.clone());
                changes
            }
            Edit::Undo(target) | Edit::Redo(target) => {
                let undo = matches!(edit, Edit::Undo(_));
                match self.restore(*target, undo) {
                    Ok(changes) => changes,
                    Err(why) => return Outcome::Refused(why),
                }
            }
        };
        self.revision += 1;
        let revision = self.revision;
        self.applied.insert(id, revision);
        let touched: Vec<ChunkCoord> = changes.iter().filter(|(_, s)| !s.is_empty()).map(|(c, _)| *c).collect();
        for c in &touched {
            self.dirty.insert(c.0.to_array(), revision);
        }
        Outcome::Applied { revision, touched }
    }

    /// The patches of the chunks changed since the last settle, with the revision of each one's
    /// last change (an unchanged patch: the chunk is generated again).
    pub fn settle(&mut self) -> Vec<(ChunkCoord, u64, ChunkPatch)> {
        let dirty = std::mem::take(&mut self.dirty);
        let mut settled = Vec::with_capacity(dirty.len());
        for (c, revision) in dirty {
            let c = ChunkCoord::new(c[0], c[1], c[2]);
            let field = self.field(c);
            let patch = ChunkPatch::diff(&field, self.generated(c));
            self.put_field(c, field);
            if patch.is_unchanged() {
                self.patches.remove(&c);
            } else {
                self.patches.insert(c, (revision, patch.clone()));
            }
            settled.push((c, revision, patch));
        }
        settled
    }

    /// A stroke's dabs on the CPU twin; what it changed, sample by sample.
    fn stroke(&mut self, stroke: &ScriptedStroke) -> Changes {
        let dabs = stroke.dabs();
        let Some(first) = dabs.first() else { return Vec::new() };
        let coords = first.chunks();
        let (lo, hi) = first.sample_box();
        let mut fields: HashMap<ChunkCoord, Vec<f32>> = coords.iter().map(|&c| (c, self.field(c))).collect();
        // The samples of each chunk inside the dab's box: the only ones it can change.
        let inside: Vec<(ChunkCoord, Vec<u32>)> = coords.iter().map(|&c| (c, box_samples(c, lo, hi))).collect();
        let before: Vec<Vec<u32>> = inside.iter().map(|(c, idx)| idx.iter().map(|&i| fields[c][i as usize].to_bits()).collect()).collect();
        for dab in &dabs {
            apply_cpu(dab, &mut fields);
        }
        let changes = inside
            .into_iter()
            .zip(before)
            .map(|((c, idx), before)| {
                let field = &fields[&c];
                let changed =
                    idx.into_iter().zip(before).map(|(i, b)| (i, b, field[i as usize].to_bits())).filter(|(_, b, a)| b != a).collect();
                (c, changed)
            })
            .collect();
        for (c, field) in fields {
            self.put_field(c, field);
        }
        changes
    }

    /// Undoes (or redoes) a stroke where every sample it changed is still as it left it (or as
    /// it found it).
    fn restore(&mut self, target: EditId, undo: bool) -> Result<Changes, String> {
        let what = if undo { "undo" } else { "redo" };
        let Some(changes) = self.undoable.get(&target) else {
            return Err(format!("that stroke cannot be {what}ne here: it is not among this world's last {UNDO_STROKES} strokes"));
        };
        // Each sample as (index, the bits it must have now, the bits to write).
        let planned: Changes = changes
            .iter()
            .map(|(c, samples)| {
                (*c, samples.iter().map(|&(i, before, after)| if undo { (i, after, before) } else { (i, before, after) }).collect())
            })
            .collect();
        let mut fields: Vec<Vec<f32>> = planned.iter().map(|(c, _)| self.field(*c)).collect();
        let intact = fields.iter().zip(&planned).all(|(f, (_, samples))| samples.iter().all(|&(i, now, _)| f[i as usize].to_bits() == now));
        if intact {
            for (f, (_, samples)) in fields.iter_mut().zip(&planned) {
                for &(i, _, write) in samples {
                    f[i as usize] = f32::from_bits(write);
                }
            }
        }
        for (f, (c, _)) in fields.into_iter().zip(&planned) {
            self.put_field(*c, f);
        }
        if !intact {
            return Err(format!("someone has edited there since, so this {what} would break their work"));
        }
        Ok(planned)
    }

    fn remember(&mut self, id: EditId, changes: Changes) {
        self.undoable.insert(id, changes);
        self.undo_order.push_back(id);
        while self.undo_order.len() > UNDO_STROKES {
            if let Some(old) = self.undo_order.pop_front() {
                self.undoable.remove(&old);
            }
        }
    }

    /// The chunk's edited density, taken out of the cache (or made: generated + patch).
    fn field(&mut self, c: ChunkCoord) -> Vec<f32> {
        if let Some(field) = self.edited.take(c) {
            return field;
        }
        let mut field = self.generated(c).to_vec();
        if let Some((_, patch)) = self.patches.get(&c) {
            // Patches in the authority were made by it or checked when read from storage.
            let _ = patch.apply(&mut field);
        }
        field
    }

    fn put_field(&mut self, c: ChunkCoord, field: Vec<f32>) {
        let dirty = &self.dirty;
        self.edited.put(c, field, |k| dirty.contains_key(&k.0.to_array()));
    }

    /// The chunks a stroke needs whose generated density is not cached: a server generates them
    /// on all its cores ([`cache_generated`](Self::cache_generated)) before applying a batch.
    pub fn uncached(&self, edit: &Edit) -> Vec<ChunkCoord> {
        match edit {
            Edit::Stroke(stroke) => {
                let chunks = stroke.dabs().first().map(|d| d.chunks()).unwrap_or_default();
                chunks.into_iter().filter(|&c| !self.generated.contains(c) && !self.edited.contains(c)).collect()
            }
            Edit::Undo(_) | Edit::Redo(_) => Vec::new(),
        }
    }

    /// Keeps a chunk's generated density (`params().chunk_field(coord)`) made elsewhere.
    pub fn cache_generated(&mut self, coord: ChunkCoord, field: Vec<f32>) {
        self.generated.put(coord, field, |_| false);
    }

    /// The chunk's generated density, from the bounded cache.
    fn generated(&mut self, c: ChunkCoord) -> &[f32] {
        if !self.generated.contains(c) {
            let field = self.params.chunk_field(c);
            self.generated.put(c, field, |_| false);
        }
        // Just put there, so present.
        self.generated.get(c).unwrap_or_default()
    }
}

/// The indices of chunk `c`'s samples (aprons included) whose world positions lie in `lo..=hi`.
fn box_samples(c: ChunkCoord, lo: IVec3, hi: IVec3) -> Vec<u32> {
    let (clo, chi) = c.sample_box();
    let (a, b) = (lo.max(clo) - clo, hi.min(chi) - clo);
    if a.cmpgt(b).any() {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(((b - a + 1).element_product()) as usize);
    for z in a.z..=b.z {
        for y in a.y..=b.y {
            for x in a.x..=b.x {
                out.push(sample_index(x as u32, y as u32, z as u32) as u32);
            }
        }
    }
    debug_assert!(b.max_element() < CHUNK_SAMPLES as i32);
    out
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
        let Outcome::Applied { revision, touched } = a.apply(id(1), &stroke(BrushMode::Dig, [31.0, 20.0, 5.0])) else { panic!() };
        assert_eq!(revision, 1);
        assert!(touched.len() >= 2, "a dab across a chunk border changes both");
        let settled = a.settle();
        assert_eq!(settled.iter().map(|(c, _, _)| *c).collect::<Vec<_>>().len(), touched.len());
        assert!(settled.iter().all(|(_, r, p)| *r == 1 && !p.is_unchanged()));
        assert_eq!(a.settle(), vec![], "settled once");
        assert_eq!(a.apply(id(1), &stroke(BrushMode::Dig, [31.0, 20.0, 5.0])), Outcome::Duplicate { revision: 1 });
        assert_eq!(a.revision(), 1);
        assert_eq!(a.changed_since(1), vec![]);
        let all = a.chunks().len();
        assert_eq!(a.changed_since(0).len(), all);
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
        // Settled after every stroke, or once for the batch: the same bits.
        let run = |settle_each: bool| {
            let mut a = world();
            for (i, e) in edits.iter().enumerate() {
                a.apply(id(i as u8), e);
                if settle_each {
                    a.settle();
                }
            }
            a.chunks().into_iter().map(|(c, p)| (c, p.clone())).collect::<Vec<_>>()
        };
        assert_eq!(run(true), run(false));
        assert!(!run(false).is_empty());
        // And the same as the brush's CPU twin on whole chunks, diffed against generation.
        let params = DensityParams::terrain(3);
        let mut fields: HashMap<ChunkCoord, Vec<f32>> = HashMap::new();
        for e in &edits {
            let Edit::Stroke(s) = e else { unreachable!() };
            for dab in s.dabs() {
                for c in dab.chunks() {
                    fields.entry(c).or_insert_with(|| params.chunk_field(c));
                }
                apply_cpu(&dab, &mut fields);
            }
        }
        let mut direct: Vec<_> =
            fields.iter().map(|(&c, f)| (c, ChunkPatch::diff(f, &params.chunk_field(c)))).filter(|(_, p)| !p.is_unchanged()).collect();
        direct.sort_by_key(|(c, _)| c.0.to_array());
        assert_eq!(run(false), direct);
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
        // A later stroke in the same chunk but on other samples does not stand in undo's way; one
        // over the first stroke's samples does: undoing the first is refused, in one sentence.
        a.apply(id(11), &stroke(BrushMode::Raise, [20.0, 12.0, 20.0]));
        a.apply(id(5), &stroke(BrushMode::Raise, [2.0, 12.0, 0.0]));
        let Outcome::Refused(why) = a.apply(id(6), &Edit::Undo(id(1))) else { panic!("undo over another stroke") };
        assert!(why.contains("edited there since"), "{why}");
        assert!(matches!(a.apply(id(7), &Edit::Undo(id(99))), Outcome::Refused(_)));
        // Undoing everything, newest first, leaves no edited chunk.
        for (n, target) in [(8, 5), (9, 2), (10, 1), (12, 11)] {
            assert!(matches!(a.apply(id(n), &Edit::Undo(id(target))), Outcome::Applied { .. }), "undo {target}");
        }
        assert_eq!(a.chunks(), vec![]);
    }
}
