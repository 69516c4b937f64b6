//! One live connection: a WebSocket that says `Hello` with a world and a token, then sends
//! edits and presence and receives the world. Everything it sends is checked (`protocol::decode`),
//! rate-limited, and answered with a sentence or a close; nothing it sends can stop the server
//! serving the others.

use crate::Limits;
use crate::world::{NO_SUCH_WORLD, Out, Registry, Request, WorldError};
use axum::extract::ws::{Message, WebSocket};
use std::time::{Duration, Instant};
use strata_core::share::protocol::{self, ClientMessage, PROTOCOL_VERSION, ServerMessage};
use tokio::sync::{mpsc, oneshot};

/// How long a new connection has to say `Hello`: long, since a page building its first ring on
/// a software GPU may not run its socket's callbacks for seconds.
const HELLO_TIMEOUT: Duration = Duration::from_secs(30);

/// A token bucket: `rate` a second, up to two seconds' worth at once.
struct Bucket {
    rate: f64,
    level: f64,
    at: Instant,
}

impl Bucket {
    fn new(rate: f64) -> Self {
        Self { rate, level: 2.0 * rate, at: Instant::now() }
    }

    fn take(&mut self, cost: f64) -> bool {
        let now = Instant::now();
        self.level = (self.level + now.duration_since(self.at).as_secs_f64() * self.rate).min(2.0 * self.rate);
        self.at = now;
        let ok = self.level >= cost;
        if ok {
            self.level -= cost;
        }
        ok
    }
}

async fn send(socket: &mut WebSocket, message: &ServerMessage) -> bool {
    socket.send(Message::Binary(protocol::encode(message).into())).await.is_ok()
}

/// Says why in one sentence, then closes; `retry`: whether connecting again may work.
async fn close_with(mut socket: WebSocket, why: impl Into<String>, retry: bool) {
    let why = why.into();
    log::debug!("closing a live connection: {why}");
    send(&mut socket, &ServerMessage::Error { why, retry }).await;
    let _ = socket.send(Message::Close(None)).await;
}

/// Closes for something the client sent or showed: connecting again would not help.
async fn close(socket: WebSocket, why: impl Into<String>) {
    close_with(socket, why, false).await;
}

pub async fn connection(mut socket: WebSocket, registry: Registry, limits: Limits) {
    let hello = match tokio::time::timeout(HELLO_TIMEOUT, socket.recv()).await {
        Ok(Some(Ok(Message::Binary(bytes)))) => protocol::decode(&bytes),
        Ok(Some(Ok(Message::Text(_)))) => return close(socket, "this server takes binary Strata messages, not text").await,
        Ok(_) => return,
        // A client too busy to say it in time may well manage on its next try.
        Err(_) => return close_with(socket, format!("no Hello within {} seconds", HELLO_TIMEOUT.as_secs()), true).await,
    };
    let (world, token, name, since) = match hello {
        Ok(ClientMessage::Hello { version, world, token, name, since }) if version == PROTOCOL_VERSION => (world, token, name, since),
        Ok(ClientMessage::Hello { version, .. }) => {
            let why =
                format!("this server speaks protocol {PROTOCOL_VERSION} and the client {version}: load the page again or update Strata");
            return close(socket, why).await;
        }
        Ok(_) => return close(socket, "the first message must be Hello").await,
        Err(e) => return close(socket, e.to_string()).await,
    };
    let (outbox, mut inbox) = mpsc::channel(limits.outbox);
    // A world that closed as the request reached it (idle, or reloading) is loaded again.
    let mut joined = Err((WorldError::Closed.to_string(), true));
    for _ in 0..3 {
        let (reply, answer) = oneshot::channel();
        let join = Request::Join { token: token.clone(), name: name.clone(), since, outbox: outbox.clone(), reply };
        joined = match registry.request(&world, join).await {
            Ok(()) => match answer.await {
                // A full world may have room later; a wrong key never opens it.
                Ok(result) => result.map_err(|why| {
                    let retry = why != NO_SUCH_WORLD;
                    (why, retry)
                }),
                Err(_) => continue,
            },
            Err(WorldError::NotFound) => Err((NO_SUCH_WORLD.to_string(), false)),
            Err(e) => Err((e.to_string(), true)),
        };
        break;
    }
    drop(outbox);
    let (peer, _) = match joined {
        Ok(joined) => joined,
        Err((why, retry)) => return close_with(socket, why, retry).await,
    };
    let mut bucket = Bucket::new(limits.edit_steps_per_second);
    let mut revision = 0;
    let ending = loop {
        tokio::select! {
            incoming = socket.recv() => {
                let bytes = match incoming {
                    Some(Ok(Message::Binary(bytes))) => bytes,
                    Some(Ok(Message::Text(_))) => break Some(("this server takes binary Strata messages, not text".to_string(), false)),
                    Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                    _ => break None,
                };
                let request = match protocol::decode(&bytes) {
                    Ok(ClientMessage::Edit { id, edit }) => {
                        let cost = edit.steps() as f64;
                        if !bucket.take(cost) {
                            let why = format!("too many edits at once: this server takes {} brush steps a second from one connection; send it again", limits.edit_steps_per_second);
                            if !send(&mut socket, &ServerMessage::Refused { id, why }).await {
                                break None;
                            }
                            continue;
                        }
                        Request::Edit { peer, id, edit }
                    }
                    Ok(ClientMessage::Presence(presence)) => Request::Presence { peer, presence },
                    Ok(ClientMessage::Hello { .. }) => break Some(("Hello came twice".to_string(), false)),
                    Err(e) => break Some((e.to_string(), false)),
                };
                if let Err(e) = registry.request(&world, request).await {
                    break Some((e.to_string(), true));
                }
            }
            out = inbox.recv() => match out {
                Some(Out { revision: r, bytes, last }) => {
                    if socket.send(Message::Binary(bytes)).await.is_err() || last {
                        break None;
                    }
                    revision = r.unwrap_or(revision);
                }
                None => {
                    // The world dropped this connection's outbox: it fell behind (or the world
                    // closed). A new outbox gets a catch-up from the revision the client has.
                    let (outbox, new_inbox) = mpsc::channel(limits.outbox);
                    inbox = new_inbox;
                    if let Err(e) = registry.request(&world, Request::Resync { peer, since: revision, outbox }).await {
                        break Some((e.to_string(), true));
                    }
                }
            }
        }
    };
    let _ = registry.request(&world, Request::Leave { peer }).await;
    if let Some((why, retry)) = ending {
        close_with(socket, why, retry).await;
    }
}
