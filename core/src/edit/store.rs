//! The edit store: every edited chunk that left the GPU, kept as its exact difference from the
//! generated density, compressed, so that an edit is never lost and comes back bit for bit. It is
//! plain data keyed by chunk, so it can be written to a file or browser storage as it is.

use crate::material::{Material, with_material};
use crate::world::chunk::{ChunkCoord, SAMPLES_PER_CHUNK};
use std::collections::HashMap;

const SAMPLES: usize = SAMPLES_PER_CHUNK as usize;
/// Bytes of the mask of changed samples.
const MASK_BYTES: usize = SAMPLES.div_ceil(8);

/// How a chunk's density differs from the generated one: a bit per sample that differs, then
/// those samples' exact values with their four bytes split into planes (sign and exponent bytes
/// repeat), all compressed with LZ4. Unedited samples cost a bit each before compression, so a
/// dab touching a corner of a chunk costs a few kilobytes, not the chunk's 171 KB. Applied to
/// the generated density it gives back the exact bits.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkPatch(Vec<u8>);

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StoreError {
    #[error("stored density is corrupt: {0}")]
    Corrupt(String),
}

impl ChunkPatch {
    /// The difference of `edited` from `generated` (one chunk each).
    pub fn diff(edited: &[f32], generated: &[f32]) -> Self {
        let changed = edited.iter().zip(generated).enumerate().take(SAMPLES).filter(|(_, (e, g))| e.to_bits() != g.to_bits());
        Self::from_changes(changed.map(|(i, (e, _))| (i as u32, e.to_bits())))
    }

    /// The patch holding exactly these samples, `(sample index, f32 bits)` in increasing index
    /// order (an index out of the chunk is left out): what [`entries`](Self::entries) gives back.
    pub fn from_changes(changes: impl IntoIterator<Item = (u32, u32)>) -> Self {
        let mut mask = vec![0u8; MASK_BYTES];
        let mut values = Vec::new();
        for (i, bits) in changes.into_iter().filter(|&(i, _)| (i as usize) < SAMPLES) {
            mask[i as usize / 8] |= 1 << (i % 8);
            values.push(bits);
        }
        let n = values.len();
        let mut bytes = mask;
        bytes.resize(MASK_BYTES + n * 4, 0);
        for (i, v) in values.iter().enumerate() {
            for (b, byte) in v.to_le_bytes().into_iter().enumerate() {
                bytes[MASK_BYTES + b * n + i] = byte;
            }
        }
        Self(lz4_flex::compress_prepend_size(&bytes))
    }

    /// No difference: the chunk is its generated density.
    pub fn unchanged() -> Self {
        Self::diff(&[], &[])
    }

    /// The changed samples as `(sample index, f32 bits)`, in order. Bytes that do not decompress
    /// to a mask and its values are an error, never a panic or a huge allocation.
    pub fn entries(&self) -> Result<Vec<(u32, u32)>, StoreError> {
        let corrupt = |why: &str| StoreError::Corrupt(why.to_string());
        let header = self.0.get(..4).ok_or(corrupt("shorter than its size header"))?;
        let size = u32::from_le_bytes([header[0], header[1], header[2], header[3]]) as usize;
        if !(MASK_BYTES..=MASK_BYTES + SAMPLES * 4).contains(&size) {
            return Err(corrupt("its size header is out of range"));
        }
        let bytes = lz4_flex::decompress_size_prepended(&self.0).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        if bytes.len() != size {
            return Err(corrupt("it decompresses to fewer bytes than its header says"));
        }
        let (mask, planes) = bytes.split_at(MASK_BYTES);
        let changed: Vec<u32> = (0..SAMPLES as u32).filter(|&i| mask[i as usize / 8] & (1 << (i % 8)) != 0).collect();
        let n = changed.len();
        if planes.len() != n * 4 || mask[SAMPLES / 8..].iter().any(|&b| b >> (SAMPLES % 8) != 0) {
            return Err(corrupt("its mask and values disagree"));
        }
        Ok(changed
            .into_iter()
            .enumerate()
            .map(|(k, i)| (i, u32::from_le_bytes([planes[k], planes[n + k], planes[2 * n + k], planes[3 * n + k]])))
            .collect())
    }

    /// Checks the patch the way a file's patches must be checked: it decodes, and every value it
    /// holds is a finite number (density the passes can mesh).
    pub fn check(&self) -> Result<(), StoreError> {
        if self.entries()?.iter().any(|&(_, bits)| !f32::from_bits(bits).is_finite()) {
            return Err(StoreError::Corrupt("a sample value is not a finite number".into()));
        }
        Ok(())
    }

    /// The same patch with every value's material bits cleared: a patch written before samples
    /// carried materials (world format 1), whose low bits were only density.
    pub fn without_materials(&self) -> Result<Self, StoreError> {
        // Against a generated chunk of NaNs every (finite) value of the patch differs, so the
        // new patch keeps exactly the old one's samples.
        let generated = vec![f32::NAN; SAMPLES];
        let mut edited = generated.clone();
        for (i, bits) in self.entries()? {
            edited[i as usize] = with_material(f32::from_bits(bits), Material::Auto);
        }
        Ok(Self::diff(&edited, &generated))
    }

    /// Applies the patch to a chunk's generated samples.
    pub fn apply(&self, generated: &mut [f32]) -> Result<(), StoreError> {
        for (i, bits) in self.entries()? {
            if let Some(s) = generated.get_mut(i as usize) {
                *s = f32::from_bits(bits);
            }
        }
        Ok(())
    }

    /// Whether no sample differs (checked without decompressing the values).
    pub fn is_unchanged(&self) -> bool {
        // Made once: a server asks this of every chunk it settles and commits.
        static UNCHANGED: std::sync::OnceLock<ChunkPatch> = std::sync::OnceLock::new();
        self == UNCHANGED.get_or_init(Self::unchanged)
    }

    /// Wraps bytes read back from storage (checked when used).
    pub fn from_bytes(bytes: Vec<u8>) -> Self {
        Self(bytes)
    }

    pub fn as_bytes(&self) -> &[u8] {
        &self.0
    }

    /// Compressed bytes.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Edited chunks whose density is not (only) on the GPU, by coordinate: those that left it, and
/// those a flush copied for a save. Each change of a chunk gets a new revision, so that a save
/// knows which chunks it still has to write (see `save::SavedMarks`).
#[derive(Debug, Default)]
pub struct EditStore {
    chunks: HashMap<ChunkCoord, ChunkPatch>,
    bytes: usize,
    /// The revision of each chunk's last change, removals included.
    revisions: HashMap<ChunkCoord, u64>,
    revision: u64,
}

impl EditStore {
    /// A store holding these chunks (a world read from storage).
    pub fn from_chunks(chunks: impl IntoIterator<Item = (ChunkCoord, ChunkPatch)>) -> Self {
        let mut store = Self::default();
        for (c, p) in chunks {
            store.insert(c, p);
        }
        store
    }

    /// Keeps a chunk's patch; an unchanged one removes the chunk (it is generated again).
    pub fn insert(&mut self, coord: ChunkCoord, patch: ChunkPatch) {
        if self.chunks.get(&coord) == Some(&patch) || (patch.is_unchanged() && !self.chunks.contains_key(&coord)) {
            return;
        }
        let old = if patch.is_unchanged() {
            self.chunks.remove(&coord)
        } else {
            self.bytes += patch.len();
            self.chunks.insert(coord, patch)
        };
        if let Some(old) = old {
            self.bytes -= old.len();
        }
        self.revision += 1;
        self.revisions.insert(coord, self.revision);
    }

    /// Every chunk that ever changed, with the revision of its last change (held or removed).
    pub fn revisions(&self) -> impl Iterator<Item = (ChunkCoord, u64)> + '_ {
        self.revisions.iter().map(|(&c, &r)| (c, r))
    }

    /// The revision of the chunk's last change, if it ever changed.
    pub fn revision(&self, coord: ChunkCoord) -> Option<u64> {
        self.revisions.get(&coord).copied()
    }

    pub fn get(&self, coord: ChunkCoord) -> Option<&ChunkPatch> {
        self.chunks.get(&coord)
    }

    pub fn contains(&self, coord: ChunkCoord) -> bool {
        self.chunks.contains_key(&coord)
    }

    /// Chunks held.
    pub fn len(&self) -> usize {
        self.chunks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.chunks.is_empty()
    }

    /// Compressed bytes held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// Every stored chunk (for writing the store out).
    pub fn iter(&self) -> impl Iterator<Item = (ChunkCoord, &ChunkPatch)> {
        self.chunks.iter().map(|(&c, p)| (c, p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::params::DensityParams;
    use crate::material::material_of;

    fn edited() -> (Vec<f32>, Vec<f32>) {
        let generated = DensityParams::terrain(3).chunk_field(ChunkCoord::new(0, 0, 0));
        let mut edited = generated.clone();
        for (i, s) in edited.iter_mut().enumerate().skip(1000).take(3000) {
            *s = (i as f32 * 0.37).sin() * 9.0;
        }
        edited[5] = -0.0;
        edited[SAMPLES - 1] = f32::MIN_POSITIVE / 2.0;
        (edited, generated)
    }

    #[test]
    fn a_patch_restores_every_bit_and_is_small() {
        let (edited, generated) = edited();
        let patch = ChunkPatch::diff(&edited, &generated);
        let mut back = generated.clone();
        patch.apply(&mut back).expect("applies");
        assert!(edited.iter().zip(&back).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(patch.entries().expect("decodes").len(), 3002);
        assert!(patch.len() < 3002 * 4 + 600, "{} bytes for 3002 changed samples", patch.len());
        assert!(ChunkPatch::diff(&generated, &generated).is_unchanged());
        assert_eq!(ChunkPatch::from_changes(patch.entries().expect("decodes")), patch, "entries make the same patch");
        assert!(ChunkPatch::unchanged().len() < 64);
    }

    #[test]
    fn a_patch_from_before_materials_keeps_its_samples_and_loses_only_their_low_bits() {
        let (edited, generated) = edited();
        let old = ChunkPatch::diff(&edited, &generated);
        let new = old.without_materials().expect("converts");
        let (a, b) = (old.entries().expect("decodes"), new.entries().expect("decodes"));
        assert_eq!(a.len(), b.len(), "the same samples");
        for (&(i, x), &(j, y)) in a.iter().zip(&b) {
            assert_eq!(i, j);
            let (x, y) = (f32::from_bits(x), f32::from_bits(y));
            assert_eq!(material_of(y), Material::Auto);
            assert_eq!(y.to_bits(), with_material(x, Material::Auto).to_bits());
        }
    }

    #[test]
    fn truncated_corrupt_or_hostile_bytes_are_errors_not_panics() {
        let (edited, generated) = edited();
        let bytes = ChunkPatch::diff(&edited, &generated).as_bytes().to_vec();
        assert!(ChunkPatch::from_bytes(bytes[..bytes.len() / 2].to_vec()).entries().is_err());
        assert!(ChunkPatch::from_bytes(bytes[..2].to_vec()).entries().is_err());
        let huge = [u32::MAX.to_le_bytes().as_slice(), &bytes[4..]].concat();
        assert!(ChunkPatch::from_bytes(huge).entries().is_err());
        // A valid header over a block holding one byte.
        assert!(ChunkPatch::from_bytes(vec![0xf0, 0x14, 0, 0, 0x10, 0x00]).entries().is_err());
        // LZ4 blocks carry no checksum: flipped bytes may decode to other samples, but never panic.
        for step in [3, 7, 11] {
            let mut flipped = bytes.clone();
            for b in flipped.iter_mut().skip(4).step_by(step) {
                *b ^= 0x5a;
            }
            let _ = ChunkPatch::from_bytes(flipped).entries();
        }
        // A mask claiming more samples than there are values is refused.
        let mut mask = vec![0xffu8; MASK_BYTES];
        mask.extend([0; 8]);
        assert!(ChunkPatch::from_bytes(lz4_flex::compress_prepend_size(&mask)).entries().is_err());
    }

    #[test]
    fn the_store_drops_unchanged_chunks_and_counts_its_bytes() {
        let (edited, generated) = edited();
        let mut store = EditStore::default();
        let (a, b) = (ChunkCoord::new(1, 2, 3), ChunkCoord::new(0, 0, 0));
        store.insert(a, ChunkPatch::diff(&edited, &generated));
        store.insert(b, ChunkPatch::diff(&edited, &generated));
        store.insert(a, ChunkPatch::unchanged());
        assert_eq!((store.len(), store.contains(a), store.bytes()), (1, false, ChunkPatch::diff(&edited, &generated).len()));
        // Each change has a revision, removals too; putting the same patch again is no change.
        let revisions: HashMap<ChunkCoord, u64> = store.revisions().collect();
        assert_eq!(revisions, HashMap::from([(b, 2), (a, 3)]));
        store.insert(b, ChunkPatch::diff(&edited, &generated));
        store.insert(ChunkCoord::new(9, 9, 9), ChunkPatch::unchanged());
        assert_eq!(store.revisions().count(), 2);
    }
}
