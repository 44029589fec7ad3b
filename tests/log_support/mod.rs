//! What the tests that run a logger wait on: how many shots the station
//! log holds, and whether the leg decisions of every one of them are
//! stored (the daemon marks the last shot decided, `leg_detection.
//! decided_through`, in the decisions' own transaction: once it is the
//! newest shot, no decision about these shots is still to come).

// Each test binary uses the part it needs.
#![allow(dead_code)]

use std::path::Path;
use std::process::Child;

/// Shots stored, and whether the decisions of all of them are stored too;
/// `(0, false)` while the log cannot be read (not made yet).
pub fn progress(db: &Path) -> (usize, bool) {
    let Ok(c) =
        rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
    else {
        return (0, false);
    };
    c.query_row(
        "SELECT (SELECT count(*) FROM shots),
                (SELECT coalesce(max(id), 0) FROM shots) =
                (SELECT coalesce(max(decided_through), 0) FROM leg_detection)",
        [],
        |r| Ok((r.get::<_, i64>(0)? as usize, r.get(1)?)),
    )
    .unwrap_or((0, false))
}

/// Whether the decisions of every stored shot are stored.
pub fn decided(db: &Path) -> bool {
    progress(db).1
}

/// Stops a logger as a caver's Ctrl-C or a service manager does (SIGTERM),
/// waits for it and asserts it exited cleanly; returns its standard error.
pub fn terminate(child: Child) -> String {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "logger exit {:?}: {stderr}",
        out.status
    );
    stderr
}
