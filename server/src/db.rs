//! Where the worlds are kept: one SQLite file (the default: WAL mode with `synchronous=FULL`,
//! so a commit that returned is on disk), or a PostgreSQL database (`postgres://…`), the same
//! schema in both. The schema has a version and migrations; a database from a newer server is
//! refused, never changed.
//!
//! - `worlds`: a world's header (a world file without chunks), its revision and the hashes of
//!   its two tokens;
//! - `chunks`: each edited chunk's exact patch and the revision of its last change (a chunk
//!   undone to its generation keeps its row, with an unchanged patch, so a server reading what
//!   changed after a revision sees it go back);
//! - `edits`: the edit log, one row per applied edit in the server's order, with its author, the
//!   id its client gave it (unique per world, so a resend is recognised after a restart) and the
//!   protocol version its bytes are in.
//!
//! The statements are written once for both engines where their SQL agrees (`$1…` numbered in
//! the order they first appear, which SQLite binds positionally too); a tick on PostgreSQL is a
//! few array statements (`UNNEST`), not one round trip per chunk.
//!
//! Several servers may share one PostgreSQL database. A tick locks its world's row (`FOR
//! UPDATE`), so one server at a time orders a world's edits; under that lock it first reads what
//! the others committed since its own revision ([`Newer`]), and its commit tells them with a
//! `NOTIFY` on [`CHANNEL`] (payload: world and revision).

use rusqlite::{Connection, OptionalExtension, params};
use std::path::{Path, PathBuf};
use std::time::Duration;
use strata_core::edit::store::ChunkPatch;
use strata_core::share::protocol::EditId;
use strata_core::world::chunk::ChunkCoord;

/// Each migration takes the schema from its index to the next version (SQLite).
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
    "
    CREATE INDEX chunks_by_revision ON chunks (world, revision);
",
];

/// The same migrations for PostgreSQL: its types, the same tables.
const PG_MIGRATIONS: [&str; MIGRATIONS.len()] = [
    "
    CREATE TABLE worlds (
        id TEXT PRIMARY KEY,
        header BYTEA NOT NULL,
        revision BIGINT NOT NULL,
        edit_hash BYTEA NOT NULL,
        view_hash BYTEA NOT NULL,
        created BIGINT NOT NULL
    );
    CREATE TABLE chunks (
        world TEXT NOT NULL REFERENCES worlds(id),
        x INTEGER NOT NULL, y INTEGER NOT NULL, z INTEGER NOT NULL,
        revision BIGINT NOT NULL,
        patch BYTEA NOT NULL,
        PRIMARY KEY (world, x, y, z)
    );
    CREATE TABLE edits (
        world TEXT NOT NULL REFERENCES worlds(id),
        revision BIGINT NOT NULL,
        author TEXT NOT NULL,
        edit_id BYTEA NOT NULL,
        edit BYTEA NOT NULL,
        PRIMARY KEY (world, revision),
        UNIQUE (world, edit_id)
    );
",
    "
    ALTER TABLE edits ADD COLUMN protocol INTEGER NOT NULL DEFAULT 1;
",
    "
    CREATE INDEX chunks_by_revision ON chunks (world, revision);
    -- Patches are compressed already (LZ4): kept out of line as they are, PostgreSQL does not
    -- try to compress them again (pglz, measured at a quarter of a tick's write time).
    ALTER TABLE chunks ALTER COLUMN patch SET STORAGE EXTERNAL;
",
];

/// The channel a PostgreSQL commit notifies, with `WORLD REVISION` as its payload.
pub const CHANNEL: &str = "strata_worlds";

/// The schema version this server writes.
pub const SCHEMA_VERSION: usize = MIGRATIONS.len();

/// Any number: the advisory lock servers take while migrating a PostgreSQL schema, so two
/// starting at once do not both run a migration.
const MIGRATION_LOCK: i64 = 0x5354_5241_5441;

#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error("the database says: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("PostgreSQL says: {}", postgres_reason(.0))]
    Postgres(#[from] postgres::Error),
    #[error("the database was written by a newer Strata server (schema {0}; this one knows up to {SCHEMA_VERSION})")]
    Newer(usize),
    #[error("the database holds a damaged row: {0}")]
    Damaged(String),
    #[error("the database has a world {0} already")]
    Exists(String),
    #[error("another server wrote world {0} at the same moment (servers share a world through PostgreSQL, not SQLite)")]
    Raced(String),
}

/// PostgreSQL's own words for a failure (its message, without the driver's wrapping).
fn postgres_reason(e: &postgres::Error) -> String {
    match e.as_db_error() {
        Some(db) => db.message().to_string(),
        None => e.to_string(),
    }
}

/// Where a server keeps its worlds.
#[derive(Clone, Debug, PartialEq)]
pub enum DbPlace {
    /// A SQLite file (made when missing).
    Sqlite(PathBuf),
    /// A PostgreSQL database, by its connection URL (`postgres://user@host:port/name`).
    Postgres(String),
}

impl DbPlace {
    /// A `postgres://` or `postgresql://` URL, else a SQLite file's path.
    pub fn parse(text: &str) -> Self {
        if text.starts_with("postgres://") || text.starts_with("postgresql://") {
            Self::Postgres(text.to_string())
        } else {
            Self::Sqlite(PathBuf::from(text))
        }
    }
}

impl std::fmt::Display for DbPlace {
    /// The place as a person may see it: a URL's password left out.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Sqlite(path) => write!(f, "{}", path.display()),
            Self::Postgres(url) => {
                let (scheme, rest) = url.split_once("://").unwrap_or(("postgres", url));
                let rest = match rest.split_once('@') {
                    Some((user, host)) => format!("{}@{host}", user.split(':').next().unwrap_or_default()),
                    None => rest.to_string(),
                };
                write!(f, "{scheme}://{rest}")
            }
        }
    }
}

/// A world's row.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldRow {
    pub header: Vec<u8>,
    pub revision: u64,
    pub edit_hash: Vec<u8>,
    pub view_hash: Vec<u8>,
}

/// One edit as the log keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedEdit {
    pub revision: u64,
    pub author: String,
    pub id: EditId,
    /// The edit in postcard (`share::authority::Edit`), as protocol `protocol` writes it.
    pub edit: Vec<u8>,
    pub protocol: u16,
}

/// An edited chunk's row: its coordinate, the revision of its last change and its patch
/// (unchanged: the chunk went back to its generation).
pub type ChunkRow = (ChunkCoord, u64, ChunkPatch);

/// What one tick commits for one world.
#[derive(Debug, Default)]
pub struct Tick {
    pub revision: u64,
    pub edits: Vec<LoggedEdit>,
    /// Each chunk's final patch in the tick.
    pub chunks: Vec<ChunkRow>,
}

/// What a world's rows say after a revision: its revision now, the chunks changed since (an
/// unchanged patch: the chunk went back to its generation) and the edit ids applied since. A
/// server adopts it to catch up with what other servers committed.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Newer {
    pub revision: u64,
    pub chunks: Vec<ChunkRow>,
    pub applied: Vec<(EditId, u64)>,
}

/// Everything a database holds of one world, to copy it into another exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldCopy {
    pub row: WorldRow,
    /// When it was made (Unix seconds).
    pub created: i64,
    pub chunks: Vec<ChunkRow>,
    pub edits: Vec<LoggedEdit>,
}

/// A world's row as both engines read it: header, revision, the tokens' hashes, created.
type WorldFields = (Vec<u8>, i64, Vec<u8>, Vec<u8>, i64);
/// An edit's row: revision, author, id, bytes, protocol.
type EditFields = (i64, String, Vec<u8>, Vec<u8>, i32);

enum Engine {
    Sqlite(Connection),
    Postgres(Box<postgres::Client>),
}

pub struct Db(Engine);

impl std::fmt::Debug for Db {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self.0 {
            Engine::Sqlite(_) => "Db(SQLite)",
            Engine::Postgres(_) => "Db(PostgreSQL)",
        })
    }
}

fn now() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() as i64)
}

fn edit_id(world: &str, bytes: Vec<u8>) -> Result<EditId, DbError> {
    let id: [u8; 16] = bytes.try_into().map_err(|_| DbError::Damaged(format!("an edit id of world {world} is not 16 bytes")))?;
    Ok(EditId(id))
}

fn checked(world: &str, c: ChunkCoord, patch: ChunkPatch) -> Result<ChunkPatch, DbError> {
    patch.check().map_err(|e| DbError::Damaged(format!("chunk {:?} of world {world}: {e}", c.0)))?;
    Ok(patch)
}

/// A stored number as the unsigned one it was written from.
fn unsigned(world: &str, what: &str, n: i64) -> Result<u64, DbError> {
    u64::try_from(n).map_err(|_| DbError::Damaged(format!("a {what} of world {world} is negative")))
}

const INSERT_WORLD: &str = "INSERT INTO worlds (id, header, revision, edit_hash, view_hash, created) VALUES ($1, $2, $3, $4, $5, $6)";
const SELECT_WORLD: &str = "SELECT header, revision, edit_hash, view_hash, created FROM worlds WHERE id = $1";
/// A world's chunks changed after revision `$2` (all of them for -1), tombstones included.
const SELECT_CHUNKS: &str = "SELECT x, y, z, revision, patch FROM chunks WHERE world = $1 AND revision > $2 ORDER BY x, y, z";
const SELECT_APPLIED: &str = "SELECT edit_id, revision FROM edits WHERE world = $1 AND revision > $2 ORDER BY revision";
const SELECT_EDITS: &str = "SELECT revision, author, edit_id, edit, protocol FROM edits WHERE world = $1 ORDER BY revision";
const UPDATE_REVISION: &str = "UPDATE worlds SET revision = $1 WHERE id = $2";

impl Db {
    /// Opens the database (a SQLite file is made when missing) and brings its schema up to date.
    pub fn open(place: &DbPlace) -> Result<Self, DbError> {
        let mut db = match place {
            DbPlace::Sqlite(path) => {
                let conn = Connection::open(path)?;
                conn.busy_timeout(Duration::from_secs(10))?;
                conn.pragma_update(None, "journal_mode", "WAL")?;
                conn.pragma_update(None, "synchronous", "FULL")?;
                conn.pragma_update(None, "foreign_keys", "ON")?;
                Self(Engine::Sqlite(conn))
            }
            DbPlace::Postgres(url) => {
                let mut client = postgres::Client::connect(url, postgres::NoTls)?;
                // A server that stops in a tick (stopped, or cut off) would hold its world's row
                // lock for good: PostgreSQL ends its session after a minute idle in a transaction
                // (a tick's own work between statements is milliseconds), before another server's
                // tick gives up waiting for the lock. A dead server's session ends at once.
                client.batch_execute("SET idle_in_transaction_session_timeout = '60s'; SET lock_timeout = '90s'")?;
                Self(Engine::Postgres(Box::new(client)))
            }
        };
        db.migrate()?;
        Ok(db)
    }

    fn migrate(&mut self) -> Result<(), DbError> {
        let newer = |version: usize| if version > SCHEMA_VERSION { Err(DbError::Newer(version)) } else { Ok(version) };
        match &mut self.0 {
            Engine::Sqlite(conn) => {
                let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
                let version: i64 = tx.pragma_query_value(None, "user_version", |r| r.get(0))?;
                let version = newer(usize::try_from(version).unwrap_or(usize::MAX))?;
                for migration in &MIGRATIONS[version..] {
                    tx.execute_batch(migration)?;
                }
                tx.pragma_update(None, "user_version", SCHEMA_VERSION as i64)?;
                tx.commit()?;
            }
            Engine::Postgres(client) => {
                let mut tx = client.transaction()?;
                tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])?;
                tx.batch_execute("CREATE TABLE IF NOT EXISTS strata_schema (version INTEGER NOT NULL)")?;
                let version: Option<i32> = tx.query_opt("SELECT version FROM strata_schema", &[])?.map(|r| r.get(0));
                let version = newer(version.map_or(0, |v| usize::try_from(v).unwrap_or(usize::MAX)))?;
                for migration in &PG_MIGRATIONS[version..] {
                    tx.batch_execute(migration)?;
                }
                tx.execute("DELETE FROM strata_schema", &[])?;
                tx.execute("INSERT INTO strata_schema (version) VALUES ($1)", &[&(SCHEMA_VERSION as i32)])?;
                tx.commit()?;
            }
        }
        Ok(())
    }

    /// A new world at revision 0 with the chunks of the file it came from, in one transaction.
    pub fn create_world(&mut self, id: &str, row: &WorldRow, chunks: Vec<(ChunkCoord, ChunkPatch)>) -> Result<(), DbError> {
        let copy = WorldCopy {
            row: WorldRow { revision: 0, ..row.clone() },
            created: now(),
            chunks: chunks.into_iter().map(|(c, p)| (c, 0, p)).collect(),
            edits: Vec::new(),
        };
        self.insert_copy(id, &copy)
    }

    /// Writes a world exactly as `copy` holds it (its row, chunks and edit log), in one
    /// transaction; a world with its id already there is refused.
    pub fn insert_copy(&mut self, id: &str, copy: &WorldCopy) -> Result<(), DbError> {
        if self.world(id)?.is_some() {
            return Err(DbError::Exists(id.to_string()));
        }
        let r = &copy.row;
        match &mut self.0 {
            Engine::Sqlite(conn) => {
                let tx = conn.transaction()?;
                tx.execute(INSERT_WORLD, params![id, r.header, r.revision as i64, r.edit_hash, r.view_hash, copy.created])?;
                sqlite_tick(&tx, id, r.revision, &copy.edits, &copy.chunks)?;
                tx.commit()?;
            }
            Engine::Postgres(client) => {
                let mut tx = client.transaction()?;
                tx.execute(INSERT_WORLD, &[&id, &r.header, &(r.revision as i64), &r.edit_hash, &r.view_hash, &copy.created])?;
                postgres_tick(&mut tx, id, r.revision, &copy.edits, &copy.chunks, None)?;
                tx.commit()?;
            }
        }
        Ok(())
    }

    /// Everything the database holds of world `id`, to copy elsewhere.
    pub fn copy_of(&mut self, id: &str) -> Result<Option<WorldCopy>, DbError> {
        let Some((row, created)) = self.world_and_created(id)? else { return Ok(None) };
        Ok(Some(WorldCopy { row, created, chunks: self.chunks(id)?, edits: self.edits(id)? }))
    }

    /// The ids of every world, in order.
    pub fn world_ids(&mut self) -> Result<Vec<String>, DbError> {
        const IDS: &str = "SELECT id FROM worlds ORDER BY id";
        Ok(match &mut self.0 {
            Engine::Sqlite(conn) => conn.prepare(IDS)?.query_map([], |r| r.get(0))?.collect::<Result<_, _>>()?,
            Engine::Postgres(client) => client.query(IDS, &[])?.iter().map(|r| r.get(0)).collect(),
        })
    }

    pub fn world(&mut self, id: &str) -> Result<Option<WorldRow>, DbError> {
        Ok(self.world_and_created(id)?.map(|(row, _)| row))
    }

    fn world_and_created(&mut self, id: &str) -> Result<Option<(WorldRow, i64)>, DbError> {
        let raw: Option<WorldFields> = match &mut self.0 {
            Engine::Sqlite(conn) => {
                conn.query_row(SELECT_WORLD, [id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))).optional()?
            }
            Engine::Postgres(client) => client.query_opt(SELECT_WORLD, &[&id])?.map(|r| (r.get(0), r.get(1), r.get(2), r.get(3), r.get(4))),
        };
        let Some((header, revision, edit_hash, view_hash, created)) = raw else { return Ok(None) };
        Ok(Some((WorldRow { header, revision: unsigned(id, "revision", revision)?, edit_hash, view_hash }, created)))
    }

    /// Every edited chunk of a world: coordinate, revision of its last change, patch (checked).
    pub fn chunks(&mut self, world: &str) -> Result<Vec<ChunkRow>, DbError> {
        let chunks = self.newer(world, None)?.map(|(_, newer)| newer.chunks).unwrap_or_default();
        Ok(chunks.into_iter().filter(|(_, _, p)| !p.is_unchanged()).collect())
    }

    /// A world's row and what changed after revision `since` (everything, for None), read in one
    /// snapshot so that they agree even while another server commits.
    pub fn newer(&mut self, world: &str, since: Option<u64>) -> Result<Option<(WorldRow, Newer)>, DbError> {
        let raw = match &mut self.0 {
            Engine::Sqlite(conn) => sqlite_read(conn, world, since)?,
            Engine::Postgres(client) => {
                let mut tx =
                    client.build_transaction().isolation_level(postgres::IsolationLevel::RepeatableRead).read_only(true).start()?;
                let raw = postgres_rows(&mut tx, world, since, false)?;
                tx.commit()?;
                raw
            }
        };
        let Some((row, newer)) = raw.map(|raw| raw.checked(world)).transpose()? else { return Ok(None) };
        Ok(Some((row, not_behind(world, newer, since.unwrap_or(0))?)))
    }

    /// Every edit id a world has applied, with its revision.
    pub fn edit_ids(&mut self, world: &str) -> Result<Vec<(EditId, u64)>, DbError> {
        Ok(self.newer(world, None)?.map(|(_, newer)| newer.applied).unwrap_or_default())
    }

    /// A world's edit log in order.
    pub fn edits(&mut self, world: &str) -> Result<Vec<LoggedEdit>, DbError> {
        let raw: Vec<EditFields> = match &mut self.0 {
            Engine::Sqlite(conn) => conn
                .prepare(SELECT_EDITS)?
                .query_map([world], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)))?
                .collect::<Result<_, _>>()?,
            Engine::Postgres(client) => {
                client.query(SELECT_EDITS, &[&world])?.iter().map(|r| (r.get(0), r.get(1), r.get(2), r.get(3), r.get(4))).collect()
            }
        };
        raw.into_iter()
            .map(|(revision, author, id, edit, protocol)| {
                let protocol =
                    u16::try_from(protocol).map_err(|_| DbError::Damaged(format!("an edit of world {world} has protocol {protocol}")))?;
                Ok(LoggedEdit { revision: unsigned(world, "revision", revision)?, author, id: edit_id(world, id)?, edit, protocol })
            })
            .collect()
    }

    /// One tick of a world, in one transaction: it locks the world (so one server at a time
    /// orders its edits), reads what was committed after revision `since` ([`Newer`]: other
    /// servers' ticks, for `make` to adopt first), writes the tick `make` returns (nothing when
    /// it has no edits) and, on PostgreSQL, notifies [`CHANNEL`]. When this returns the tick, it
    /// is committed (on disk, for SQLite).
    pub fn tick(&mut self, world: &str, since: u64, make: impl FnOnce(Newer) -> Tick) -> Result<Tick, DbError> {
        let missing = || DbError::Damaged(format!("world {world} is no longer in the database"));
        Ok(match &mut self.0 {
            Engine::Sqlite(conn) => {
                // SQLite has one write lock for the whole file, which every world's connection
                // shares: the tick is made before it is taken, so that one world's work never
                // holds up another's commit, and under it the world must still be as it was read.
                let (_, newer) = sqlite_read(conn, world, Some(since))?.ok_or_else(missing)?.checked(world)?;
                let newer = not_behind(world, newer, since)?;
                let read = newer.revision;
                let tick = make(newer);
                if !tick.edits.is_empty() {
                    let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
                    let now: i64 = tx.query_row("SELECT revision FROM worlds WHERE id = $1", [world], |r| r.get(0))?;
                    if now != read as i64 {
                        return Err(DbError::Raced(world.to_string()));
                    }
                    sqlite_tick(&tx, world, tick.revision, &tick.edits, &tick.chunks)?;
                    tx.commit()?;
                }
                tick
            }
            Engine::Postgres(client) => {
                let mut tx = client.transaction()?;
                let (_, newer) = postgres_rows(&mut tx, world, Some(since), true)?.ok_or_else(missing)?.checked(world)?;
                let tick = make(not_behind(world, newer, since)?);
                if !tick.edits.is_empty() {
                    let notice = format!("{world} {}", tick.revision);
                    postgres_tick(&mut tx, world, tick.revision, &tick.edits, &tick.chunks, Some(notice))?;
                }
                tx.commit()?;
                tick
            }
        })
    }

    /// Moves a SQLite file's write-ahead log into the database file and empties it, so the
    /// file's size is what the worlds take (PostgreSQL keeps its own files).
    pub fn checkpoint(&self) -> Result<(), DbError> {
        if let Engine::Sqlite(conn) = &self.0 {
            conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
        }
        Ok(())
    }

    /// Bytes of a SQLite database file and its write-ahead log.
    pub fn bytes(path: &Path) -> u64 {
        let wal = path.with_extension(format!("{}-wal", path.extension().and_then(|e| e.to_str()).unwrap_or_default()));
        [path.to_path_buf(), wal].iter().filter_map(|p| std::fs::metadata(p).ok()).map(|m| m.len()).sum()
    }
}

/// A world's rows as both engines read them, before they are checked.
struct Rows {
    world: WorldFields,
    chunks: Vec<(i32, i32, i32, i64, Vec<u8>)>,
    applied: Vec<(Vec<u8>, i64)>,
}

impl Rows {
    fn checked(self, world: &str) -> Result<(WorldRow, Newer), DbError> {
        let (header, revision, edit_hash, view_hash, _) = self.world;
        let revision = unsigned(world, "revision", revision)?;
        let chunks = self
            .chunks
            .into_iter()
            .map(|(x, y, z, revision, patch)| {
                let c = ChunkCoord::new(x, y, z);
                Ok((c, unsigned(world, "chunk revision", revision)?, checked(world, c, ChunkPatch::from_bytes(patch))?))
            })
            .collect::<Result<_, DbError>>()?;
        let applied = self
            .applied
            .into_iter()
            .map(|(id, revision)| Ok((edit_id(world, id)?, unsigned(world, "revision", revision)?)))
            .collect::<Result<_, DbError>>()?;
        Ok((WorldRow { header, revision, edit_hash, view_hash }, Newer { revision, chunks, applied }))
    }
}

/// Whether the world is still at `since`: nothing after it to read (the common case, where no
/// other server committed since, skips two queries under the lock).
fn current(world: &WorldFields, since: Option<u64>) -> bool {
    since.is_some_and(|s| world.1 == s as i64)
}

/// The bound value of a `revision > $2` for rows after `since` (every row for None).
fn after(since: Option<u64>) -> i64 {
    since.map_or(-1, |s| s as i64)
}

/// What the database says after `since`, unless it is behind it: a server's world never runs
/// ahead of the database except when the database was replaced under it.
fn not_behind(world: &str, newer: Newer, since: u64) -> Result<Newer, DbError> {
    if newer.revision < since {
        return Err(DbError::Damaged(format!(
            "world {world} is at revision {} in the database, behind the {since} this server holds (was the database restored under it?)",
            newer.revision
        )));
    }
    Ok(newer)
}

/// A world's row and its rows after `since`, read in one SQLite transaction.
fn sqlite_read(conn: &mut Connection, world: &str, since: Option<u64>) -> Result<Option<Rows>, DbError> {
    let tx = conn.transaction()?;
    let rows = sqlite_rows(&tx, world, since)?;
    tx.commit()?;
    Ok(rows)
}

/// A world's row and its rows after `since`, inside a SQLite transaction.
fn sqlite_rows(tx: &rusqlite::Transaction, world: &str, since: Option<u64>) -> Result<Option<Rows>, DbError> {
    let Some(fields) = tx.query_row(SELECT_WORLD, [world], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))).optional()?
    else {
        return Ok(None);
    };
    if current(&fields, since) {
        return Ok(Some(Rows { world: fields, chunks: Vec::new(), applied: Vec::new() }));
    }
    let chunks = tx
        .prepare_cached(SELECT_CHUNKS)?
        .query_map(params![world, after(since)], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)))?
        .collect::<Result<_, _>>()?;
    let applied = tx
        .prepare_cached(SELECT_APPLIED)?
        .query_map(params![world, after(since)], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<Result<_, _>>()?;
    Ok(Some(Rows { world: fields, chunks, applied }))
}

/// A world's row (locked until the transaction ends, with `lock`) and its rows after `since`,
/// inside a PostgreSQL transaction.
fn postgres_rows(tx: &mut postgres::Transaction, world: &str, since: Option<u64>, lock: bool) -> Result<Option<Rows>, DbError> {
    let select = if lock { format!("{SELECT_WORLD} FOR UPDATE") } else { SELECT_WORLD.to_string() };
    let Some(row) = tx.query_opt(&select, &[&world])? else { return Ok(None) };
    let fields = (row.get(0), row.get(1), row.get(2), row.get(3), row.get(4));
    if current(&fields, since) {
        return Ok(Some(Rows { world: fields, chunks: Vec::new(), applied: Vec::new() }));
    }
    let chunks =
        tx.query(SELECT_CHUNKS, &[&world, &after(since)])?.iter().map(|r| (r.get(0), r.get(1), r.get(2), r.get(3), r.get(4))).collect();
    let applied = tx.query(SELECT_APPLIED, &[&world, &after(since)])?.iter().map(|r| (r.get(0), r.get(1))).collect();
    Ok(Some(Rows { world: fields, chunks, applied }))
}

const UPSERT_CHUNK: &str = "INSERT INTO chunks (world, x, y, z, revision, patch) VALUES ($1, $2, $3, $4, $5, $6)
     ON CONFLICT (world, x, y, z) DO UPDATE SET revision = excluded.revision, patch = excluded.patch";
const INSERT_EDIT: &str = "INSERT INTO edits (world, revision, author, edit_id, edit, protocol) VALUES ($1, $2, $3, $4, $5, $6)";

/// A tick's rows (a whole world's, for a copy), inside a SQLite transaction; a chunk undone to its
/// generation keeps its row as a tombstone, as on PostgreSQL.
fn sqlite_tick(tx: &rusqlite::Transaction, world: &str, revision: u64, edits: &[LoggedEdit], chunks: &[ChunkRow]) -> Result<(), DbError> {
    let mut edit = tx.prepare_cached(INSERT_EDIT)?;
    for e in edits {
        edit.execute(params![world, e.revision as i64, e.author, e.id.0.as_slice(), e.edit, e.protocol])?;
    }
    let mut put = tx.prepare_cached(UPSERT_CHUNK)?;
    for (c, at, patch) in chunks {
        put.execute(params![world, c.0.x, c.0.y, c.0.z, *at as i64, patch.as_bytes()])?;
    }
    tx.execute(UPDATE_REVISION, params![revision as i64, world])?;
    Ok(())
}

/// A tick's rows inside a PostgreSQL transaction, in one statement (each kind of row over arrays,
/// then the revision, then the notice with `notice` as its payload, if any): the world's row
/// lock is held for as few round trips as can be. A chunk undone to its generation keeps its row
/// as a tombstone, so other servers see it go.
fn postgres_tick(
    tx: &mut postgres::Transaction,
    world: &str,
    revision: u64,
    edits: &[LoggedEdit],
    chunks: &[ChunkRow],
    notice: Option<String>,
) -> Result<(), DbError> {
    let e = edits;
    let revisions: Vec<i64> = e.iter().map(|e| e.revision as i64).collect();
    let authors: Vec<&str> = e.iter().map(|e| e.author.as_str()).collect();
    let ids: Vec<&[u8]> = e.iter().map(|e| e.id.0.as_slice()).collect();
    let bytes: Vec<&[u8]> = e.iter().map(|e| e.edit.as_slice()).collect();
    let protocols: Vec<i32> = e.iter().map(|e| i32::from(e.protocol)).collect();
    let axis = |a: usize| -> Vec<i32> { chunks.iter().map(|(c, _, _)| c.0[a]).collect() };
    let (x, y, z) = (axis(0), axis(1), axis(2));
    let at: Vec<i64> = chunks.iter().map(|(_, r, _)| *r as i64).collect();
    let patches: Vec<&[u8]> = chunks.iter().map(|(_, _, p)| p.as_bytes()).collect();
    tx.execute(
        "WITH logged AS (
             INSERT INTO edits (world, revision, author, edit_id, edit, protocol)
             SELECT $1, * FROM UNNEST($2::bigint[], $3::text[], $4::bytea[], $5::bytea[], $6::integer[])
         ), patched AS (
             INSERT INTO chunks (world, x, y, z, revision, patch)
             SELECT $1, * FROM UNNEST($7::integer[], $8::integer[], $9::integer[], $10::bigint[], $11::bytea[])
             ON CONFLICT (world, x, y, z) DO UPDATE SET revision = excluded.revision, patch = excluded.patch
         ), moved AS (
             UPDATE worlds SET revision = $12 WHERE id = $1
         )
         SELECT pg_notify($13, $14) WHERE $14::text IS NOT NULL",
        &[&world, &revisions, &authors, &ids, &bytes, &protocols, &x, &y, &z, &at, &patches, &(revision as i64), &CHANNEL, &notice],
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> WorldRow {
        WorldRow { header: vec![1, 2, 3], revision: 0, edit_hash: vec![4; 32], view_hash: vec![5; 32] }
    }

    /// A SQLite file of this test's own that holds nothing yet (and its folder, to remove).
    fn fresh_sqlite(name: &str) -> (DbPlace, PathBuf) {
        let dir = std::env::temp_dir().join(format!("strata-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("w.sqlite");
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", path.display()));
        }
        (DbPlace::Sqlite(path), dir)
    }

    /// An empty PostgreSQL database of this test's own, on the cluster the test script starts
    /// (`STRATA_TEST_POSTGRES` names a database there that may create others). Without one the
    /// test fails: it never skips.
    fn fresh_postgres(name: &str) -> DbPlace {
        let admin = std::env::var("STRATA_TEST_POSTGRES")
            .expect("the PostgreSQL tests need STRATA_TEST_POSTGRES: scripts/test.sh starts a throwaway cluster and sets it");
        let mut client = postgres::Client::connect(&admin, postgres::NoTls).expect("the test cluster answers");
        let db = format!("strata_{name}_{}", std::process::id());
        client.batch_execute(&format!("DROP DATABASE IF EXISTS {db}")).expect("drops");
        client.batch_execute(&format!("CREATE DATABASE {db}")).expect("creates");
        let (server, _) = admin.rsplit_once('/').expect("a URL with a database name");
        DbPlace::Postgres(format!("{server}/{db}"))
    }

    /// Commits a tick as a server at the revision before its first edit would.
    fn commit(db: &mut Db, world: &str, tick: Tick) -> Result<(), DbError> {
        let since = tick.edits.first().map_or(tick.revision, |e| e.revision - 1);
        db.tick(world, since, |_| tick).map(drop)
    }

    /// Sets the schema version a database says it has, as another server would have left it.
    fn set_version(db: &mut Db, version: i32) {
        match &mut db.0 {
            Engine::Sqlite(conn) => conn.pragma_update(None, "user_version", version).expect("sets"),
            Engine::Postgres(client) => {
                client.execute("UPDATE strata_schema SET version = $1", &[&version]).expect("sets");
            }
        }
    }

    fn a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema(place: &DbPlace) {
        let mut db = Db::open(place).expect("opens");
        db.create_world("w", &row(), Vec::new()).expect("creates");
        assert!(matches!(db.create_world("w", &row(), Vec::new()), Err(DbError::Exists(_))), "a world is made once");
        let patch = ChunkPatch::diff(&[1.0; 4], &[0.0; 4]);
        let edit = LoggedEdit { revision: 1, author: "Ann".into(), id: EditId([9; 16]), edit: vec![0], protocol: 2 };
        let tick = Tick { revision: 1, edits: vec![edit.clone()], chunks: vec![(ChunkCoord::new(1, -2, 3), 1, patch.clone())] };
        commit(&mut db, "w", tick).expect("commits");
        drop(db);
        let mut db = Db::open(place).expect("reopens");
        assert_eq!(db.world("w").expect("reads").map(|w| w.revision), Some(1));
        assert_eq!(db.chunks("w").expect("reads"), vec![(ChunkCoord::new(1, -2, 3), 1, patch)]);
        assert_eq!(db.edit_ids("w").expect("reads"), vec![(EditId([9; 16]), 1)]);
        let again = Tick { revision: 2, edits: vec![LoggedEdit { revision: 2, ..edit }], chunks: vec![] };
        assert!(commit(&mut db, "w", again).is_err(), "an edit id is applied once");
        assert_eq!(db.world("w").expect("reads").map(|w| w.revision), Some(1), "a failed tick leaves nothing");
        // A chunk undone to its generated density is no longer an edited chunk, but a server that
        // was at revision 1 reads that it went back.
        let undo = LoggedEdit { revision: 2, author: "Ann".into(), id: EditId([8; 16]), edit: vec![2], protocol: 2 };
        let undone = Tick { revision: 2, edits: vec![undo], chunks: vec![(ChunkCoord::new(1, -2, 3), 2, ChunkPatch::unchanged())] };
        commit(&mut db, "w", undone).expect("commits");
        assert!(db.chunks("w").expect("reads").is_empty());
        let (_, newer) = db.newer("w", Some(1)).expect("reads").expect("there");
        let went_back = vec![(ChunkCoord::new(1, -2, 3), 2, ChunkPatch::unchanged())];
        assert_eq!(newer, Newer { revision: 2, chunks: went_back, applied: vec![(EditId([8; 16]), 2)] });
        assert_eq!(db.newer("w", Some(2)).expect("reads").map(|(_, n)| n), Some(Newer { revision: 2, ..Newer::default() }));
        // A server further on than the database (it was restored under it) is told, not obeyed.
        let behind = db.tick("w", 5, |_| Tick::default()).map(drop);
        assert!(matches!(&behind, Err(DbError::Damaged(why)) if why.contains("behind the 5")), "{behind:?}");
        // A database from a newer server is refused, not changed.
        set_version(&mut db, 99);
        drop(db);
        assert!(matches!(Db::open(place), Err(DbError::Newer(99))));
    }

    #[test]
    fn a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema_in_sqlite() {
        let (place, dir) = fresh_sqlite("db");
        a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema(&place);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema_in_postgres() {
        a_tick_is_kept_and_a_resent_edit_id_is_refused_by_the_schema(&fresh_postgres("tick"));
    }

    fn a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it(place: &DbPlace) {
        match place {
            DbPlace::Sqlite(path) => {
                let conn = Connection::open(path).expect("opens");
                conn.execute_batch(MIGRATIONS[0]).expect("the first schema");
                conn.pragma_update(None, "user_version", 1).expect("sets");
                conn.execute("INSERT INTO worlds VALUES ('w', x'01', 1, x'04', x'05', 0)", []).expect("a world");
                conn.execute("INSERT INTO edits VALUES ('w', 1, 'Ann', zeroblob(16), x'00')", []).expect("an edit of protocol 1");
            }
            DbPlace::Postgres(url) => {
                let mut client = postgres::Client::connect(url, postgres::NoTls).expect("connects");
                client.batch_execute(PG_MIGRATIONS[0]).expect("the first schema");
                client
                    .batch_execute("CREATE TABLE strata_schema (version INTEGER NOT NULL); INSERT INTO strata_schema VALUES (1)")
                    .expect("sets");
                client.batch_execute("INSERT INTO worlds VALUES ('w', '\\x01', 1, '\\x04', '\\x05', 0)").expect("a world");
                client
                    .batch_execute("INSERT INTO edits VALUES ('w', 1, 'Ann', '\\x00000000000000000000000000000000', '\\x00')")
                    .expect("an edit of protocol 1");
            }
        }
        let mut db = Db::open(place).expect("migrates");
        let edit = LoggedEdit { revision: 2, author: "Bo".into(), id: EditId([3; 16]), edit: vec![1], protocol: 2 };
        commit(&mut db, "w", Tick { revision: 2, edits: vec![edit], chunks: vec![] }).expect("commits");
        let log: Vec<(u64, u16)> = db.edits("w").expect("reads").iter().map(|e| (e.revision, e.protocol)).collect();
        assert_eq!(log, vec![(1, 1), (2, 2)]);
        drop(db);
        // Migrated once: opening again changes nothing.
        let mut db = Db::open(place).expect("opens");
        assert_eq!(db.edits("w").expect("reads").len(), 2);
    }

    #[test]
    fn a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it_in_sqlite() {
        let (place, dir) = fresh_sqlite("db-migrate");
        a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it(&place);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it_in_postgres() {
        a_first_schema_database_is_migrated_and_its_log_says_which_protocol_wrote_it(&fresh_postgres("migrate"));
    }

    /// Two servers' connections on one database: a tick first reads what the other committed
    /// after its revision, and the other reads the tick back the same way.
    fn a_tick_first_reads_what_another_server_committed_since_its_revision(place: &DbPlace) {
        let (mut a, mut b) = (Db::open(place).expect("opens"), Db::open(place).expect("opens"));
        a.create_world("w", &row(), Vec::new()).expect("creates");
        let (c, patch) = (ChunkCoord::new(0, 1, 0), |v: f32| ChunkPatch::diff(&[v; 4], &[0.0; 4]));
        let edit = |r: u64| LoggedEdit { revision: r, author: "Ann".into(), id: EditId([r as u8; 16]), edit: vec![r as u8], protocol: 2 };
        commit(&mut a, "w", Tick { revision: 1, edits: vec![edit(1)], chunks: vec![(c, 1, patch(1.0))] }).expect("commits");
        let mut seen = None;
        b.tick("w", 0, |newer| {
            seen = Some(newer);
            Tick { revision: 2, edits: vec![edit(2)], chunks: vec![(c, 2, patch(2.0))] }
        })
        .expect("commits");
        assert_eq!(seen, Some(Newer { revision: 1, chunks: vec![(c, 1, patch(1.0))], applied: vec![(EditId([1; 16]), 1)] }));
        let (_, newer) = a.newer("w", Some(1)).expect("reads").expect("there");
        assert_eq!(newer, Newer { revision: 2, chunks: vec![(c, 2, patch(2.0))], applied: vec![(EditId([2; 16]), 2)] });
        // A server that did not adopt revision 2 and writes its own revision 2 is refused.
        assert!(commit(&mut a, "w", Tick { revision: 2, edits: vec![edit(2)], chunks: vec![] }).is_err());
        assert_eq!(a.world("w").expect("reads").map(|w| w.revision), Some(2));
    }

    #[test]
    fn a_tick_first_reads_what_another_server_committed_since_its_revision_in_sqlite() {
        let (place, dir) = fresh_sqlite("db-newer");
        a_tick_first_reads_what_another_server_committed_since_its_revision(&place);
        // SQLite's tick is made before the file's write lock is taken: a commit landing between
        // the read and the write fails the tick rather than forking the world.
        let (mut a, mut b) = (Db::open(&place).expect("opens"), Db::open(&place).expect("opens"));
        let edit = |r: u64, n: u8| LoggedEdit { revision: r, author: "Bo".into(), id: EditId([n; 16]), edit: vec![n], protocol: 2 };
        let raced = b.tick("w", 2, |_| {
            commit(&mut a, "w", Tick { revision: 3, edits: vec![edit(3, 30)], chunks: vec![] }).expect("the other commits first");
            Tick { revision: 3, edits: vec![edit(3, 31)], chunks: vec![] }
        });
        assert!(matches!(raced, Err(DbError::Raced(_))), "{raced:?}");
        assert_eq!(b.edit_ids("w").expect("reads").last(), Some(&(EditId([30; 16]), 3)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_tick_first_reads_what_another_server_committed_since_its_revision_in_postgres_and_notifies_them() {
        let place = fresh_postgres("newer");
        let DbPlace::Postgres(url) = &place else { unreachable!("a PostgreSQL place") };
        let mut listener = postgres::Client::connect(url, postgres::NoTls).expect("connects");
        listener.batch_execute(&format!("LISTEN {CHANNEL}")).expect("listens");
        a_tick_first_reads_what_another_server_committed_since_its_revision(&place);
        use postgres::fallible_iterator::FallibleIterator;
        let mut notices = listener.notifications();
        let heard: Vec<String> =
            notices.timeout_iter(Duration::from_secs(2)).map(|n| Ok(n.payload().to_string())).take(3).collect().expect("hears");
        // Each commit once; the refused one told nobody (the third wait ends at the timeout).
        assert_eq!(heard, vec!["w 1".to_string(), "w 2".to_string()]);
    }

    #[test]
    fn a_world_copied_from_sqlite_to_postgres_and_back_is_the_same_row_for_row() {
        let (sqlite, dir) = fresh_sqlite("db-copy");
        let mut from = Db::open(&sqlite).expect("opens");
        let patch = |v: f32| ChunkPatch::diff(&[v; 8], &[0.0; 8]);
        from.create_world("w", &row(), vec![(ChunkCoord::new(0, 0, 0), patch(1.0))]).expect("creates");
        for r in 1..=3u64 {
            let edit = LoggedEdit { revision: r, author: format!("P{r}"), id: EditId([r as u8; 16]), edit: vec![r as u8; 5], protocol: 2 };
            let tick = Tick { revision: r, edits: vec![edit], chunks: vec![(ChunkCoord::new(r as i32, -1, 7), r, patch(r as f32))] };
            commit(&mut from, "w", tick).expect("commits");
        }
        let original = from.copy_of("w").expect("reads").expect("there");
        assert_eq!((original.chunks.len(), original.edits.len(), original.row.revision), (4, 3, 3));
        let postgres = fresh_postgres("copy");
        let mut there = Db::open(&postgres).expect("opens");
        there.insert_copy("w", &original).expect("copies");
        assert!(matches!(there.insert_copy("w", &original), Err(DbError::Exists(_))), "a copy never overwrites a world");
        let in_postgres = there.copy_of("w").expect("reads").expect("there");
        assert_eq!(in_postgres, original);
        let (back, back_dir) = fresh_sqlite("db-copy-back");
        let mut back = Db::open(&back).expect("opens");
        back.insert_copy("w", &in_postgres).expect("copies");
        assert_eq!(back.copy_of("w").expect("reads"), Some(original));
        assert_eq!(back.world_ids().expect("lists"), vec!["w".to_string()]);
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(&back_dir);
    }

    #[test]
    fn a_place_is_a_postgres_url_or_a_file_and_shows_no_password() {
        assert_eq!(DbPlace::parse("worlds.sqlite"), DbPlace::Sqlite("worlds.sqlite".into()));
        let url = DbPlace::parse("postgres://strata:secret@db.local:5432/worlds");
        assert_eq!(url, DbPlace::Postgres("postgres://strata:secret@db.local:5432/worlds".into()));
        assert_eq!(url.to_string(), "postgres://strata@db.local:5432/worlds");
        assert_eq!(DbPlace::parse("postgresql://db/w").to_string(), "postgresql://db/w");
    }
}
