//! A world in the server: one task owns it (its authority, its database connection, the people
//! in it), so its edits happen in one order. Requests queue in a bounded channel; each tick
//! takes all that have queued, applies them on a blocking thread, commits the tick in one
//! transaction and only then acknowledges and broadcasts. A world with nobody in it closes after
//! a while and is loaded again when someone comes back.
//!
//! Servers sharing a PostgreSQL database may each have the world open: a tick locks the world's
//! row, adopts what the others committed since and then applies its own requests, and a notice
//! (`notices`) that another server committed makes the world read it and pass it on.

use crate::db::{Db, DbError, DbPlace, LoggedEdit, Newer, Tick};
use crate::{Limits, token};
use axum::body::Bytes;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Arc;
use std::time::{Duration, Instant};
use strata_core::edit::store::ChunkPatch;
use strata_core::save::format::{self, WorldHeader};
use strata_core::share::authority::{Authority, Edit, Outcome};
use strata_core::share::protocol::{
    self, Access, Applied, CATCH_UP_BYTES, ELSEWHERE, EditId, Peer, PeerId, Presence, ServerMessage, WireChunk,
};
use strata_core::world::chunk::ChunkCoord;
use tokio::sync::{Mutex, mpsc, oneshot};

/// How long a world nobody is in stays loaded.
const IDLE: Duration = Duration::from_secs(30);
/// The most requests one tick takes.
const MAX_BATCH: usize = 512;
/// Requests waiting for a world, from all its connections together.
const QUEUE: usize = 1024;

/// A message on its way to one connection, with the revision it brings that connection up to.
#[derive(Debug)]
pub struct Out {
    pub revision: Option<u64>,
    pub bytes: Bytes,
    /// An `Error`: the connection closes after sending it.
    pub last: bool,
}

impl Out {
    fn new(message: &ServerMessage) -> Self {
        let last = matches!(message, ServerMessage::Error { .. });
        Self { revision: brings_to(message), bytes: Bytes::from(protocol::encode(message)), last }
    }
}

/// The revision a client holds once it has this message (and all before it).
fn brings_to(message: &ServerMessage) -> Option<u64> {
    match message {
        ServerMessage::Live { revision } | ServerMessage::Update { revision, .. } => Some(*revision),
        _ => None,
    }
}

pub enum Request {
    /// A connection showing a token: it joins with the access the token gives, or gets one
    /// sentence (the same for a wrong token as for no world, so it learns nothing of any world).
    Join {
        token: String,
        name: String,
        since: Option<u64>,
        outbox: mpsc::Sender<Out>,
        reply: oneshot::Sender<Result<(PeerId, Access), String>>,
    },
    /// The connection's outbox filled and was dropped; this one takes over from `since`.
    Resync {
        peer: PeerId,
        since: u64,
        outbox: mpsc::Sender<Out>,
    },
    Edit {
        peer: PeerId,
        id: EditId,
        edit: Edit,
    },
    Presence {
        peer: PeerId,
        presence: Presence,
    },
    Leave {
        peer: PeerId,
    },
    /// Another server committed this revision of the world (None: it may have, while this
    /// server was not hearing their notices); the world reads what it lacks from the database.
    Behind {
        revision: Option<u64>,
    },
    /// The world as a world file, at its last committed revision, for either token.
    Pull {
        token: String,
        reply: oneshot::Sender<Result<Vec<u8>, String>>,
    },
}

/// Acknowledgements kept per connection, to send again after it fell behind.
const RECENT_ACKS: usize = 512;

struct PeerState {
    info: Peer,
    outbox: Option<mpsc::Sender<Out>>,
    last_presence: Option<Instant>,
    /// The last acknowledgements sent: a connection that fell behind may have missed them.
    recent_acks: VecDeque<(EditId, u64)>,
}

impl PeerState {
    /// Queues a message; a full outbox is dropped, which tells the connection it fell behind.
    fn send(&mut self, out: Out) {
        if let Some(tx) = &self.outbox
            && tx.try_send(out).is_err()
        {
            self.outbox = None;
        }
    }
}

/// What a wrong token, or a world that is not here, is told.
pub const NO_SUCH_WORLD: &str = "there is no world with this id and key on this server (check that the link is whole)";

struct WorldState {
    id: String,
    header: WorldHeader,
    edit_hash: Vec<u8>,
    view_hash: Vec<u8>,
    authority: Authority,
    db: Db,
    peers: BTreeMap<PeerId, PeerState>,
    next_peer: PeerId,
    limits: Limits,
}

/// Marker colours, one per person in turn.
const COLOURS: [[u8; 3]; 8] =
    [[230, 80, 60], [60, 140, 230], [250, 190, 40], [120, 200, 90], [200, 90, 210], [40, 200, 200], [250, 130, 170], [160, 110, 60]];

impl WorldState {
    fn load(db_place: &DbPlace, id: &str, limits: Limits) -> Result<Option<Self>, DbError> {
        let mut db = Db::open(db_place)?;
        let Some((row, all)) = db.newer(id, None)? else { return Ok(None) };
        let header = format::decode(&row.header).map_err(|e| DbError::Damaged(format!("the header of world {id}: {e}")))?.header;
        // Chunks taken back to their generation too, for catch-ups from before that.
        let authority = Authority::new(header.params, row.revision, all.chunks, all.applied);
        let (edit_hash, view_hash) = (row.edit_hash, row.view_hash);
        Ok(Some(Self { id: id.into(), header, edit_hash, view_hash, authority, db, peers: BTreeMap::new(), next_peer: 1, limits }))
    }

    fn broadcast(&mut self, message: &ServerMessage, except: Option<PeerId>) {
        let Out { revision, bytes, last } = Out::new(message);
        for (id, p) in &mut self.peers {
            if Some(*id) != except {
                p.send(Out { revision, bytes: bytes.clone(), last });
            }
        }
    }

    fn send(&mut self, peer: PeerId, message: &ServerMessage) {
        if let Some(p) = self.peers.get_mut(&peer) {
            p.send(Out::new(message));
        }
    }

    /// The world's chunks changed after `since` (all of them without it), then `Live`.
    fn catch_up(&mut self, since: Option<u64>) -> Vec<ServerMessage> {
        let revision = self.authority.revision();
        let chunks = match since.filter(|&s| s <= revision) {
            Some(s) => self.authority.changed_since(s),
            None => self.authority.chunks(),
        };
        let chunks = chunks.into_iter().map(|(c, patch)| WireChunk { coord: c.0.to_array(), patch: patch.as_bytes().to_vec() });
        let mut messages: Vec<ServerMessage> =
            in_runs(chunks).into_iter().filter(|run| !run.is_empty()).map(|chunks| ServerMessage::Chunks { revision, chunks }).collect();
        messages.push(ServerMessage::Live { revision });
        messages
    }

    /// An `Update` to everyone; when its chunks are many (a server far behind the others
    /// catching up in one go) they go ahead in `Chunks` of about `CATCH_UP_BYTES` each.
    fn broadcast_update(&mut self, revision: u64, applied: Vec<Applied>, chunks: Vec<WireChunk>) {
        let mut runs = in_runs(chunks);
        let last = runs.pop().unwrap_or_default();
        for chunks in runs {
            self.broadcast(&ServerMessage::Chunks { revision, chunks }, None);
        }
        self.broadcast(&ServerMessage::Update { revision, applied, chunks: last }, None);
    }

    /// The access a token gives here.
    fn access(&self, token: &str) -> Result<Access, String> {
        // Both hashes are compared, so the time taken does not tell which matched.
        let (edit, view) = (token::matches(token, &self.edit_hash), token::matches(token, &self.view_hash));
        match (edit, view) {
            (true, _) => Ok(Access::Edit),
            (_, true) => Ok(Access::View),
            _ => Err(NO_SUCH_WORLD.into()),
        }
    }

    fn join(&mut self, token: &str, name: String, since: Option<u64>, outbox: mpsc::Sender<Out>) -> Result<(PeerId, Access), String> {
        let access = self.access(token)?;
        if self.peers.len() >= self.limits.peers_per_world {
            return Err(format!("this world already has the most people it takes ({}); try again later", self.limits.peers_per_world));
        }
        let id = self.next_peer;
        self.next_peer += 1;
        let info = Peer { id, name, colour: COLOURS[id as usize % COLOURS.len()], access };
        let welcome = ServerMessage::Welcome {
            world: self.id.clone(),
            header: format::encode(&self.header, []).map_err(|e| e.to_string())?,
            revision: self.authority.revision(),
            access,
            you: id,
            peers: self.peers.values().map(|p| p.info.clone()).collect(),
        };
        self.broadcast(&ServerMessage::Joined(info.clone()), None);
        let mut state = PeerState { info, outbox: Some(outbox), last_presence: None, recent_acks: VecDeque::new() };
        state.send(Out::new(&welcome));
        for m in self.catch_up(since) {
            state.send(Out::new(&m));
        }
        self.peers.insert(id, state);
        Ok((id, access))
    }

    /// The world file at the committed revision.
    fn world_file(&mut self) -> Result<Vec<u8>, String> {
        let revision = self.authority.revision();
        format::encode_shared(&self.header, self.authority.chunks(), revision).map_err(|e| e.to_string())
    }

    /// Generates the chunks the batch's strokes need and the cache lacks, on every core: a
    /// stroke on new ground costs a dozen milliseconds a chunk, which would hold up the tick.
    fn prepare(&mut self, batch: &[Request]) {
        let mut needed: Vec<ChunkCoord> = batch
            .iter()
            .filter_map(|r| match r {
                Request::Edit { edit, .. } => Some(self.authority.uncached(edit)),
                _ => None,
            })
            .flatten()
            .collect();
        needed.sort_by_key(|c| c.0.to_array());
        needed.dedup();
        let params = *self.authority.params();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(needed.len().max(1));
        let per = needed.len().div_ceil(threads).max(1);
        let generated: Vec<(ChunkCoord, Vec<f32>)> = std::thread::scope(|scope| {
            let workers: Vec<_> = needed
                .chunks(per)
                .map(|part| scope.spawn(move || part.iter().map(|&c| (c, params.chunk_field(c))).collect::<Vec<_>>()))
                .collect();
            workers.into_iter().filter_map(|w| w.join().ok()).flatten().collect()
        });
        for (c, field) in generated {
            self.authority.cache_generated(c, field);
        }
    }

    /// One tick: every queued request, one commit, then the acknowledgements and broadcasts.
    /// Under the world's lock the tick first adopts what other servers committed since this
    /// one's revision, so that its edits follow theirs and everyone here is sent both.
    fn tick(&mut self, batch: Vec<Request>) -> Result<(), DbError> {
        self.prepare(&batch);
        let mut pending = Vec::new();
        let mut after_commit = Vec::new();
        let mut behind = false;
        for request in batch {
            match request {
                Request::Edit { peer, id, edit } => {
                    let Some(p) = self.peers.get(&peer) else { continue };
                    if p.info.access != Access::Edit {
                        self.send(
                            peer,
                            &ServerMessage::Refused { id, why: "this is a view link: it can watch the world but not edit it".into() },
                        );
                        continue;
                    }
                    // The author's name is taken now: they may leave before the commit.
                    pending.push((peer, p.info.name.clone(), id, edit));
                }
                Request::Presence { peer, presence } => {
                    let interval = Duration::from_secs_f64(1.0 / self.limits.presence_per_second);
                    let Some(p) = self.peers.get_mut(&peer) else { continue };
                    if p.last_presence.is_some_and(|t| t.elapsed() < interval) {
                        continue;
                    }
                    p.last_presence = Some(Instant::now());
                    self.broadcast(&ServerMessage::Moved { id: peer, presence }, Some(peer));
                }
                Request::Leave { peer } => {
                    if self.peers.remove(&peer).is_some() {
                        self.broadcast(&ServerMessage::Left { id: peer }, None);
                    }
                }
                // Nobody here to pass it on to: a joiner or a puller reads the database anyway.
                Request::Behind { revision } => {
                    behind |= !self.peers.is_empty() && revision.is_none_or(|r| r > self.authority.revision());
                }
                // What a joiner or a puller sees must be committed, and the database's latest.
                other => {
                    behind = true;
                    after_commit.push(other);
                }
            }
        }
        let since = self.authority.revision();
        let mut adopted = Newer::default();
        let mut outcomes = Vec::new();
        let mut settled = Vec::new();
        if !pending.is_empty() {
            let authority = &mut self.authority;
            let tick = self.db.tick(&self.id, since, |newer| {
                authority.adopt(newer.revision, &newer.chunks, &newer.applied);
                adopted = newer;
                let mut tick = Tick::default();
                for (peer, author, id, edit) in pending {
                    let outcome = authority.apply(id, &edit);
                    if let Outcome::Applied { revision, .. } = outcome {
                        let edit = protocol::encode(&edit);
                        tick.edits.push(LoggedEdit { revision, author, id, edit, protocol: protocol::PROTOCOL_VERSION });
                    }
                    outcomes.push((peer, id, outcome));
                }
                tick.revision = authority.revision();
                tick.chunks = authority.settle();
                tick
            })?;
            settled = tick.chunks;
        } else if behind && let Some((_, newer)) = self.db.newer(&self.id, Some(since))? {
            self.authority.adopt(newer.revision, &newer.chunks, &newer.applied);
            adopted = newer;
        }
        let revision = self.authority.revision();
        if revision > since {
            let mut applied: Vec<Applied> = adopted.applied.iter().map(|&(_, revision)| Applied { revision, author: ELSEWHERE }).collect();
            applied.extend(outcomes.iter().filter_map(|(peer, _, o)| match o {
                Outcome::Applied { revision, .. } => Some(Applied { revision: *revision, author: *peer }),
                _ => None,
            }));
            // Each chunk once, as this tick left it (this server's edits came after the adopted).
            let chunks: BTreeMap<[i32; 3], &ChunkPatch> =
                adopted.chunks.iter().chain(&settled).map(|(c, _, patch)| (c.0.to_array(), patch)).collect();
            let chunks = chunks.into_iter().map(|(coord, patch)| WireChunk { coord, patch: patch.as_bytes().to_vec() }).collect();
            self.broadcast_update(revision, applied, chunks);
        }
        for (peer, id, outcome) in outcomes {
            let revision = match outcome {
                Outcome::Applied { revision, .. } | Outcome::Duplicate { revision } => revision,
                Outcome::Refused(why) => {
                    self.send(peer, &ServerMessage::Refused { id, why });
                    continue;
                }
            };
            if let Some(p) = self.peers.get_mut(&peer) {
                p.send(Out::new(&ServerMessage::Ack { id, revision }));
                p.recent_acks.push_back((id, revision));
                if p.recent_acks.len() > RECENT_ACKS {
                    p.recent_acks.pop_front();
                }
            }
        }
        for request in after_commit {
            match request {
                Request::Join { token, name, since, outbox, reply } => {
                    let _ = reply.send(self.join(&token, name, since, outbox));
                }
                Request::Resync { peer, since, outbox } => {
                    let messages = self.catch_up(Some(since));
                    match self.peers.get_mut(&peer) {
                        Some(p) => {
                            p.outbox = Some(outbox);
                            for m in messages {
                                p.send(Out::new(&m));
                            }
                            // Acknowledgements it may have missed (one it had already is ignored).
                            for (id, revision) in p.recent_acks.clone() {
                                p.send(Out::new(&ServerMessage::Ack { id, revision }));
                            }
                        }
                        // The world was loaded again since this connection joined.
                        None => {
                            let _ = outbox.try_send(Out::new(&ServerMessage::Error {
                                why: "the server reloaded this world; reconnect".into(),
                                retry: true,
                            }));
                        }
                    }
                }
                Request::Pull { token, reply } => {
                    let _ = reply.send(self.access(&token).and_then(|_| self.world_file()));
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// Chunks in runs of about `CATCH_UP_BYTES` each, in order (one run, maybe empty, for few).
fn in_runs(chunks: impl IntoIterator<Item = WireChunk>) -> Vec<Vec<WireChunk>> {
    let (mut runs, mut run, mut bytes) = (Vec::new(), Vec::new(), 0);
    for chunk in chunks {
        if bytes >= CATCH_UP_BYTES {
            runs.push(std::mem::take(&mut run));
            bytes = 0;
        }
        bytes += chunk.patch.len();
        run.push(chunk);
    }
    runs.push(run);
    runs
}

/// The worlds loaded now, each by the sender of its task's queue.
#[derive(Clone)]
pub struct Registry {
    db: DbPlace,
    limits: Limits,
    open: Arc<Mutex<HashMap<String, mpsc::Sender<Request>>>>,
}

#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("there is no such world on this server")]
    NotFound,
    #[error("the server cannot read this world: {0}")]
    Db(#[from] DbError),
    #[error("the server is closing this world; try again")]
    Closed,
}

impl Registry {
    pub fn new(db: DbPlace, limits: Limits) -> Self {
        Self { db, limits, open: Arc::default() }
    }

    /// Where the worlds are kept.
    pub fn db(&self) -> &DbPlace {
        &self.db
    }

    /// The queue of the world's task, loading the world first when nobody has it open.
    async fn queue(&self, id: &str) -> Result<mpsc::Sender<Request>, WorldError> {
        let mut open = self.open.lock().await;
        if let Some(tx) = open.get(id).filter(|tx| !tx.is_closed()) {
            return Ok(tx.clone());
        }
        let (place, key, limits) = (self.db.clone(), id.to_string(), self.limits);
        let state = tokio::task::spawn_blocking(move || WorldState::load(&place, &key, limits)).await.map_err(|_| WorldError::Closed)??;
        let state = state.ok_or(WorldError::NotFound)?;
        let (tx, rx) = mpsc::channel(QUEUE);
        open.insert(id.to_string(), tx.clone());
        tokio::spawn(run(state, rx, self.clone()));
        Ok(tx)
    }

    /// Sends a request to the world's task (reloading the world once if it just closed).
    pub async fn request(&self, id: &str, request: Request) -> Result<(), WorldError> {
        match self.queue(id).await?.send(request).await {
            Ok(()) => Ok(()),
            Err(mpsc::error::SendError(request)) => self.queue(id).await?.send(request).await.map_err(|_| WorldError::Closed),
        }
    }

    /// Tells world `id`, if it is open here, that another server committed `revision` of it
    /// (None: it may have). A world not open here is read whole when someone comes.
    pub async fn behind(&self, id: &str, revision: Option<u64>) {
        let tx = self.open.lock().await.get(id).cloned();
        if let Some(tx) = tx {
            // A world that closed meanwhile reads the database when it is next loaded.
            let _ = tx.send(Request::Behind { revision }).await;
        }
    }

    /// Tells every open world that it may be behind the database.
    pub async fn all_behind(&self) {
        let ids: Vec<String> = self.open.lock().await.keys().cloned().collect();
        for id in ids {
            self.behind(&id, None).await;
        }
    }

    /// Removes the world if nothing has queued for it since it went idle.
    async fn retire(&self, id: &str, rx: &mpsc::Receiver<Request>) -> bool {
        let mut open = self.open.lock().await;
        if !rx.is_empty() {
            return false;
        }
        open.remove(id);
        true
    }
}

/// A world's task: serves it until it goes idle or fails, then lets its database connection
/// go on a blocking thread (a PostgreSQL client may not be dropped where tasks run).
async fn run(state: WorldState, rx: mpsc::Receiver<Request>, registry: Registry) {
    if let Some(state) = serve(state, rx, registry).await {
        let _ = tokio::task::spawn_blocking(move || drop(state)).await;
    }
}

/// Ticks the world's requests in batches; returns the world when it is done with it.
async fn serve(mut state: WorldState, mut rx: mpsc::Receiver<Request>, registry: Registry) -> Option<WorldState> {
    // When the world closes if nobody comes: counted from when the last person left, however
    // many notices of other servers' edits come meanwhile.
    let mut idle_until = None;
    loop {
        let first = if state.peers.is_empty() {
            let deadline = *idle_until.get_or_insert_with(|| tokio::time::Instant::now() + IDLE);
            match tokio::time::timeout_at(deadline, rx.recv()).await {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(_) if registry.retire(&state.id, &rx).await => break,
                Err(_) => continue,
            }
        } else {
            idle_until = None;
            match rx.recv().await {
                Some(r) => r,
                None => break,
            }
        };
        let mut batch = vec![first];
        while batch.len() < MAX_BATCH
            && let Ok(r) = rx.try_recv()
        {
            batch.push(r);
        }
        let ticked = tokio::task::spawn_blocking(move || {
            let result = state.tick(batch);
            (state, result)
        })
        .await;
        match ticked {
            Ok((s, Ok(()))) => state = s,
            Ok((mut s, Err(e))) => {
                // Nothing of the failed tick was acknowledged; whoever reconnects gets the world
                // as it is on disk and resends what was not acknowledged.
                log::error!("world {}: a commit failed, closing the world: {e}", s.id);
                let why =
                    ServerMessage::Error { why: "the server could not save the last edits; reconnect to resend them".into(), retry: true };
                s.broadcast(&why, None);
                registry.open.lock().await.remove(&s.id);
                return Some(s);
            }
            Err(_) => {
                log::error!("a world's tick panicked; closing it");
                return None;
            }
        }
    }
    Some(state)
}
