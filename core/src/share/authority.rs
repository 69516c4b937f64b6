//! The authority: a shared world as its server keeps it. Edits are applied one at a time, in the
//! server's order, with the brush's CPU twin on the CPU reference density, and what is sent on
//! is the exact patches that result, never the commands: clients' GPUs may fuse and reassociate
//! floating point, so only data makes every client's density equal the server's bit for bit.
//!
//! The chunks being sculpted stay in memory as edited density, so a stroke costs its own box of
//! samples; their patches are made once per batch ([`Authority::settle`]), however many strokes
//! the batch laid on them. Undo and redo are edits too, and exact: a stroke (a person's whole
//! drag, however many messages it took) keeps the bits of each sample it changed, before and
//! after; undo puts the befores back only where every one of those samples is still as the stroke
//! left it, all or nothing, so it never breaks someone else's later work.

use super::protocol::EditId;
use crate::density::params::DensityParams;
use crate::edit::brush::{Brush, Dab, Plane, STRENGTH_LIMIT, apply_cpu};
use crate::edit::script::ScriptedStroke;
use crate::edit::store::ChunkPatch;
use crate::material::Material;
use crate::world::chunk::{CHUNK_SAMPLES, ChunkCoord, sample_index};
use crate::world::chunk::{WORLD_LIMIT, within_world};
use glam::IVec3;
use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, VecDeque};

/// Chunks kept as edited density while they are sculpted (171 KB each; made again from the
/// generation and their patch when dropped, a dozen milliseconds of CPU).
pub const CACHED_CHUNKS: usize = 512;
/// Strokes whose changed samples are kept, so their authors can undo them.
pub const UNDO_STROKES: usize = 512;

/// One change to a shared world, as clients send it and the edit log keeps it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Edit {
    /// A scripted stroke: one brush held at one place for some steps.
    Stroke(ScriptedStroke),
    /// A stretch of a person's drag: one brush, the dabs of consecutive frames.
    Drag(Drag),
    /// Takes back the stroke with this id (a drag's: the id of its first stretch), all of it.
    Undo(EditId),
    /// Puts an undone stroke back.
    Redo(EditId),
}

/// The most dabs one drag message carries (a client sends a long drag in several).
pub const MAX_DRAG_DABS: usize = 120;

/// Dabs of one drag: a brush, what paint lays down, flatten's plane (fixed for the stroke), and
/// where each frame's dab fell with how much it laid on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drag {
    /// The stroke this stretch goes on with: the id of its first stretch (none for the first).
    /// Undo takes the whole stroke back.
    pub continues: Option<EditId>,
    pub brush: Brush,
    pub material: Material,
    /// Flatten's plane: a point on it and its normal.
    pub plane: Option<([f64; 3], [f32; 3])>,
    pub dabs: Vec<DragDab>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DragDab {
    pub centre: [f64; 3],
    /// As `Dab::amount`: density or blend this frame (the brush's rate times the frame time).
    pub amount: f32,
}

impl Drag {
    /// The drag of these dabs of one stroke (all with its brush, plane and material), going on
    /// with the stroke whose first stretch was `continues`.
    pub fn of(dabs: &[Dab], continues: Option<EditId>) -> Option<Self> {
        let first = dabs.first()?;
        Some(Self {
            continues,
            brush: first.brush,
            material: first.material,
            plane: first.plane.map(|p| (p.point.to_array(), p.normal.to_array())),
            dabs: dabs.iter().map(|d| DragDab { centre: d.centre.to_array(), amount: d.amount }).collect(),
        })
    }

    pub fn to_dabs(&self) -> Vec<Dab> {
        let plane = self
            .plane
            .map(|(point, normal)| Plane { point: DVec3::from_array(point), normal: Vec3::from_array(normal).normalize_or(Vec3::Y) });
        let (brush, material) = (self.brush, self.material);
        self.dabs.iter().map(|d| Dab { brush, centre: DVec3::from_array(d.centre), amount: d.amount, plane, material }).collect()
    }

    /// What it needs to be applied, if it cannot be: as "it needs …" ends.
    pub fn problem(&self) -> Option<String> {
        if !(1..=MAX_DRAG_DABS).contains(&self.dabs.len()) {
            return Some(format!("from 1 to {MAX_DRAG_DABS} dabs"));
        }
        if let Some(why) = self.brush.problem() {
            return Some(why);
        }
        if !self.dabs.iter().all(|d| within_world(&d.centre)) {
            return Some(format!("dabs within ±{WORLD_LIMIT} voxels"));
        }
        if !self.dabs.iter().all(|d| d.amount.is_finite() && d.amount >= 0.0 && d.amount <= STRENGTH_LIMIT) {
            return Some(format!("amounts from 0 to {STRENGTH_LIMIT}"));
        }
        if let Some((point, normal)) = &self.plane
            && !(within_world(point) && normal.iter().all(|v| v.is_finite()) && Vec3::from_array(*normal).length() > 1e-6)
        {
            return Some("a plane through a point within the world and a finite, non-zero normal".into());
        }
        None
    }
}

impl Edit {
    /// The dabs it lays down (none for undo and redo).
    pub fn dabs(&self) -> Vec<Dab> {
        match self {
            Self::Stroke(s) => s.dabs(),
            Self::Drag(d) => d.to_dabs(),
            Self::Undo(_) | Self::Redo(_) => Vec::new(),
        }
    }

    /// What it costs against a connection's rate: its dabs (one for undo and redo).
    pub fn steps(&self) -> usize {
        self.dabs().len().max(1)
    }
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

/// The samples an edit changed in one chunk: index, bits before, bits after.
type Changes = Vec<(ChunkCoord, Vec<(u32, u32, u32)>)>;

/// The samples a whole stroke changed, by chunk and index: bits before its first change and
/// after its last.
type StrokeChanges = BTreeMap<[i32; 3], BTreeMap<u32, (u32, u32)>>;

/// A chunk being sculpted: its edited density, and the generated bits of every sample that is
/// or was edited (every other sample still has its generated value), so its patch is made from
/// those samples alone.
struct Sculpted {
    field: Vec<f32>,
    base: BTreeMap<u32, u32>,
}

impl Sculpted {
    /// Sample `i` is about to be written over `old` bits.
    fn writing(&mut self, i: u32, old: u32) {
        // A sample not in `base` was never edited, so its old bits are the generated ones.
        self.base.entry(i).or_insert(old);
    }

    fn patch(&self) -> ChunkPatch {
        let changed = self.base.iter().map(|(&i, &generated)| (i, self.field[i as usize].to_bits(), generated));
        ChunkPatch::from_changes(changed.filter(|&(_, now, generated)| now != generated).map(|(i, now, _)| (i, now)))
    }
}

/// The chunks being sculpted, the least recently used dropped first (never a pinned one).
struct SculptCache {
    chunks: HashMap<ChunkCoord, (Sculpted, u64)>,
    uses: u64,
    limit: usize,
}

impl SculptCache {
    fn contains(&self, c: ChunkCoord) -> bool {
        self.chunks.contains_key(&c)
    }

    fn take(&mut self, c: ChunkCoord) -> Option<Sculpted> {
        self.chunks.remove(&c).map(|(s, _)| s)
    }

    fn put(&mut self, c: ChunkCoord, chunk: Sculpted, pinned: impl Fn(ChunkCoord) -> bool) {
        if self.chunks.len() >= self.limit && !self.chunks.contains_key(&c) {
            let oldest = self.chunks.iter().filter(|(k, _)| !pinned(**k)).min_by_key(|(_, (_, used))| *used).map(|(&k, _)| k);
            if let Some(oldest) = oldest {
                self.chunks.remove(&oldest);
            }
        }
        self.uses += 1;
        self.chunks.insert(c, (chunk, self.uses));
    }
}

pub struct Authority {
    params: DensityParams,
    /// Every chunk ever edited, as of the last settle: the revision of its last change and its
    /// patch. A chunk taken back to its generation stays, with an unchanged patch, so that a
    /// catch-up from before that revision sends it back too.
    patches: HashMap<ChunkCoord, (u64, ChunkPatch)>,
    revision: u64,
    /// Every edit id ever applied, with its revision (resends are recognised across restarts).
    applied: HashMap<EditId, u64>,
    /// The last strokes, by the id of their first edit, with what they changed.
    undoable: HashMap<EditId, StrokeChanges>,
    undo_order: VecDeque<EditId>,
    sculpting: SculptCache,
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
            sculpting: SculptCache { chunks: HashMap::new(), uses: 0, limit: CACHED_CHUNKS },
            dirty: BTreeMap::new(),
        }
    }

    /// The same authority keeping at most `chunks` chunks in memory (at least 1).
    pub fn with_cache_limit(mut self, chunks: usize) -> Self {
        self.sculpting.limit = chunks.max(1);
        self
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn params(&self) -> &DensityParams {
        &self.params
    }

    /// Every edited chunk, in coordinate order.
    pub fn chunks(&mut self) -> Vec<(ChunkCoord, &ChunkPatch)> {
        self.changed_since(0)
    }

    /// The chunks changed after `revision`, in coordinate order: a reconnecting client's
    /// catch-up (an unchanged patch: the chunk went back to its generation). For 0, every
    /// edited chunk.
    pub fn changed_since(&mut self, revision: u64) -> Vec<(ChunkCoord, &ChunkPatch)> {
        self.settle();
        let wanted = |(r, p): &(u64, ChunkPatch)| if revision == 0 { !p.is_unchanged() } else { *r > revision };
        let mut all: Vec<_> = self.patches.iter().filter(|(_, rp)| wanted(rp)).map(|(&c, (_, p))| (c, p)).collect();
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
            Edit::Stroke(_) | Edit::Drag(_) => {
                let changes = self.dabs(&edit.dabs());
                match edit {
                    // A stretch of a stroke whose record is not here (it began on another server,
                    // before a restart, or long ago) starts none: undo would take back only part.
                    Edit::Drag(Drag { continues: Some(first), .. }) => {
                        if self.undoable.contains_key(first) {
                            self.remember(*first, &changes);
                        }
                    }
                    _ => self.remember(id, &changes),
                }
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
        let touched = changes.iter().filter(|(_, s)| !s.is_empty()).map(|(c, _)| *c).collect();
        Outcome::Applied { revision, touched }
    }

    /// The patches of the chunks changed since the last settle, with the revision of each one's
    /// last change (an unchanged patch: the chunk is generated again).
    pub fn settle(&mut self) -> Vec<(ChunkCoord, u64, ChunkPatch)> {
        let dirty: Vec<([i32; 3], u64)> = self.dirty.iter().map(|(&c, &r)| (c, r)).collect();
        let mut settled = Vec::with_capacity(dirty.len());
        for (key, revision) in dirty {
            let c = ChunkCoord::new(key[0], key[1], key[2]);
            let chunk = self.sculpted(c);
            let patch = chunk.patch();
            self.patches.insert(c, (revision, patch.clone()));
            // Unpinned only once its patch holds it; the chunks still to settle stay pinned.
            self.dirty.remove(&key);
            self.put(c, chunk);
            settled.push((c, revision, patch));
        }
        settled
    }

    /// Takes what other servers committed after this authority's revision, between batches
    /// (after a settle): their chunks' rows (an unchanged patch: back to its generation), the
    /// edit ids they applied and the revision they reached. A chunk being sculpted here is made
    /// again from its generated density, which it still holds, and the new patch. Strokes made
    /// here keep their undo records: undo's check refuses where the others have edited since.
    pub fn adopt(&mut self, revision: u64, chunks: &[(ChunkCoord, u64, ChunkPatch)], applied: &[(EditId, u64)]) {
        debug_assert!(self.dirty.is_empty(), "adopted between batches only");
        for &(c, at, ref patch) in chunks {
            self.patches.insert(c, (at, patch.clone()));
            if let Some(mut chunk) = self.sculpting.take(c) {
                for (&i, &generated) in &chunk.base {
                    chunk.field[i as usize] = f32::from_bits(generated);
                }
                let again = self.sculpted_from(c, chunk.field);
                self.put(c, again);
            }
        }
        self.applied.extend(applied.iter().copied());
        self.revision = self.revision.max(revision);
    }

    /// Dabs on the CPU twin; what they changed, sample by sample.
    fn dabs(&mut self, dabs: &[Dab]) -> Changes {
        let Some((lo, hi)) = dabs.iter().map(Dab::sample_box).reduce(|(a, b), (c, d)| (a.min(c), b.max(d))) else { return Vec::new() };
        let coords = chunks_of(dabs);
        let mut chunks: HashMap<ChunkCoord, Sculpted> = coords.iter().map(|&c| (c, self.sculpted(c))).collect();
        let mut fields: HashMap<ChunkCoord, Vec<f32>> = chunks.iter_mut().map(|(&c, s)| (c, std::mem::take(&mut s.field))).collect();
        // The samples of each chunk inside the dab's box: the only ones it can change.
        let inside: Vec<(ChunkCoord, Vec<u32>)> = coords.iter().map(|&c| (c, box_samples(c, lo, hi))).collect();
        let before: Vec<Vec<u32>> = inside
            .iter()
            .map(|(c, idx)| {
                let field = &fields[c];
                idx.iter().map(|&i| field[i as usize].to_bits()).collect()
            })
            .collect();
        for dab in dabs {
            apply_cpu(dab, &mut fields);
        }
        let mut changes: Changes = Vec::with_capacity(inside.len());
        for ((c, idx), before) in inside.into_iter().zip(before) {
            let (Some(chunk), Some(field)) = (chunks.get_mut(&c), fields.remove(&c)) else { continue };
            let changed: Vec<(u32, u32, u32)> =
                idx.into_iter().zip(before).map(|(i, b)| (i, b, field[i as usize].to_bits())).filter(|(_, b, a)| b != a).collect();
            chunk.field = field;
            for &(i, before, _) in &changed {
                chunk.writing(i, before);
            }
            changes.push((c, changed));
        }
        // Marked before they go back, so that putting one back cannot drop another unsettled.
        self.mark_dirty(&changes);
        for (c, chunk) in chunks {
            self.put(c, chunk);
        }
        changes
    }

    /// The changed chunks wait for the next settle, as the coming revision's.
    fn mark_dirty(&mut self, changes: &Changes) {
        for (c, samples) in changes {
            if !samples.is_empty() {
                self.dirty.insert(c.0.to_array(), self.revision + 1);
            }
        }
    }

    /// Undoes (or redoes) a whole stroke where every sample it changed is still as it left it (or
    /// as it found it); else changes nothing.
    fn restore(&mut self, target: EditId, undo: bool) -> Result<Changes, String> {
        let what = if undo { "undo" } else { "redo" };
        let Some(changes) = self.undoable.get(&target) else {
            return Err(format!("that stroke cannot be {what}ne here: it is not among this world's last {UNDO_STROKES} strokes"));
        };
        // Each sample as (index, the bits it must have now, the bits to write).
        let planned: Changes = changes
            .iter()
            .map(|(&[x, y, z], samples)| {
                let swap = |(&i, &(before, after)): (&u32, &(u32, u32))| if undo { (i, after, before) } else { (i, before, after) };
                (ChunkCoord::new(x, y, z), samples.iter().map(swap).collect())
            })
            .collect();
        let mut chunks: Vec<Sculpted> = planned.iter().map(|(c, _)| self.sculpted(*c)).collect();
        let intact =
            chunks.iter().zip(&planned).all(|(s, (_, samples))| samples.iter().all(|&(i, now, _)| s.field[i as usize].to_bits() == now));
        if intact {
            for (s, (_, samples)) in chunks.iter_mut().zip(&planned) {
                for &(i, now, write) in samples {
                    s.writing(i, now);
                    s.field[i as usize] = f32::from_bits(write);
                }
            }
            self.mark_dirty(&planned);
        }
        for (s, (c, _)) in chunks.into_iter().zip(&planned) {
            self.put(*c, s);
        }
        if !intact {
            return Err(format!("someone has edited there since, so this {what} would break their work"));
        }
        Ok(planned)
    }

    /// Adds what an edit changed to its stroke's record (a new stroke's first).
    fn remember(&mut self, stroke: EditId, changes: &Changes) {
        if !self.undoable.contains_key(&stroke) {
            self.undo_order.push_back(stroke);
            while self.undo_order.len() > UNDO_STROKES {
                if let Some(old) = self.undo_order.pop_front() {
                    self.undoable.remove(&old);
                }
            }
        }
        let record = self.undoable.entry(stroke).or_default();
        for (c, samples) in changes.iter().filter(|(_, s)| !s.is_empty()) {
            let chunk = record.entry(c.0.to_array()).or_default();
            for &(i, before, after) in samples {
                chunk.entry(i).and_modify(|(_, last)| *last = after).or_insert((before, after));
            }
        }
    }

    /// The chunk as it is being sculpted, taken out of the cache (or made from its generation
    /// and its patch).
    fn sculpted(&mut self, c: ChunkCoord) -> Sculpted {
        match self.sculpting.take(c) {
            Some(chunk) => chunk,
            None => self.sculpted_from(c, self.params.chunk_field(c)),
        }
    }

    fn sculpted_from(&self, c: ChunkCoord, generated: Vec<f32>) -> Sculpted {
        let mut chunk = Sculpted { field: generated, base: BTreeMap::new() };
        // Patches in the authority were made by it or checked when read from storage.
        let entries = self.patches.get(&c).and_then(|(_, p)| p.entries().ok()).unwrap_or_default();
        for (i, bits) in entries {
            if let Some(s) = chunk.field.get_mut(i as usize) {
                chunk.base.insert(i, s.to_bits());
                *s = f32::from_bits(bits);
            }
        }
        chunk
    }

    fn put(&mut self, c: ChunkCoord, chunk: Sculpted) {
        let dirty = &self.dirty;
        self.sculpting.put(c, chunk, |k| dirty.contains_key(&k.0.to_array()));
    }

    /// The chunks a stroke needs that are not in memory: a server generates them on all its
    /// cores ([`cache_generated`](Self::cache_generated)) before applying a batch.
    pub fn uncached(&self, edit: &Edit) -> Vec<ChunkCoord> {
        chunks_of(&edit.dabs()).into_iter().filter(|&c| !self.sculpting.contains(c)).collect()
    }

    /// Takes a chunk's generated density (`params().chunk_field(coord)`) made elsewhere.
    pub fn cache_generated(&mut self, coord: ChunkCoord, generated: Vec<f32>) {
        if !self.sculpting.contains(coord) {
            let chunk = self.sculpted_from(coord, generated);
            self.put(coord, chunk);
        }
    }
}

/// Every chunk some dab touches, once each, in coordinate order.
fn chunks_of(dabs: &[Dab]) -> Vec<ChunkCoord> {
    let mut chunks: Vec<ChunkCoord> = dabs.iter().flat_map(Dab::chunks).collect();
    chunks.sort_by_key(|c| c.0.to_array());
    chunks.dedup();
    chunks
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

    fn patches(a: &mut Authority) -> Vec<(ChunkCoord, ChunkPatch)> {
        a.chunks().into_iter().map(|(c, p)| (c, p.clone())).collect()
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

    /// Two servers sharing a world by turns, each adopting the rows the other committed, end
    /// with the bits of one server applying every edit in the same order.
    #[test]
    fn two_authorities_adopting_each_others_rows_end_as_one_applying_every_edit_in_order() {
        let (mut a, mut b, mut one) = (world(), world(), world());
        // Both sculpt the same chunks, so each adopts rows over chunks it holds in memory.
        let edits: Vec<Edit> = (0..10)
            .map(|i| {
                let mode = [BrushMode::Dig, BrushMode::Raise, BrushMode::Smooth, BrushMode::Paint, BrushMode::Flatten][i % 5];
                stroke(mode, [28.0 + (i % 3) as f64 * 2.0, 12.0, 4.0 + (i % 2) as f64 * 3.0])
            })
            .collect();
        for (i, e) in edits.iter().enumerate() {
            let id = id(i as u8);
            let (writer, reader) = if i % 3 == 1 { (&mut b, &mut a) } else { (&mut a, &mut b) };
            let Outcome::Applied { revision, .. } = writer.apply(id, e) else { panic!("edit {i} applies") };
            reader.adopt(revision, &writer.settle(), &[(id, revision)]);
            one.apply(id, e);
            one.settle();
            assert_eq!(patches(writer), patches(&mut one), "edit {i}: the writer holds the world");
            assert_eq!(patches(reader), patches(&mut one), "edit {i}: the reader adopted it");
        }
        assert_eq!((a.revision(), b.revision()), (10, 10));
        // A resend to the other server is recognised from the adopted ids.
        assert_eq!(b.apply(id(0), &edits[0]), Outcome::Duplicate { revision: 1 });
        // B's own stroke (edit 7) cannot be undone over A's later strokes there.
        assert!(matches!(b.apply(id(50), &Edit::Undo(id(7))), Outcome::Refused(_)));
        // A chunk taken back to its generation by A leaves B too.
        let (mut c, mut d) = (world(), world());
        let dig = stroke(BrushMode::Dig, [100.0, 12.0, 100.0]);
        c.apply(id(1), &dig);
        d.adopt(1, &c.settle(), &[(id(1), 1)]);
        assert!(!patches(&mut d).is_empty());
        c.apply(id(2), &Edit::Undo(id(1)));
        let back = c.settle();
        assert!(back.iter().all(|(_, _, p)| p.is_unchanged()));
        d.adopt(2, &back, &[(id(2), 2)]);
        assert_eq!(patches(&mut d), vec![]);
    }

    #[test]
    fn chunks_dropped_from_memory_come_back_from_their_patches_with_the_same_bits() {
        let edits: Vec<Edit> = (0..12)
            .map(|i| {
                let mode = [BrushMode::Dig, BrushMode::Raise, BrushMode::Smooth, BrushMode::Paint][i % 4];
                stroke(mode, [(i % 3) as f64 * 30.0 - 1.0, 12.0, (i / 3) as f64 * 20.0 - 30.0])
            })
            .collect();
        let run = |limit: usize| {
            let mut a = world().with_cache_limit(limit);
            for (i, e) in edits.iter().enumerate() {
                a.apply(id(i as u8), e);
                a.settle();
            }
            // Undo of the first stroke, whose chunks have long left a small cache.
            let undone = a.apply(id(100), &Edit::Undo(id(0)));
            assert!(matches!(undone, Outcome::Applied { .. }), "limit {limit}: {undone:?}");
            patches(&mut a)
        };
        assert_eq!(run(2), run(CACHED_CHUNKS));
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
        let flatten = Brush { mode: BrushMode::Flatten, radius: 5.0, ..Brush::default() };
        let drag = Drag {
            continues: None,
            brush: flatten,
            material: Material::Auto,
            plane: Some(([2.0, 9.0, 2.0], [0.2, 1.0, 0.0])),
            dabs: (0..20).map(|i| DragDab { centre: [f64::from(i) * 1.5 - 10.0, 10.0, 3.0], amount: 0.3 }).collect(),
        };
        let edits = [
            stroke(BrushMode::Raise, [3.0, 10.0, 3.0]),
            stroke(BrushMode::Smooth, [5.0, 10.0, 2.0]),
            Edit::Drag(drag),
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
            patches(&mut a)
        };
        assert_eq!(run(true), run(false));
        assert!(!run(false).is_empty());
        // And the same as the brush's CPU twin on whole chunks, diffed against generation.
        let params = DensityParams::terrain(3);
        let mut fields: HashMap<ChunkCoord, Vec<f32>> = HashMap::new();
        for e in &edits {
            for dab in e.dabs() {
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
        let after_first = patches(&mut a);
        a.apply(id(2), &stroke(BrushMode::Raise, [40.0, 12.0, 40.0]));
        // Undoing the second (elsewhere) gives back the world after the first, bit for bit.
        assert!(matches!(a.apply(id(3), &Edit::Undo(id(2))), Outcome::Applied { .. }));
        assert_eq!(patches(&mut a), after_first);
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

    #[test]
    fn undo_takes_back_a_whole_drag_or_none_of_it() {
        let drag = |x: f64, continues: Option<EditId>| {
            let dabs = (0..6).map(|i| DragDab { centre: [x + f64::from(i), 12.0, 0.0], amount: 0.5 }).collect();
            Edit::Drag(Drag { continues, brush: Brush::default(), material: Material::Auto, plane: None, dabs })
        };
        let mut a = world();
        let untouched = patches(&mut a);
        // One stroke in three stretches, along x from 0 to 18 (it crosses a chunk border).
        a.apply(id(1), &drag(0.0, None));
        a.apply(id(2), &drag(6.0, Some(id(1))));
        a.apply(id(3), &drag(12.0, Some(id(1))));
        let stroked = patches(&mut a);
        assert!(!stroked.is_empty());
        // Someone raises over its last stretch only: the undo is refused and changes nothing.
        a.apply(id(10), &stroke(BrushMode::Raise, [16.0, 12.0, 0.0]));
        let raised = patches(&mut a);
        let Outcome::Refused(why) = a.apply(id(4), &Edit::Undo(id(1))) else { panic!("undo over someone's stroke") };
        assert!(why.contains("edited there since"), "{why}");
        assert_eq!(patches(&mut a), raised, "a refused undo changes nothing");
        // Once theirs is undone, the whole stroke goes in one undo and comes back in one redo.
        assert!(matches!(a.apply(id(11), &Edit::Undo(id(10))), Outcome::Applied { .. }));
        assert!(matches!(a.apply(id(5), &Edit::Undo(id(1))), Outcome::Applied { .. }));
        assert_eq!(patches(&mut a), untouched);
        assert!(matches!(a.apply(id(6), &Edit::Redo(id(1))), Outcome::Applied { .. }));
        assert_eq!(patches(&mut a), stroked);
        // A stretch is not a stroke of its own.
        assert!(matches!(a.apply(id(7), &Edit::Undo(id(2))), Outcome::Refused(_)));
        // A stroke whose first stretch came through another server (or before a restart) cannot
        // be undone here: its later stretches alone would be a part of it.
        let mut b = world();
        b.apply(id(2), &drag(6.0, Some(id(1))));
        b.apply(id(3), &drag(12.0, Some(id(1))));
        let Outcome::Refused(why) = b.apply(id(4), &Edit::Undo(id(1))) else { panic!("a partial undo") };
        assert!(why.contains("cannot be undone here"), "{why}");
    }

    #[test]
    fn a_chunk_taken_back_to_its_generation_is_in_a_catch_up_from_before_but_not_in_the_world() {
        let mut a = world();
        a.apply(id(1), &stroke(BrushMode::Dig, [100.0, 12.0, 100.0]));
        let dug = a.changed_since(0).len();
        assert!(dug > 0);
        a.apply(id(2), &Edit::Undo(id(1)));
        assert_eq!(a.chunks(), vec![], "no chunk is edited");
        let back = a.changed_since(1);
        assert_eq!(back.len(), dug, "a client at revision 1 is sent every chunk going back");
        assert!(back.iter().all(|(_, p)| p.is_unchanged()));
        assert_eq!(a.changed_since(2), vec![]);
        // Loaded again from storage, tombstones and all, the same.
        let rows: Vec<_> = a.patches.iter().map(|(&c, (r, p))| (c, *r, p.clone())).collect();
        let mut again = Authority::new(DensityParams::terrain(3), 2, rows, []);
        assert_eq!(again.chunks(), vec![]);
        assert_eq!(again.changed_since(1).len(), dug);
    }
}
