//! A shared world, live: the WebSocket to `strata serve` and what travels on it. The person's
//! dabs go to the server as drags (a stroke in pieces of at most a tenth of a second), their
//! undo and redo as the server's undo of their own strokes, their camera a few times a second;
//! what comes back is the world's exact patches, adopted over what was drawn, and who is here.
//! Edits not yet acknowledged stay queued, in order, through a lost connection: each reconnect
//! (with backoff) sends them again, and the server applies each id once. A drawn edit the server
//! refuses is taken back by loading the world from the server again.
//!
//! The session lives in the frame sink (`frame`, called inside the app's frame, only queues and
//! sends) and in the socket's callbacks (outside any frame, they may command the app).

use crate::promise::Settle;
use crate::report::Reporter;
use glam::DVec3;
use serde::Serialize;
use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::rc::Rc;
use strata::app::{Command, FrameReport, PeerMarker, Sharing, StrataApp};
use strata::edit::brush::Dab;
use strata::edit::store::ChunkPatch;
use strata::world::chunk::ChunkCoord;
use strata_core::share::authority::{Drag, Edit, MAX_DRAG_DABS};
use strata_core::share::link::ShareLink;
use strata_core::share::protocol::{
    self, Access, ClientMessage, ELSEWHERE, EditId, PROTOCOL_VERSION, Peer, PeerId, Presence, ServerMessage, WireChunk,
};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// The longest stretch of a drag sent as one edit (ms).
const DRAG_EVERY_MS: f64 = 100.0;
/// How often the person's camera and cursor are sent (ms).
const PRESENCE_EVERY_MS: f64 = 250.0;
/// The longest wait between reconnection attempts (ms).
const MAX_BACKOFF_MS: f64 = 5000.0;

/// Where a session is, in the words the page shows.
#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    Connecting,
    Live,
    Reconnecting {
        attempt: u32,
    },
    /// It will not try again (a wrong link, a server of another version).
    Closed,
}

/// An edit waiting for its acknowledgement, and the promise waiting with it (scripted strokes;
/// it rejects if the session closes first).
struct Waiting {
    id: EditId,
    edit: Edit,
    reply: Option<Settle>,
}

pub struct Session {
    link: ShareLink,
    name: String,
    runner: eframe::WebRunner,
    report: Reporter,
    socket: Option<web_sys::WebSocket>,
    state: State,
    why: Option<String>,
    /// The revision the adopted world is at (`None` before the first welcome).
    revision: Option<u64>,
    you: PeerId,
    access: Access,
    peers: BTreeMap<PeerId, (Peer, Option<Presence>)>,
    outbox: VecDeque<Waiting>,
    drag: Vec<Dab>,
    drag_started: f64,
    /// The stroke being drawn (the id of its first drag), then each finished one (undo takes
    /// them back).
    stroke: Option<EditId>,
    undo: Vec<EditId>,
    redo: Vec<EditId>,
    /// The server refused something this page drew: the world is loaded from it again.
    reload: bool,
    presence_at: f64,
    /// The socket's callbacks, kept alive with it.
    callbacks: Vec<Closure<dyn FnMut(JsValue)>>,
}

/// The page's slot for its session: empty until a link is opened or the world is shared.
pub type Slot = Rc<RefCell<Option<Session>>>;

fn now() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

/// 128 bits from the browser's random source.
pub fn edit_id() -> Result<EditId, String> {
    let mut id = [0u8; 16];
    let crypto = web_sys::window().and_then(|w| w.crypto().ok()).ok_or("this browser has no random source (crypto)")?;
    crypto.get_random_values_with_u8_array(&mut id).map_err(|_| "the browser's random source failed")?;
    Ok(EditId(id))
}

#[derive(Serialize)]
struct ShareDetail<'a> {
    state: &'a str,
    live: bool,
    waiting: usize,
    access: &'a str,
    revision: Option<u64>,
    peers: Vec<PeerDetail<'a>>,
    message: Option<&'a str>,
}

#[derive(Serialize)]
struct PeerDetail<'a> {
    id: PeerId,
    name: &'a str,
    position: Option<[f64; 3]>,
}

#[derive(Serialize)]
struct PeerEvent<'a> {
    kind: &'a str,
    id: PeerId,
    name: &'a str,
}

#[derive(Serialize)]
struct RemoteEdit<'a> {
    revision: u64,
    by: Vec<&'a str>,
    chunks: usize,
}

/// Where the browser keeps a world's unacknowledged edits, so a page reloaded (or navigated away
/// from and back to) while the server was away sends them when it is back (the server applies
/// each id once). Session storage: each tab keeps its own, so two tabs never overwrite each
/// other's.
fn outbox_key(world: &str) -> String {
    format!("strata.outbox.{world}")
}

fn tab_storage() -> Option<web_sys::Storage> {
    web_sys::window().and_then(|w| w.session_storage().ok().flatten())
}

/// The edits a page of this tab left waiting for this world, each checked as the server
/// would check it (a damaged entry is dropped).
fn kept(world: &str) -> VecDeque<Waiting> {
    let text = tab_storage().and_then(|s| s.get_item(&outbox_key(world)).ok().flatten()).unwrap_or_default();
    text.split(',')
        .filter_map(|hex| {
            (0..hex.len()).step_by(2).map(|i| hex.get(i..i + 2).and_then(|b| u8::from_str_radix(b, 16).ok())).collect::<Option<Vec<u8>>>()
        })
        .filter_map(|bytes| match protocol::decode(&bytes) {
            Ok(ClientMessage::Edit { id, edit }) => Some(Waiting { id, edit, reply: None }),
            _ => None,
        })
        .collect()
}

/// Starts a session on `link` in `slot` (replacing one there).
pub fn start(slot: &Slot, link: ShareLink, runner: eframe::WebRunner, report: Reporter) {
    let outbox = kept(&link.world);
    let session = Session {
        link,
        name: guest_name(),
        runner,
        report,
        socket: None,
        state: State::Connecting,
        why: None,
        revision: None,
        you: 0,
        access: Access::View,
        peers: BTreeMap::new(),
        outbox,
        drag: Vec::new(),
        drag_started: 0.0,
        stroke: None,
        undo: Vec::new(),
        redo: Vec::new(),
        reload: false,
        presence_at: 0.0,
        callbacks: Vec::new(),
    };
    if let Some(old) = slot.borrow_mut().replace(session) {
        old.close();
    }
    connect(slot);
}

/// Opens the socket; its callbacks drive the session.
fn connect(slot: &Slot) {
    let mut guard = slot.borrow_mut();
    let Some(session) = guard.as_mut() else { return };
    let socket = match web_sys::WebSocket::new(&session.link.live_url()) {
        Ok(s) => s,
        Err(_) => {
            drop(guard);
            return retry(slot, "the server's address cannot be reached");
        }
    };
    socket.set_binary_type(web_sys::BinaryType::Arraybuffer);
    let on = |slot: &Slot, f: fn(&Slot, JsValue)| {
        let slot = slot.clone();
        Closure::<dyn FnMut(JsValue)>::new(move |e| f(&slot, e))
    };
    let (open, message, close) = (on(slot, opened), on(slot, received), on(slot, closed));
    socket.set_onopen(Some(open.as_ref().unchecked_ref()));
    socket.set_onmessage(Some(message.as_ref().unchecked_ref()));
    socket.set_onclose(Some(close.as_ref().unchecked_ref()));
    session.callbacks = vec![open, message, close];
    session.socket = Some(socket);
}

fn opened(slot: &Slot, _: JsValue) {
    if let Some(s) = slot.borrow_mut().as_mut() {
        let hello = ClientMessage::Hello {
            version: PROTOCOL_VERSION,
            world: s.link.world.clone(),
            token: s.link.token.clone(),
            name: s.name.clone(),
            since: s.revision,
        };
        s.send(&hello);
    }
}

fn closed(slot: &Slot, _: JsValue) {
    let fatal = slot.borrow().as_ref().is_none_or(|s| s.state == State::Closed);
    if !fatal {
        retry(slot, "the connection to the server was lost");
    }
}

/// Tries again after a wait that doubles with each failed attempt.
fn retry(slot: &Slot, why: &str) {
    let attempt = {
        let mut guard = slot.borrow_mut();
        let Some(s) = guard.as_mut() else { return };
        let attempt = match s.state {
            State::Reconnecting { attempt } => attempt + 1,
            _ => 1,
        };
        s.state = State::Reconnecting { attempt };
        s.why = Some(why.into());
        s.socket = None;
        s.tell();
        attempt
    };
    let wait = (250.0 * 2f64.powi(attempt as i32 - 1)).min(MAX_BACKOFF_MS);
    let slot = slot.clone();
    let again = Closure::once_into_js(move || connect(&slot));
    if let Some(w) = web_sys::window() {
        let _ = w.set_timeout_with_callback_and_timeout_and_arguments_0(again.unchecked_ref(), wait as i32);
    }
}

fn received(slot: &Slot, event: JsValue) {
    let Some(data) = event.dyn_ref::<web_sys::MessageEvent>().map(|e| e.data()) else { return };
    let bytes = js_sys::Uint8Array::new(&data).to_vec();
    let mut guard = slot.borrow_mut();
    let Some(s) = guard.as_mut() else { return };
    match protocol::decode_server(&bytes) {
        Ok(message) => {
            s.handle(message);
            if std::mem::take(&mut s.reload) {
                drop(guard);
                reload(slot);
            }
        }
        Err(e) => {
            s.state = State::Closed;
            s.why = Some(format!("the server sent something this page cannot read ({e}); load the page again"));
            s.tell();
            if let Some(socket) = s.socket.take() {
                let _ = socket.close();
            }
        }
    }
}

/// Connects again as a newcomer: the world as the server has it replaces what is shown (what
/// still waits is sent again once live).
fn reload(slot: &Slot) {
    if let Some(s) = slot.borrow_mut().as_mut() {
        if let Some(socket) = s.socket.take() {
            socket.set_onclose(None);
            let _ = socket.close();
        }
        s.revision = None;
        s.state = State::Connecting;
        s.tell();
    }
    connect(slot);
}

impl Session {
    fn send(&self, message: &ClientMessage) {
        if let Some(socket) = &self.socket
            && socket.ready_state() == web_sys::WebSocket::OPEN
        {
            let _ = socket.send_with_u8_array(&protocol::encode(message));
        }
    }

    fn command(&self, command: Command) {
        if let Some(mut app) = self.runner.app_mut::<StrataApp>() {
            app.command(command);
        }
    }

    /// Keeps the unacknowledged edits in the browser's storage (see [`kept`]), whenever they
    /// change. A full or refused storage keeps them in memory only, and the page says so.
    fn keep(&self) {
        let Some(storage) = tab_storage() else { return };
        let key = outbox_key(&self.link.world);
        if self.outbox.is_empty() {
            let _ = storage.remove_item(&key);
            return;
        }
        let entries: Vec<String> = self
            .outbox
            .iter()
            .map(|w| protocol::encode(&ClientMessage::Edit { id: w.id, edit: w.edit.clone() }).iter().map(|b| format!("{b:02x}")).collect())
            .collect();
        if storage.set_item(&key, &entries.join(",")).is_err() {
            self.report.fail("the browser's storage is full: the edits waiting for the server are kept only until this page closes");
        }
    }

    pub fn close(self) {
        if let Some(socket) = &self.socket {
            socket.set_onclose(None);
            let _ = socket.close();
        }
        self.command(Command::Sharing(None));
    }

    /// A new edit id (the page is told when the browser cannot make one).
    fn new_id(&self) -> Option<EditId> {
        edit_id().map_err(|e| self.report.fail(&e)).ok()
    }

    /// Queues an edit (sent now when live, else on reconnect).
    fn queue(&mut self, id: EditId, edit: Edit, reply: Option<Settle>) {
        if self.state == State::Live {
            self.send(&ClientMessage::Edit { id, edit: edit.clone() });
        }
        self.outbox.push_back(Waiting { id, edit, reply });
        self.keep();
    }

    fn handle(&mut self, message: ServerMessage) {
        match message {
            ServerMessage::Welcome { header, revision, access, you, peers, .. } => {
                if self.revision.is_none() {
                    // The world as the server keeps it, in place of whatever was shown.
                    self.command(Command::Open { bytes: header, discard_unsaved: true, reply: Box::new(|_| {}) });
                }
                self.revision = Some(revision);
                (self.access, self.you) = (access, you);
                self.peers = peers.into_iter().map(|p| (p.id, (p, None))).collect();
            }
            ServerMessage::Chunks { revision, chunks } => {
                self.adopt(chunks);
                self.revision = Some(revision);
            }
            ServerMessage::Live { revision } => {
                self.revision = Some(revision);
                self.state = State::Live;
                self.why = None;
                for w in &self.outbox {
                    self.send(&ClientMessage::Edit { id: w.id, edit: w.edit.clone() });
                }
            }
            ServerMessage::Update { revision, applied, chunks } => {
                let n = chunks.len();
                self.adopt(chunks);
                self.revision = Some(revision);
                let mut by: Vec<&str> = applied
                    .iter()
                    .filter(|a| a.author != self.you)
                    .filter_map(|a| match a.author {
                        // People on another server sharing the world are not in this one's list.
                        ELSEWHERE => Some("someone on another server"),
                        author => self.peers.get(&author).map(|(p, _)| p.name.as_str()),
                    })
                    .collect();
                by.sort_unstable();
                by.dedup();
                if !by.is_empty() {
                    self.report.emit("remote-edit", &RemoteEdit { revision, by, chunks: n });
                }
            }
            ServerMessage::Ack { id, .. } => {
                if let Some(at) = self.outbox.iter().position(|w| w.id == id) {
                    if let Some(Waiting { reply: Some(settle), .. }) = self.outbox.remove(at) {
                        settle.resolve(&JsValue::UNDEFINED);
                    }
                    self.keep();
                }
            }
            ServerMessage::Refused { id, why } => {
                if let Some(at) = self.outbox.iter().position(|w| w.id == id)
                    && let Some(w) = self.outbox.remove(at)
                {
                    match (w.reply, &w.edit) {
                        (Some(settle), _) => settle.reject(&why),
                        (None, edit) => {
                            self.report.fail(&why);
                            match *edit {
                                // The stroke stays where it was: undoable (or redoable) again.
                                Edit::Undo(stroke) => move_stroke(&mut self.redo, &mut self.undo, stroke),
                                Edit::Redo(stroke) => move_stroke(&mut self.undo, &mut self.redo, stroke),
                                // What was drawn of it is not in the world.
                                Edit::Drag(_) => self.reload = true,
                                // Scripted strokes are only ever drawn by the server.
                                Edit::Stroke(_) => {}
                            }
                        }
                    }
                    self.keep();
                }
            }
            ServerMessage::Joined(peer) => {
                self.report.emit("peer", &PeerEvent { kind: "join", id: peer.id, name: &peer.name });
                self.peers.insert(peer.id, (peer, None));
            }
            ServerMessage::Left { id } => {
                if let Some((peer, _)) = self.peers.remove(&id) {
                    self.report.emit("peer", &PeerEvent { kind: "leave", id, name: &peer.name });
                }
            }
            ServerMessage::Moved { id, presence } => {
                if let Some((_, at)) = self.peers.get_mut(&id) {
                    *at = Some(presence);
                }
            }
            ServerMessage::Error { why, retry } => {
                // A link refused, or a message the server could not take: trying again would not help.
                if !retry {
                    self.state = State::Closed;
                }
                self.why = Some(why.clone());
                self.report.fail(&why);
            }
        }
        self.tell();
    }

    fn adopt(&self, chunks: Vec<WireChunk>) {
        let chunks: Vec<(ChunkCoord, ChunkPatch)> = chunks
            .into_iter()
            .map(|c| (ChunkCoord::new(c.coord[0], c.coord[1], c.coord[2]), ChunkPatch::from_bytes(c.patch)))
            .filter(|(_, p)| p.check().is_ok())
            .collect();
        if !chunks.is_empty() {
            self.command(Command::Adopt(chunks));
        }
    }

    fn state_words(&self) -> String {
        let waiting = self.outbox.len();
        let base = match self.state {
            State::Connecting => "connecting".to_string(),
            State::Live => "live".to_string(),
            State::Reconnecting { attempt } => format!("reconnecting (try {attempt})"),
            State::Closed => "offline".to_string(),
        };
        let view = if self.access == Access::View && self.revision.is_some() { ", view only" } else { "" };
        match waiting {
            0 => format!("{base}{view}"),
            n => format!("{base}{view}, {n} edit{} waiting", if n == 1 { "" } else { "s" }),
        }
    }

    /// Tells the app (markers, the panel) and the page (`data-strata-share`, a `share` event).
    /// Not from inside a frame, where the app is busy: see [`tell_page`](Self::tell_page).
    fn tell(&self) {
        let words = self.state_words();
        let peers: Vec<PeerMarker> = self
            .peers
            .values()
            .filter(|(p, _)| p.id != self.you)
            .filter_map(|(p, at)| {
                at.map(|a| PeerMarker {
                    name: p.name.clone(),
                    colour: p.colour,
                    position: DVec3::from_array(a.position),
                    cursor: a.cursor.map(DVec3::from_array),
                })
            })
            .collect();
        let can_edit = self.access == Access::Edit || self.revision.is_none();
        self.command(Command::Sharing(Some(Sharing { status: words, peers, can_edit })));
        self.tell_page();
    }

    /// Tells the page: `data-strata-share` (JSON) and a `share` event.
    fn tell_page(&self) {
        let words = self.state_words();
        let detail = ShareDetail {
            state: &words,
            live: self.state == State::Live,
            waiting: self.outbox.len(),
            access: if self.access == Access::Edit { "edit" } else { "view" },
            revision: self.revision,
            peers: self
                .peers
                .values()
                .filter(|(p, _)| p.id != self.you)
                .map(|(p, at)| PeerDetail { id: p.id, name: &p.name, position: at.map(|a| a.position) })
                .collect(),
            message: self.why.as_deref(),
        };
        let json = js_sys::JSON::stringify(&crate::report::to_js(&detail)).ok().and_then(|s| s.as_string());
        self.report.set("data-strata-share", &json.unwrap_or_default());
        self.report.emit("share", &detail);
    }

    /// One frame of the person's: their dabs into drags, undo and redo, their camera.
    pub fn frame(&mut self, r: &FrameReport) {
        let t = now();
        if self.drag.is_empty() && !r.dabs.is_empty() {
            self.drag_started = t;
        }
        self.drag.extend_from_slice(r.dabs);
        let due = r.stroke_ended || self.drag.len() >= MAX_DRAG_DABS || t - self.drag_started >= DRAG_EVERY_MS;
        let before = self.outbox.len();
        if due && !self.drag.is_empty() {
            for part in std::mem::take(&mut self.drag).chunks(MAX_DRAG_DABS) {
                if let Some(drag) = Drag::of(part, self.stroke)
                    && let Some(id) = self.new_id()
                {
                    self.queue(id, Edit::Drag(drag), None);
                    self.stroke.get_or_insert(id);
                }
            }
        }
        if r.stroke_ended
            && let Some(stroke) = self.stroke.take()
        {
            self.undo.push(stroke);
            self.redo.clear();
        }
        if r.undo_asked
            && let Some(stroke) = self.undo.pop()
            && let Some(id) = self.new_id()
        {
            self.queue(id, Edit::Undo(stroke), None);
            self.redo.push(stroke);
        }
        if r.redo_asked
            && let Some(stroke) = self.redo.pop()
            && let Some(id) = self.new_id()
        {
            self.queue(id, Edit::Redo(stroke), None);
            self.undo.push(stroke);
        }
        if self.state == State::Live && t - self.presence_at >= PRESENCE_EVERY_MS {
            self.presence_at = t;
            let c = r.camera;
            self.send(&ClientMessage::Presence(Presence {
                position: c.position.to_array(),
                yaw: c.yaw,
                pitch: c.pitch,
                cursor: r.cursor.map(|p| p.to_array()),
            }));
        }
        if self.outbox.len() != before {
            self.tell_page();
        }
    }

    /// Scripted strokes through the server; resolves once the last is committed.
    pub fn strokes(&mut self, strokes: Vec<strata::edit::script::ScriptedStroke>) -> js_sys::Promise {
        if self.access == Access::View && self.revision.is_some() {
            return js_sys::Promise::reject(&js_sys::Error::new("this is a view link: it can watch the world but not edit it"));
        }
        let Some(ids) = strokes.iter().map(|_| self.new_id()).collect::<Option<Vec<EditId>>>() else {
            return js_sys::Promise::reject(&js_sys::Error::new("this browser has no random source (crypto)"));
        };
        let (promise, mut settle) = Settle::new();
        let count = strokes.len();
        for (i, (id, s)) in ids.into_iter().zip(strokes).enumerate() {
            self.queue(id, Edit::Stroke(s), if i + 1 == count { settle.take() } else { None });
        }
        // No strokes: nothing to wait for.
        if let Some(settle) = settle {
            settle.resolve(&JsValue::UNDEFINED);
        }
        self.tell();
        promise
    }

    pub fn link(&self) -> &ShareLink {
        &self.link
    }
}

/// Moves a stroke from the top of one stack back to the other (a refused undo or redo).
fn move_stroke(from: &mut Vec<EditId>, to: &mut Vec<EditId>, stroke: EditId) {
    if let Some(at) = from.iter().rposition(|&s| s == stroke) {
        from.remove(at);
        to.push(stroke);
    }
}

/// A name for a person who gave none: "guest" and four hex digits.
fn guest_name() -> String {
    edit_id().map_or_else(|_| "guest".into(), |id| format!("guest {:02x}{:02x}", id.0[0], id.0[1]))
}
