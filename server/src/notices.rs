//! Notices between servers sharing a PostgreSQL database: every commit notifies
//! [`db::CHANNEL`](crate::db::CHANNEL) with `WORLD REVISION`, and each server listens on a
//! connection of its own and tells the world, if it has it open, to read what it lacks. When the
//! connection is lost (the database restarting) it connects again, and every open world reads
//! the database, since notices sent meanwhile were missed.

use crate::db::CHANNEL;
use crate::world::Registry;
use postgres::fallible_iterator::FallibleIterator;
use std::time::Duration;
use tokio::runtime::Handle;

/// The longest wait between tries to connect again.
const MOST_BACKOFF: Duration = Duration::from_secs(5);
/// How long the connection may be silent before it is checked.
const QUIET: Duration = Duration::from_secs(10);

/// Listens on a thread of its own (the driver blocks) for as long as the server runs.
pub fn listen(url: String, registry: Registry, runtime: Handle) -> std::io::Result<()> {
    std::thread::Builder::new().name("strata-notices".into()).spawn(move || {
        let mut backoff = Duration::from_millis(100);
        let mut lost = false;
        loop {
            match hear(&url, &registry, &runtime, &mut lost) {
                Ok(()) => log::warn!("the notices of other servers' edits stopped (the database closed the connection); listening again"),
                Err(e) => log::warn!("the notices of other servers' edits stopped: {e}; listening again"),
            }
            lost = true;
            std::thread::sleep(backoff);
            backoff = (backoff * 2).min(MOST_BACKOFF);
        }
    })?;
    Ok(())
}

/// One connection's notices, until it is lost.
fn hear(url: &str, registry: &Registry, runtime: &Handle, lost: &mut bool) -> Result<(), postgres::Error> {
    let mut config: postgres::Config = url.parse()?;
    // Data the database does not take within this long ends the connection, so a link that died
    // without a word is found by the next quiet check, not by TCP hours later.
    config.tcp_user_timeout(QUIET).keepalives_idle(QUIET);
    let mut client = config.connect(postgres::NoTls)?;
    client.batch_execute(&format!("LISTEN {CHANNEL}"))?;
    if std::mem::take(lost) {
        log::warn!("hearing other servers' edits again");
    }
    // Commits made before this listened (while it started, or was away) were not heard: every
    // world open here reads the database once.
    let all = registry.clone();
    runtime.spawn(async move { all.all_behind().await });
    loop {
        let notice = client.notifications().timeout_iter(QUIET).next()?;
        let Some(notice) = notice else {
            // Quiet for a while, or closed: a statement tells which.
            if client.is_closed() {
                return Ok(());
            }
            client.batch_execute("SELECT 1")?;
            continue;
        };
        // Written by `Db::tick`; anything else on the channel is not ours and is passed over.
        let Some((world, revision)) = notice.payload().split_once(' ') else { continue };
        let Ok(revision) = revision.parse::<u64>() else { continue };
        let (registry, world) = (registry.clone(), world.to_string());
        runtime.spawn(async move { registry.behind(&world, Some(revision)).await });
    }
}
