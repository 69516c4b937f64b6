//! `strata bench serve`: headless clients (no GPU) on a real `strata serve` process, each sending
//! a radius-6 dab every 100 ms near a spot of its own (every fourth shares its neighbour's), for
//! a fixed time. Per client count: committed strokes a second, stroke → seen-by-others latency
//! (p50, p99), strokes lost (must be 0), bytes per stroke on the wire and in the database, and
//! the server's memory. `--db postgres://…` runs the server on PostgreSQL instead of a fresh
//! SQLite file (each run pushes a world of its own there).

use super::percentile;
use crate::cli::{BenchArgs, CliError};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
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
    sent_at: &Mutex<HashMap<u64, Instant>>,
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
                    sent_at.lock().map_err(|_| failed("a client thread failed"))?.insert(revision, at);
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

fn one_count(
    density: &DensityParams,
    clients: usize,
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
    let exe = std::env::current_exe().map_err(failed)?;
    let mut server = Command::new(exe)
        .args(["serve", "--db", &db_arg, "--addr", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .map_err(failed)?;
    let result = (|| {
        let mut first = String::new();
        BufReader::new(server.stdout.take().ok_or_else(|| failed("no server output"))?).read_line(&mut first).map_err(failed)?;
        let url = first.trim().rsplit(' ').next().unwrap_or_default().to_string();
        let world = format::new_world(*density, Default::default());
        let created = client::push(&url, &format::encode(&world.header, [])?).map_err(failed)?;
        let link = ShareLink::parse(&created.edit).map_err(|e| failed(format!("the server's link {e}")))?;
        let db_before = db_bytes(&place)?;
        let start = Arc::new(Barrier::new(clients + 1));
        let sent_at = Arc::new(Mutex::new(HashMap::new()));
        let threads: Vec<_> = (0..clients)
            .map(|i| {
                let (link, start, sent_at, centre) = (link.clone(), start.clone(), sent_at.clone(), spot(density, i));
                std::thread::spawn(move || client_run(&link, i, centre, seconds, &start, &sent_at))
            })
            .collect();
        start.wait();
        let mut figures = Vec::new();
        for t in threads {
            figures.push(t.join().map_err(|_| failed("a client thread panicked"))??);
        }
        let (rss, peak) = memory_mib(server.id());
        let sent_at = sent_at.lock().map_err(|_| failed("a client thread failed"))?;
        let latencies: Vec<f64> = figures
            .iter()
            .flat_map(|f| &f.seen)
            .filter_map(|(r, t)| sent_at.get(r).map(|s| t.duration_since(*s).as_secs_f64() * 1e3))
            .collect();
        let sent: usize = figures.iter().map(|f| f.sent).sum();
        let acked: usize = figures.iter().map(|f| f.acked).sum();
        let (revision, _) = {
            let bytes = client::pull(&link).map_err(failed)?;
            let w = format::decode(&bytes).map_err(failed)?;
            (w.revision.unwrap_or_default(), w.chunks.len())
        };
        let bytes_in: u64 = figures.iter().map(|f| f.bytes_in).sum();
        let db_growth = db_bytes(&place)?.saturating_sub(db_before);
        let up = protocol::encode(&ClientMessage::Edit { id: EditId([0; 16]), edit: Edit::Stroke(dab([0.0; 3], BrushMode::Dig)) }).len();
        let first: Vec<f64> = figures.iter().map(|f| f.first_ms).collect();
        let per = |n: f64| if acked == 0 { f64::NAN } else { n / acked as f64 };
        let value = serde_json::json!({
            "db": if matches!(place, DbPlace::Postgres(_)) { "postgres" } else { "sqlite" },
            "clients": clients,
            "seconds": seconds,
            "strokes_sent": sent,
            "strokes_committed": acked,
            "server_revision": revision,
            "committed_per_second": acked as f64 / seconds,
            "seen_by_others_ms_p50": percentile(&latencies, 0.5),
            "seen_by_others_ms_p99": percentile(&latencies, 0.99),
            "first_stroke_ack_ms_p50": percentile(&first, 0.5),
            "first_stroke_ack_ms_max": percentile(&first, 1.0),
            "strokes_lost": sent - acked,
            "bytes_per_stroke_up": up,
            "bytes_per_stroke_down_per_client": per(bytes_in as f64 / clients as f64),
            "db_bytes_per_stroke": per(db_growth as f64),
            "server_rss_mib": rss,
            "server_peak_rss_mib": peak,
        });
        println!(
            "  {clients:>3} clients on {}: {:>6.1} strokes/s committed, seen by others in p50 {:>6.1} ms, p99 {:>6.1} ms (first stroke on new ground acknowledged in p50 {:.0} ms, at worst {:.0}); lost {}; {up} B up and {:.0} B down per stroke, {:.0} B in the database; server {:.0} MiB (peak {:.0})",
            if matches!(place, DbPlace::Postgres(_)) { "PostgreSQL" } else { "SQLite" },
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
    let _ = server.kill();
    let _ = server.wait();
    result
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let counts: Vec<usize> = args
        .clients
        .split(',')
        .map(|c| c.trim().parse::<usize>().ok().filter(|n| (1..=100).contains(n)))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            CliError::Usage(format!("`--clients {}` is not valid: expected counts from 1 to 100, such as 2,16,64", args.clients))
        })?;
    if !(1.0..=600.0).contains(&args.seconds) {
        return Err(CliError::Usage("`--seconds` must be from 1 to 600".into()));
    }
    let dir = std::env::temp_dir().join(format!("strata-bench-serve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(failed)?;
    println!(
        "bench serve: clients each sending a radius-{RADIUS} dab every {} ms for {} s, through a real server on loopback",
        DAB_EVERY.as_millis(),
        args.seconds
    );
    let postgres = args.db.as_deref().map(DbPlace::parse);
    if let (Some(db), Some(DbPlace::Sqlite(_))) = (&args.db, &postgres) {
        return Err(CliError::Usage(format!(
            "`--db {db}` is not valid: expected a postgres:// URL (without one, each run has a fresh SQLite file)"
        )));
    }
    let mut rows = Vec::new();
    for &n in &counts {
        // With a PostgreSQL database, each count runs on SQLite too, for the ratio in one run.
        rows.push(one_count(density, n, args.seconds, &dir, None)?);
        if let Some(db) = &postgres {
            rows.push(one_count(density, n, args.seconds, &dir, Some(db))?);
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
