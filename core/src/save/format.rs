//! The world file, byte for byte as `docs/WORLD_FORMAT.md` describes it: a signature, the format
//! version, a table of sections (tag, offset, length, CRC-32) with a CRC of its own, then the
//! sections. `HEAD` holds the [`WorldHeader`] in postcard; `CHNK` every edited chunk's
//! [`ChunkPatch`] behind a version byte. Painted materials ride in the density samples' low
//! bits (`crate::material`), so they need no section of their own: format 2 says the bits mean
//! materials, and a format 1 file's patches are read with those bits cleared.
//!
//! Reading trusts nothing: every length is checked against the bytes that are really there
//! before anything is allocated, every section against its checksum, every value against the
//! rules typed input gets. Pure logic, shared by the native file and the browser's storage.

use crate::camera::Camera;
use crate::density::params::DensityParams;
use crate::edit::brush::{Brush, DEFAULT_FALLOFF};
use crate::edit::store::{ChunkPatch, StoreError};
use crate::world::chunk::{CHUNK_CELLS, ChunkCoord, WORLD_LIMIT};
use glam::IVec3;
use std::collections::HashSet;

/// The first eight bytes of every world file. The high first byte tells it from text.
pub const MAGIC: [u8; 8] = *b"\x89STRATA\n";
/// The format this build writes and the newest it reads. 2: density samples carry materials.
pub const FORMAT_VERSION: u16 = 2;
/// The encoding of a chunk's patch: mask and byte planes, LZ4 (`ChunkPatch`); 2: its values'
/// low bits are the painted material.
pub const PATCH_VERSION: u8 = 2;
/// Patches of this encoding have no materials: their values' low bits are cleared on reading.
pub const PATCH_BEFORE_MATERIALS: u8 = 1;
/// Bytes before the section table: magic, version, section count, table CRC.
const PREAMBLE: usize = 16;
/// Bytes of one section table entry: tag, offset, length, CRC.
const ENTRY: usize = 24;
/// Bytes of a chunk record before its patch: x, y, z, patch version, patch length.
const RECORD: usize = 17;
/// The most sections a file may list (this format writes two).
const MAX_SECTIONS: usize = 64;
/// Chunk coordinates a file may hold: the world limit, in chunks, and one more for the aprons.
const CHUNK_LIMIT: i32 = (WORLD_LIMIT / CHUNK_CELLS as f64) as i32 + 1;

pub const HEAD: [u8; 4] = *b"HEAD";
pub const CHNK: [u8; 4] = *b"CHNK";
/// Optional (lower-case: a reader may skip it): the revision of the shared world the file was
/// pulled from, a little-endian u64.
pub const SHRD: [u8; 4] = *b"shrd";

/// Where the camera was when the world was saved.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraPose {
    pub position: [f64; 3],
    /// Radians, as [`Camera`] has them.
    pub yaw: f32,
    pub pitch: f32,
}

impl CameraPose {
    pub fn of(camera: &Camera) -> Self {
        Self { position: camera.position.to_array(), yaw: camera.yaw, pitch: camera.pitch }
    }

    pub fn camera(&self) -> Camera {
        Camera { position: glam::DVec3::from_array(self.position), yaw: self.yaw, pitch: self.pitch, ..Camera::default() }
    }
}

/// Everything about a world but its edited chunks.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldHeader {
    /// The generation the patches are differences from.
    pub params: DensityParams,
    pub camera: CameraPose,
    pub brush: Brush,
}

/// A world as a file holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldFile {
    pub header: WorldHeader,
    /// Sorted by coordinate, each chunk once.
    pub chunks: Vec<(ChunkCoord, ChunkPatch)>,
    /// The shared world's revision, when the file was pulled from a server.
    pub revision: Option<u64>,
}

/// A world with these parameters and no edits, seen from above the origin.
pub fn new_world(params: DensityParams, brush: Brush) -> WorldFile {
    let camera = crate::camera::start_camera(&params, 0.0, 0.0);
    WorldFile { header: WorldHeader { params, camera: CameraPose::of(&camera), brush }, chunks: Vec::new(), revision: None }
}

/// A section as the table lists it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Section {
    pub tag: [u8; 4],
    pub offset: u64,
    pub length: u64,
    pub crc: u32,
}

/// Why bytes are not a world this build can open; each reads as the end of a sentence that
/// starts with the file's name.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FormatError {
    #[error("it is empty")]
    Empty,
    #[error("it is not a Strata world (it does not start with the world file signature)")]
    NotAWorld,
    #[error("it was written by a newer Strata (world format {0}; this build reads formats 1 to {FORMAT_VERSION})")]
    FutureVersion(u16),
    #[error("it is cut short: {0}")]
    Truncated(String),
    #[error("it is damaged: {0}")]
    Corrupt(String),
    #[error("it holds {0}")]
    Invalid(String),
}

fn corrupt(why: impl Into<String>) -> FormatError {
    FormatError::Corrupt(why.into())
}

fn invalid(why: impl Into<String>) -> FormatError {
    FormatError::Invalid(why.into())
}

fn tag_name(tag: [u8; 4]) -> String {
    tag.iter().map(|&b| if b.is_ascii_graphic() { b as char } else { '?' }).collect()
}

/// Why a world could not be put into bytes: its header did not serialise. Never seen, but a file
/// without its header could not be opened, so nothing is written instead.
#[derive(Debug, thiserror::Error)]
#[error("the world could not be written: its header could not be encoded ({0})")]
pub struct EncodeError(String);

/// The bytes of a world file. Chunks are written in coordinate order, so the same world always
/// gives the same bytes.
pub fn encode<'a>(header: &WorldHeader, chunks: impl IntoIterator<Item = (ChunkCoord, &'a ChunkPatch)>) -> Result<Vec<u8>, EncodeError> {
    encode_sections(header, chunks, None)
}

/// The bytes of a world file pulled from a shared world at `revision`.
pub fn encode_shared<'a>(
    header: &WorldHeader,
    chunks: impl IntoIterator<Item = (ChunkCoord, &'a ChunkPatch)>,
    revision: u64,
) -> Result<Vec<u8>, EncodeError> {
    encode_sections(header, chunks, Some(revision))
}

fn encode_sections<'a>(
    header: &WorldHeader,
    chunks: impl IntoIterator<Item = (ChunkCoord, &'a ChunkPatch)>,
    revision: Option<u64>,
) -> Result<Vec<u8>, EncodeError> {
    let head = postcard::to_allocvec(header).map_err(|e| EncodeError(e.to_string()))?;
    let mut sorted: Vec<(ChunkCoord, &ChunkPatch)> = chunks.into_iter().collect();
    sorted.sort_by_key(|(c, _)| c.0.to_array());
    let mut chnk = Vec::with_capacity(4 + sorted.iter().map(|(_, p)| RECORD + p.len()).sum::<usize>());
    chnk.extend((sorted.len() as u32).to_le_bytes());
    for (c, patch) in sorted {
        for v in c.0.to_array() {
            chnk.extend(v.to_le_bytes());
        }
        chnk.push(PATCH_VERSION);
        chnk.extend((patch.len() as u32).to_le_bytes());
        chnk.extend(patch.as_bytes());
    }
    let mut sections = vec![(HEAD, head), (CHNK, chnk)];
    if let Some(revision) = revision {
        sections.push((SHRD, revision.to_le_bytes().to_vec()));
    }
    let mut out = Vec::with_capacity(PREAMBLE + sections.len() * ENTRY + sections.iter().map(|(_, b)| b.len()).sum::<usize>());
    out.extend(MAGIC);
    out.extend(FORMAT_VERSION.to_le_bytes());
    out.extend((sections.len() as u16).to_le_bytes());
    out.extend([0; 4]);
    let mut offset = (PREAMBLE + sections.len() * ENTRY) as u64;
    for (tag, bytes) in &sections {
        out.extend(tag);
        out.extend(offset.to_le_bytes());
        out.extend((bytes.len() as u64).to_le_bytes());
        out.extend(crc32fast::hash(bytes).to_le_bytes());
        offset += bytes.len() as u64;
    }
    let table_crc = table_crc(&out);
    out[12..16].copy_from_slice(&table_crc.to_le_bytes());
    for (_, bytes) in sections {
        out.extend(bytes);
    }
    Ok(out)
}

/// The CRC over the preamble (its CRC field excluded) and the section table.
fn table_crc(head_and_table: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&head_and_table[..12]);
    h.update(&head_and_table[PREAMBLE..]);
    h.finalize()
}

/// The section table of a world file, checked: signature, version, table checksum, every
/// section within the file.
pub fn sections(bytes: &[u8]) -> Result<Vec<Section>, FormatError> {
    if bytes.is_empty() {
        return Err(FormatError::Empty);
    }
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err(FormatError::NotAWorld);
    }
    let preamble = bytes.get(..PREAMBLE).ok_or_else(|| FormatError::Truncated("the header ends early".into()))?;
    let version = u16::from_le_bytes([preamble[8], preamble[9]]);
    if version == 0 {
        return Err(corrupt("its format version is 0"));
    }
    if version > FORMAT_VERSION {
        return Err(FormatError::FutureVersion(version));
    }
    let count = usize::from(u16::from_le_bytes([preamble[10], preamble[11]]));
    if count > MAX_SECTIONS {
        return Err(corrupt(format!("its header lists {count} sections")));
    }
    let table_end = PREAMBLE + count * ENTRY;
    let table = bytes.get(..table_end).ok_or_else(|| FormatError::Truncated("the section table ends early".into()))?;
    if table_crc(table) != u32::from_le_bytes([preamble[12], preamble[13], preamble[14], preamble[15]]) {
        return Err(corrupt("the checksum of its section table does not match"));
    }
    let mut out: Vec<Section> = Vec::with_capacity(count);
    for entry in table[PREAMBLE..].chunks_exact(ENTRY) {
        let u64_at = |i: usize| u64::from_le_bytes(entry[i..i + 8].try_into().unwrap_or_default());
        let s = Section {
            tag: [entry[0], entry[1], entry[2], entry[3]],
            offset: u64_at(4),
            length: u64_at(12),
            crc: u32::from_le_bytes([entry[20], entry[21], entry[22], entry[23]]),
        };
        let name = tag_name(s.tag);
        if out.iter().any(|o| o.tag == s.tag) {
            return Err(corrupt(format!("section {name} twice")));
        }
        let end = s.offset.checked_add(s.length).ok_or_else(|| corrupt(format!("an impossible length for section {name}")))?;
        if s.offset < table_end as u64 {
            return Err(corrupt(format!("section {name} overlapping the section table")));
        }
        if end > bytes.len() as u64 {
            return Err(FormatError::Truncated(format!("section {name} ends {} bytes past the end of the file", end - bytes.len() as u64)));
        }
        out.push(s);
    }
    Ok(out)
}

/// The bytes of a section whose checksum matches.
fn section<'a>(bytes: &'a [u8], table: &[Section], tag: [u8; 4]) -> Result<&'a [u8], FormatError> {
    let s = table.iter().find(|s| s.tag == tag).ok_or_else(|| corrupt(format!("no {} section", tag_name(tag))))?;
    // `sections` checked that it lies within the file.
    let data = &bytes[s.offset as usize..(s.offset + s.length) as usize];
    if crc32fast::hash(data) != s.crc {
        return Err(corrupt(format!("the checksum of section {} does not match", tag_name(tag))));
    }
    Ok(data)
}

/// Reads a world file, checking every byte of it.
pub fn decode(bytes: &[u8]) -> Result<WorldFile, FormatError> {
    let table = sections(bytes)?;
    // A tag starting with an upper-case letter is critical: a reader that does not know it
    // cannot open the world without losing data. Lower-case ones may be skipped.
    if let Some(s) = table.iter().find(|s| s.tag[0].is_ascii_uppercase() && s.tag != HEAD && s.tag != CHNK) {
        return Err(invalid(format!(
            "a section {} that this build does not know (it was probably written by a newer Strata)",
            tag_name(s.tag)
        )));
    }
    let mut head = section(bytes, &table, HEAD)?.to_vec();
    if format_version(bytes) < 2 {
        // Format 1's brush ended before its falloff, the header's last field: the one it had.
        head.extend(DEFAULT_FALLOFF.to_le_bytes());
    }
    let header = decode_header(&head)?;
    let chunks = decode_chunks(section(bytes, &table, CHNK)?)?;
    let revision = match table.iter().any(|s| s.tag == SHRD) {
        true => {
            let data = section(bytes, &table, SHRD)?;
            let bytes: [u8; 8] = data.try_into().map_err(|_| corrupt("its shared-world revision is not 8 bytes"))?;
            Some(u64::from_le_bytes(bytes))
        }
        false => None,
    };
    Ok(WorldFile { header, chunks, revision })
}

/// The `HEAD` section: the header in postcard, every value checked.
pub fn decode_header(data: &[u8]) -> Result<WorldHeader, FormatError> {
    let (mut header, rest) =
        postcard::take_from_bytes::<WorldHeader>(data).map_err(|e| corrupt(format!("its header cannot be read ({e})")))?;
    if !rest.is_empty() {
        return Err(corrupt(format!("{} stray bytes after its header", rest.len())));
    }
    header.params.check().map_err(|e| invalid(format!("generation parameters that are not valid: {e}")))?;
    header.params = header.params.with_derived();
    let c = header.camera;
    if !c.position.iter().all(|v| v.is_finite() && v.abs() <= WORLD_LIMIT) {
        return Err(invalid(format!("a camera position outside ±{WORLD_LIMIT} voxels")));
    }
    if !(c.yaw.is_finite() && c.pitch.is_finite() && c.pitch.abs() <= 1.56) {
        return Err(invalid("a camera direction that is not valid"));
    }
    if header.brush.problem().is_some() {
        return Err(invalid("brush settings that are not valid"));
    }
    Ok(header)
}

/// A patch read from storage in encoding `version`, checked, in this build's encoding.
pub fn upgrade(patch: ChunkPatch, version: u8) -> Result<ChunkPatch, StoreError> {
    patch.check()?;
    if version == PATCH_BEFORE_MATERIALS { patch.without_materials() } else { Ok(patch) }
}

/// The encoding of the patches stored beside a world whose header is this (chunk-less) world
/// file: the browser keeps patches without a version byte of their own.
pub fn patch_version(header_file: &[u8]) -> u8 {
    if format_version(header_file) < 2 { PATCH_BEFORE_MATERIALS } else { PATCH_VERSION }
}

/// The format version a world file says it has (this build's, for bytes too short to say).
fn format_version(file: &[u8]) -> u16 {
    file.get(8..10).map_or(FORMAT_VERSION, |v| u16::from_le_bytes([v[0], v[1]]))
}

/// The `CHNK` section: a count, then per chunk its coordinate, patch version, length and patch.
pub fn decode_chunks(data: &[u8]) -> Result<Vec<(ChunkCoord, ChunkPatch)>, FormatError> {
    let short = |what: &str| corrupt(format!("its chunk section ends inside {what}"));
    let count = data.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok_or_else(|| short("its chunk count"))? as usize;
    // Every record takes at least RECORD bytes: a count beyond that cannot be true.
    if count > (data.len() - 4) / RECORD {
        return Err(corrupt(format!("its chunk section claims {count} chunks in {} bytes", data.len())));
    }
    let mut at = 4;
    let mut chunks = Vec::with_capacity(count);
    let mut seen = HashSet::with_capacity(count);
    for i in 0..count {
        let record = data.get(at..at + RECORD).ok_or_else(|| short(&format!("chunk record {}", i + 1)))?;
        let i32_at = |k: usize| i32::from_le_bytes([record[k], record[k + 1], record[k + 2], record[k + 3]]);
        let coord = ChunkCoord(IVec3::new(i32_at(0), i32_at(4), i32_at(8)));
        let version = record[12];
        let length = u32::from_le_bytes([record[13], record[14], record[15], record[16]]) as usize;
        at += RECORD;
        // i32::MIN has no absolute value: tested first, so a hostile record cannot overflow.
        if coord.0.min_element() == i32::MIN || coord.0.abs().max_element() > CHUNK_LIMIT {
            return Err(invalid(format!("chunk {:?}, beyond the world limit of ±{WORLD_LIMIT} voxels", coord.0.to_array())));
        }
        if version != PATCH_VERSION && version != PATCH_BEFORE_MATERIALS {
            return Err(invalid(format!("chunk {:?} in an unknown encoding ({version})", coord.0.to_array())));
        }
        let end = at.checked_add(length).filter(|&end| end <= data.len());
        let bytes = end.map(|end| &data[at..end]).ok_or_else(|| short(&format!("the data of chunk {:?}", coord.0.to_array())))?;
        at += length;
        if !seen.insert(coord) {
            return Err(invalid(format!("chunk {:?} twice", coord.0.to_array())));
        }
        let patch = upgrade(ChunkPatch::from_bytes(bytes.to_vec()), version)
            .map_err(|e| invalid(format!("chunk {:?}, whose {e}", coord.0.to_array())))?;
        chunks.push((coord, patch));
    }
    if at != data.len() {
        return Err(corrupt(format!("{} stray bytes after its last chunk", data.len() - at)));
    }
    chunks.sort_by_key(|(c, _)| c.0.to_array());
    Ok(chunks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::brush::{BrushMode, BrushShape};
    use crate::world::chunk::SAMPLES_PER_CHUNK;

    fn header() -> WorldHeader {
        WorldHeader {
            params: DensityParams::terrain(7),
            camera: CameraPose { position: [12.5, 40.0, -3.0], yaw: 0.6, pitch: -0.2 },
            brush: Brush { mode: BrushMode::Dig, shape: BrushShape::Cube, radius: 7.0, strength: 1.5, falloff: 0.5 },
        }
    }

    /// Patches of real terrain chunks with a dab's worth of samples changed.
    fn patches(n: i32) -> Vec<(ChunkCoord, ChunkPatch)> {
        let params = DensityParams::terrain(7);
        (0..n)
            .map(|i| {
                let c = ChunkCoord::new(i - n / 2, 0, i % 3);
                let generated = params.chunk_field(c);
                let mut edited = generated.clone();
                for (k, s) in edited.iter_mut().enumerate().skip(200 * i as usize).take(900) {
                    *s = (*s - 3.0 - (k % 7) as f32 * 0.25).max(-64.0);
                }
                (c, ChunkPatch::diff(&edited, &generated))
            })
            .collect()
    }

    fn file(n: i32) -> Vec<u8> {
        let chunks = patches(n);
        encode(&header(), chunks.iter().map(|(c, p)| (*c, p))).expect("encodes")
    }

    #[test]
    fn a_world_round_trips_and_encodes_deterministically() {
        let chunks = patches(5);
        let bytes = encode(&header(), chunks.iter().map(|(c, p)| (*c, p))).expect("encodes");
        let back = decode(&bytes).expect("decodes");
        assert_eq!(back.header, header());
        let mut sorted = chunks.clone();
        sorted.sort_by_key(|(c, _)| c.0.to_array());
        assert_eq!(back.chunks, sorted);
        let reversed = encode(&header(), chunks.iter().rev().map(|(c, p)| (*c, p))).expect("encodes");
        assert_eq!(bytes, reversed, "the same world gives the same bytes");
        assert_eq!(&bytes[..8], &MAGIC);
        // An empty world is a valid world.
        let empty = decode(&encode(&header(), []).expect("encodes")).expect("decodes");
        assert!(empty.chunks.is_empty());
        assert_eq!(back.revision, None);
    }

    #[test]
    fn a_pulled_world_keeps_its_revision_and_a_damaged_one_is_refused() {
        let chunks = patches(2);
        let bytes = encode_shared(&header(), chunks.iter().map(|(c, p)| (*c, p)), 41).expect("encodes");
        let back = decode(&bytes).expect("decodes");
        assert_eq!((back.revision, back.chunks.len()), (Some(41), 2));
        let mut damaged = bytes.clone();
        let last = damaged.len() - 1;
        damaged[last] ^= 1;
        assert!(message(&damaged).contains("section shrd"));
    }

    /// Recomputes every checksum, so that a mutation reaches the parsers behind them.
    fn reseal(bytes: &mut [u8]) {
        let Some(count) = bytes.get(10..12).map(|b| usize::from(u16::from_le_bytes([b[0], b[1]]))) else { return };
        let table_end = PREAMBLE + count.min(MAX_SECTIONS) * ENTRY;
        if bytes.len() < table_end {
            return;
        }
        for e in 0..count.min(MAX_SECTIONS) {
            let at = PREAMBLE + e * ENTRY;
            let offset = u64::from_le_bytes(bytes[at + 4..at + 12].try_into().expect("8 bytes"));
            let length = u64::from_le_bytes(bytes[at + 12..at + 20].try_into().expect("8 bytes"));
            let Some(end) = offset.checked_add(length).filter(|&e| e <= bytes.len() as u64) else { continue };
            let crc = crc32fast::hash(&bytes[offset as usize..end as usize]);
            bytes[at + 20..at + 24].copy_from_slice(&crc.to_le_bytes());
        }
        let crc = table_crc(&bytes[..table_end]);
        bytes[12..16].copy_from_slice(&crc.to_le_bytes());
    }

    fn message(bytes: &[u8]) -> String {
        let e = decode(bytes).expect_err("refused").to_string();
        assert!(!e.contains('\n') && !e.is_empty(), "one sentence: {e}");
        e
    }

    #[test]
    fn every_kind_of_bad_file_gets_a_sentence_naming_its_problem() {
        let good = file(3);
        assert_eq!(message(&[]), "it is empty");
        assert!(message(b"hello, this is a text file\n").contains("not a Strata world"));
        assert!(message(&[0x89, b'S']).contains("not a Strata world"));
        let mut rng = crate::rng::Xorshift::new(0x2545_f491_4f6c_dd1d);
        let random: Vec<u8> = (0..4096).map(|_| rng.next_u64() as u8).collect();
        assert!(message(&random).contains("not a Strata world"));
        let mut wrong_magic = good.clone();
        wrong_magic[3] = b'X';
        assert!(message(&wrong_magic).contains("not a Strata world"));
        let mut future = good.clone();
        future[8] = 9;
        assert!(message(&future).contains("newer Strata (world format 9"));
        // Truncated at every byte.
        for n in 1..good.len() {
            let e = message(&good[..n]);
            assert!(e.contains("cut short") || e.contains("not a Strata world") || e.contains("damaged"), "{n}: {e}");
        }
        // A flipped byte anywhere is caught by a checksum.
        for at in (8..good.len()).step_by(7) {
            let mut flipped = good.clone();
            flipped[at] ^= 0x10;
            let e = message(&flipped);
            assert!(e.contains("damaged") || e.contains("newer") || e.contains("cut short"), "{at}: {e}");
        }
        // A section length past the end.
        let mut long = good.clone();
        long[PREAMBLE + ENTRY + 12..PREAMBLE + ENTRY + 20].copy_from_slice(&(1u64 << 40).to_le_bytes());
        reseal(&mut long);
        assert!(message(&long).contains("section CHNK ends"));
        let mut unknown = good.clone();
        unknown[PREAMBLE..PREAMBLE + 4].copy_from_slice(b"MATX");
        reseal(&mut unknown);
        assert!(message(&unknown).contains("section MATX that this build does not know"));
    }

    /// A file with `chunks` as its chunk section (checksums right).
    fn with_chunks(records: &[(IVec3, u8, Vec<u8>)]) -> Vec<u8> {
        let mut chnk = (records.len() as u32).to_le_bytes().to_vec();
        for (c, version, bytes) in records {
            c.to_array().iter().for_each(|v| chnk.extend(v.to_le_bytes()));
            chnk.push(*version);
            chnk.extend((bytes.len() as u32).to_le_bytes());
            chnk.extend(bytes);
        }
        let mut out = file(0);
        let head_len = u64::from_le_bytes(out[PREAMBLE + 12..PREAMBLE + 20].try_into().expect("8 bytes"));
        let chnk_offset = (PREAMBLE + 2 * ENTRY) as u64 + head_len;
        out.truncate(chnk_offset as usize);
        let at = PREAMBLE + ENTRY;
        out[at + 12..at + 20].copy_from_slice(&(chnk.len() as u64).to_le_bytes());
        out.extend(chnk);
        reseal(&mut out);
        out
    }

    #[test]
    fn a_format_1_world_opens_with_its_edits_and_no_stray_materials() {
        let old = patches(3);
        let records: Vec<(IVec3, u8, Vec<u8>)> = old.iter().map(|(c, p)| (c.0, PATCH_BEFORE_MATERIALS, p.as_bytes().to_vec())).collect();
        let mut bytes = with_chunks(&records);
        bytes[8..10].copy_from_slice(&1u16.to_le_bytes());
        // Format 1's header: the brush had no falloff.
        let head_len = u64::from_le_bytes(bytes[PREAMBLE + 12..PREAMBLE + 20].try_into().expect("8 bytes"));
        let head_at = PREAMBLE + 2 * ENTRY;
        bytes.drain(head_at + head_len as usize - 4..head_at + head_len as usize);
        bytes[PREAMBLE + 12..PREAMBLE + 20].copy_from_slice(&(head_len - 4).to_le_bytes());
        let chnk_offset = u64::from_le_bytes(bytes[PREAMBLE + ENTRY + 4..PREAMBLE + ENTRY + 12].try_into().expect("8 bytes"));
        bytes[PREAMBLE + ENTRY + 4..PREAMBLE + ENTRY + 12].copy_from_slice(&(chnk_offset - 4).to_le_bytes());
        reseal(&mut bytes);
        assert_eq!(patch_version(&bytes), PATCH_BEFORE_MATERIALS);
        let back = decode(&bytes).expect("a format 1 world still opens");
        assert_eq!(back.header, header(), "its header, with the falloff brushes had then");
        assert_eq!(back.chunks.len(), 3);
        for ((c, before), (d, after)) in old.iter().zip(&back.chunks) {
            assert_eq!(c, d);
            let (before, after) = (before.entries().expect("decodes"), after.entries().expect("decodes"));
            assert_eq!(before.len(), after.len(), "every edited sample is kept");
            for (&(i, x), &(j, y)) in before.iter().zip(&after) {
                assert_eq!((i, y), (j, crate::material::with_material(f32::from_bits(x), crate::material::Material::Auto).to_bits()));
            }
        }
        // This build's files keep their bits as they are.
        assert_eq!(patch_version(&file(0)), PATCH_VERSION);
        assert_eq!(decode(&file(3)).expect("decodes").chunks, {
            let mut p = patches(3);
            p.sort_by_key(|(c, _)| c.0.to_array());
            p
        });
    }

    #[test]
    fn hostile_chunk_records_are_refused() {
        let (_, good) = patches(1).remove(0);
        let ok = with_chunks(&[(IVec3::new(1, 2, 3), 1, good.as_bytes().to_vec())]);
        assert_eq!(decode(&ok).expect("decodes").chunks.len(), 1);
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (with_chunks(&[(IVec3::new(400_000, 0, 0), 1, good.as_bytes().to_vec())]), "beyond the world limit"),
            (with_chunks(&[(IVec3::new(i32::MIN, 0, 0), 1, good.as_bytes().to_vec())]), "beyond the world limit"),
            (with_chunks(&[(IVec3::ONE, 1, good.as_bytes().to_vec()), (IVec3::ONE, 1, good.as_bytes().to_vec())]), "twice"),
            (with_chunks(&[(IVec3::ONE, 7, good.as_bytes().to_vec())]), "unknown encoding"),
            // A decompressed size far beyond the data.
            (with_chunks(&[(IVec3::ONE, 1, [u32::MAX.to_le_bytes().as_slice(), &good.as_bytes()[4..]].concat())]), "size header"),
            // A mask claiming more samples than there are values.
            (with_chunks(&[(IVec3::ONE, 1, lz4_flex::compress_prepend_size(&[0xff; 6000]))]), "disagree"),
            // A value that is not a number.
            (
                with_chunks(&[(IVec3::ONE, 1, {
                    let mut edited = vec![0.0; SAMPLES_PER_CHUNK as usize];
                    edited[17] = f32::NAN;
                    ChunkPatch::diff(&edited, &vec![0.0; SAMPLES_PER_CHUNK as usize]).as_bytes().to_vec()
                })]),
                "not a finite",
            ),
        ];
        for (bytes, expected) in cases {
            let e = message(&bytes);
            assert!(e.contains(expected), "expected `{expected}`: {e}");
        }
        // A count far beyond the records there are.
        let mut many = with_chunks(&[]);
        let n = many.len();
        many[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
        reseal(&mut many);
        assert!(message(&many).contains("claims 4294967295 chunks"));
    }

    #[test]
    fn parameters_camera_and_brush_that_are_not_valid_are_refused() {
        let encode_header = |h: WorldHeader| encode(&h, []).expect("encodes");
        let cases = [
            (WorldHeader { params: DensityParams { frequency: f32::NAN, ..header().params }, ..header() }, "`frequency`"),
            (WorldHeader { params: DensityParams { octaves: 40, ..header().params }, ..header() }, "`octaves`"),
            (WorldHeader { params: DensityParams { kind: 17, ..header().params }, ..header() }, "`kind`"),
            (WorldHeader { params: DensityParams { gain: f32::INFINITY, ..header().params }, ..header() }, "`gain`"),
            (WorldHeader { camera: CameraPose { position: [f64::NAN, 0.0, 0.0], ..header().camera }, ..header() }, "camera position"),
            (WorldHeader { camera: CameraPose { position: [0.0, 1e9, 0.0], ..header().camera }, ..header() }, "camera position"),
            (WorldHeader { camera: CameraPose { yaw: f32::INFINITY, ..header().camera }, ..header() }, "camera direction"),
            (WorldHeader { brush: Brush { radius: 500.0, ..header().brush }, ..header() }, "brush settings"),
        ];
        for (h, expected) in cases {
            let e = message(&encode_header(h));
            assert!(e.contains(expected), "expected `{expected}`: {e}");
        }
        // The derived reach is recomputed, never taken from the file.
        let back = decode(&encode_header(header())).expect("decodes");
        assert_eq!(back.header.params.detail_reach, DensityParams::terrain(7).detail_reach);
    }

    /// Thousands of truncations, flips and splices of real files, with and without their
    /// checksums mended: decoding never panics, and whatever it accepts is a valid world.
    #[test]
    fn seeded_mutations_of_real_files_never_panic() {
        let files = [file(4), file(9), encode(&header(), []).expect("encodes")];
        let mut rng = crate::rng::Xorshift::new(0x9e37_79b9_7f4a_7c15);
        let mut next = move || rng.next_u64();
        let mut accepted = 0;
        for round in 0..6000 {
            let mut bytes = files[round % files.len()].clone();
            let n = bytes.len() as u64;
            match next() % 4 {
                0 => bytes.truncate((next() % n) as usize),
                1 => {
                    for _ in 0..1 + next() % 4 {
                        let at = (next() % n) as usize;
                        bytes[at] ^= 1 << (next() % 8);
                    }
                }
                2 => {
                    // Splice a run of another file (or this one) over a random place.
                    let other = &files[(next() % files.len() as u64) as usize];
                    let from = (next() % other.len() as u64) as usize;
                    let len = (next() % 64) as usize;
                    let to = (next() % n) as usize;
                    let run = &other[from..(from + len).min(other.len())];
                    bytes.splice(to..(to + run.len()).min(bytes.len()), run.iter().copied());
                }
                _ => {
                    let at = (next() % n) as usize;
                    let v = next().to_le_bytes();
                    bytes.splice(at..(at + 4).min(bytes.len()), v[..4].iter().copied());
                }
            }
            if round % 2 == 1 {
                reseal(&mut bytes);
            }
            if let Ok(world) = decode(&bytes) {
                accepted += 1;
                for (_, patch) in &world.chunks {
                    assert!(patch.check().is_ok());
                }
            }
        }
        // Mended checksums let some mutations through to valid worlds (a changed camera, say);
        // most are refused.
        assert!(accepted < 3000, "{accepted} of 6000 mutated files were accepted");
    }
}
