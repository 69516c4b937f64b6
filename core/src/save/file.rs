//! World files on disk (native). A save is atomic: the bytes go to a temporary file in the same
//! folder, are flushed to the disk, and the temporary file is renamed over the old world, so a
//! process killed at any instant leaves the previous save openable. The writing runs on a
//! thread of its own, so the frame that asked for it never waits.

use super::format::{self, FormatError, WorldFile};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// World files larger than this are refused before they are read (a world of a million edited
/// chunks is about 8 GB; this is room for a hundred thousand).
pub const MAX_FILE_BYTES: u64 = 1 << 30;
/// The extension of world files.
pub const EXTENSION: &str = "strata";

#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("`{path}` cannot be opened: {source}")]
    Format { path: String, source: FormatError },
    #[error("`{path}` cannot be read: {reason}")]
    Read { path: String, reason: String },
    #[error("`{path}` is {size} bytes, larger than a world file may be ({MAX_FILE_BYTES} bytes)")]
    TooLarge { path: String, size: u64 },
    #[error("`{path}` cannot be saved: {reason}")]
    Write { path: String, reason: String },
}

/// Reads and checks a world file.
pub fn read(path: &Path) -> Result<WorldFile, FileError> {
    let name = path.display().to_string();
    let read_error = |e: std::io::Error| FileError::Read { path: name.clone(), reason: e.to_string() };
    let size = std::fs::metadata(path).map_err(read_error)?.len();
    if size > MAX_FILE_BYTES {
        return Err(FileError::TooLarge { path: name, size });
    }
    let bytes = std::fs::read(path).map_err(read_error)?;
    format::decode(&bytes).map_err(|source| FileError::Format { path: name, source })
}

/// The temporary file a save of `path` writes first: hidden, in the same folder (a rename
/// across file systems would not be atomic).
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.saving"))
}

/// Writes `bytes` to `path` atomically: temporary file, flushed to disk, renamed over `path`,
/// and the folder flushed so that the rename itself survives a power cut.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let write_error = |e: std::io::Error| FileError::Write { path: path.display().to_string(), reason: e.to_string() };
    let temporary = temporary_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&temporary)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&temporary, path)?;
        let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        // Not every platform can open a folder to flush it; the rename has happened either way.
        if let Ok(dir) = std::fs::File::open(folder) {
            let _ = dir.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result.map_err(write_error)
}

/// A save running on its own thread.
#[derive(Debug)]
pub struct FileSave {
    pub path: PathBuf,
    done: mpsc::Receiver<Result<(), FileError>>,
}

impl FileSave {
    /// Starts writing `bytes` to `path` (atomically, creating its folder if needed).
    pub fn start(path: PathBuf, bytes: Vec<u8>) -> Self {
        let (tx, done) = mpsc::channel();
        let target = path.clone();
        std::thread::spawn(move || {
            let folder = target.parent().filter(|p| !p.as_os_str().is_empty());
            let made = folder.map_or(Ok(()), std::fs::create_dir_all);
            let result = made
                .map_err(|e| FileError::Write { path: target.display().to_string(), reason: e.to_string() })
                .and_then(|()| write_atomic(&target, &bytes));
            let _ = tx.send(result);
        });
        Self { path, done }
    }

    /// The outcome, once the file is in place (or the write failed).
    pub fn poll(&self) -> Option<Result<(), FileError>> {
        match self.done.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => {
                Some(Err(FileError::Write { path: self.path.display().to_string(), reason: "the saving thread stopped".into() }))
            }
        }
    }

    /// Waits for the outcome (the command line, tests).
    pub fn wait(self) -> Result<(), FileError> {
        self.done
            .recv()
            .unwrap_or_else(|_| Err(FileError::Write { path: self.path.display().to_string(), reason: "the saving thread stopped".into() }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_save_goes_first_to_a_hidden_file_beside_the_world() {
        assert_eq!(temporary_path(Path::new("/w/cave.strata")), Path::new("/w/.cave.strata.saving"));
    }

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("strata-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("w.strata");
        write_atomic(&path, b"first").expect("writes");
        write_atomic(&path, b"second").expect("writes");
        assert_eq!(std::fs::read(&path).expect("reads"), b"second");
        assert!(!temporary_path(&path).exists());
        let e = read(&path).expect_err("not a world").to_string();
        assert!(e.contains("w.strata` cannot be opened: it is not a Strata world"), "{e}");
        let missing = read(&dir.join("missing.strata")).expect_err("missing").to_string();
        assert!(missing.contains("missing.strata` cannot be read"), "{missing}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
