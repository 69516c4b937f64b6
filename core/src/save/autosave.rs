//! Autosaves that recover (native). Every session autosaves under a name of its own: a world's
//! beside it (`cave.strata` → `cave.autosave-SESSION.strata`), an untitled world's in the user's
//! data folder (`untitled.autosave-SESSION.strata`). So no session, and no second window,
//! ever writes over an autosave another one left; the next start finds those that hold work the
//! world does not ([`Autosaves::waiting`]) and offers them, and one is only ever moved aside
//! ([`set_aside`]) or, once a save of the world holds all it held, removed.

use super::file::{EXTENSION, FileError};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The autosaves of one session.
#[derive(Clone, Debug, PartialEq)]
pub struct Autosaves {
    /// Where untitled worlds autosave.
    pub folder: PathBuf,
    /// This session's part of its autosaves' names.
    pub session: String,
}

/// An autosave another session left, holding work its world lacks.
#[derive(Clone, Debug, PartialEq)]
pub struct Waiting {
    pub path: PathBuf,
    pub modified: SystemTime,
}

/// The name untitled worlds autosave under.
const UNTITLED: &str = "untitled";

/// When a file was last changed, if it is there.
pub fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The stem of `path`'s file name (`cave` for `/w/cave.strata`).
fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(|| "world".into(), |s| s.to_string_lossy().into_owned())
}

impl Autosaves {
    pub fn new(folder: PathBuf, session: String) -> Self {
        Self { folder, session }
    }

    /// This user's: untitled worlds in the data folder (`$XDG_DATA_HOME/strata`, else
    /// `~/.local/share/strata`), the session named for the second it started and its process.
    pub fn for_this_session() -> Self {
        let data = std::env::var_os("XDG_DATA_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
            .unwrap_or_else(std::env::temp_dir);
        let started = SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        Self::new(data.join("strata"), format!("{started}-{}", std::process::id()))
    }

    /// The folder and stem of `world`'s autosaves (`None`: an untitled world's).
    fn place(&self, world: Option<&Path>) -> (PathBuf, String) {
        match world {
            Some(p) => (p.parent().filter(|f| !f.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf(), stem(p)),
            None => (self.folder.clone(), UNTITLED.into()),
        }
    }

    /// Where this session autosaves `world` (`None`: untitled).
    pub fn path(&self, world: Option<&Path>) -> PathBuf {
        let (folder, stem) = self.place(world);
        folder.join(format!("{stem}.autosave-{}.{EXTENSION}", self.session))
    }

    /// The autosaves other sessions left that hold work `world` lacks, newest first: for a
    /// world, those newer than its file (all of them if it has none); for an untitled one,
    /// every untitled autosave. The older name, `STEM.autosave.strata`, is found too.
    pub fn waiting(&self, world: Option<&Path>) -> Vec<Waiting> {
        let (folder, stem) = self.place(world);
        let since = world.and_then(modified);
        let prefix = format!("{stem}.autosave");
        let suffix = format!(".{EXTENSION}");
        let own = self.path(world);
        let mut found: Vec<Waiting> = std::fs::read_dir(&folder)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                let after = name.strip_prefix(&prefix).and_then(|rest| rest.strip_suffix(&suffix));
                // `cave.autosave.strata` or `cave.autosave-SESSION.strata`, not `cave.autosaved.strata`.
                after.is_some_and(|a| a.is_empty() || a.starts_with('-'))
            })
            .map(|e| e.path())
            .filter(|p| *p != own)
            .filter_map(|path| modified(&path).map(|modified| Waiting { path, modified }))
            .filter(|w| since.is_none_or(|s| w.modified > s))
            .collect();
        found.sort_by_key(|w| std::cmp::Reverse(w.modified));
        found
    }
}

/// Whether `path` is an autosave's (opened, it belongs to the world it was made for, not to
/// itself).
pub fn is_autosave(path: &Path) -> bool {
    stem(path).contains(".autosave")
}

/// The world an autosave belongs to: `cave.strata` beside `cave.autosave-….strata`; `None` for
/// an untitled world's.
pub fn world_of(autosave: &Path) -> Option<PathBuf> {
    let name = stem(autosave);
    let (world, _) = name.split_once(".autosave")?;
    (world != UNTITLED).then(|| autosave.with_file_name(format!("{world}.{EXTENSION}")))
}

/// Moves an autosave aside, keeping every byte: it becomes a world file of its own
/// (`cave.autosave-S.strata` → `cave.recovered-S.strata`), no longer offered. Returns where.
pub fn set_aside(autosave: &Path) -> Result<PathBuf, FileError> {
    let name = stem(autosave);
    let kept = match name.split_once(".autosave") {
        Some((world, session)) => format!("{world}.recovered{session}.{EXTENSION}"),
        None => format!("{name}.recovered.{EXTENSION}"),
    };
    let to = autosave.with_file_name(kept);
    let fail = |reason: String| FileError::Write { path: autosave.display().to_string(), reason };
    if to.exists() {
        return Err(fail(format!("`{}` is there already", to.display())));
    }
    std::fs::rename(autosave, &to).map_err(|e| fail(e.to_string()))?;
    Ok(to)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("strata-autosave-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir
    }

    fn touch(path: &Path, bytes: &[u8], age_seconds: u64) {
        std::fs::write(path, bytes).expect("writes");
        let when = SystemTime::now() - Duration::from_secs(age_seconds);
        std::fs::File::options().write(true).open(path).and_then(|f| f.set_modified(when)).expect("dates");
    }

    #[test]
    fn each_session_autosaves_under_its_own_name() {
        let a = Autosaves::new("/data/strata".into(), "100-1".into());
        let b = Autosaves::new("/data/strata".into(), "100-2".into());
        let world = Path::new("/w/cave.strata");
        assert_eq!(a.path(Some(world)), Path::new("/w/cave.autosave-100-1.strata"));
        assert_ne!(a.path(Some(world)), b.path(Some(world)));
        assert_eq!(a.path(None), Path::new("/data/strata/untitled.autosave-100-1.strata"));
        assert_ne!(a.path(None), b.path(None), "two untitled sessions never share an autosave");
        assert!(is_autosave(&a.path(Some(world))) && is_autosave(&a.path(None)) && !is_autosave(world));
        assert_eq!(world_of(&a.path(Some(world))).as_deref(), Some(world));
        assert_eq!(world_of(Path::new("/w/cave.autosave.strata")).as_deref(), Some(world));
        assert_eq!(world_of(&a.path(None)), None);
    }

    #[test]
    fn autosaves_newer_than_their_world_wait_and_older_ones_do_not() {
        let dir = folder("waiting");
        let world = dir.join("cave.strata");
        touch(&world, b"world", 100);
        touch(&dir.join("cave.autosave.strata"), b"old name, newer", 10);
        touch(&dir.join("cave.autosave-5-5.strata"), b"newest", 1);
        touch(&dir.join("cave.autosave-4-4.strata"), b"stale", 200);
        touch(&dir.join("cavern.autosave-6-6.strata"), b"another world's", 1);
        touch(&dir.join("cave.autosaved.strata"), b"not an autosave", 1);
        let me = Autosaves::new(dir.join("data"), "7-7".into());
        touch(&me.path(Some(&world)), b"mine", 0);
        let waiting: Vec<PathBuf> = me.waiting(Some(&world)).into_iter().map(|w| w.path).collect();
        assert_eq!(waiting, [dir.join("cave.autosave-5-5.strata"), dir.join("cave.autosave.strata")], "newest first, mine left out");
        // A world never saved: every autosave of it waits, the stale one too.
        std::fs::remove_file(&world).expect("removes");
        assert_eq!(me.waiting(Some(&world)).len(), 3);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_untitled_autosave_waits_until_it_is_set_aside_with_its_bytes() {
        let dir = folder("untitled");
        let earlier = Autosaves::new(dir.clone(), "1-1".into());
        let later = Autosaves::new(dir.clone(), "2-2".into());
        touch(&earlier.path(None), b"session one's edits", 5);
        let waiting = later.waiting(None);
        assert_eq!(waiting.len(), 1);
        assert!(earlier.waiting(None).is_empty(), "a session's own autosave does not wait for it");
        let kept = set_aside(&waiting[0].path).expect("sets aside");
        assert_eq!(kept, dir.join("untitled.recovered-1-1.strata"));
        assert_eq!(std::fs::read(&kept).expect("kept"), b"session one's edits");
        assert!(later.waiting(None).is_empty(), "set aside, it is offered no more");
        // Setting aside never writes over a world file already there.
        touch(&earlier.path(None), b"again", 0);
        let e = set_aside(&earlier.path(None)).expect_err("taken").to_string();
        assert!(e.contains("is there already"), "{e}");
        assert_eq!(std::fs::read(&kept).expect("kept"), b"session one's edits");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
