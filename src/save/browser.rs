//! Worlds in the browser: IndexedDB (through rexie) holds each world's header and its edited
//! chunks, one record per chunk, so an autosave writes only what changed. A chunk counts as
//! saved only once its transaction's `complete` event has fired; a failed or refused write (a
//! full quota) leaves it pending, keeps every edit in memory and says so in one sentence.
//! Worlds download as the same world files the native build writes, and open from them.
//!
//! The database itself is `idb.rs`.
//!
//! `localStorage["strata.world"]` names the world the page opens.
//!
//! One instance writes a world at a time (`lock.rs`): a second tab on it shows it read-only,
//! with one sentence and two ways on — Take over (the writer saves, hands the world over and
//! shows it read-only in turn; this one reads it again as the writer left it) or Open a copy
//! (the world as shown, under a new id). Whenever the lock is granted, the world is read again
//! first, so no write is ever made over a chunk another instance saved meanwhile.

use super::format::{self, WorldFile, WorldHeader};
pub use super::idb::ReadWorld;
pub use super::idb::open_database;
use super::idb::{delete_world, list_worlds, read_world, write_world};
use super::lock::{Holding, Lock, Waker, WorldLock};
use super::saver::{PendingWrite, Saver, StartWrite};
use super::{CameraPose, Offer, Opened, SaveContext, SavedMarks, Snapshot, StorageStatus, WorldRequest, WorldStorage};
use eframe::egui;
use js_sys::{Array, Uint8Array};
use rexie::Rexie;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use strata_core::edit::store::{ChunkPatch, EditStore};
use strata_core::world::chunk::ChunkCoord;
use wasm_bindgen::{JsCast, JsValue};

const CURRENT: &str = "strata.world";
/// An autosave starts this long after the last change (and after a stroke ends).
const AUTOSAVE_DELAY: f64 = 0.75;
/// After a failed write, the next try waits this long.
const RETRY_SECONDS: f64 = 10.0;
/// The camera alone is written at most this often.
const CAMERA_SECONDS: f64 = 5.0;

/// A world the list or a link names that is not stored here (any more).
pub const MISSING: &str = "that world is no longer in the browser's storage";
const NO_STORAGE: &str = "the browser's storage is not available; use Download world to keep your edits";
const ELSEWHERE: &str =
    "this world is open for editing in another tab or embed, so here it is only shown: Take over to edit it here, or Open a copy";
const ASKING: &str = "a moment: this page is checking whether another tab is editing this world";
const RELOADING: &str = "a moment: this page is reading the world as the other tab left it";
const HANDED_OVER: &str = "another tab took this world over; here it is only shown now";
const NO_LOCKS: &str = "this browser cannot tell whether another tab edits this world (it lacks Web Locks): keep it open in one tab only";
/// The channel on which an instance asks the writer of a world (named by its id) to hand it over.
const HAND_OVERS: &str = "strata.hand-over";

fn local_storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok().flatten()
}

/// The id of the world the page opens, if one was saved.
pub fn current_world() -> Option<String> {
    local_storage()?.get_item(CURRENT).ok().flatten()
}

fn set_current_world(id: &str) {
    if let Some(s) = local_storage() {
        let _ = s.set_item(CURRENT, id);
    }
}

/// A new world's id: 64 bits from the browser's random source, so that two tabs making a world
/// in the same millisecond never share one.
fn new_id() -> String {
    let mut bits = [0u8; 8];
    let drawn = web_sys::window().and_then(|w| w.crypto().ok()).is_some_and(|c| c.get_random_values_with_u8_array(&mut bits).is_ok());
    if !drawn {
        // No random source (it is in every browser with WebGPU): the time and Math.random.
        let mixed = (js_sys::Date::now() as u64) ^ ((js_sys::Math::random() * 2f64.powi(53)) as u64).rotate_left(11);
        bits = mixed.to_le_bytes();
    }
    format!("w{}", bits.iter().map(|b| format!("{b:02x}")).collect::<String>())
}

/// A name for a new world: its kind, seed and when it was made.
fn world_name(params: &strata_core::density::params::DensityParams) -> String {
    let date: String = js_sys::Date::new_0().to_iso_string().as_string().unwrap_or_default().chars().take(16).collect();
    format!("{} seed {} · {}", params.kind().name(), params.seed, date.replace('T', " "))
}

/// A value another task fills in.
type Slot<T> = Rc<RefCell<Option<T>>>;

/// An IndexedDB transaction on its way.
pub struct IdbWrite(Slot<Result<(), String>>);

impl PendingWrite for IdbWrite {
    fn poll(&mut self) -> Option<Result<(), String>> {
        self.0.borrow_mut().take()
    }
}

/// A download, answered as soon as it is started.
pub struct Downloaded(Option<Result<(), String>>);

impl PendingWrite for Downloaded {
    fn poll(&mut self) -> Option<Result<(), String>> {
        self.0.take()
    }
}

/// Offers `bytes` as a file download.
pub fn download(name: &str, bytes: &[u8]) -> Result<(), String> {
    let fail = |e: JsValue| format!("the download could not start ({e:?})");
    let document = web_sys::window().and_then(|w| w.document()).ok_or("the page has no document")?;
    let parts = Array::of1(&Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("application/octet-stream");
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(fail)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(fail)?;
    let a: web_sys::HtmlAnchorElement = document.create_element("a").map_err(fail)?.dyn_into().map_err(|_| "no anchor element")?;
    a.set_href(&url);
    a.set_download(name);
    document.body().ok_or("the page has no body")?.append_child(&a).map_err(fail)?;
    a.click();
    a.remove();
    // The browser reads the blob after the click returns (and may ask where to save it first):
    // the URL goes a minute later, not at once.
    let revoke = wasm_bindgen::closure::Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    let window = web_sys::window().ok_or("the page has no window")?;
    window.set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000).map_err(fail)?;
    Ok(())
}

/// Something finished elsewhere that the next frame acts on.
enum Arrival {
    /// A world file's bytes (picked or dropped).
    File {
        name: String,
        bytes: Vec<u8>,
    },
    /// A world read from storage.
    Stored {
        id: String,
        name: String,
        file: Box<WorldFile>,
    },
    Worlds(Vec<(String, String)>),
    Failed(String),
    /// Another instance asks for this world.
    HandOverAsked,
    /// It was handed over between frames.
    HandedOver,
    /// The world as storage holds it, read again once the lock was granted.
    Reread(ReadWorld),
}

/// What lands between frames (reads, lists, files, messages), for the next frame to take:
/// each one wakes the app.
struct Arrivals {
    list: RefCell<Vec<Arrival>>,
    waker: Waker,
}

impl Arrivals {
    fn push(&self, arrival: Arrival) {
        self.list.borrow_mut().push(arrival);
        self.waker.wake();
    }

    fn take(&self) -> Vec<Arrival> {
        std::mem::take(&mut *self.list.borrow_mut())
    }
}

/// Hears other instances of the origin ask for this one's world.
struct HandOvers {
    channel: web_sys::BroadcastChannel,
    _heard: wasm_bindgen::closure::Closure<dyn FnMut(web_sys::MessageEvent)>,
}

impl HandOvers {
    /// Hears asks for world `id`. One that comes while `idle` (every edit saved as the last frame
    /// ended, see `end_frame`) is answered at once, `lock` handed over: a tab in the background
    /// draws no frames, and must not keep the world from the tab a person is looking at.
    /// Otherwise it waits for the frames to save what is unsaved first.
    fn listen(id: &str, arrivals: &Rc<Arrivals>, idle: &Rc<Cell<bool>>, lock: Lock) -> Option<Self> {
        let channel = web_sys::BroadcastChannel::new(HAND_OVERS).ok()?;
        let (id, arrivals, idle) = (id.to_string(), arrivals.clone(), idle.clone());
        let heard = wasm_bindgen::closure::Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            if e.data().as_string().is_none_or(|asked| asked != id) || lock.holding() != Holding::Held {
                return;
            }
            if idle.replace(false) {
                lock.hand_over();
                arrivals.push(Arrival::HandedOver);
            } else {
                arrivals.push(Arrival::HandOverAsked);
            }
        });
        channel.set_onmessage(Some(heard.as_ref().unchecked_ref()));
        Some(Self { channel, _heard: heard })
    }
}

impl Drop for HandOvers {
    fn drop(&mut self) {
        self.channel.set_onmessage(None);
        self.channel.close();
    }
}

/// Whether `store` holds exactly `chunks`.
fn holds(store: &EditStore, chunks: &[(ChunkCoord, ChunkPatch)]) -> bool {
    store.len() == chunks.len() && chunks.iter().all(|(c, p)| store.get(*c) == Some(p))
}

/// The page's storage.
pub struct BrowserStorage {
    db: Option<Rc<Rexie>>,
    id: String,
    name: String,
    saver: Saver<IdbWrite>,
    downloads: Saver<Downloaded>,
    error: Option<String>,
    /// When the brush was last seen drawing, seconds.
    last_stroke: f64,
    /// When a write last failed, to wait before trying again.
    failed_at: f64,
    /// The camera last written, and when.
    camera_saved: (CameraPose, f64),
    persisted: bool,
    worlds: Vec<(String, String)>,
    arrivals: Rc<Arrivals>,
    waker: Waker,
    /// Whether this instance writes the world (see `lock.rs`).
    lock: WorldLock,
    hand_overs: Option<HandOvers>,
    /// Asked to hand the world over: it goes once every edit is saved.
    handing_over: bool,
    /// This instance asked for the world and waits for the writer to hand it over.
    taking_over: bool,
    /// The world is being read again, the lock just granted: nothing is written until it is in.
    rereading: bool,
    /// Every edit was saved as the last frame ended (see `HandOvers::listen`).
    idle: Rc<Cell<bool>>,
    notice: Option<String>,
}

impl BrowserStorage {
    /// Storage for the world `id` (read from the database, or new), which holds `saved`.
    pub fn new(db: Option<Rc<Rexie>>, id: Option<String>, name: Option<String>, saved: SavedMarks, error: Option<String>) -> Self {
        let id = id.unwrap_or_else(new_id);
        let waker = Waker::default();
        let (arrivals, idle) = (Rc::new(Arrivals { list: RefCell::default(), waker: waker.clone() }), Rc::default());
        let lock = WorldLock::ask(&id, true, waker.clone());
        let storage = Self {
            db,
            hand_overs: HandOvers::listen(&id, &arrivals, &idle, lock.lock()),
            lock,
            idle,
            handing_over: false,
            taking_over: false,
            rereading: false,
            // Without Web Locks nothing keeps two tabs from writing one world: the person is told.
            notice: (!WorldLock::is_supported()).then(|| NO_LOCKS.to_string()),
            id,
            name: name.unwrap_or_default(),
            saver: Saver::new(saved),
            downloads: Saver::new(SavedMarks::default()),
            error,
            last_stroke: f64::NEG_INFINITY,
            failed_at: f64::NEG_INFINITY,
            camera_saved: (CameraPose { position: [f64::NAN; 3], yaw: 0.0, pitch: 0.0 }, f64::NEG_INFINITY),
            persisted: false,
            worlds: Vec::new(),
            arrivals,
            waker,
        };
        storage.refresh_list();
        storage
    }

    fn refresh_list(&self) {
        let Some(db) = self.db.clone() else { return };
        let arrivals = self.arrivals.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let listed = listed(&db).await;
            arrivals.push(listed);
        });
    }

    /// Starts writing the world's header and changed chunks (naming a new world first).
    fn start_write(
        &mut self,
        world: &crate::world::World,
        camera: CameraPose,
        brush: strata_core::edit::brush::Brush,
    ) -> StartWrite<IdbWrite> {
        if self.name.is_empty() {
            self.name = world_name(world.params());
        }
        let (db, id, name) = (self.db.clone(), self.id.clone(), self.name.clone());
        Box::new(move |world, marks| {
            let db = db.ok_or(NO_STORAGE)?;
            let header = format::encode(&WorldHeader { params: *world.params(), camera, brush }, []).map_err(|e| e.to_string())?;
            let store = world.edits.store();
            let pending = marks.pending(store);
            let chunks = pending.iter().map(|&(c, _, p)| (c, p.map(|p| p.as_bytes().to_vec()))).collect();
            let revisions = store.revisions().collect();
            let slot: Slot<Result<(), String>> = Rc::default();
            let done = slot.clone();
            wasm_bindgen_futures::spawn_local(async move {
                let result = write_world(db, id, name, header, chunks).await;
                *done.borrow_mut() = Some(result);
            });
            Ok((IdbWrite(slot), revisions))
        })
    }

    /// Becomes a world opened from a file: a new id, its every chunk to be written.
    fn adopt(&mut self, file: WorldFile, id: Option<String>, name: String, saved: bool, cx: &mut SaveContext) -> Opened {
        let opened = super::open(cx.world, cx.gpu, file);
        let marks = if saved { SavedMarks::all_saved(cx.world.edits.store()) } else { SavedMarks::default() };
        let db = self.db.take();
        *self = Self::new(db, id, Some(name), marks, None);
        set_current_world(&self.id);
        opened
    }

    fn arrive(&mut self, arrival: Arrival, cx: &mut SaveContext) -> Option<Opened> {
        match arrival {
            Arrival::Worlds(w) => self.worlds = w,
            Arrival::Failed(e) => self.error = Some(e),
            Arrival::File { name, bytes } => match format::decode(&bytes) {
                Ok(file) => return Some(self.adopt(file, None, name.trim_end_matches(".strata").to_string(), false, cx)),
                Err(e) => self.error = Some(format!("`{name}` cannot be opened: {e}")),
            },
            Arrival::Stored { id, name, file } => return Some(self.adopt(*file, Some(id), name, true, cx)),
            Arrival::HandOverAsked => self.handing_over |= self.lock.holding() == Holding::Held,
            Arrival::HandedOver => self.notice = Some(HANDED_OVER.into()),
            Arrival::Reread(read) => self.reread(read, cx),
        }
        None
    }

    /// The lock was just granted: the world as storage holds it now replaces the one in memory
    /// (which has no edits of its own: an instance that does not write refuses them), unless
    /// they are the same. The camera stays where the person has it.
    fn reread(&mut self, read: ReadWorld, cx: &mut SaveContext) {
        self.rereading = false;
        match read {
            ReadWorld::World { file, .. } => {
                if file.header.params != *cx.world.params() || !holds(cx.world.edits.store(), &file.chunks) {
                    cx.world.replace(cx.gpu, file.header.params, EditStore::from_chunks(file.chunks));
                }
                self.saver = Saver::new(SavedMarks::all_saved(cx.world.edits.store()));
            }
            // Never stored (a new world), or deleted meanwhile: what is here is all of it, and
            // all of it is written.
            ReadWorld::Missing => self.saver = Saver::new(SavedMarks::default()),
            ReadWorld::Unreadable(e) => self.error = Some(e),
        }
    }

    /// Whether this instance may write the world now: it holds the lock, and has read the world
    /// again since it was granted (see `read_only`).
    fn writes(&self) -> bool {
        self.read_only().is_none()
    }

    /// The lock's changes: granted (read the world again), or asked for by another instance
    /// (hand it over once every edit is saved).
    fn follow_lock(&mut self, cx: &mut SaveContext) {
        if self.lock.take_granted()
            && let Some(db) = self.db.clone()
        {
            self.rereading = true;
            self.taking_over = false;
            let (id, arrivals) = (self.id.clone(), self.arrivals.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let read = read_world(&db, &id).await;
                arrivals.push(Arrival::Reread(read));
            });
        }
        if self.handing_over && !self.saver.is_busy() && !cx.stroking {
            if self.saver.is_saved(cx.world) {
                self.handing_over = false;
                self.lock.hand_over();
                self.notice = Some(HANDED_OVER.into());
            } else if self.writes() && cx.now - self.failed_at >= RETRY_SECONDS {
                let start = self.start_write(cx.world, CameraPose::of(cx.camera), *cx.brush);
                self.saver.request(cx.world, cx.gpu, start);
            }
        }
    }

    /// Asks the browser to keep this page's storage (best effort until granted).
    fn persist(&mut self) {
        if std::mem::replace(&mut self.persisted, true) {
            return;
        }
        let Some(promise) = web_sys::window().and_then(|w| w.navigator().storage().persist().ok()) else { return };
        wasm_bindgen_futures::spawn_local(async move {
            let granted = wasm_bindgen_futures::JsFuture::from(promise).await.ok().and_then(|v| v.as_bool());
            log::info!("persistent storage granted: {granted:?}");
        });
    }

    fn pick(&self) {
        let arrivals = self.arrivals.clone();
        let picked = (|| {
            let document = web_sys::window()?.document()?;
            let input: web_sys::HtmlInputElement = document.create_element("input").ok()?.dyn_into().ok()?;
            input.set_type("file");
            input.set_accept(".strata");
            let chosen = input.clone();
            let on_change = wasm_bindgen::closure::Closure::once(move || {
                let Some(file) = chosen.files().and_then(|l| l.get(0)) else { return };
                let name = file.name();
                let promise = file.array_buffer();
                wasm_bindgen_futures::spawn_local(async move {
                    let arrival = match wasm_bindgen_futures::JsFuture::from(promise).await {
                        Ok(buffer) => Arrival::File { name, bytes: Uint8Array::new(&buffer).to_vec() },
                        Err(_) => Arrival::Failed(format!("`{name}` could not be read")),
                    };
                    arrivals.push(arrival);
                });
            });
            input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
            on_change.forget();
            input.click();
            Some(())
        })();
        if picked.is_none() {
            self.arrivals.push(Arrival::Failed("the file chooser could not be opened".into()));
        }
    }
}

impl WorldStorage for BrowserStorage {
    fn dropped(&mut self, file: egui::DroppedFileHandle) -> Option<WorldRequest> {
        let arrivals = self.arrivals.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.path().display().to_string();
            let arrival = match file.bytes_async().await {
                Ok(bytes) => Arrival::File { name, bytes },
                Err(e) => Arrival::Failed(format!("`{name}` could not be read: {e}")),
            };
            arrivals.push(arrival);
        });
        None
    }

    fn update(&mut self, cx: &mut SaveContext) -> Option<Opened> {
        let arrivals = self.arrivals.take();
        let mut opened = None;
        for a in arrivals {
            opened = self.arrive(a, cx).or(opened);
        }
        self.follow_lock(cx);
        match self.downloads.update(cx.world) {
            // Started: where it ends up is the browser's to say (its downloads list).
            Some(Ok(())) => self.notice = Some("the world's download has started: your browser keeps it with its downloads".into()),
            Some(Err(e)) => self.error = Some(e),
            None => {}
        }
        match self.saver.update(cx.world) {
            Some(Ok(())) => {
                self.error = None;
                if self.worlds.iter().all(|(id, _)| *id != self.id) {
                    set_current_world(&self.id);
                    self.refresh_list();
                }
            }
            Some(Err(e)) => {
                self.error = Some(e);
                self.failed_at = cx.now;
            }
            None => {}
        }
        if cx.stroking {
            self.last_stroke = cx.now;
        }
        let unsaved = !self.saver.is_saved(cx.world);
        if unsaved {
            self.persist();
        }
        // The camera alone is worth writing for a world that is stored.
        let pose = CameraPose::of(cx.camera);
        let stored = cx.world.edits.is_edited() || self.worlds.iter().any(|(id, _)| *id == self.id);
        let camera_due = stored && pose != self.camera_saved.0 && cx.now - self.camera_saved.1 >= CAMERA_SECONDS;
        let quiet = !cx.stroking && cx.now - self.last_stroke >= AUTOSAVE_DELAY && cx.now - self.failed_at >= RETRY_SECONDS;
        if quiet && (unsaved || camera_due) && !self.saver.is_busy() && self.writes() {
            let start = self.start_write(cx.world, pose, *cx.brush);
            if self.saver.request(cx.world, cx.gpu, start) {
                self.camera_saved = (pose, cx.now);
            }
        }
        opened
    }

    fn request(&mut self, request: WorldRequest, cx: &mut SaveContext) -> Option<Opened> {
        match request {
            WorldRequest::Save if !self.writes() => self.error = self.read_only().map(str::to_string),
            WorldRequest::Save => {
                let start = self.start_write(cx.world, CameraPose::of(cx.camera), *cx.brush);
                if !self.saver.request(cx.world, cx.gpu, start) {
                    self.error = Some("a save is already on its way; try again in a moment".into());
                }
            }
            WorldRequest::Download => {
                let (camera, brush) = (*cx.camera, *cx.brush);
                let name = if self.name.is_empty() { "world".to_string() } else { self.name.replace([' ', '·', ':'], "-") };
                let start: StartWrite<Downloaded> = Box::new(move |world, _| {
                    let snapshot = Snapshot::of(world, &camera, &brush);
                    let done = snapshot.encode().map_err(|e| e.to_string()).and_then(|bytes| download(&format!("{name}.strata"), &bytes));
                    Ok((Downloaded(Some(done)), Vec::new()))
                });
                self.downloads.request(cx.world, cx.gpu, start);
            }
            WorldRequest::Pick => self.pick(),
            WorldRequest::OpenFile { name, file } => return Some(self.adopt(file, None, name, false, cx)),
            WorldRequest::Open(id) => {
                let Some(db) = self.db.clone() else {
                    self.error = Some(NO_STORAGE.into());
                    return None;
                };
                let arrivals = self.arrivals.clone();
                wasm_bindgen_futures::spawn_local(async move {
                    let arrival = match read_world(&db, &id).await {
                        ReadWorld::World { name, file } => Arrival::Stored { id, name, file },
                        ReadWorld::Missing => Arrival::Failed(MISSING.into()),
                        ReadWorld::Unreadable(e) => Arrival::Failed(e),
                    };
                    arrivals.push(arrival);
                });
            }
            WorldRequest::New(params) => {
                return Some(self.adopt(super::new_world(params, *cx.brush), None, String::new(), false, cx));
            }
            WorldRequest::Delete(id) => {
                if id == self.id {
                    self.error = Some("this is the world you are in: open another one before deleting it".into());
                    return None;
                }
                let Some(db) = self.db.clone() else {
                    self.error = Some(NO_STORAGE.into());
                    return None;
                };
                let (arrivals, waker) = (self.arrivals.clone(), self.waker.clone());
                wasm_bindgen_futures::spawn_local(async move {
                    // Held while it is deleted, so no tab writes it meanwhile.
                    let lock = WorldLock::ask(&id, false, waker);
                    lock.answered().await;
                    let deleted = match lock.holding() {
                        Holding::Held => delete_world(&db, &id).await,
                        _ => Err("that world is open in another tab: close it there before deleting it".into()),
                    };
                    drop(lock);
                    if let Err(e) = deleted {
                        arrivals.push(Arrival::Failed(e));
                    }
                    let listed = listed(&db).await;
                    arrivals.push(listed);
                });
            }
            WorldRequest::SaveAs(_) => self.error = Some("in the browser, use Download world to keep a copy as a file".into()),
            WorldRequest::TakeOver => match (&self.hand_overs, self.lock.holding()) {
                (Some(h), Holding::Elsewhere) if h.channel.post_message(&self.id.as_str().into()).is_ok() => {
                    self.taking_over = true;
                    self.notice = None;
                }
                _ => {
                    self.error = Some("the other tab could not be asked for this world; close it there, and this tab takes it over".into())
                }
            },
            WorldRequest::OpenCopy => {
                // The world as shown, under a new id: this instance writes the copy.
                let name = if self.name.is_empty() { world_name(cx.world.params()) } else { self.name.clone() };
                let db = self.db.take();
                *self = Self::new(db, None, Some(format!("{name} (copy)")), SavedMarks::default(), None);
            }
            WorldRequest::Recover(_) | WorldRequest::SetAside(_) => {
                self.error = Some("that is for the window's autosaves; the browser saves every edit as it goes".into());
            }
        }
        None
    }

    fn end_frame(&mut self, world: &crate::world::World) {
        let edits = &world.edits;
        let idle = self.writes() && !self.saver.is_busy() && !edits.is_stroking() && !edits.is_busy() && self.saver.is_saved(world);
        self.idle.set(idle);
    }

    fn wake_with(&mut self, ctx: egui::Context) {
        self.waker.set(ctx);
    }

    fn read_only(&self) -> Option<&str> {
        match self.lock.holding() {
            Holding::Asking => Some(ASKING),
            Holding::Elsewhere => Some(ELSEWHERE),
            Holding::Held if self.rereading || self.lock.is_granted_unseen() => Some(RELOADING),
            Holding::Held => None,
        }
    }

    fn status(&self, world: &crate::world::World) -> StorageStatus {
        let others = self.worlds.iter().filter(|(id, _)| *id != self.id).cloned().collect();
        let stored = self.worlds.iter().any(|(id, _)| *id == self.id);
        let offers = match self.lock.holding() {
            Holding::Elsewhere if self.taking_over => vec![Offer {
                sentence: "waiting for the other tab to save this world and hand it over…".into(),
                choices: vec![("Open a copy".into(), WorldRequest::OpenCopy)],
            }],
            Holding::Elsewhere => vec![Offer {
                sentence: ELSEWHERE.into(),
                choices: vec![("Take over".into(), WorldRequest::TakeOver), ("Open a copy".into(), WorldRequest::OpenCopy)],
            }],
            _ => Vec::new(),
        };
        StorageStatus {
            name: if self.name.is_empty() { "this world".into() } else { self.name.clone() },
            id: stored.then(|| self.id.clone()),
            saved: self.saver.is_saved(world),
            saving: self.saver.is_busy(),
            error: self.error.clone(),
            autosave: Some("in this browser, within a second or two of each edit".into()),
            worlds: others,
            offers,
            notice: self.notice.clone(),
        }
    }
}

/// The saved worlds, newest first, or why they cannot be listed.
async fn listed(db: &Rexie) -> Arrival {
    list_worlds(db).await.map_or_else(Arrival::Failed, Arrival::Worlds)
}

/// The world the page opens, with its id: the one `asked` for (a link's), or the one this
/// browser noted last, or (when it could not note one: `localStorage` refused) the one saved
/// last.
pub async fn restore(db: &Rexie, asked: Option<&str>) -> Option<(String, ReadWorld)> {
    let id = match asked.map(str::to_string).or_else(current_world) {
        Some(id) => id,
        None => list_worlds(db).await.ok()?.into_iter().next()?.0,
    };
    let read = read_world(db, &id).await;
    Some((id, read))
}
