//! The window as a person closes it: under Xvfb, the window manager's close (`WM_DELETE_WINDOW`)
//! on a world with unsaved edits writes them before the process ends — into the world's file,
//! or for an untitled world into the session's autosave that the next start offers.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use x11rb::connection::Connection;
use x11rb::protocol::xproto::{AtomEnum, ClientMessageEvent, ConnectionExt as _, EventMask, Window};

/// An X server of the test's own, stopped when dropped.
struct Xvfb {
    server: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Self {
        // -displayfd: the server picks a free display and prints its number once it listens.
        let mut server = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the window test needs Xvfb (apt-get install xvfb)");
        let mut line = String::new();
        BufReader::new(server.stdout.take().expect("piped")).read_line(&mut line).expect("Xvfb says its display");
        Self { server, display: format!(":{}", line.trim()) }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

/// The top-level window called `title`, once it is there.
fn find_window(conn: &impl Connection, root: Window, title: &str) -> Option<Window> {
    let children = conn.query_tree(root).ok()?.reply().ok()?.children;
    children.into_iter().find(|&w| {
        let name = conn.get_property(false, w, AtomEnum::WM_NAME, AtomEnum::ANY, 0, 64).ok().and_then(|c| c.reply().ok());
        name.is_some_and(|n| n.value == title.as_bytes())
    })
}

/// Runs the window with `args` until it is up, closes it as a window manager does, and waits
/// for the process to end; returns its stderr.
fn open_and_close(x: &Xvfb, home: &Path, args: &[&str]) -> String {
    let mut strata = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(args)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .env("HOME", home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("RUST_LOG", "warn")
        .stderr(Stdio::piped())
        .spawn()
        .expect("strata runs");
    let (conn, screen) = x11rb::connect(Some(&x.display)).expect("connects to Xvfb");
    let root = conn.setup().roots[screen].root;
    let started = Instant::now();
    let window = loop {
        if let Some(w) = find_window(&conn, root, "Strata") {
            break w;
        }
        if let Ok(Some(status)) = strata.try_wait() {
            panic!("the window ended before it opened ({status})");
        }
        assert!(started.elapsed() < Duration::from_secs(90), "the window never opened");
        std::thread::sleep(Duration::from_millis(100));
    };
    // A few frames first, as a person would see before closing.
    std::thread::sleep(Duration::from_secs(2));
    let atom = |name: &[u8]| conn.intern_atom(false, name).expect("asks").reply().expect("an atom").atom;
    let (protocols, delete) = (atom(b"WM_PROTOCOLS"), atom(b"WM_DELETE_WINDOW"));
    let close = ClientMessageEvent::new(32, window, protocols, [delete, x11rb::CURRENT_TIME, 0, 0, 0]);
    conn.send_event(false, window, EventMask::NO_EVENT, close).expect("sends");
    conn.flush().expect("flushes");
    let closed = Instant::now();
    let status = loop {
        if let Some(status) = strata.try_wait().expect("waits") {
            break status;
        }
        assert!(closed.elapsed() < Duration::from_secs(60), "the window did not close");
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    if let Some(mut e) = strata.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    assert!(status.success(), "the window ended with {status}: {stderr}");
    stderr
}

fn strata(args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_strata")).args(args).env("RUST_LOG", "warn").output().expect("strata runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null)
}

/// What a world file holds, bit for bit (`world info`'s digest of every edited sample).
fn edits_digest(path: &Path) -> String {
    let info = strata(&["world", "info", path.to_str().expect("a UTF-8 path"), "--json"]);
    assert!(info["edited_chunks"].as_u64().is_some_and(|n| n > 0), "{info}");
    info["edits_sha256"].as_str().expect("a digest").to_string()
}

#[test]
fn closing_the_window_writes_its_unsaved_edits_first() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("window");
    let _ = std::fs::remove_dir_all(&dir);
    let untitled_folder = dir.join("data/strata");
    std::fs::create_dir_all(&untitled_folder).expect("temp dir");
    let strokes = dir.join("dig.json");
    std::fs::write(&strokes, r#"[{"mode": "dig", "centre": [0, 20, 0], "radius": 8, "strength": 4, "steps": 3}]"#).expect("writes");
    let edited = dir.join("edited.strata");
    strata(&["edit", edited.to_str().unwrap(), "--edits", strokes.to_str().unwrap(), "--density", "sphere:radius=20"]);
    let digest = edits_digest(&edited);
    let x = Xvfb::start();

    // An autosave that another session left, opened: its edits belong to cave.strata, which
    // does not hold them yet. Closing saves them there, and the autosave is then redundant.
    let autosave = dir.join("cave.autosave-1-1.strata");
    std::fs::copy(&edited, &autosave).expect("copies");
    open_and_close(&x, &dir, &["--world", autosave.to_str().unwrap()]);
    assert_eq!(edits_digest(&dir.join("cave.strata")), digest, "the world's file holds every edit");
    assert!(!autosave.exists(), "once saved, the autosave it came from goes");

    // An untitled world's autosave, opened and closed: it is kept as this session's own
    // autosave, which the next start offers (the one it came from stays: no world's file holds
    // its edits yet).
    let untitled = untitled_folder.join("untitled.autosave-1-1.strata");
    std::fs::copy(&edited, &untitled).expect("copies");
    open_and_close(&x, &dir, &["--world", untitled.to_str().unwrap()]);
    // (eframe keeps the panel's settings, app.ron, beside them.)
    let kept: Vec<_> = std::fs::read_dir(&untitled_folder)
        .expect("lists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "strata"))
        .collect();
    assert_eq!(kept.len(), 2, "{kept:?}");
    let own: Vec<_> = kept.iter().filter(|p| **p != untitled).collect();
    assert_eq!(own.len(), 1, "this session's autosave has a name of its own: {kept:?}");
    assert_eq!(edits_digest(own[0]), digest);
}
