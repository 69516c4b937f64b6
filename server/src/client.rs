//! The native client of a shared world, blocking: the command line (`strata edit LINK`,
//! `strata world push` / `pull`), the serve benchmark and the tests use it. It keeps the world as
//! the server sends it (the exact patches), so a client's world can be compared with a pulled one.

use crate::http::Created;
use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::TcpStream;
use std::time::{Duration, Instant};
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::Brush;
use strata_core::edit::store::ChunkPatch;
use strata_core::save::format::{self, WorldHeader};
use strata_core::share::authority::Edit;
use strata_core::share::link::ShareLink;
use strata_core::share::protocol::{self, Access, ClientMessage, EditId, PROTOCOL_VERSION, PeerId, Presence, ServerMessage};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("cannot reach the server at {server}: {reason}")]
    Connect { server: String, reason: String },
    #[error("the connection to the server was lost: {0}")]
    Lost(String),
    #[error("the server said: {0}")]
    Server(String),
    #[error("the server sent something that is not a Strata message: {0}")]
    Protocol(String),
    #[error("the server sent a world that cannot be opened: {0}")]
    World(String),
    #[error("the operating system's random source failed: {0}")]
    Random(String),
}

impl ClientError {
    /// Whether trying again later may work (the server restarting), rather than never.
    pub fn is_transient(&self) -> bool {
        matches!(self, Self::Connect { .. } | Self::Lost(_))
    }
}

/// A fresh random edit id.
pub fn edit_id() -> Result<EditId, ClientError> {
    let mut id = [0u8; 16];
    getrandom::fill(&mut id).map_err(|e| ClientError::Random(e.to_string()))?;
    Ok(EditId(id))
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder().timeout_global(Some(Duration::from_secs(60))).http_status_as_error(false).build().into()
}

/// Reads a failed response's one-sentence body.
fn refusal(mut response: ureq::http::Response<ureq::Body>) -> ClientError {
    let status = response.status();
    let text = response.body_mut().with_config().limit(4096).read_to_string().unwrap_or_default();
    ClientError::Server(if text.is_empty() { format!("HTTP {status}") } else { text })
}

/// Uploads a world file; the server answers its id and links.
pub fn push(server: &str, world_file: &[u8]) -> Result<Created, ClientError> {
    let server = server.trim_end_matches('/');
    let url = format!("{server}/api/worlds");
    let connect = |e: ureq::Error| ClientError::Connect { server: server.into(), reason: e.to_string() };
    let mut response = agent().post(&url).content_type("application/octet-stream").send(world_file).map_err(connect)?;
    if !response.status().is_success() {
        return Err(refusal(response));
    }
    let text = response.body_mut().read_to_string().map_err(|e| ClientError::Lost(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| ClientError::Protocol(e.to_string()))
}

/// The world as it is now on the server, as world file bytes (with its revision).
pub fn pull(link: &ShareLink) -> Result<Vec<u8>, ClientError> {
    let url = format!("{}/api/worlds/{}", link.server, link.world);
    let connect = |e: ureq::Error| ClientError::Connect { server: link.server.clone(), reason: e.to_string() };
    let mut response = agent().get(&url).header("Authorization", &format!("Bearer {}", link.token)).call().map_err(connect)?;
    if !response.status().is_success() {
        return Err(refusal(response));
    }
    response.body_mut().with_config().limit(1 << 30).read_to_vec().map_err(|e| ClientError::Lost(e.to_string()))
}

/// A live connection to one world.
pub struct LiveClient {
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    pub you: PeerId,
    pub access: Access,
    pub header: WorldHeader,
    /// The revision this client's world is at.
    pub revision: u64,
    /// The world's edited chunks as the server sent them.
    pub chunks: BTreeMap<[i32; 3], ChunkPatch>,
    /// Bytes received, every message counted.
    pub bytes_in: u64,
    /// Whether the chunks are checked and kept (a load test's clients only count them).
    pub keep_world: bool,
}

impl std::fmt::Debug for LiveClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveClient").field("you", &self.you).field("revision", &self.revision).finish_non_exhaustive()
    }
}

impl LiveClient {
    /// Connects, says Hello and takes the catch-up until the world is live. `since` with
    /// `chunks`: a reconnect that keeps the world it had.
    pub fn connect(link: &ShareLink, name: &str, held: Option<(u64, BTreeMap<[i32; 3], ChunkPatch>)>) -> Result<Self, ClientError> {
        let connect = |reason: String| ClientError::Connect { server: link.server.clone(), reason };
        // The socket zeroes the free part of its read buffer before each read: 16 KiB a read,
        // not the default 128 KiB, where most reads bring a few kilobytes.
        let config = tungstenite::protocol::WebSocketConfig::default().read_buffer_size(16 * 1024);
        let (mut socket, _) =
            tungstenite::client::connect_with_config(link.live_url(), Some(config), 3).map_err(|e| connect(e.to_string()))?;
        if let MaybeTlsStream::Plain(tcp) = socket.get_ref() {
            let _ = tcp.set_nodelay(true);
        }
        let (since, chunks) = held.map_or((None, BTreeMap::new()), |(r, c)| (Some(r), c));
        let hello = ClientMessage::Hello {
            version: PROTOCOL_VERSION,
            world: link.world.clone(),
            token: link.token.clone(),
            name: name.into(),
            since,
        };
        socket.send(Message::Binary(protocol::encode(&hello).into())).map_err(|e| ClientError::Lost(e.to_string()))?;
        let mut client = Self {
            socket,
            you: 0,
            access: Access::View,
            header: format::new_world(DensityParams::terrain(0), Brush::default()).header,
            revision: 0,
            chunks,
            bytes_in: 0,
            keep_world: true,
        };
        match client.receive(Some(Duration::from_secs(30)))? {
            Some(ServerMessage::Welcome { header, revision, access, you, .. }) => {
                client.header = format::decode(&header).map_err(|e| ClientError::World(e.to_string()))?.header;
                (client.revision, client.access, client.you) = (revision, access, you);
            }
            Some(other) => return Err(ClientError::Protocol(format!("expected Welcome, got {other:?}"))),
            None => return Err(ClientError::Lost("no Welcome in 30 seconds".into())),
        }
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            match client.receive(Some(deadline.saturating_duration_since(Instant::now())))? {
                Some(ServerMessage::Live { .. }) => return Ok(client),
                Some(_) => {}
                None => return Err(ClientError::Lost("the world's catch-up did not finish in 60 seconds".into())),
            }
        }
    }

    pub fn send(&mut self, message: &ClientMessage) -> Result<(), ClientError> {
        self.socket.send(Message::Binary(protocol::encode(message).into())).map_err(|e| ClientError::Lost(e.to_string()))
    }

    pub fn edit(&mut self, id: EditId, edit: Edit) -> Result<(), ClientError> {
        self.send(&ClientMessage::Edit { id, edit })
    }

    pub fn presence(&mut self, presence: Presence) -> Result<(), ClientError> {
        self.send(&ClientMessage::Presence(presence))
    }

    /// The next message, within `timeout` (None: wait as long as it takes); the world's chunks
    /// and revision follow what it says. `Ok(None)` when nothing came in time; a server's
    /// `Error` is `Err(Server)`.
    pub fn receive(&mut self, timeout: Option<Duration>) -> Result<Option<ServerMessage>, ClientError> {
        if let MaybeTlsStream::Plain(tcp) = self.socket.get_ref() {
            // A zero timeout would mean "block forever" to the socket.
            let _ = tcp.set_read_timeout(timeout.map(|t| t.max(Duration::from_millis(1))));
        }
        let bytes = match self.socket.read() {
            Ok(Message::Binary(bytes)) => bytes,
            Ok(Message::Close(_)) => return Err(ClientError::Lost("the server closed the connection".into())),
            Ok(_) => return Ok(None),
            Err(tungstenite::Error::Io(e)) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => return Ok(None),
            Err(e) => return Err(ClientError::Lost(e.to_string())),
        };
        self.bytes_in += bytes.len() as u64;
        let message = protocol::decode_server(&bytes).map_err(|e| ClientError::Protocol(e.to_string()))?;
        match &message {
            ServerMessage::Chunks { revision, .. } | ServerMessage::Update { revision, .. } if !self.keep_world => {
                self.revision = self.revision.max(*revision);
            }
            ServerMessage::Chunks { chunks, revision } | ServerMessage::Update { chunks, revision, .. } => {
                for c in chunks {
                    let patch = ChunkPatch::from_bytes(c.patch.clone());
                    patch.check().map_err(|e| ClientError::World(e.to_string()))?;
                    if patch.is_unchanged() {
                        self.chunks.remove(&c.coord);
                    } else {
                        self.chunks.insert(c.coord, patch);
                    }
                }
                self.revision = self.revision.max(*revision);
            }
            ServerMessage::Live { revision } => self.revision = *revision,
            ServerMessage::Error { why, retry: true } => return Err(ClientError::Lost(why.clone())),
            ServerMessage::Error { why, retry: false } => return Err(ClientError::Server(why.clone())),
            _ => {}
        }
        Ok(Some(message))
    }

    pub fn close(mut self) {
        let _ = self.socket.close(None);
        let _ = self.socket.flush();
    }
}
