//! Shared worlds through a real `strata serve` process on a free loopback port: two people's
//! strokes reach both and a pulled world is the server's order replayed; a server killed with
//! SIGKILL twenty times loses no acknowledged stroke and applies each once; view links watch but
//! cannot edit; and hostile messages get a sentence or a close while the server serves on. On
//! PostgreSQL (the cluster the test script starts) the same: killed ten times, nothing
//! acknowledged is lost; two servers on one database serve one world to people on either (a
//! stroke through one reaches the other's client within a second) and, killed by turns while
//! both stream, lose nothing acknowledged and apply each stroke once; and a world migrated
//! SQLite → PostgreSQL → SQLite pulls byte for byte the same.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};
use strata_core::density::params::DensityParams;
use strata_core::edit::brush::{Brush, BrushMode, BrushShape};
use strata_core::edit::script::ScriptedStroke;
use strata_core::edit::store::ChunkPatch;
use strata_core::material::Material;
use strata_core::rng::Xorshift;
use strata_core::save::format;
use strata_core::share::authority::{Authority, Edit};
use strata_core::share::link::ShareLink;
use strata_core::share::protocol::{self, Access, ClientMessage, EditId, MAX_CLIENT_MESSAGE, PROTOCOL_VERSION, ServerMessage};
use strata_server::client::{self, LiveClient};
use strata_server::db::{Db, DbPlace};

fn temp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("serve").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A `strata serve` process on one loopback port, which can be killed and started again there.
struct Server {
    child: Child,
    /// `--db`: a SQLite file or a PostgreSQL URL.
    db: String,
    port: u16,
    /// What it printed on stderr, echoed as it comes.
    stderr: Arc<std::sync::Mutex<String>>,
}

/// The `strata` binary with these arguments, logging warnings only.
fn strata(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_strata"));
    command.args(args).env("RUST_LOG", "warn");
    command
}

/// Runs `strata` to its end: its status and output.
fn run_strata(args: &[&str]) -> std::process::Output {
    strata(args).output().expect("strata runs")
}

/// A free port, chosen once, so that a restarted server is where its clients look.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port").port()
}

/// An empty PostgreSQL database of this test's own, on the cluster the test script starts
/// (`STRATA_TEST_POSTGRES`). Without one the test fails: it never skips.
fn fresh_postgres(name: &str) -> String {
    let admin = std::env::var("STRATA_TEST_POSTGRES")
        .expect("the PostgreSQL tests need STRATA_TEST_POSTGRES: scripts/test.sh starts a throwaway cluster and sets it");
    let mut client = postgres::Client::connect(&admin, postgres::NoTls).expect("the test cluster answers");
    let db = format!("strata_serve_{name}_{}", std::process::id());
    client.batch_execute(&format!("DROP DATABASE IF EXISTS {db}")).expect("drops");
    client.batch_execute(&format!("CREATE DATABASE {db}")).expect("creates");
    let (cluster, _) = admin.rsplit_once('/').expect("a URL with a database name");
    format!("{cluster}/{db}")
}

impl Server {
    fn start(dir: &Path) -> Self {
        Self::on(dir.join("worlds.sqlite").to_str().expect("utf-8").to_string(), free_port())
    }

    fn on(db: String, port: u16) -> Self {
        let mut child = strata(&["serve", "--db", &db, "--addr", &format!("127.0.0.1:{port}")])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("strata serve starts");
        let stderr = Arc::new(std::sync::Mutex::new(String::new()));
        let (kept, from) = (stderr.clone(), child.stderr.take().expect("stderr"));
        std::thread::spawn(move || {
            for line in BufReader::new(from).lines().map_while(Result::ok) {
                eprintln!("strata serve: {line}");
                kept.lock().map(|mut k| k.push_str(&(line + "\n"))).ok();
            }
        });
        let mut first = String::new();
        BufReader::new(child.stdout.take().expect("stdout")).read_line(&mut first).expect("its first line");
        assert_eq!(first.trim(), format!("strata serve: listening on http://127.0.0.1:{port}"), "the first line is the address");
        Self { child, db, port, stderr }
    }

    /// Whether any of its threads panicked so far.
    fn panicked(&self) -> bool {
        self.said("panicked")
    }

    /// Whether it has printed this on stderr so far.
    fn said(&self, what: &str) -> bool {
        self.stderr.lock().is_ok_and(|s| s.contains(what))
    }

    fn url(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    /// SIGKILL, then the same database on the same port.
    fn kill_and_restart(&mut self) {
        self.child.kill().expect("SIGKILL");
        let _ = self.child.wait();
        *self = Self::on(self.db.clone(), self.port);
    }

    fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn params() -> DensityParams {
    DensityParams::terrain(7).with_derived()
}

/// A new world pushed to the server: its edit and view links.
fn push(server: &Server) -> (ShareLink, ShareLink) {
    let world = format::new_world(params(), Brush::default());
    let created = client::push(&server.url(), &format::encode(&world.header, []).expect("encodes")).expect("pushes");
    (ShareLink::parse(&created.edit).expect("edit link"), ShareLink::parse(&created.view).expect("view link"))
}

fn stroke(mode: BrushMode, centre: [f64; 3], radius: f32) -> ScriptedStroke {
    ScriptedStroke {
        mode,
        shape: BrushShape::Sphere,
        centre,
        radius,
        strength: 1.5,
        steps: 1,
        normal: None,
        material: Material::Rock,
        falloff: 0.5,
    }
}

/// Strokes scattered over a few chunks near the surface, every mode.
fn strokes(n: usize, seed: u64) -> Vec<ScriptedStroke> {
    let mut rng = Xorshift::new(seed);
    let modes = [BrushMode::Dig, BrushMode::Raise, BrushMode::Smooth, BrushMode::Paint, BrushMode::Flatten];
    (0..n).map(|i| stroke(modes[i % modes.len()], [rng.range(-20.0, 40.0), rng.range(30.0, 50.0), rng.range(-20.0, 40.0)], 4.0)).collect()
}

/// A pulled world's chunks.
fn pulled(link: &ShareLink) -> (u64, BTreeMap<[i32; 3], ChunkPatch>) {
    let world = format::decode(&client::pull(link).expect("pulls")).expect("a valid world file");
    (world.revision.expect("a pulled world has a revision"), world.chunks.into_iter().map(|(c, p)| (c.0.to_array(), p)).collect())
}

/// A distinct id for the replay's `i`th stroke.
fn nth(i: usize) -> EditId {
    let mut id = [0; 16];
    id[..8].copy_from_slice(&(i as u64).to_le_bytes());
    EditId(id)
}

fn chunks_of(a: &mut Authority) -> BTreeMap<[i32; 3], ChunkPatch> {
    a.chunks().into_iter().map(|(c, p)| (c.0.to_array(), p.clone())).collect()
}

#[test]
fn two_peoples_interleaved_strokes_reach_both_and_the_pulled_world_is_the_servers_order_replayed() {
    let server = Server::start(&temp("two"));
    let (link, _) = push(&server);
    let mut a = LiveClient::connect(&link, "Ann", None).expect("Ann connects");
    let mut b = LiveClient::connect(&link, "Bo", None).expect("Bo connects");
    assert_eq!((a.access, b.access), (Access::Edit, Access::Edit));
    let all = strokes(24, 3);
    let mut sent: BTreeMap<EditId, ScriptedStroke> = BTreeMap::new();
    // Ann and Bo send by turns without waiting, so their strokes meet in the server's queue.
    for (i, s) in all.iter().enumerate() {
        let id = client::edit_id().expect("random");
        sent.insert(id, s.clone());
        let who = if i % 2 == 0 { &mut a } else { &mut b };
        who.edit(id, Edit::Stroke(s.clone())).expect("sends");
    }
    let mut order: BTreeMap<u64, EditId> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while (a.revision < 24 || b.revision < 24 || order.len() < 24) && Instant::now() < deadline {
        for who in [&mut a, &mut b] {
            if let Some(ServerMessage::Ack { id, revision }) = who.receive(Some(Duration::from_millis(20))).expect("stays connected") {
                assert!(order.insert(revision, id).is_none(), "each revision is one stroke");
            }
        }
    }
    assert_eq!((a.revision, b.revision, order.len()), (24, 24, 24), "both saw every stroke, each acknowledged once");
    assert_eq!(a.chunks, b.chunks, "Ann's world and Bo's are the same bits");
    let (revision, world) = pulled(&link);
    assert_eq!(revision, 24);
    assert_eq!(world, a.chunks, "the pulled world is what the clients hold");
    let mut replay = Authority::new(params(), 0, [], []);
    for id in order.values() {
        replay.apply(*id, &Edit::Stroke(sent[id].clone()));
    }
    assert_eq!(world, chunks_of(&mut replay), "the world is the strokes replayed in the server's order");
    assert!(!world.is_empty());
}

#[test]
fn a_server_killed_twenty_times_keeps_every_acknowledged_stroke_and_applies_each_once() {
    let dir = temp("kill");
    killed(Server::start(&dir), &dir, 20);
}

#[test]
fn a_server_on_postgres_killed_ten_times_keeps_every_acknowledged_stroke_and_applies_each_once() {
    let dir = temp("kill-postgres");
    killed(Server::on(fresh_postgres("kill"), free_port()), &dir, 10);
}

/// A `strata edit` process streaming strokes through one link, one at a time, each acknowledged
/// before the next, reconnecting through restarts.
struct Editor {
    child: Child,
    /// `(K, R)` of each `stroke K of N committed as revision R` it printed, in order.
    acks: Arc<std::sync::Mutex<Vec<(usize, usize)>>>,
    reader: std::thread::JoinHandle<()>,
}

/// Writes strokes as a `strata edit` script; returns them as it reads them back (a centre in
/// JSON may come back a bit away from the `f64` it was written from).
fn script(strokes: &[ScriptedStroke], path: &Path) -> Vec<ScriptedStroke> {
    let json: Vec<serde_json::Value> = strokes
        .iter()
        .map(|s| serde_json::json!({ "mode": s.mode, "centre": s.centre, "radius": s.radius, "strength": s.strength, "material": s.material }))
        .collect();
    let text = serde_json::to_string(&json).expect("json");
    std::fs::write(path, &text).expect("writes the strokes");
    serde_json::from_str(&text).expect("reads back")
}

impl Editor {
    /// `strata edit` on the script at `script` (see [`script`]).
    fn start(link: &ShareLink, script: &Path) -> Self {
        let mut child = strata(&["edit", &link.url(), "--edits", script.to_str().expect("utf-8")])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("strata edit starts");
        let acks = Arc::new(std::sync::Mutex::new(Vec::new()));
        let (kept, stdout) = (acks.clone(), child.stdout.take().expect("stdout"));
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Some(rest) = line.strip_prefix("stroke ") {
                    let words: Vec<&str> = rest.split(' ').collect();
                    let (k, r): (usize, usize) = (words[0].parse().expect("K"), words[6].parse().expect("R"));
                    kept.lock().expect("acks").push((k, r));
                }
            }
        });
        Self { child, acks, reader }
    }

    /// How many of its strokes are acknowledged so far.
    fn acked(&self) -> usize {
        self.acks.lock().expect("acks").len()
    }

    /// Waits for it to end: whether it succeeded, and its acknowledgements.
    fn finish(mut self) -> (bool, Vec<(usize, usize)>) {
        let status = self.child.wait().expect("strata edit ends");
        self.reader.join().expect("its lines were read");
        let acks = self.acks.lock().expect("acks").clone();
        (status.success(), acks)
    }
}

/// `strata edit` streams strokes to `server`, which is SIGKILLed `times` times at random moments
/// and restarted: every acknowledged stroke is in the world after each restart, each once.
fn killed(mut server: Server, dir: &Path, times: usize) {
    let (link, _) = push(&server);
    let path = dir.join("strokes.json");
    let all = script(&strokes(400, 11), &path);
    let editor = Editor::start(&link, &path);
    let mut replay = Authority::new(params(), 0, [], []);
    let mut rng = Xorshift::new(5);
    let mut kills = 0;
    while kills < times {
        std::thread::sleep(Duration::from_millis(rng.range(60.0, 300.0) as u64));
        let before = editor.acked();
        assert!(before < all.len(), "kill {} came after the editor had finished: the test needs more strokes", kills + 1);
        server.kill_and_restart();
        kills += 1;
        let (revision, world) = pulled(&link);
        assert!(revision as usize >= before, "kill {kills}: {before} strokes were acknowledged, the world has {revision}");
        for (i, s) in all.iter().enumerate().take(revision as usize).skip(replay.revision() as usize) {
            replay.apply(nth(i), &Edit::Stroke(s.clone()));
        }
        assert_eq!(world, chunks_of(&mut replay), "kill {kills}: the world at revision {revision} is its first {revision} strokes");
        eprintln!("kill {kills}: {before} strokes acknowledged before it, {revision} in the world after it");
    }
    let (finished, acks) = editor.finish();
    assert!(finished, "strata edit finished through {kills} restarts");
    for (k, r) in acks {
        assert_eq!(k, r, "stroke {k} became revision {r}: a stroke was applied twice or lost");
    }
    let (revision, world) = pulled(&link);
    assert_eq!(revision as usize, all.len(), "every stroke exactly once");
    for (i, s) in all.iter().enumerate().skip(replay.revision() as usize) {
        replay.apply(nth(i), &Edit::Stroke(s.clone()));
    }
    assert_eq!(world, chunks_of(&mut replay));
}

/// Two `strata serve` processes on one fresh PostgreSQL database, and a new world's edit link
/// through each.
fn two_servers(name: &str) -> ([Server; 2], [ShareLink; 2]) {
    let db = fresh_postgres(name);
    let servers = [Server::on(db.clone(), free_port()), Server::on(db, free_port())];
    let (through_a, _) = push(&servers[0]);
    let through_b = ShareLink { server: servers[1].url(), ..through_a.clone() };
    (servers, [through_a, through_b])
}

#[test]
fn a_stroke_through_one_server_reaches_a_client_of_the_other_within_a_second_and_both_pull_the_same_world() {
    let (servers, links) = two_servers("two_servers");
    let mut ann = LiveClient::connect(&links[0], "Ann", None).expect("Ann connects to server A");
    let mut bo = LiveClient::connect(&links[1], "Bo", None).expect("Bo connects to server B");
    let all = strokes(16, 17);
    let mut slowest = Duration::ZERO;
    for (i, s) in all.iter().enumerate() {
        // By turns through either server, each on the other's ground too.
        let (from, to) = if i % 2 == 0 { (&mut ann, &mut bo) } else { (&mut bo, &mut ann) };
        let revision = i as u64 + 1;
        let sent = Instant::now();
        from.edit(client::edit_id().expect("random"), Edit::Stroke(s.clone())).expect("sends");
        while to.revision < revision && sent.elapsed() < Duration::from_secs(5) {
            to.receive(Some(Duration::from_millis(5))).expect("stays connected");
        }
        let took = sent.elapsed();
        assert_eq!(to.revision, revision, "stroke {i} reached the client of the other server");
        assert!(took < Duration::from_secs(1), "stroke {i} took {took:?} to reach the client of the other server");
        slowest = slowest.max(took);
        while from.revision < revision {
            from.receive(Some(Duration::from_secs(5))).expect("stays connected");
        }
    }
    eprintln!("the slowest of {} strokes reached the other server's client in {slowest:?}", all.len());
    assert_eq!(ann.chunks, bo.chunks, "Ann's world and Bo's are the same bits");
    let (from_a, from_b) = (client::pull(&links[0]).expect("pulls"), client::pull(&links[1]).expect("pulls"));
    assert_eq!(from_a, from_b, "pulled from either server, the world is the same bytes");
    let (revision, world) = pulled(&links[1]);
    assert_eq!((revision, &world), (all.len() as u64, &ann.chunks));
    assert!(servers.iter().all(|s| !s.panicked()), "no thread of either server panicked");
}

#[test]
fn two_servers_killed_by_turns_ten_times_while_both_stream_lose_no_acknowledged_stroke_and_apply_each_once() {
    let dir = temp("kill-two-servers");
    let (mut servers, links) = two_servers("kill_two");
    let paths = [0, 1].map(|i| dir.join(format!("strokes-{i}.json")));
    let scripts = [0, 1].map(|i| script(&strokes(STROKES_EACH, 21 + i as u64), &paths[i]));
    let editors = [0, 1].map(|i| Editor::start(&links[i], &paths[i]));
    let mut rng = Xorshift::new(9);
    for kill in 1..=10 {
        std::thread::sleep(Duration::from_millis(rng.range(60.0, 300.0) as u64));
        let before: usize = editors.iter().map(Editor::acked).sum();
        assert!(
            editors.iter().all(|e| e.acked() < STROKES_EACH),
            "kill {kill} came after an editor had finished: the test needs more strokes"
        );
        let (victim, other) = (kill % 2, 1 - kill % 2);
        // A server that wrote a revision another had written would fail its commit and close
        // the world; its people would resend, so only its log would tell.
        assert!(!servers[victim].said("a commit failed"), "kill {kill}: no commit failed before it");
        servers[victim].child.kill().expect("SIGKILL");
        let _ = servers[victim].child.wait();
        // The other server has the world alone: its editor's strokes go on being committed.
        let (mark, down) = (editors[other].acked(), Instant::now());
        while editors[other].acked() == mark && down.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(5));
        }
        let (alone, took) = (editors[other].acked() - mark, down.elapsed());
        assert!(alone > 0, "kill {kill}: the other server committed nothing in 5 s with the first server dead");
        std::thread::sleep(Duration::from_millis(200));
        let (db, port) = (servers[victim].db.clone(), servers[victim].port);
        servers[victim] = Server::on(db, port);
        let (revision, _) = pulled(&links[victim]);
        assert!(revision as usize >= before, "kill {kill}: {before} strokes were acknowledged, the world has {revision}");
        eprintln!(
            "kill {kill} (server {victim}): {before} acknowledged before it, the other server's next in {took:?}, {revision} in the world after it"
        );
    }
    for (i, editor) in editors.into_iter().enumerate() {
        let (finished, acks) = editor.finish();
        assert!(finished, "editor {i} finished through the kills");
        assert!(acks.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 < w[1].1), "editor {i}'s acknowledgements came in order");
    }
    let (from_a, from_b) = (client::pull(&links[0]).expect("pulls"), client::pull(&links[1]).expect("pulls"));
    assert_eq!(from_a, from_b, "pulled from either server, the world is the same bytes");
    let (revision, world) = pulled(&links[0]);
    assert_eq!(revision as usize, 2 * STROKES_EACH, "every stroke of both once");
    // The log: each editor's strokes once each, in its order, and the world is the log replayed.
    let url = &servers[0].db;
    let log = Db::open(&DbPlace::Postgres(url.clone())).and_then(|mut db| db.edits(&links[0].world)).expect("reads the log");
    let mut replay = Authority::new(params(), 0, [], []);
    let mut through = [Vec::new(), Vec::new()];
    for (i, logged) in log.iter().enumerate() {
        assert_eq!(logged.revision, i as u64 + 1);
        let edit = protocol::decode_logged(&logged.edit).expect("a logged edit");
        let Edit::Stroke(stroke) = &edit else { panic!("revision {} is not a stroke", logged.revision) };
        let from = scripts.iter().position(|s| s.contains(stroke)).expect("every logged stroke was sent");
        through[from].push(stroke.clone());
        replay.apply(logged.id, &edit);
    }
    assert_eq!(through, scripts, "each editor's strokes are in the log once each, in its order");
    assert_eq!(world, chunks_of(&mut replay), "the world is its log replayed");
    assert!(servers.iter().all(|s| !s.panicked() && !s.said("a commit failed")), "no thread panicked and no commit failed");
}

/// Strokes each editor streams in the two-server test: enough to outlast ten kills.
const STROKES_EACH: usize = 600;

#[test]
fn a_view_link_watches_but_cannot_edit() {
    let server = Server::start(&temp("view"));
    let (edit, view) = push(&server);
    let mut watcher = LiveClient::connect(&view, "Cy", None).expect("a view link connects");
    assert_eq!(watcher.access, Access::View);
    let id = client::edit_id().expect("random");
    watcher.edit(id, Edit::Stroke(stroke(BrushMode::Dig, [0.0, 40.0, 0.0], 6.0))).expect("sends");
    let refusal = loop {
        match watcher.receive(Some(Duration::from_secs(10))).expect("stays connected") {
            Some(ServerMessage::Refused { id: r, why }) if r == id => break why,
            Some(_) => {}
            None => panic!("no answer to a view link's stroke"),
        }
    };
    assert!(refusal.contains("view link"), "{refusal}");
    // What an editor does reaches the watcher.
    let mut editor = LiveClient::connect(&edit, "Di", None).expect("connects");
    editor.edit(client::edit_id().expect("random"), Edit::Stroke(stroke(BrushMode::Dig, [0.0, 40.0, 0.0], 6.0))).expect("sends");
    let deadline = Instant::now() + Duration::from_secs(30);
    while watcher.revision < 1 && Instant::now() < deadline {
        watcher.receive(Some(Duration::from_millis(50))).expect("stays connected");
    }
    assert_eq!(watcher.revision, 1);
    assert!(!watcher.chunks.is_empty());
    assert_eq!(pulled(&view).0, 1, "a view link can pull");
    // The command line says so in one sentence and exits 2.
    let script = temp("view-cli").join("s.json");
    std::fs::write(&script, r#"[{"mode": "dig", "centre": [0, 40, 0], "radius": 6}]"#).expect("writes");
    let o = run_strata(&["edit", &view.url(), "--edits", script.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("strata: error: this is a view link"), "{}", String::from_utf8_lossy(&o.stderr));
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

fn raw(server: &Server) -> Socket {
    let (socket, _) = tungstenite::connect(format!("ws://127.0.0.1:{}/api/live", server.port)).expect("connects");
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(Duration::from_secs(15))).expect("timeout");
    }
    socket
}

fn hello(link: &ShareLink, version: u16) -> Vec<u8> {
    protocol::encode(&ClientMessage::Hello {
        version,
        world: link.world.clone(),
        token: link.token.clone(),
        name: "Eve".into(),
        since: None,
    })
}

/// Reads until the server's `Error` (its sentence) or the end of the connection (None).
fn error_or_close(socket: &mut Socket) -> Option<String> {
    loop {
        match socket.read() {
            Ok(tungstenite::Message::Binary(b)) => {
                if let Ok(ServerMessage::Error { why, .. }) = protocol::decode_server(&b) {
                    return Some(why);
                }
            }
            Ok(tungstenite::Message::Close(_)) | Err(_) => return None,
            Ok(_) => {}
        }
    }
}

#[test]
fn hostile_messages_get_a_sentence_or_a_close_and_the_server_serves_on() {
    let mut server = Server::start(&temp("hostile"));
    let (link, _) = push(&server);
    let wrong_key = ShareLink { token: "0".repeat(32), ..link.clone() };
    let wrong_world = ShareLink { world: "0".repeat(16), ..link.clone() };
    let good_hello = hello(&link, PROTOCOL_VERSION);
    let valid =
        protocol::encode(&ClientMessage::Edit { id: EditId([4; 16]), edit: Edit::Stroke(stroke(BrushMode::Dig, [0.0, 40.0, 0.0], 6.0)) });
    let nan = protocol::encode(&ClientMessage::Edit {
        id: EditId([1; 16]),
        edit: Edit::Stroke(stroke(BrushMode::Dig, [f64::NAN, 0.0, 0.0], 6.0)),
    });
    let far =
        protocol::encode(&ClientMessage::Edit { id: EditId([2; 16]), edit: Edit::Stroke(stroke(BrushMode::Dig, [0.0, 1e9, 0.0], 6.0)) });
    let huge_radius =
        protocol::encode(&ClientMessage::Edit { id: EditId([3; 16]), edit: Edit::Stroke(stroke(BrushMode::Dig, [0.0, 0.0, 0.0], 1e6)) });
    // (what is sent first, what follows a good Hello, the words the sentence must have)
    let first_messages: Vec<(&str, Vec<u8>, &str)> = vec![
        ("garbage", b"\xff\xfe garbage".to_vec(), "not a Strata message"),
        ("truncated hello", good_hello[..good_hello.len() / 2].to_vec(), "not a Strata message"),
        ("a stroke before hello", valid, "the first message must be Hello"),
        ("wrong version", hello(&link, PROTOCOL_VERSION + 1), "protocol"),
        ("wrong world", hello(&wrong_world, PROTOCOL_VERSION), "no world with this id and key"),
        ("wrong key", hello(&wrong_key, PROTOCOL_VERSION), "no world with this id and key"),
    ];
    for (what, bytes, expected) in first_messages {
        let mut s = raw(&server);
        s.send(tungstenite::Message::Binary(bytes.into())).expect("sends");
        let why = error_or_close(&mut s).unwrap_or_else(|| panic!("{what}: closed without a sentence"));
        assert!(why.contains(expected), "{what}: {why}");
    }
    let mut text = raw(&server);
    text.send(tungstenite::Message::Text("hello".into())).expect("sends");
    assert!(error_or_close(&mut text).is_some_and(|w| w.contains("binary")));
    let after_hello: Vec<(&str, Vec<u8>, &str)> = vec![
        ("a NaN centre", nan, "a centre within"),
        ("a centre far out", far, "a centre within"),
        ("a huge radius", huge_radius, "a radius from"),
        ("hello twice", good_hello.clone(), "Hello came twice"),
        ("stray bytes", [good_hello.as_slice(), &[0, 0]].concat(), "not a Strata message"),
    ];
    for (what, bytes, expected) in after_hello {
        let mut s = raw(&server);
        s.send(tungstenite::Message::Binary(good_hello.clone().into())).expect("sends");
        s.send(tungstenite::Message::Binary(bytes.into())).expect("sends");
        let why = error_or_close(&mut s).unwrap_or_else(|| panic!("{what}: closed without a sentence"));
        assert!(why.contains(expected), "{what}: {why}");
    }
    // A message past the size limit closes the connection.
    let mut s = raw(&server);
    s.send(tungstenite::Message::Binary(good_hello.clone().into())).expect("sends");
    let _ = s.send(tungstenite::Message::Binary(vec![0u8; MAX_CLIENT_MESSAGE * 4].into()));
    assert_eq!(error_or_close(&mut s), None, "an oversized message closes the connection");
    // A flood of valid strokes: past the rate limit each gets a sentence, and the connection lives.
    let mut flood = LiveClient::connect(&link, "Flo", None).expect("connects");
    for _ in 0..1500 {
        flood.edit(client::edit_id().expect("random"), Edit::Stroke(stroke(BrushMode::Raise, [5.0, 40.0, 5.0], 2.0))).expect("sends");
    }
    // By id: a connection that fell behind is caught up and sent its recent acknowledgements
    // again, so one may come twice.
    let (mut acked, mut refused) = (std::collections::HashSet::new(), std::collections::HashSet::new());
    while acked.len() + refused.len() < 1500 {
        match flood.receive(Some(Duration::from_secs(30))).expect("the flooding connection stays open") {
            Some(ServerMessage::Ack { id, .. }) => {
                acked.insert(id);
            }
            Some(ServerMessage::Refused { id, why }) => {
                assert!(why.contains("too many edits"), "{why}");
                refused.insert(id);
            }
            Some(_) => {}
            None => panic!("no answer after {} acks and {} refusals", acked.len(), refused.len()),
        }
    }
    let (acks, refusals) = (acked.len(), refused.len());
    assert!(acks >= 1 && refusals >= 1 && acked.is_disjoint(&refused), "{acks} acknowledged, {refusals} refused");
    // HTTP: a damaged world, a missing or wrong key, a bad id: one sentence each.
    let url = server.url();
    let created = client::push(&url, b"not a world");
    assert!(created.as_ref().is_err_and(|e| e.to_string().contains("cannot be shared: it is not a Strata world")), "{created:?}");
    for bad in [&wrong_key, &wrong_world, &ShareLink { world: "zz".into(), ..link.clone() }] {
        let e = client::pull(bad).expect_err("refused").to_string();
        assert!(e.contains("no world with this id and key"), "{e}");
    }
    // Still serving: a good client edits and the world has every acknowledged stroke.
    assert!(server.alive(), "the server survived");
    let mut good = LiveClient::connect(&link, "Gus", None).expect("connects after all that");
    let id = client::edit_id().expect("random");
    good.edit(id, Edit::Stroke(stroke(BrushMode::Dig, [0.0, 40.0, 0.0], 5.0))).expect("sends");
    loop {
        match good.receive(Some(Duration::from_secs(30))).expect("connected") {
            Some(ServerMessage::Ack { id: a, revision }) if a == id => {
                assert_eq!(revision as usize, acks + 1);
                break;
            }
            Some(_) => {}
            None => panic!("no acknowledgement"),
        }
    }
    assert_eq!(pulled(&link).0 as usize, acks + 1);
}

#[test]
fn the_command_line_pushes_and_pulls_worlds_and_names_bad_links() {
    let dir = temp("cli");
    let server = Server::start(&dir);
    let world = dir.join("w.strata");
    let file = format::new_world(params(), Brush::default());
    std::fs::write(&world, format::encode(&file.header, []).expect("encodes")).expect("writes");
    let o = run_strata(&["world", "push", world.to_str().expect("utf-8"), "--server", &server.url(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let links: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let edit = links["edit"].as_str().expect("an edit link");
    assert!(ShareLink::parse(edit).is_ok() && ShareLink::parse(links["view"].as_str().expect("a view link")).is_ok());
    assert_eq!(links["world"].as_str(), Some(ShareLink::parse(edit).expect("parses").world.as_str()));
    let out = dir.join("pulled.strata");
    let o = run_strata(&["world", "pull", edit, "--out", out.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_strata(&["world", "info", out.to_str().expect("utf-8"), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(info["revision"], 0);
    let unreachable = "http://127.0.0.1:1/#world=0123456789abcdef&key=00112233445566778899aabbccddeeff";
    let cases: &[(&[&str], i32, &str)] = &[
        (&["world", "pull", "w.strata", "--out", "x.strata"], 2, "is not a shared world's link: it does not start with http://"),
        (&["world", "pull", "http://h/#world=12", "--out", "x.strata"], 2, "no `#world=…&key=…` part"),
        (&["world", "push", world.to_str().expect("utf-8"), "--server", "ftp://h"], 2, "expected http://HOST:PORT"),
        (&["world", "push", "missing.strata", "--server", &server.url()], 2, "missing.strata"),
        (&["world", "pull", unreachable, "--out", "x.strata"], 1, "cannot reach the server"),
        (&["edit", unreachable, "--edits", "missing.json"], 2, "missing.json"),
        (&["serve", "--addr", "nowhere"], 2, "`--addr nowhere` is not valid"),
        (&["serve", "--max-brush-steps", "0", "--addr", "127.0.0.1:0"], 2, "`--max-brush-steps` must be from 1 to 100000"),
        (&["serve", "--max-brush-steps", "NaN", "--addr", "127.0.0.1:0"], 2, "`--max-brush-steps` must be from 1 to 100000"),
        (&["serve", "--web", "/nonexistent", "--addr", "127.0.0.1:0"], 2, "has no index.html"),
    ];
    for (args, code, expected) in cases {
        let o = run_strata(args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {stderr}");
        assert!(stderr.contains(expected) && stderr.lines().count() == 1, "{args:?}: {stderr}");
    }
}

#[test]
fn a_world_migrated_from_sqlite_to_postgres_and_back_pulls_byte_for_byte_the_same() {
    let dir = temp("migrate");
    let sqlite = dir.join("worlds.sqlite").to_str().expect("utf-8").to_string();
    let (link, original) = {
        let server = Server::on(sqlite.clone(), free_port());
        let (link, _) = push(&server);
        let mut ann = LiveClient::connect(&link, "Ann", None).expect("connects");
        for s in strokes(12, 17) {
            ann.edit(client::edit_id().expect("random"), Edit::Stroke(s)).expect("sends");
        }
        let deadline = Instant::now() + Duration::from_secs(60);
        while ann.revision < 12 && Instant::now() < deadline {
            ann.receive(Some(Duration::from_millis(20))).expect("stays connected");
        }
        assert_eq!(ann.revision, 12);
        (link.clone(), client::pull(&link).expect("pulls"))
    };
    // Served from each database in turn, the same link (on that server's address) pulls the same bytes.
    let pull_from = |db: &str| {
        let server = Server::on(db.to_string(), free_port());
        client::pull(&ShareLink { server: server.url(), ..link.clone() }).expect("pulls")
    };
    let postgres = fresh_postgres("migrate");
    let migrate = |from: &str, to: &str| run_strata(&["world", "migrate", "--from", from, "--to", to]);
    let o = migrate(&sqlite, &postgres);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("copied 1 worlds"), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(pull_from(&postgres) == original, "pulled from PostgreSQL, the world is the same bytes");
    let back = dir.join("back.sqlite").to_str().expect("utf-8").to_string();
    let o = migrate(&postgres, &back);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(pull_from(&back) == original, "and back in SQLite, the same bytes again");
    // A world the target has already is never overwritten.
    let o = migrate(&sqlite, &postgres);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("already: nothing was copied") && stderr.lines().count() == 1, "{stderr}");
    let o = migrate(&sqlite, "postgres://nobody@127.0.0.1:1/none");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("cannot open the database `postgres://nobody@127.0.0.1:1/none`"), "{stderr}");
}

/// A PostgreSQL cluster of one test's own (`scripts/postgres.sh`), to stop and start under a
/// running server; removed when dropped.
struct Cluster {
    dir: PathBuf,
    url: String,
}

impl Cluster {
    fn script(what: &str, dir: &Path) -> String {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/postgres.sh");
        let o = Command::new(script).args([what, dir.to_str().expect("utf-8")]).output().expect("postgres.sh runs");
        assert!(o.status.success(), "postgres.sh {what}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    }

    fn start(dir: PathBuf) -> Self {
        let url = Self::script("start", &dir);
        Self { dir, url }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        Self::script("stop", &self.dir);
    }
}

#[test]
fn a_database_restarted_under_running_servers_loses_nothing_acknowledged_and_both_recover() {
    let dir = temp("restart-postgres");
    let cluster = Cluster::start(dir.join("cluster"));
    let server = Server::on(cluster.url.clone(), free_port());
    let other = Server::on(cluster.url.clone(), free_port());
    let (link, _) = push(&server);
    let mut ann = LiveClient::connect(&link, "Ann", None).expect("connects");
    let ack = |client: &mut LiveClient, id: EditId| loop {
        match client.receive(Some(Duration::from_secs(30))) {
            Ok(Some(ServerMessage::Ack { id: a, revision })) if a == id => return Ok(revision),
            Ok(Some(ServerMessage::Error { why, .. })) => return Err(why),
            Ok(Some(_)) => {}
            Ok(None) => return Err("no answer in 30 s".to_string()),
            Err(e) => return Err(e.to_string()),
        }
    };
    let first = client::edit_id().expect("random");
    ann.edit(first, Edit::Stroke(stroke(BrushMode::Dig, [0.0, 40.0, 0.0], 5.0))).expect("sends");
    assert_eq!(ack(&mut ann, first), Ok(1));
    // The database goes away: the next stroke is not acknowledged, and the server says why.
    Cluster::script("pause", &cluster.dir);
    let second = client::edit_id().expect("random");
    ann.edit(second, Edit::Stroke(stroke(BrushMode::Raise, [8.0, 40.0, 0.0], 5.0))).expect("sends");
    let why = ack(&mut ann, second).expect_err("nothing is acknowledged that is not committed");
    assert!(why.contains("could not save the last edits"), "{why}");
    // While it is away, joining says so in one sentence; the server itself runs on.
    let refused = LiveClient::connect(&link, "Bo", None).map(|_| ()).expect_err("no world to join");
    assert!(refused.to_string().contains("cannot read this world"), "{refused}");
    Cluster::script("resume", &cluster.dir);
    // Back: reconnected, the resent stroke is applied once, after the first.
    let mut ann = LiveClient::connect(&link, "Ann", None).expect("reconnects");
    ann.edit(second, Edit::Stroke(stroke(BrushMode::Raise, [8.0, 40.0, 0.0], 5.0))).expect("resends");
    assert_eq!(ack(&mut ann, second), Ok(2));
    let (revision, world) = pulled(&link);
    assert_eq!(revision, 2);
    assert!(!world.is_empty());
    // A second server on the database heard nothing while it was away; it listens again, and
    // what comes through the first reaches its people.
    let mut bo = LiveClient::connect(&ShareLink { server: other.url(), ..link.clone() }, "Bo", None).expect("Bo connects");
    assert_eq!(bo.revision, 2);
    let third = client::edit_id().expect("random");
    ann.edit(third, Edit::Stroke(stroke(BrushMode::Dig, [16.0, 40.0, 0.0], 5.0))).expect("sends");
    assert_eq!(ack(&mut ann, third), Ok(3));
    let sent = Instant::now();
    while bo.revision < 3 && sent.elapsed() < Duration::from_secs(15) {
        bo.receive(Some(Duration::from_millis(20))).expect("Bo stays connected");
    }
    assert_eq!(bo.revision, 3, "a stroke through the first server reached the second's client after the restart");
    assert_eq!(bo.chunks, pulled(&link).1);
    assert!(other.said("notices of other servers' edits stopped"), "the second server said so");
    assert!(!server.panicked() && !other.panicked(), "no thread of either server panicked");
}
