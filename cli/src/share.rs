//! Shared worlds on the command line: `strata serve`, `strata world push` / `pull`, and
//! `strata edit LINK`, which sculpts through the server as a client and keeps going through a
//! server restart.

use crate::cli::CliError;
use crate::strokes;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use strata::edit::script::ScriptedStroke;
use strata::save::file;
use strata_core::share::authority::Edit;
use strata_core::share::link::ShareLink;
use strata_core::share::protocol::{Access, EditId, ServerMessage};
use strata_server::client::{self, ClientError, LiveClient};
use strata_server::db::{Db, DbError, DbPlace};
use strata_server::{Limits, ServeOptions};

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Where the worlds are kept: a SQLite file (made when missing), or a PostgreSQL database
    /// by its URL (`postgres://user@host:port/name`).
    #[arg(long, default_value = "worlds.sqlite")]
    pub db: String,
    /// Where to listen; port 0 picks a free one (the first line printed says which).
    #[arg(long, default_value = "127.0.0.1:8090")]
    pub addr: String,
    /// Also serve the built web app from this folder (`dist/`), so the server is the whole site.
    #[arg(long)]
    pub web: Option<PathBuf>,
    /// The most people in one world at once.
    #[arg(long, default_value_t = Limits::default().peers_per_world)]
    pub max_peers: usize,
    /// The most brush steps one connection may send a second (twice that at once); the rest are
    /// refused.
    #[arg(long, default_value_t = Limits::default().edit_steps_per_second)]
    pub max_brush_steps: f64,
}

/// How long `strata edit LINK` keeps trying to reach a server that went away.
const RECONNECT_FOR: Duration = Duration::from_secs(60);

fn share_error(e: ClientError) -> CliError {
    match e {
        ClientError::Server(why) => CliError::Usage(why),
        other => CliError::Share(other.to_string()),
    }
}

fn link(text: &str) -> Result<ShareLink, CliError> {
    ShareLink::parse(text).map_err(|e| CliError::Usage(format!("the link `{text}` is not a shared world's link: it {e}")))
}

/// `strata serve`.
pub fn serve(args: &ServeArgs) -> Result<(), CliError> {
    let addr: SocketAddr = args
        .addr
        .parse()
        .map_err(|_| CliError::Usage(format!("`--addr {}` is not valid: expected an address such as 127.0.0.1:8090", args.addr)))?;
    if !(1..=10_000).contains(&args.max_peers) {
        return Err(CliError::Usage("`--max-peers` must be from 1 to 10000".into()));
    }
    if !(1.0..=100_000.0).contains(&args.max_brush_steps) {
        return Err(CliError::Usage("`--max-brush-steps` must be from 1 to 100000".into()));
    }
    let limits = Limits { peers_per_world: args.max_peers, edit_steps_per_second: args.max_brush_steps, ..Limits::default() };
    let options = ServeOptions { db: DbPlace::parse(&args.db), addr, web: args.web.clone(), limits };
    strata_server::run(options, |addr| {
        // The first line: tests and scripts read the address (and a port 0's choice) from it.
        println!("strata serve: listening on http://{addr}");
        use std::io::Write;
        let _ = std::io::stdout().flush();
    })
    .map_err(|e| match e {
        strata_server::ServeError::NoWeb(_) | strata_server::ServeError::Listen { .. } | strata_server::ServeError::Db { .. } => {
            CliError::Usage(e.to_string())
        }
        other => CliError::Share(other.to_string()),
    })
}

/// `strata world push`.
pub fn push(path: &Path, server: &str, json: bool) -> Result<(), CliError> {
    if !(server.starts_with("http://") || server.starts_with("https://")) {
        return Err(CliError::Usage(format!("`--server {server}` is not valid: expected http://HOST:PORT")));
    }
    // Read and checked here first, so a bad file is named before anything is sent.
    file::read(path)?;
    let bytes = std::fs::read(path).map_err(|e| file::FileError::Read { path: path.display().to_string(), reason: e.to_string() })?;
    let created = client::push(server, &bytes).map_err(share_error)?;
    if json {
        println!("{}", serde_json::json!({ "world": created.world, "edit": created.edit, "view": created.view }));
    } else {
        println!("shared {} as world {}", path.display(), created.world);
        println!("  edit link (anyone with it can sculpt): {}", created.edit);
        println!("  view link (anyone with it can watch):  {}", created.view);
    }
    Ok(())
}

/// `strata world pull`.
pub fn pull(text: &str, out: &Path) -> Result<(), CliError> {
    let link = link(text)?;
    let bytes = client::pull(&link).map_err(share_error)?;
    let world =
        strata::save::format::decode(&bytes).map_err(|e| CliError::Share(format!("the server sent a world that cannot be opened: {e}")))?;
    file::write_atomic(out, &bytes)?;
    let revision = world.revision.unwrap_or_default();
    println!("wrote {} (world {} at revision {revision}, {} edited chunks)", out.display(), link.world, world.chunks.len());
    Ok(())
}

/// `strata world migrate --from A --to B`: every world of A copied into B exactly, each in one
/// transaction; refused before anything is written if B has any of them already.
pub fn migrate(from: &str, to: &str) -> Result<(), CliError> {
    let (from, to) = (DbPlace::parse(from), DbPlace::parse(to));
    if from == to {
        return Err(CliError::Usage(format!("`--from` and `--to` are the same database ({from})")));
    }
    let open = |place: &DbPlace| Db::open(place).map_err(|e| CliError::Usage(format!("cannot open the database `{place}`: {e}")));
    let (mut source, mut target) = (open(&from)?, open(&to)?);
    let failed = |place: &DbPlace, e: DbError| CliError::Share(format!("the database `{place}` failed: {e}"));
    let ids = source.world_ids().map_err(|e| failed(&from, e))?;
    for id in &ids {
        if target.world(id).map_err(|e| failed(&to, e))?.is_some() {
            return Err(CliError::Usage(format!("`{to}` has a world {id} already: nothing was copied")));
        }
    }
    let (mut chunks, mut edits) = (0, 0);
    for id in &ids {
        let copy = source
            .copy_of(id)
            .map_err(|e| failed(&from, e))?
            .ok_or_else(|| CliError::Share(format!("world {id} went from `{from}` while it was copied")))?;
        (chunks, edits) = (chunks + copy.chunks.len(), edits + copy.edits.len());
        target.insert_copy(id, &copy).map_err(|e| failed(&to, e))?;
    }
    println!("copied {} worlds ({chunks} edited chunks, {edits} logged edits) from {from} to {to}", ids.len());
    Ok(())
}

/// Whether the `strata edit` argument is a link rather than a file.
pub fn is_link(text: &str) -> bool {
    text.starts_with("http://") || text.starts_with("https://")
}

/// `strata edit LINK --edits strokes.json`: each stroke through the server, one at a time, each
/// acknowledged (committed) before the next; through a lost connection or a server restart it
/// reconnects with backoff and resends what was not acknowledged (the server applies it once).
pub fn edit(text: &str, edits: &Path) -> Result<(), CliError> {
    let link = link(text)?;
    let strokes = strokes::load(edits)?;
    let ids = strokes.iter().map(|_| client::edit_id()).collect::<Result<Vec<EditId>, _>>().map_err(share_error)?;
    let mut done = 0;
    let mut revision = 0;
    // Before the server has answered once, an unreachable server is a mistake to report at
    // once; after that, it is a restart to wait out.
    let mut since_contact: Option<Instant> = None;
    let mut backoff = Duration::from_millis(50);
    while done < strokes.len() {
        let contact = since_contact;
        match send_from(&link, &strokes, &ids, &mut done, &mut revision, &mut since_contact) {
            Ok(()) => {}
            Err(e) if e.is_transient() && since_contact.is_some_and(|t| t.elapsed() < RECONNECT_FOR) => {
                // The wait doubles while the server stays away and starts short again after it answered.
                if since_contact != contact {
                    backoff = Duration::from_millis(50);
                }
                eprintln!("strata: reconnecting to {} ({e})", link.server);
                std::thread::sleep(backoff);
                backoff = (backoff * 2).min(Duration::from_secs(1));
            }
            Err(e) => return Err(share_error(e)),
        }
    }
    println!("applied {} strokes to world {} (revision {revision})", strokes.len(), link.world);
    Ok(())
}

/// One connection's worth of `edit`: sends strokes from `done` on until all are acknowledged or
/// the connection fails.
fn send_from(
    link: &ShareLink,
    strokes: &[ScriptedStroke],
    ids: &[EditId],
    done: &mut usize,
    revision: &mut u64,
    contact: &mut Option<Instant>,
) -> Result<(), ClientError> {
    let mut live = LiveClient::connect(link, "strata edit", None)?;
    *contact = Some(Instant::now());
    if live.access == Access::View {
        live.close();
        return Err(ClientError::Server("this is a view link: it can watch the world but not edit it (ask for the edit link)".into()));
    }
    while *done < strokes.len() {
        let id = ids[*done];
        live.edit(id, Edit::Stroke(strokes[*done].clone()))?;
        loop {
            match live.receive(Some(Duration::from_secs(30)))? {
                Some(ServerMessage::Ack { id: acked, revision: r }) if acked == id => {
                    *contact = Some(Instant::now());
                    *done += 1;
                    *revision = r;
                    println!("stroke {} of {} committed as revision {r}", *done, strokes.len());
                    break;
                }
                Some(ServerMessage::Refused { id: refused, why }) if refused == id => {
                    if why.contains("too many edits") {
                        // The server's rate limit: wait a moment and send it again.
                        std::thread::sleep(Duration::from_millis(100));
                        live.edit(id, Edit::Stroke(strokes[*done].clone()))?;
                        continue;
                    }
                    return Err(ClientError::Server(format!("stroke {} was refused: {why}", *done + 1)));
                }
                Some(_) => {}
                None => return Err(ClientError::Lost("no acknowledgement in 30 seconds".into())),
            }
        }
    }
    live.close();
    Ok(())
}
