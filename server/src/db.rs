//! The embedded store: one SQLite file in WAL mode with `synchronous=FULL`, so a commit that
//! returned is on disk. The schema has a version (`PRAGMA user_version`) and migrations; a
//! database from a newer server is refused, never changed.
//!
//! - `worlds`: a world's header (a world file without chunks), its revision and the hashes of
//!   its two tokens;
//! - `chunks`: each edited chunk's exact patch and the revision of its last change;
//! - `edits`: the edit log, one row per applied edit in the server's order, with its author, the
//!   id its client gave it (unique per world, so a resend is recognised after a restart) and the
//!   protocol version its bytes are in.

use rusqlite::{Connection, OptionalExtension, params};
use std::path::Path;
use std::time::Duration;
use strata_core::edit::store::ChunkPatch;
use strata_core::share::protocol::EditId;
use strata_core::world::chunk::ChunkCoord;

/// Each migration takes the schema from its index to the next version.
const MIGRATIONS: &[&str] = &[
    "
    CREATE TABLE worlds (
        id TEXT PRIMARY KEY,
        header BLOB NOT NULL,
        revision INTEGER NOT NULL,
        edit_hash BLOB NOT NULL,
        view_hash BLOB NOT NULL,
        created INTEGER NOT NULL
    );
    CREATE TABLE chunks (
        world TEXT NOT NULL REFERENCES worlds(id),
        x INTEGER NOT NULL, y INTEGER NOT NULL, z INTEGER NOT NULL,
        revision INTEGER NOT NULL,
        patch BLOB NOT NULL,
        PRIMARY KEY (world, x, y, z)
    ) WITHOUT ROWID;
    CREATE TABLE edits (
        world TEXT NOT NULL REFERENCES worlds(id),
        revision INTEGER NOT NULL,
        author TEXT NOT NULL,
        edit_id BLOB NOT NULL,
        edit BLOB NOT NULL,
        PRIMARY KEY (world, revision),
        UNIQUE (world, edit_id)
    ) WITHOUT ROWID;
",
    "
    ALTER TABLE edits ADD COLUMN protocol INTEGER NOT NULL DEFAULT 1;
",
];

/// The schema version this server writes.
pub const SCHEMA_VERSION: usize = MIGRATIONS.len();

#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error("the database says: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("the database was written by a newer Strata server (schema {0}; this one knows up to {SCHEMA_VERSION})")]
    Newer(usize),
    #[error("the database holds a damaged row: {0}")]
    Damaged(String),
}

/// A world's row.
#[derive(Debug)]
pub struct WorldRow {
    pub header: Vec<u8>,
    pub revision: u64,
    pub edit_hash: Vec<u8>,
    pub view_hash: Vec<u8>,
}

/// One edit as the log keeps it.
#[derive(Debug, Clone)]
pub struct LoggedEdit {
    pub revision: u64,
    pub author: String,
    pub id: EditId,
    /// The edit in postcard (`share::authority::Edit`), as protocol `protocol` writes it.
    pub edit: Vec<u8>,
    pub protocol: u16,
}

/// What one tick commits for one world.
#[derive(Debug, Default)]
pub struct Tick {
    pub revision: u64,
    pub edits: Vec<LoggedEdit>,
    /// Each chunk's final patch in the tick (unchanged: the row goes).
    pub chunks: Vec<(ChunkCoord, u64, ChunkPatch)>,
}

#[derive(Debug)]
pub struct Db(Connection);

impl Db {
    /// Opens (or creates) the database and brings its schema up to date.
    pub fn open(path: &Path) -> Result<Self, DbError> {
        let conn = Connection::open(path)?;
        conn.busy_timeout(Duration::from_secs(10))?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        let mut db = Self(conn);
        db.migrate()?;
        Ok(db)
    }

    fn migrate(&mut self) -> Result<(), DbError> {
        let tx = self.0.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
        let version: i64 = tx.pragma_query_value(None, "user_version", |r| r.get(0))?;
        let version = usize::try_from(version).unwrap_or(usize::MAX);
        if version > SCHEMA_VERSION {
            return Err(DbError::Newer(version));
        }
        for migration in &MIGRATIONS[version..] {
            tx.execute_batch(migration)?;
        }
        tx.pragma_update(None, "user_version", SCHEMA_VERSION as i64)?;
        tx.commit()?;
        Ok(())
    }

    /// A new world at revision 0 with the chunks of the file it came from, in one transaction.
    pub fn create_world(&mut self, id: &str, row: &WorldRow, chunks: &[(ChunkCoord, ChunkPatch)]) -> Result<(), DbError> {
        let tx = self.0.transaction()?;
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() as i64);
        tx.execute(
            "INSERT INTO worlds (id, header, revision, edit_hash, view_hash, created) VALUES (?1, ?2, 0, ?3, ?4, ?5)",
            params![id, row.header, row.edit_hash, row.view_hash, now],
        )?;
        {
            let mut insert = tx.prepare("INSERT INTO chunks (world, x, y, z, revision, patch) VALUES (?1, ?2, ?3, ?4, 0, ?5)")?;
            for (c, patch) in chunks {
                insert.execute(params![id, c.0.x, c.0.y, c.0.z, patch.as_bytes()])?;
            }
        }
        tx.commit()?;
        Ok(())
    }

    pub fn world(&self, id: &str) -> Result<Option<WorldRow>, DbError> {
        Ok(self
            .0
            .query_row("SELECT header, revision, edit_hash, view_hash FROM worlds WHERE id = ?1", [id], |r| {
                Ok(WorldRow { header: r.get(0)?, revision: r.get::<_, i64>(1)? as u64, edit_hash: r.get(2)?, view_hash: r.get(3)? })
            })
            .optional()?)
    }

    /// Every edited chunk of a world: coordinate, revision of its last change, patch (checked).
    pub fn chunks(&self, world: &str) -> Result<Vec<(ChunkCoord, u64, ChunkPatch)>, DbError> {
        let mut q = self.0.prepare("SELECT x, y, z, revision, patch FROM chunks WHERE world = ?1")?;
        let rows = q.query_map([world], |r| {
            Ok((ChunkCoord::new(r.get(0)?, r.get(1)?, r.get(2)?), r.get::<_, i64>(3)? as u64, ChunkPatch::from_bytes(r.get(4)?)))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (c, revision, patch) = row?;
            patch.check().map_err(|e| DbError::Damaged(format!("chunk {:?} of world {world}: {e}", c.0)))?;
            out.push((c, revision, patch));
        }
        Ok(out)
    }

    /// Every edit id a world has applied, with its revision.
    pub fn edit_ids(&self, world: &str) -> Result<Vec<(EditId, u64)>, DbError> {
        let mut q = self.0.prepare("SELECT edit_id, revision FROM edits WHERE world = ?1")?;
        let rows = q.query_map([world], |r| Ok((r.get::<_, Vec<u8>>(0)?, r.get::<_, i64>(1)? as u64)))?;
        let mut out = Vec::new();
        for row in rows {
            let (id, revision) = row?;
            let id: [u8; 16] = id.try_into().map_err(|_| DbError::Damaged(format!("an edit id of world {world} is not 16 bytes")))?;
            out.push((EditId(id), revision));
        }
        Ok(out)
    }

    /// A world's edit log in order.
    pub fn edits(&self, world: &str) -> Result<Vec<LoggedEdit>, DbError> {
        let mut q = self.0.prepare("SELECT revision, author, edit_id, edit, protocol FROM edits WHERE world = ?1 ORDER BY revision")?;
        let rows = q.query_map([world], |r| {
            Ok((r.get::<_, i64>(0)? as u64, r.get::<_, String>(1)?, r.get::<_, Vec<u8>>(2)?, r.get::<_, Vec<u8>>(3)?, r.get::<_, u16>(4)?))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (revision, author, id, edit, protocol) = row?;
            let id: [u8; 16] = id.try_into().map_err(|_| DbError::Damaged(format!("an edit id of world {world} is not 16 bytes")))?;
            out.push(LoggedEdit { revision, author, id: EditId(id), edit, protocol });
        }
        Ok(out)
    }

    /// One tick of a world: its edits, its chunks' final patches and its new revision, in one
    /// transaction. When this returns Ok the tick is on disk.
    pub fn commit(&mut self, world: &str, tick: &Tick) -> Result<(), DbError> {
        let tx = self.0.transaction()?;
        {
            let mut edit =
                tx.prepare_cached("INSERT INTO edits (world, revision, author, edit_id, edit, protocol) VALUES (?1, ?2, ?3, ?4, ?5, ?6)")?;
            for e in &tick.edits {
                edit.execute(params![world, e.revision as i64, e.author, e.id.0.as_slice(), e.edit, e.protocol])?;
            }
            let mut put = tx.prepare_cached(
                "INSERT INTO chunks (world, x, y, z, revision, patch) VALUES (?1, ?2, ?3, ?4, ?5, ?6)
                 ON CONFLICT (world, x, y, z) DO UPDATE SET revision = excluded.revision, patch = excluded.patch",
            )?;
            let mut remove = tx.prepare_cached("DELETE FROM chunks WHERE world = ?1 AND x = ?2 AND y = ?3 AND z = ?4")?;
            for (c, revision, patch) in &tick.chunks {
                if patch.is_unchanged() {
                    remove.execute(params![world, c.0.x, c.0.y, c.0.z])?;
                } else {
                    put.execute(params![world, c.0.x, c.0.y, c.0.z, *revision as i64, patch.as_bytes()])?;
                }
            }
        }
        tx.execute("UPDATE worlds SET revision = ?2 WHERE id = ?1", params![world, tick.revision as i64])?;
        tx.commit()?;
        Ok(())
    }

    /// Moves the write-ahead log into the database file and empties it, so the file's size is
    /// what the worlds take.
    pub fn checkpoint(&self) -> Result<(), DbError> {
        self.0.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
        Ok(())
    }

    /// Bytes of the database file and its write-ahead log.
    pub fn bytes(path: &Path) -> u64 {
        let wal = path.with_extension(format!("{}-wal", path.extension().and_then(|e| e.to_str()).unwrap_or_default()));
        [path.to_path_buf(), wal].iter().filter_map(|p| std::fs::metadata(p).ok()).map(|m| m.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> WorldRow {
        WorldRow { header: vec![1, 2, 3], revision: 0, edit_hash: vec![4; 32], view_hash: vec![5; 32] }
    }

    /// A folder of this test's own and a database path in it that holds nothing yet.
    fn fresh(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
        let dir = std::env::temp_dir().join(format!("strata-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("w.sqlite");
        let _ = std::fs::remove_file(&path);
        (dir, path)
    }

    #[test]
    fn a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema() {
        let (dir, path) = fresh("db");
        let mut db = Db::open(&path).expect("opens");
        db.create_world("w", &row(), &[]).expect("creates");
        let patch = ChunkPatch::diff(&[1.0; 4], &[0.0; 4]);
        let edit = LoggedEdit { revision: 1, author: "Ann".into(), id: EditId([9; 16]), edit: vec![0], protocol: 2 };
        let tick = Tick { revision: 1, edits: vec![edit.clone()], chunks: vec![(ChunkCoord::new(1, 2, 3), 1, patch.clone())] };
        db.commit("w", &tick).expect("commits");
        drop(db);
        let mut db = Db::open(&path).expect("reopens");
        assert_eq!(db.world("w").expect("reads").map(|w| w.revision), Some(1));
        assert_eq!(db.chunks("w").expect("reads"), vec![(ChunkCoord::new(1, 2, 3), 1, patch)]);
        assert_eq!(db.edit_ids("w").expect("reads"), vec![(EditId([9; 16]), 1)]);
        let again = Tick { revision: 2, edits: vec![LoggedEdit { revision: 2, ..edit }], chunks: vec![] };
        assert!(db.commit("w", &again).is_err(), "an edit id is applied once");
        assert_eq!(db.world("w").expect("reads").map(|w| w.revision), Some(1), "a failed tick leaves nothing");
        // A database from a newer server is refused, not changed.
        db.0.pragma_update(None, "user_version", 99).expect("sets");
        drop(db);
        assert!(matches!(Db::open(&path), Err(DbError::Newer(99))));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it() {
        let (dir, path) = fresh("db-migrate");
        {
            let conn = Connection::open(&path).expect("opens");
            conn.execute_batch(MIGRATIONS[0]).expect("the first schema");
            conn.pragma_update(None, "user_version", 1).expect("sets");
            conn.execute("INSERT INTO worlds VALUES ('w', x'01', 1, x'04', x'05', 0)", []).expect("a world");
            conn.execute("INSERT INTO edits VALUES ('w', 1, 'Ann', zeroblob(16), x'00')", []).expect("an edit of protocol 1");
        }
        let mut db = Db::open(&path).expect("migrates");
        let version: i64 = db.0.pragma_query_value(None, "user_version", |r| r.get(0)).expect("reads");
        assert_eq!(version as usize, SCHEMA_VERSION);
        let edit = LoggedEdit { revision: 2, author: "Bo".into(), id: EditId([3; 16]), edit: vec![1], protocol: 2 };
        db.commit("w", &Tick { revision: 2, edits: vec![edit], chunks: vec![] }).expect("commits");
        let log: Vec<(u64, u16)> = db.edits("w").expect("reads").iter().map(|e| (e.revision, e.protocol)).collect();
        assert_eq!(log, vec![(1, 1), (2, 2)]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
