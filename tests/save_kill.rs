//! A save killed at any instant leaves the previous save openable: a child process saves two
//! worlds in turn over one path, as fast as it can, and is killed with SIGKILL at random moments,
//! sixty times; after every kill the file opens and is one of the two worlds, byte for byte. The
//! child saves either with `write_atomic` itself or through `FileSave`, the write thread the
//! window's saves and autosaves go through, so a kill also lands while that thread writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use strata::density::params::DensityParams;
use strata::edit::brush::Brush;
use strata::edit::store::{ChunkPatch, EditStore};
use strata::save::Snapshot;
use strata::save::file::{read, temporary_path, write_atomic};
use strata::save::format::CameraPose;
use strata::world::chunk::ChunkCoord;
use strata_core::save::file::FileSave;

const CHILD: &str = "STRATA_SAVE_KILL_CHILD";
/// How the child saves: [`Writer::name`].
const WRITER: &str = "STRATA_SAVE_KILL_WRITER";

/// What the child saves with.
#[derive(Clone, Copy, Debug)]
enum Writer {
    /// `write_atomic` on the child's main thread.
    Atomic,
    /// `FileSave::start(..).wait()`: the write on a thread of its own, as the window saves.
    Thread,
}

impl Writer {
    fn name(self) -> &'static str {
        match self {
            Self::Atomic => "atomic",
            Self::Thread => "thread",
        }
    }

    fn save(self, path: &Path, bytes: &[u8]) -> bool {
        match self {
            Self::Atomic => write_atomic(path, bytes).is_ok(),
            Self::Thread => FileSave::start(path.to_path_buf(), bytes.to_vec()).wait().is_ok(),
        }
    }
}

/// A world of `n` edited chunks (about 6 KB each), distinct for each `seed`.
fn world(seed: u32, n: i32) -> Vec<u8> {
    let params = DensityParams::terrain(seed);
    let store = EditStore::from_chunks((0..n).map(|i| {
        let c = ChunkCoord::new(i % 8, 0, i / 8);
        let generated = params.chunk_field(ChunkCoord::new(0, 0, 0));
        let mut edited = generated.clone();
        for s in edited.iter_mut().skip(500 + i as usize * 37).take(1500) {
            *s -= 2.5;
        }
        (c, ChunkPatch::diff(&edited, &generated))
    }));
    let camera = CameraPose { position: [f64::from(seed), 40.0, 0.0], yaw: 0.0, pitch: 0.0 };
    Snapshot::new(&params, &store, camera, Brush::default()).encode().expect("encodes")
}

/// The two worlds' bytes, kept beside the file the child saves to.
fn sources(path: &Path) -> [PathBuf; 2] {
    [path.with_extension("a"), path.with_extension("b")]
}

/// The child: saves the two worlds in turn until it is killed.
#[test]
fn child_saves_until_killed() {
    let Some(path) = std::env::var_os(CHILD) else { return };
    let path = PathBuf::from(path);
    let named = std::env::var(WRITER).unwrap_or_default();
    let writer = [Writer::Atomic, Writer::Thread].into_iter().find(|w| w.name() == named).expect("the parent names the writer");
    let worlds = sources(&path).map(|p| std::fs::read(p).expect("the worlds to save"));
    for i in 0.. {
        if !writer.save(&path, &worlds[i % 2]) {
            std::process::exit(3);
        }
    }
}

fn spawn_child(path: &Path, writer: Writer) -> std::process::Child {
    Command::new(std::env::current_exe().expect("the test binary"))
        .args(["--exact", "child_saves_until_killed", "--nocapture", "--test-threads", "1"])
        .env(CHILD, path)
        .env(WRITER, writer.name())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the child starts")
}

#[test]
fn a_save_killed_at_any_moment_leaves_the_previous_one_openable() {
    kill_while_saving(Writer::Atomic);
}

#[test]
fn a_save_on_the_window_s_write_thread_killed_at_any_moment_leaves_the_previous_one_openable() {
    kill_while_saving(Writer::Thread);
}

/// Sixty kills of a child saving with `writer`; after each, the file is one of the two worlds.
fn kill_while_saving(writer: Writer) {
    if std::env::var_os(CHILD).is_some() {
        return;
    }
    // A folder per writer: the two tests run at once.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("save-kill-{}", writer.name()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("killed.strata");
    let worlds = [world(1, 48), world(2, 48)];
    for (source, bytes) in sources(&path).iter().zip(&worlds) {
        std::fs::write(source, bytes).expect("writes");
    }
    write_atomic(&path, &worlds[0]).expect("the first save");
    let mut rng = strata_core::rng::Xorshift::new(0x2545_f491_4f6c_dd1d);
    let mut saw_second = 0;
    for kill in 0..60 {
        let mut child = spawn_child(&path, writer);
        // Let it start (the test harness takes a few milliseconds) and save for a random while.
        let state = rng.next_u64();
        std::thread::sleep(Duration::from_millis(15 + state % 50) + Duration::from_micros(state % 997));
        child.kill().expect("SIGKILL");
        child.wait().expect("the child ends");
        let bytes = std::fs::read(&path).expect("the world file is there");
        let which = worlds.iter().position(|w| *w == bytes);
        assert!(which.is_some(), "{writer:?} kill {kill}: the file is neither world ({} bytes)", bytes.len());
        read(&path).unwrap_or_else(|e| panic!("{writer:?} kill {kill}: {e}"));
        saw_second += usize::from(which == Some(1));
    }
    // The child did save between kills (otherwise the test proves nothing).
    assert!(saw_second > 0, "the {writer:?} child never finished a save");
    // A temporary file may be left by a kill; the next save replaces it.
    write_atomic(&path, &worlds[0]).expect("saves again");
    assert!(!temporary_path(&path).exists());
    let _ = std::fs::remove_dir_all(&dir);
}
