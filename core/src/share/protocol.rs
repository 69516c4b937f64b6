//! The messages between a Strata server and its clients, over a WebSocket, one binary frame per
//! message, in postcard. Every message a client can send is bad input until [`decode`] has
//! checked it: its size, its bytes and every value in it (a stroke by the strokes file's rules).

use super::authority::Edit;
use serde::{Deserialize, Serialize};

/// The protocol this build speaks. A `Hello` with another version is answered with one sentence
/// and a close.
pub const PROTOCOL_VERSION: u16 = 2;
/// The largest message a client may send (a stroke is about a hundred bytes).
pub const MAX_CLIENT_MESSAGE: usize = 16 * 1024;
/// The most bytes of patches one catch-up message carries; a world's catch-up is as many of
/// them as it needs.
pub const CATCH_UP_BYTES: usize = 1 << 20;
/// The longest name a person may give (bytes of UTF-8).
pub const MAX_NAME: usize = 32;
/// The most steps one stroke sent to a server may take (a strokes file allows more).
pub const MAX_LIVE_STEPS: u32 = 64;

/// An edit's identity, 128 bits chosen at random by the client that made it, so that an edit
/// resent after a lost acknowledgement is applied once. Only its author hears it back (in `Ack`),
/// and undo names a stroke by it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EditId(pub [u8; 16]);

impl EditId {
    /// Lower-case hex, for logs and tests.
    pub fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// A person in a world, numbered by the server for as long as they are connected (from 1).
pub type PeerId = u32;

/// The author of an edit that came through another server sharing the world's database.
pub const ELSEWHERE: PeerId = 0;

/// Where a person is and what their brush points at (drawn for the others as a marker).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Presence {
    pub position: [f64; 3],
    /// Radians, as the camera has them.
    pub yaw: f32,
    pub pitch: f32,
    /// The brush's hit point, when it is over the terrain.
    pub cursor: Option<[f64; 3]>,
}

/// What a connection may do, given by the token it showed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Access {
    Edit,
    View,
}

/// One chunk's state after a revision: its exact patch (`ChunkPatch` bytes; an unchanged patch
/// means the chunk is generated again).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WireChunk {
    pub coord: [i32; 3],
    #[serde(with = "serde_bytes")]
    pub patch: Vec<u8>,
}

/// An edit as the server applied it: which revision it made and whose it was.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Applied {
    pub revision: u64,
    pub author: PeerId,
}

/// Someone who is here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peer {
    pub id: PeerId,
    pub name: String,
    /// sRGB, for their marker.
    pub colour: [u8; 3],
    pub access: Access,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ClientMessage {
    /// The first message of every connection: which world, with which token. The token travels
    /// here, never in a URL a proxy would log. `since`: the revision the client already holds
    /// (a reconnect), so the catch-up carries only what changed after it.
    Hello {
        version: u16,
        world: String,
        token: String,
        name: String,
        since: Option<u64>,
    },
    /// A stroke (by the strokes file's rules), or the undo or redo of one of your own.
    Edit {
        id: EditId,
        edit: Edit,
    },
    Presence(Presence),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ServerMessage {
    /// The answer to `Hello`: the world's header (a world file without chunks), its revision, who
    /// you are and who is here. Catch-up messages follow, then `Live`.
    Welcome {
        world: String,
        header: Vec<u8>,
        revision: u64,
        access: Access,
        you: PeerId,
        peers: Vec<Peer>,
    },
    /// Chunks of the world as it is at `revision` (a catch-up, in as many messages as it takes).
    Chunks {
        revision: u64,
        chunks: Vec<WireChunk>,
    },
    /// The catch-up is complete: from here on, every revision arrives as an `Update`.
    Live {
        revision: u64,
    },
    /// Edits committed, in the server's order, and the chunks they changed as they are now.
    Update {
        revision: u64,
        applied: Vec<Applied>,
        chunks: Vec<WireChunk>,
    },
    /// Your edit is committed (sent only once it is on disk), as `revision`.
    Ack {
        id: EditId,
        revision: u64,
    },
    /// Your edit was not applied, and why, in one sentence.
    Refused {
        id: EditId,
        why: String,
    },
    Joined(Peer),
    Left {
        id: PeerId,
    },
    Moved {
        id: PeerId,
        presence: Presence,
    },
    /// Why the server is closing this connection, in one sentence; `retry`: connecting again
    /// may work (the world was busy or reloading), rather than never (a wrong link, a bad message).
    Error {
        why: String,
        retry: bool,
    },
}

/// Why a client's message was not taken.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MessageError {
    #[error("the message is {0} bytes, more than the {MAX_CLIENT_MESSAGE} a client may send")]
    TooLarge(usize),
    #[error("the message is not a Strata message ({0})")]
    Malformed(String),
    #[error("the stroke is not valid: it needs {0}")]
    BadStroke(String),
    #[error("the presence is not valid: it needs finite positions within the world limit")]
    BadPresence,
    #[error("the name is not valid: it needs 1 to {MAX_NAME} bytes of printable text")]
    BadName,
}

/// A message's bytes (encoding plain data into a vector cannot fail; an empty vector would be
/// refused by the other side).
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    postcard::to_allocvec(message).unwrap_or_default()
}

/// A server's message, as a client reads it.
pub fn decode_server(bytes: &[u8]) -> Result<ServerMessage, MessageError> {
    decode_exact(bytes)
}

/// A client's message, as the server reads it: size, bytes and values checked.
pub fn decode(bytes: &[u8]) -> Result<ClientMessage, MessageError> {
    if bytes.len() > MAX_CLIENT_MESSAGE {
        return Err(MessageError::TooLarge(bytes.len()));
    }
    let message: ClientMessage = decode_exact(bytes)?;
    match &message {
        ClientMessage::Hello { name, .. } => {
            if name.is_empty() || name.len() > MAX_NAME || name.chars().any(char::is_control) {
                return Err(MessageError::BadName);
            }
        }
        ClientMessage::Edit { edit: Edit::Stroke(stroke), .. } => {
            if let Some(why) = stroke.problem() {
                return Err(MessageError::BadStroke(why));
            }
            if stroke.steps > MAX_LIVE_STEPS {
                return Err(MessageError::BadStroke(format!("at most {MAX_LIVE_STEPS} steps on a shared world")));
            }
        }
        ClientMessage::Presence(p) => {
            let inside = crate::world::chunk::within_world;
            if !(inside(&p.position) && p.cursor.as_ref().is_none_or(inside) && p.yaw.is_finite() && p.pitch.is_finite()) {
                return Err(MessageError::BadPresence);
            }
        }
        ClientMessage::Edit { edit: Edit::Drag(drag), .. } => {
            if let Some(why) = drag.problem() {
                return Err(MessageError::BadStroke(why));
            }
        }
        ClientMessage::Edit { .. } => {}
    }
    Ok(message)
}

/// An edit as a server's log keeps it (written by this protocol version), to replay or inspect.
pub fn decode_logged(bytes: &[u8]) -> Result<Edit, MessageError> {
    decode_exact(bytes)
}

fn decode_exact<T: for<'a> Deserialize<'a>>(bytes: &[u8]) -> Result<T, MessageError> {
    let (message, rest) = postcard::take_from_bytes(bytes).map_err(|e| MessageError::Malformed(e.to_string()))?;
    if !rest.is_empty() {
        return Err(MessageError::Malformed(format!("{} stray bytes after it", rest.len())));
    }
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::brush::{Brush, BrushMode, BrushShape};
    use crate::edit::script::ScriptedStroke;
    use crate::material::Material;
    use crate::share::authority::{Drag, DragDab};

    fn stroke() -> ScriptedStroke {
        ScriptedStroke {
            mode: BrushMode::Dig,
            shape: BrushShape::Sphere,
            centre: [1.0, 2.0, 3.0],
            radius: 6.0,
            strength: 1.0,
            steps: 2,
            normal: None,
            material: Material::Auto,
            falloff: 0.5,
        }
    }

    #[test]
    fn messages_round_trip() {
        let messages = [
            ClientMessage::Hello { version: PROTOCOL_VERSION, world: "w".into(), token: "t".into(), name: "Ann".into(), since: Some(4) },
            ClientMessage::Edit { id: EditId([7; 16]), edit: Edit::Stroke(stroke()) },
            ClientMessage::Edit { id: EditId([1; 16]), edit: Edit::Undo(EditId([7; 16])) },
            ClientMessage::Presence(Presence { position: [1.0, 2.0, 3.0], yaw: 0.5, pitch: -0.2, cursor: Some([0.0; 3]) }),
        ];
        for m in messages {
            assert_eq!(decode(&encode(&m)), Ok(m));
        }
        let update = ServerMessage::Update {
            revision: 9,
            applied: vec![Applied { revision: 9, author: 3 }],
            chunks: vec![WireChunk { coord: [1, -2, 3], patch: vec![1, 2, 3] }],
        };
        assert_eq!(decode_server(&encode(&update)), Ok(update));
    }

    #[test]
    fn hostile_messages_are_refused_in_one_sentence() {
        let good = encode(&ClientMessage::Edit { id: EditId([7; 16]), edit: Edit::Stroke(stroke()) });
        let nan = ScriptedStroke { centre: [f64::NAN, 0.0, 0.0], ..stroke() };
        let far = ScriptedStroke { centre: [2e7, 0.0, 0.0], ..stroke() };
        let steps = ScriptedStroke { steps: MAX_LIVE_STEPS + 1, ..stroke() };
        let big = ScriptedStroke { radius: 1e9, ..stroke() };
        let drag = |dabs: usize, amount: f32, plane: Option<([f64; 3], [f32; 3])>| {
            let d = DragDab { centre: [0.0, 10.0, 0.0], amount };
            encode(&ClientMessage::Edit {
                id: EditId([5; 16]),
                edit: Edit::Drag(Drag { continues: None, brush: Brush::default(), material: Material::Auto, plane, dabs: vec![d; dabs] }),
            })
        };
        assert!(decode(&drag(60, 0.2, Some(([0.0; 3], [0.0, 1.0, 0.0])))).is_ok());
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (drag(0, 0.2, None), "from 1 to 120 dabs"),
            (drag(121, 0.2, None), "from 1 to 120 dabs"),
            (drag(1000, 0.2, None), "more than"),
            (drag(3, f32::NAN, None), "amounts from 0"),
            (drag(3, 1e6, None), "amounts from 0"),
            (drag(3, 0.2, Some(([0.0; 3], [0.0, 0.0, 0.0]))), "non-zero normal"),
            (drag(3, 0.2, Some(([1e300, 0.0, 0.0], [0.0, 1.0, 0.0]))), "a plane through a point"),
            (vec![], "not a Strata message"),
            (b"GET / HTTP/1.1".to_vec(), "not a Strata message"),
            (good[..good.len() - 3].to_vec(), "not a Strata message"),
            ([good.as_slice(), &[0]].concat(), "stray bytes"),
            (vec![0; MAX_CLIENT_MESSAGE + 1], "more than"),
            (vec![200], "not a Strata message"),
            (encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(nan) }), "a centre within"),
            (encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(far) }), "a centre within"),
            (encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(steps) }), "at most 64 steps"),
            (encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(big) }), "a radius from"),
            (
                encode(&ClientMessage::Presence(Presence { position: [f64::INFINITY, 0.0, 0.0], yaw: 0.0, pitch: 0.0, cursor: None })),
                "presence is not valid",
            ),
            (
                encode(&ClientMessage::Hello {
                    version: PROTOCOL_VERSION,
                    world: "w".into(),
                    token: "t".into(),
                    name: "a\nb".into(),
                    since: None,
                }),
                "name is not valid",
            ),
            (
                encode(&ClientMessage::Hello {
                    version: PROTOCOL_VERSION,
                    world: "w".into(),
                    token: "t".into(),
                    name: String::new(),
                    since: None,
                }),
                "name is not valid",
            ),
        ];
        for (bytes, expected) in cases {
            let e = decode(&bytes).expect_err(expected).to_string();
            assert!(e.contains(expected), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
        // Every prefix of a good message, and every byte flipped, is an error or a checked message.
        for n in 0..good.len() {
            assert!(decode(&good[..n]).is_err());
        }
        for i in 0..good.len() {
            let mut bad = good.clone();
            bad[i] ^= 0xff;
            if let Ok(ClientMessage::Edit { edit: Edit::Stroke(stroke), .. }) = decode(&bad) {
                assert_eq!(stroke.problem(), None);
            }
        }
    }
}
