//! The HTTP side: `POST /api/worlds` takes a world file and answers its two links,
//! `GET /api/worlds/{id}` (with the token as `Authorization: Bearer …`) gives the world as a world
//! file, `GET /api/live` is the live WebSocket, and with `--web` every other path is the web
//! app's files. Errors are one sentence of plain text with the fitting status.

use crate::db::{Db, WorldRow};
use crate::world::{NO_SUCH_WORLD, Registry, Request, WorldError};
use crate::{Limits, live, token};
use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::WebSocketUpgrade;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use std::net::SocketAddr;
use strata_core::save::format;
use strata_core::share::link::{ShareLink, WORLD_ID_LEN, is_hex};
use strata_core::share::protocol::MAX_CLIENT_MESSAGE;
use tokio::sync::oneshot;

#[derive(Clone)]
pub struct App {
    pub registry: Registry,
    pub limits: Limits,
    /// Where the server listens, for links when a request names no host.
    pub addr: SocketAddr,
}

/// The links `POST /api/worlds` answers with.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct Created {
    pub world: String,
    pub edit: String,
    pub view: String,
}

fn fail(status: StatusCode, why: impl Into<String>) -> Response {
    (status, [(header::CONTENT_TYPE, "text/plain; charset=utf-8")], why.into()).into_response()
}

pub fn router(app: App, web: Option<std::path::PathBuf>) -> Router {
    let max_world = app.limits.max_world_bytes;
    let router = Router::new()
        .route("/api/health", get(|| async { "ok" }))
        .route("/api/worlds", post(create).layer(DefaultBodyLimit::max(max_world)))
        .route("/api/worlds/{id}", get(pull))
        .route("/api/live", get(live))
        .with_state(app);
    match web {
        Some(dir) => router.fallback_service(tower_http::services::ServeDir::new(dir)),
        None => router
            .fallback(|| async { fail(StatusCode::NOT_FOUND, "no such page (this server serves no web app: start it with --web DIR)") }),
    }
}

/// `http://HOST` as the client reached the server (the request's Host header when it is a
/// plain host name), else the address it listens on.
fn origin(headers: &HeaderMap, addr: SocketAddr) -> String {
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .filter(|h| !h.is_empty() && h.len() <= 255 && h.bytes().all(|b| b.is_ascii_alphanumeric() || b".-:[]".contains(&b)));
    format!("http://{}", host.map_or_else(|| addr.to_string(), str::to_string))
}

async fn create(State(app): State<App>, headers: HeaderMap, body: Bytes) -> Response {
    let file = match format::decode(&body) {
        Ok(file) => file,
        Err(e) => return fail(StatusCode::BAD_REQUEST, format!("the uploaded world cannot be shared: {e}")),
    };
    let place = app.registry.db().clone();
    let created = tokio::task::spawn_blocking(move || {
        let (id, edit, view) = (token::world_id()?, token::token()?, token::token()?);
        let row = WorldRow {
            header: format::encode(&file.header, [])?,
            revision: 0,
            edit_hash: token::hash(&edit),
            view_hash: token::hash(&view),
        };
        Db::open(&place)?.create_world(&id, &row, file.chunks)?;
        Ok::<_, Box<dyn std::error::Error + Send + Sync>>((id, edit, view))
    })
    .await;
    match created {
        Ok(Ok((world, edit, view))) => {
            log::info!("world {world} created");
            let server = origin(&headers, app.addr);
            let link = |token: String| ShareLink { server: server.clone(), world: world.clone(), token }.url();
            let created = Created { edit: link(edit), view: link(view), world };
            (StatusCode::CREATED, axum::Json(created)).into_response()
        }
        Ok(Err(e)) => {
            log::error!("creating a world failed: {e}");
            fail(StatusCode::INTERNAL_SERVER_ERROR, format!("the server could not keep the world: {e}"))
        }
        Err(_) => fail(StatusCode::INTERNAL_SERVER_ERROR, "the server could not keep the world"),
    }
}

async fn pull(State(app): State<App>, Path(id): Path<String>, headers: HeaderMap) -> Response {
    let token = headers.get(header::AUTHORIZATION).and_then(|h| h.to_str().ok()).and_then(|h| h.strip_prefix("Bearer "));
    let (Some(token), true) = (token, is_hex(&id, WORLD_ID_LEN)) else {
        return fail(StatusCode::NOT_FOUND, NO_SUCH_WORLD);
    };
    let (reply, answer) = oneshot::channel();
    match app.registry.request(&id, Request::Pull { token: token.to_string(), reply }).await {
        Ok(()) => match answer.await {
            Ok(Ok(bytes)) => ([(header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response(),
            Ok(Err(why)) => fail(StatusCode::NOT_FOUND, why),
            Err(_) => fail(StatusCode::SERVICE_UNAVAILABLE, WorldError::Closed.to_string()),
        },
        Err(WorldError::NotFound) => fail(StatusCode::NOT_FOUND, NO_SUCH_WORLD),
        Err(e) => fail(StatusCode::SERVICE_UNAVAILABLE, e.to_string()),
    }
}

/// Bytes a connection reads at a time.
const READ_BUFFER: usize = 4096;

async fn live(State(app): State<App>, ws: WebSocketUpgrade) -> Response {
    // A client's messages are small (a drag is a few hundred bytes), and the socket zeroes the
    // free part of its read buffer before each read: at the default 128 KiB that was a sixth of
    // the server's CPU with 64 people sculpting.
    ws.max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .read_buffer_size(READ_BUFFER)
        .on_upgrade(move |socket| live::connection(socket, app.registry, app.limits))
}
