//! `strata bench serve`: headless clients (no GPU) on a real `strata serve` process, each sending
//! a radius-6 dab every 100 ms near a spot of its own (every fourth shares its neighbour's), for
//! a fixed time. Per client count: committed strokes a second, stroke → seen-by-others latency
//! (p50, p99), strokes lost (must be 0), bytes per stroke on the wire and in the database, and
//! the server's memory. `--db postgres://…` runs each count on PostgreSQL as well as on a fresh
//! SQLite file (each run pushes a world of its own there), and `--servers 1,2` with it runs that
//! many servers on the one database, client `i` on server `i mod n`: the latency is then also
//! given for strokes seen by clients of another server than the author's, and the database's
//! own time per stroke (PostgreSQL's `active_time`) says how many servers it would carry.

use super::percentile;
use crate::cli::{BenchArgs, CliError};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Barrier, Mutex};
use std::time::{Duration, Instant};
use strata::density::params::DensityParams;
use strata::edit::brush::{BrushMode, BrushShape};
use strata::edit::script::ScriptedStroke;
use strata::material::Material;
use strata::save::format;
use strata_core::share::authority::Edit;
use strata_core::share::link::ShareLink;
use strata_core::share::protocol::{self, ClientMessage, EditId, ServerMessage};
use strata_server::client::{self, LiveClient};
use strata_server::db::{Db, DbPlace};

const DAB_EVERY: Duration = Duration::from_millis(100);
const RADIUS: f32 = 6.0;
/// How long the clients wait for their last acknowledgements after sending stops.
const DRAIN: Duration = Duration::from_secs(10);

/// A radius-6 dab of one step.
fn dab(centre: [f64; 3], mode: BrushMode) -> ScriptedStroke {
    ScriptedStroke {
        mode,
        shape: BrushShape::Sphere,
        centre,
        radius: RADIUS,
        strength: 1.0,
        steps: 1,
        normal: None,
        material: Material::Auto,
        falloff: 0.5,
    }
}

/// What one client saw.
#[derive(Default)]
struct ClientFigures {
    /// From the first dab on new ground to its acknowledgement.
    first_ms: f64,
    sent: usize,
    acked: usize,
    /// (revision, when this client saw it) for others' strokes.
    seen: Vec<(u64, Instant)>,
    bytes_in: u64,
}

fn failed(why: impl std::fmt::Display) -> CliError {
    CliError::Share(format!("bench serve: {why}"))
}

/// A client's spot: a grid 40 voxels apart on the surface; every fourth client shares the one
/// before it, so some strokes meet in the same chunks.
fn spot(density: &DensityParams, i: usize) -> [f64; 3] {
    let k = if i % 4 == 3 { i - 1 } else { i };
    let (x, z) = (((k % 8) as f64 - 4.0) * 40.0, ((k / 8) as f64 - 4.0) * 40.0);
    let y = density.ground_level(x as f32, z as f32).map_or(0.0, f64::from);
    [x, y, z]
}

fn client_run(
    link: &ShareLink,
    i: usize,
    centre: [f64; 3],
    seconds: f64,
    start: &Barrier,
    sent_at: &Mutex<HashMap<u64, (Instant, usize)>>,
    server: usize,
) -> Result<ClientFigures, CliError> {
    let mut live = LiveClient::connect(link, &format!("bench {i}"), None).map_err(failed)?;
    // The clients share the server's two cores: they count what arrives but do not unpack it,
    // as a browser on its own machine would.
    live.keep_world = false;
    let mut figures = ClientFigures::default();
    // A first dab, acknowledged before the clock starts: it lands on ground the server has not
    // generated yet (a dozen milliseconds of CPU a chunk), which is timed apart.
    let first = Instant::now();
    let id = client::edit_id().map_err(failed)?;
    live.edit(id, Edit::Stroke(dab(centre, BrushMode::Raise))).map_err(failed)?;
    loop {
        match live.receive(Some(DRAIN)).map_err(failed)? {
            Some(ServerMessage::Ack { id: acked, .. }) if acked == id => break,
            Some(ServerMessage::Refused { why, .. }) => return Err(failed(format!("a stroke was refused: {why}"))),
            Some(_) => {}
            None => return Err(failed("the first dab was not acknowledged")),
        }
    }
    figures.first_ms = first.elapsed().as_secs_f64() * 1e3;
    let mut pending: HashMap<EditId, Instant> = HashMap::new();
    start.wait();
    let begin = Instant::now();
    let mut next = begin + DAB_EVERY.mul_f64((i % 10) as f64 / 10.0);
    let mut last_ack = Instant::now();
    loop {
        let now = Instant::now();
        let sending = now.duration_since(begin).as_secs_f64() < seconds;
        if !sending && (pending.is_empty() || last_ack.elapsed() > DRAIN) {
            break;
        }
        if sending && now >= next {
            let mode = if figures.sent % 2 == 0 { BrushMode::Dig } else { BrushMode::Raise };
            let jitter = (figures.sent % 5) as f64 - 2.0;
            let stroke = dab([centre[0] + jitter, centre[1], centre[2] - jitter], mode);
            let id = client::edit_id().map_err(failed)?;
            live.edit(id, Edit::Stroke(stroke)).map_err(failed)?;
            pending.insert(id, Instant::now());
            figures.sent += 1;
            next += DAB_EVERY;
        }
        let wait = if sending { next.saturating_duration_since(Instant::now()) } else { Duration::from_millis(50) };
        match live.receive(Some(wait)).map_err(failed)? {
            Some(ServerMessage::Ack { id, revision }) => {
                if let Some(at) = pending.remove(&id) {
                    figures.acked += 1;
                    last_ack = Instant::now();
                    sent_at.lock().map_err(|_| failed("a client thread failed"))?.insert(revision, (at, server));
                }
            }
            Some(ServerMessage::Update { applied, .. }) => {
                let now = Instant::now();
                figures.seen.extend(applied.iter().filter(|a| a.author != live.you).map(|a| (a.revision, now)));
            }
            Some(ServerMessage::Refused { why, .. }) => return Err(failed(format!("a stroke was refused: {why}"))),
            _ => {}
        }
    }
    figures.bytes_in = live.bytes_in;
    live.close();
    Ok(figures)
}

/// The server's resident memory now and at its peak, in MiB (Linux's /proc).
fn memory_mib(pid: u32) -> (f64, f64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The bytes the worlds take in the database now: a SQLite file (its log checkpointed first),
/// or a PostgreSQL database's size.
fn db_bytes(place: &DbPlace) -> Result<u64, CliError> {
    match place {
        DbPlace::Sqlite(path) => {
            Db::open(place).and_then(|d| d.checkpoint()).map_err(failed)?;
            Ok(Db::bytes(path))
        }
        DbPlace::Postgres(url) => {
            let mut client = postgres::Client::connect(url, postgres::NoTls).map_err(failed)?;
            let size: i64 = client.query_one("SELECT pg_database_size(current_database())", &[]).map_err(failed)?.get(0);
            Ok(size.max(0) as u64)
        }
    }
}

/// A `strata serve` process on a free loopback port, and its address.
fn start_server(db: &str) -> Result<(Child, String), CliError> {
    let exe = std::env::current_exe().map_err(failed)?;
    let mut server = Command::new(exe)
        .args(["serve", "--db", db, "--addr", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .map_err(failed)?;
    let mut first = String::new();
    let read = server
        .stdout
        .take()
        .ok_or_else(|| failed("no server output"))
        .and_then(|out| BufReader::new(out).read_line(&mut first).map_err(failed));
    if let Err(e) = read {
        let _ = server.kill();
        let _ = server.wait();
        return Err(e);
    }
    Ok((server, first.trim().rsplit(' ').next().unwrap_or_default().to_string()))
}

/// Milliseconds PostgreSQL has spent executing statements in the database (its `active_time`);
/// nothing for SQLite, which runs inside the server.
fn db_active_ms(place: &DbPlace) -> Result<Option<f64>, CliError> {
    let DbPlace::Postgres(url) = place else { return Ok(None) };
    let mut client = postgres::Client::connect(url, postgres::NoTls).map_err(failed)?;
    let row = client.query_one("SELECT active_time FROM pg_stat_database WHERE datname = current_database()", &[]).map_err(failed)?;
    Ok(row.get::<_, Option<f64>>(0))
}

fn one_count(
    density: &DensityParams,
    clients: usize,
    servers: usize,
    seconds: f64,
    dir: &Path,
    on: Option<&DbPlace>,
) -> Result<serde_json::Value, CliError> {
    let place = match on {
        Some(place) => place.clone(),
        None => {
            let db = dir.join(format!("bench-{clients}.sqlite"));
            for suffix in ["", "-wal", "-shm"] {
                let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
            }
            DbPlace::Sqlite(db)
        }
    };
    let db_arg = match &place {
        DbPlace::Sqlite(path) => path.display().to_string(),
        DbPlace::Postgres(url) => url.clone(),
    };
    let mut running: Vec<Child> = Vec::new();
    let result = (|| {
        let running = &mut running;
        let mut urls = Vec::new();
        for _ in 0..servers {
            let (child, url) = start_server(&db_arg)?;
            running.push(child);
            urls.push(url);
        }
        let world = format::new_world(*density, Default::default());
        let created = client::push(&urls[0], &format::encode(&world.header, [])?).map_err(failed)?;
        let link = ShareLink::parse(&created.edit).map_err(|e| failed(format!("the server's link {e}")))?;
        let links: Vec<ShareLink> = urls.iter().map(|url| ShareLink { server: url.clone(), ..link.clone() }).collect();
        let db_before = db_bytes(&place)?;
        let start = Arc::new(Barrier::new(clients + 1));
        let sent_at = Arc::new(Mutex::new(HashMap::new()));
        let threads: Vec<_> = (0..clients)
            .map(|i| {
                let (link, start, sent_at, centre) = (links[i % servers].clone(), start.clone(), sent_at.clone(), spot(density, i));
                std::thread::spawn(move || client_run(&link, i, centre, seconds, &start, &sent_at, i % servers))
            })
            .collect();
        start.wait();
        let active_before = db_active_ms(&place)?;
        let mut figures = Vec::new();
        for t in threads {
            figures.push(t.join().map_err(|_| failed("a client thread panicked"))??);
        }
        let memory: Vec<(f64, f64)> = running.iter().map(|s| memory_mib(s.id())).collect();
        let (rss, peak) = memory.iter().fold((0.0, 0.0), |(r, p), (a, b)| (r + a, p + b));
        let sent_at = sent_at.lock().map_err(|_| failed("a client thread failed"))?;
        // Each stroke as seen by each other client, and whether that client was on another server.
        let seen: Vec<(f64, bool)> = figures
            .iter()
            .enumerate()
            .flat_map(|(i, f)| f.seen.iter().map(move |s| (i % servers, s)))
            .filter_map(|(on, (r, t))| sent_at.get(r).map(|(s, from)| (t.duration_since(*s).as_secs_f64() * 1e3, *from != on)))
            .collect();
        let latencies: Vec<f64> = seen.iter().map(|(ms, _)| *ms).collect();
        let across: Vec<f64> = seen.iter().filter(|(_, other)| *other).map(|(ms, _)| *ms).collect();
        let sent: usize = figures.iter().map(|f| f.sent).sum();
        let acked: usize = figures.iter().map(|f| f.acked).sum();
        let pulls = links.iter().map(|l| client::pull(l).map_err(failed)).collect::<Result<Vec<_>, _>>()?;
        if pulls.windows(2).any(|w| w[0] != w[1]) {
            return Err(failed("the servers pulled different worlds"));
        }
        let revision = format::decode(&pulls[0]).map_err(failed)?.revision.unwrap_or_default();
        let bytes_in: u64 = figures.iter().map(|f| f.bytes_in).sum();
        let db_growth = db_bytes(&place)?.saturating_sub(db_before);
        // A connection reports its statistics at most once a second, and at its end: the servers
        // stop before the database's time is read.
        for server in running.iter_mut() {
            let _ = server.kill();
            let _ = server.wait();
        }
        std::thread::sleep(Duration::from_millis(500));
        let active_after = db_active_ms(&place)?;
        let up = protocol::encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(dab([0.0; 3], BrushMode::Dig)) }).len();
        let first: Vec<f64> = figures.iter().map(|f| f.first_ms).collect();
        let per = |n: f64| if acked == 0 { f64::NAN } else { n / acked as f64 };
        let db_ms_per_stroke = active_before.zip(active_after).map(|(a, b)| per(b - a));
        let (engine, engine_name) = match place {
            DbPlace::Postgres(_) => ("postgres", "PostgreSQL"),
            DbPlace::Sqlite(_) => ("sqlite", "SQLite"),
        };
        let value = serde_json::json!({
            "db": engine,
            "servers": servers,
            "clients": clients,
            "seconds": seconds,
            "strokes_sent": sent,
            "strokes_committed": acked,
            "server_revision": revision,
            "committed_per_second": acked as f64 / seconds,
            "seen_by_others_ms_p50": percentile(&latencies, 0.5),
            "seen_by_others_ms_p99": percentile(&latencies, 0.99),
            "seen_across_servers_ms_p50": percentile(&across, 0.5),
            "seen_across_servers_ms_p99": percentile(&across, 0.99),
            "db_ms_per_stroke": db_ms_per_stroke,
            "first_stroke_ack_ms_p50": percentile(&first, 0.5),
            "first_stroke_ack_ms_max": percentile(&first, 1.0),
            "strokes_lost": sent - acked,
            "bytes_per_stroke_up": up,
            "bytes_per_stroke_down_per_client": per(bytes_in as f64 / clients as f64),
            "db_bytes_per_stroke": per(db_growth as f64),
            "server_rss_mib": rss,
            "server_peak_rss_mib": peak,
        });
        let across_text = if servers > 1 {
            format!(" (by another server's clients p50 {:.1} ms, p99 {:.1} ms)", percentile(&across, 0.5), percentile(&across, 0.99))
        } else {
            String::new()
        };
        let db_text = db_ms_per_stroke.map_or(String::new(), |ms| format!(", {ms:.2} ms of database time"));
        println!(
            "  {clients:>3} clients on {servers} server{} on {}: {:>6.1} strokes/s committed, seen by others in p50 {:>6.1} ms, p99 {:>6.1} ms{across_text} (first stroke on new ground acknowledged in p50 {:.0} ms, at worst {:.0}); lost {}; {up} B up and {:.0} B down per stroke, {:.0} B in the database{db_text}; servers {:.0} MiB (peak {:.0})",
            if servers == 1 { "" } else { "s" },
            engine_name,
            acked as f64 / seconds,
            percentile(&latencies, 0.5),
            percentile(&latencies, 0.99),
            percentile(&first, 0.5),
            percentile(&first, 1.0),
            sent - acked,
            per(bytes_in as f64 / clients as f64),
            per(db_growth as f64),
            rss,
            peak
        );
        // Each client's first dab, then the timed ones.
        if revision as usize != acked + clients {
            return Err(failed(format!("the server has {revision} strokes but {} were acknowledged", acked + clients)));
        }
        Ok(value)
    })();
    for mut server in running {
        let _ = server.kill();
        let _ = server.wait();
    }
    result
}

/// A flag's comma-separated counts, each from 1 to `most`.
fn parse_counts(flag: &str, text: &str, most: usize, example: &str) -> Result<Vec<usize>, CliError> {
    text.split(',')
        .map(|c| c.trim().parse::<usize>().ok().filter(|n| (1..=most).contains(n)))
        .collect::<Option<_>>()
        .ok_or_else(|| CliError::Usage(format!("`{flag} {text}` is not valid: expected counts from 1 to {most}, such as {example}")))
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let counts = parse_counts("--clients", &args.clients, 100, "2,16,64")?;
    if !(1.0..=600.0).contains(&args.seconds) {
        return Err(CliError::Usage("`--seconds` must be from 1 to 600".into()));
    }
    let postgres = args.db.as_deref().map(DbPlace::parse);
    if let (Some(db), Some(DbPlace::Sqlite(_))) = (&args.db, &postgres) {
        return Err(CliError::Usage(format!(
            "`--db {db}` is not valid: expected a postgres:// URL (without one, each run has a fresh SQLite file)"
        )));
    }
    let servers = parse_counts("--servers", &args.servers, 8, "1,2")?;
    if postgres.is_none() && servers != [1] {
        return Err(CliError::Usage("`--servers` needs `--db postgres://…`: servers share a world through PostgreSQL".into()));
    }
    let dir = std::env::temp_dir().join(format!("strata-bench-serve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(failed)?;
    println!(
        "bench serve: clients each sending a radius-{RADIUS} dab every {} ms for {} s, through real servers on loopback",
        DAB_EVERY.as_millis(),
        args.seconds
    );
    let mut rows = Vec::new();
    for &n in &counts {
        // With a PostgreSQL database, each count runs on SQLite with one server too, for the
        // ratio in one run.
        rows.push(one_count(density, n, 1, args.seconds, &dir, None)?);
        if let Some(db) = &postgres {
            for &s in &servers {
                rows.push(one_count(density, n, s, args.seconds, &dir, Some(db))?);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "bench": "serve", "dab_every_ms": DAB_EVERY.as_millis() as u64, "radius": RADIUS, "runs": rows })
        );
    }
    Ok(())
}
