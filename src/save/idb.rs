//! The browser's database (IndexedDB, through rexie): each world's header and its edited
//! chunks, one record per chunk, written in one transaction that counts only once `complete`
//! has fired.
//!
//! Database `strata`, version 1:
//! - `worlds`: key = world id → `[name, header, saved at (ms)]`, the header a world file with
//!   no chunks (`format::encode`), so it is checked like any file when read;
//! - `chunks`: key = `[world id, x, y, z]` → the chunk's `ChunkPatch` bytes.
//!

use super::format::{self, WorldFile};
use glam::IVec3;
use js_sys::{Array, Uint8Array};
use rexie::{ObjectStore, Rexie, TransactionMode, TransactionResult};
use std::rc::Rc;
use strata_core::edit::store::ChunkPatch;
use strata_core::world::chunk::ChunkCoord;
use wasm_bindgen::{JsCast, JsValue};

const DATABASE: &str = "strata";
const WORLDS: &str = "worlds";
const CHUNKS: &str = "chunks";

const QUOTA: &str = "The browser's storage for this page is full, so your latest edits are kept in memory only and \
    closing or reloading the page would lose them: use Download world to keep them.";

/// Opens the database (made on first use).
pub async fn open_database() -> Result<Rc<Rexie>, String> {
    Rexie::builder(DATABASE)
        .version(1)
        .add_object_store(ObjectStore::new(WORLDS))
        .add_object_store(ObjectStore::new(CHUNKS))
        .build()
        .await
        .map(Rc::new)
        .map_err(|e| format!("the browser's storage could not be opened ({e}), so edits last only until the page closes"))
}

fn chunk_key(world: &str, c: ChunkCoord) -> JsValue {
    let key = Array::of4(&world.into(), &c.0.x.into(), &c.0.y.into(), &c.0.z.into());
    key.into()
}

/// Every chunk key of a world: `[id] <= key < [id, []]` (numbers sort before arrays).
fn world_range(world: &str) -> Result<rexie::KeyRange, String> {
    let lo: JsValue = Array::of1(&world.into()).into();
    let hi: JsValue = Array::of2(&world.into(), &Array::new()).into();
    rexie::KeyRange::bound(&lo, &hi, None, None).map_err(|e| e.to_string())
}

/// Whether a failed write was the quota.
fn is_quota(e: &rexie::Error) -> bool {
    let named = |d: &web_sys::DomException| d.name() == "QuotaExceededError";
    match e {
        rexie::Error::IdbError(idb::Error::DomException(d)) => named(d),
        rexie::Error::IdbError(idb::Error::UpdateFailed(v)) => v.dyn_ref::<web_sys::DomException>().is_some_and(named),
        rexie::Error::IdbError(idb::Error::UnexpectedJsType(_, v)) => {
            v.dyn_ref::<web_sys::IdbRequest>().and_then(|r| r.error().ok().flatten()).is_some_and(|d| named(&d))
        }
        _ => false,
    }
}

pub(super) fn write_error(e: &rexie::Error) -> String {
    if is_quota(e) { QUOTA.to_string() } else { format!("Saving to the browser's storage failed ({e}); your edits are kept in memory.") }
}

/// One transaction: the world's header, then its changed chunks (puts and deletes). Resolves
/// once `complete` has fired; an aborted transaction (Chromium's answer to a full quota) fails.
pub(super) async fn write_world(
    db: Rc<Rexie>,
    id: String,
    name: String,
    header: Vec<u8>,
    chunks: Vec<(ChunkCoord, Option<Vec<u8>>)>,
) -> Result<(), String> {
    let run = async {
        let tx = db.transaction(&[WORLDS, CHUNKS], TransactionMode::ReadWrite)?;
        let worlds = tx.store(WORLDS)?;
        let store = tx.store(CHUNKS)?;
        let meta = Array::of3(&name.into(), &Uint8Array::from(&header[..]), &js_sys::Date::now().into());
        worlds.put(&meta, Some(&id.as_str().into())).await?;
        for (c, bytes) in chunks {
            match bytes {
                Some(b) => store.put(&Uint8Array::from(&b[..]), Some(&chunk_key(&id, c))).await.map(|_| ())?,
                None => store.delete(chunk_key(&id, c)).await?,
            }
        }
        // Straight after the last request: `done` listens from now on.
        tx.done().await
    };
    match run.await {
        Ok(TransactionResult::Committed) => Ok(()),
        Ok(TransactionResult::Aborted) => Err(QUOTA.to_string()),
        Err(e) => Err(write_error(&e)),
    }
}

/// A world read from the browser's storage, or why not.
pub enum ReadWorld {
    World {
        name: String,
        file: Box<WorldFile>,
    },
    /// No world with that id is stored here.
    Missing,
    /// It is there but cannot be read or is damaged (one sentence).
    Unreadable(String),
}

/// Reads a world: its header and every chunk, checked like a file's.
pub async fn read_world(db: &Rexie, id: &str) -> ReadWorld {
    match read(db, id).await {
        Ok(Some((name, file))) => ReadWorld::World { name, file: Box::new(file) },
        Ok(None) => ReadWorld::Missing,
        Err(e) => ReadWorld::Unreadable(e),
    }
}

async fn read(db: &Rexie, id: &str) -> Result<Option<(String, WorldFile)>, String> {
    let unreadable = |e: &dyn std::fmt::Display| format!("the saved world could not be read from the browser's storage ({e})");
    let tx = db.transaction(&[WORLDS, CHUNKS], TransactionMode::ReadOnly).map_err(|e| unreadable(&e))?;
    let meta = tx.store(WORLDS).map_err(|e| unreadable(&e))?.get(id.into()).await.map_err(|e| unreadable(&e))?;
    let Some(meta) = meta else { return Ok(None) };
    let store = tx.store(CHUNKS).map_err(|e| unreadable(&e))?;
    let range = world_range(id)?;
    let keys = store.get_all_keys(Some(range.clone()), None).await.map_err(|e| unreadable(&e))?;
    let values = store.get_all(Some(range), None).await.map_err(|e| unreadable(&e))?;
    let meta = Array::from(&meta);
    let name = meta.get(0).as_string().unwrap_or_default();
    let header_file = Uint8Array::new(&meta.get(1)).to_vec();
    let header = format::decode(&header_file).map_err(|e| format!("the saved world is damaged: {e}"))?.header;
    let encoding = format::patch_version(&header_file);
    let mut chunks = Vec::with_capacity(keys.len());
    for (key, value) in keys.iter().zip(values) {
        let key = Array::from(key);
        let n = |i: u32| key.get(i).as_f64().filter(|v| v.fract() == 0.0 && v.abs() < 1e9).map(|v| v as i32);
        let (Some(x), Some(y), Some(z)) = (n(1), n(2), n(3)) else { return Err("the saved world has a damaged chunk key".into()) };
        let patch = format::upgrade(ChunkPatch::from_bytes(Uint8Array::new(&value).to_vec()), encoding)
            .map_err(|e| format!("the saved world's chunk {x},{y},{z} is damaged: {e}"))?;
        chunks.push((ChunkCoord(IVec3::new(x, y, z)), patch));
    }
    Ok(Some((name, WorldFile { header, chunks, revision: None })))
}

/// The saved worlds, `(id, name)`, newest first.
pub(super) async fn list_worlds(db: &Rexie) -> Result<Vec<(String, String)>, String> {
    let unreadable = |e: rexie::Error| format!("the list of saved worlds could not be read from the browser's storage ({e})");
    let tx = db.transaction(&[WORLDS], TransactionMode::ReadOnly).map_err(unreadable)?;
    let store = tx.store(WORLDS).map_err(unreadable)?;
    let keys = store.get_all_keys(None, None).await.map_err(unreadable)?;
    let values = store.get_all(None, None).await.map_err(unreadable)?;
    let mut worlds: Vec<(f64, String, String)> = keys
        .into_iter()
        .zip(values)
        .filter_map(|(k, v)| {
            let meta = Array::from(&v);
            Some((meta.get(2).as_f64().unwrap_or(0.0), k.as_string()?, meta.get(0).as_string().unwrap_or_default()))
        })
        .collect();
    worlds.sort_by(|a, b| b.0.total_cmp(&a.0));
    Ok(worlds.into_iter().map(|(_, id, name)| (id, name)).collect())
}

pub(super) async fn delete_world(db: &Rexie, id: &str) -> Result<(), String> {
    let run = async {
        let tx = db.transaction(&[WORLDS, CHUNKS], TransactionMode::ReadWrite)?;
        tx.store(WORLDS)?.delete(id.into()).await?;
        let chunks = tx.store(CHUNKS)?;
        let keys = chunks.get_all_keys(Some(world_range(id).map_err(|_| rexie::Error::TransactionAbortFailed)?), None).await?;
        for k in keys {
            chunks.delete(k).await?;
        }
        tx.done().await
    };
    match run.await {
        Ok(TransactionResult::Committed) => Ok(()),
        Ok(TransactionResult::Aborted) => Err("the world could not be deleted".into()),
        Err(e) => Err(format!("the world could not be deleted ({e})")),
    }
}
