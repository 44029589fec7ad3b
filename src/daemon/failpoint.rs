//! Failpoints for the restart tests, as storage engines have them: with
//! `HEDGEHOG_FAILPOINT=NAME:N` in its environment the logger aborts (no
//! destructors, no flush: as abrupt as SIGKILL) the `N`th time it reaches
//! the point `NAME`. Without the variable a point costs one load.
//!
//! The points: `after-commit` (a shot is committed, its ack not yet
//! released), `before-decisions` (on the store thread, before a shot's
//! leg decisions are written), `while-revisable` (leg detection holds a
//! run still open to revision, its decisions not yet written).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

static ARMED: OnceLock<Option<(String, u64)>> = OnceLock::new();
static HITS: AtomicU64 = AtomicU64::new(0);

fn armed() -> &'static Option<(String, u64)> {
    ARMED.get_or_init(|| {
        let v = std::env::var("HEDGEHOG_FAILPOINT").ok()?;
        let (name, n) = v.split_once(':')?;
        Some((name.to_string(), n.parse().ok()?))
    })
}

/// Aborts the process the `N`th time `name` is reached, when armed.
pub(super) fn reached(name: &str) {
    if let Some((armed, n)) = armed()
        && armed == name
        && HITS.fetch_add(1, Ordering::SeqCst) + 1 == *n
    {
        eprintln!("hedgehog: failpoint {name}:{n} reached: aborting");
        std::process::abort();
    }
}
