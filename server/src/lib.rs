//! `strata serve`: a server that keeps shared worlds. HTTP and a live WebSocket (axum on tokio)
//! in front, one task per open world applying everyone's edits in one order with the CPU
//! authority (`strata_core::share`), SQLite (or PostgreSQL) underneath. It links no GPU code.
//!
//! - `db`: the schema, its migrations and the one transaction per tick;
//! - `world`: a world's task, its ticks, catch-ups and broadcasts;
//! - `live`: one WebSocket connection, its checks and limits;
//! - `notices`: what other servers on the same PostgreSQL database committed;
//! - `http`: the routes;
//! - `token`: capability tokens.

pub mod client;
pub mod db;
pub mod http;
pub mod live;
pub mod notices;
pub mod token;
pub mod world;

use std::net::SocketAddr;
use std::path::PathBuf;

/// The limits that keep a server alive whatever its clients send.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Connections in one world at once.
    pub peers_per_world: usize,
    /// Messages waiting for one connection; past that it is sent a catch-up instead.
    pub outbox: usize,
    /// Brush steps one connection may send a second (twice that at once).
    pub edit_steps_per_second: f64,
    /// Presence updates of one person passed on a second.
    pub presence_per_second: f64,
    /// The largest world file that can be pushed.
    pub max_world_bytes: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self { peers_per_world: 100, outbox: 256, edit_steps_per_second: 200.0, presence_per_second: 5.0, max_world_bytes: 256 << 20 }
    }
}

#[derive(Debug)]
pub struct ServeOptions {
    pub db: db::DbPlace,
    pub addr: SocketAddr,
    /// The built web app to serve at `/`.
    pub web: Option<PathBuf>,
    pub limits: Limits,
}

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("cannot open the database `{path}`: {reason}")]
    Db { path: String, reason: String },
    #[error("cannot listen on {addr}: {reason}")]
    Listen { addr: SocketAddr, reason: String },
    #[error("the web app folder `{0}` has no index.html (build it first: scripts/serve.sh does)")]
    NoWeb(String),
    #[error("the server stopped: {0}")]
    Io(#[from] std::io::Error),
}

/// Runs the server until it is interrupted (Ctrl-C or SIGTERM). `listening` is told the address
/// once the port is open, before any request is taken.
pub fn run(options: ServeOptions, listening: impl FnOnce(SocketAddr)) -> Result<(), ServeError> {
    if let Some(web) = &options.web
        && !web.join("index.html").is_file()
    {
        return Err(ServeError::NoWeb(web.display().to_string()));
    }
    // Opening the database here creates it and runs its migrations, so a bad path is one sentence
    // before the port opens.
    db::Db::open(&options.db).map_err(|e| ServeError::Db { path: options.db.to_string(), reason: e.to_string() })?;
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(options.addr)
            .await
            .map_err(|e| ServeError::Listen { addr: options.addr, reason: e.to_string() })?;
        let addr = listener.local_addr()?;
        let registry = world::Registry::new(options.db.clone(), options.limits);
        if let db::DbPlace::Postgres(url) = options.db {
            notices::listen(url, registry.clone(), tokio::runtime::Handle::current())?;
        }
        let app = http::App { registry, limits: options.limits, addr };
        listening(addr);
        axum::serve(listener, http::router(app, options.web)).with_graceful_shutdown(interrupted()).await?;
        Ok(())
    })
}

async fn interrupted() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term = match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(term) => term,
            Err(_) => return std::future::pending().await,
        };
        tokio::select! {
            _ = ctrl_c => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
}
