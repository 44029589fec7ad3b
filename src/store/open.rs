//! Opening the station log: creating a new file, checking that an existing
//! one is ours and not too new, migrating an older one forward (each step in
//! one transaction), and the read-only opening of the readers.
//!
//! # Files that cannot be written
//!
//! [`Store::open`] is for the commands that write. A file it may not write
//! (read-only to this user), or one in a folder it may not write (SQLite
//! keeps the `-wal` and `-shm` files of a WAL log beside it), is refused
//! as [`StoreError::NotWritable`], naming the file and why, before anything
//! is written; a file that cannot be made (its folder is read-only or
//! missing) is refused the same way.
//!
//! [`Store::open_read_only`] is for the commands that only read, and opens
//! the file with SQLite's read-only flag. A read-only file works. In a
//! folder it cannot write, SQLite can read a WAL log in place only in some
//! cases (it needs a `-shm` file beside the log, and makes do without one
//! only when the log itself is read-only and there is no `-wal`): a
//! writable log in a read-only folder, or a `-wal` beside the log (a
//! logger was killed, or the files were copied while one ran) with no
//! `-shm`, are refused as "attempt to write a readonly database" or
//! "unable to open". Then, when there is no `-shm` (so no one can be
//! writing the log: a writer makes one), the log and its `-wal` are copied
//! into a private temporary folder and read there, so the reader sees
//! every committed shot, the `-wal`'s too. The copy is removed when the
//! [`Store`] is dropped; a reader of a copy (`hedgehog live --watch`) sees
//! no later change, and none can come while the folder stays read-only.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, ErrorCode, MAIN_DB, OpenFlags, TransactionBehavior};

use super::{Corruption, Store, StoreError, schema};

/// A private copy of a station log and its `-wal`, removed on drop.
pub(super) struct Scratch {
    dir: PathBuf,
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `path` with `suffix` after its file name (`cave.sqlite-wal`).
fn beside(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

impl Scratch {
    /// Copies `path` and its `-wal`, if any, into a new private folder;
    /// the copy's path.
    fn copy(path: &Path) -> std::io::Result<(Scratch, PathBuf)> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "hedgehog-read-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        builder.create(&dir)?;
        let scratch = Scratch { dir };
        let copy = scratch.dir.join("log.sqlite");
        std::fs::copy(path, &copy)?;
        let wal = beside(path, "-wal");
        if wal.exists() {
            std::fs::copy(wal, beside(&copy, "-wal"))?;
        }
        Ok((scratch, copy))
    }
}

/// What a [`StoreError::NotWritable`] of an existing log adds.
const READERS: &str =
    " (commands that only read, such as `hedgehog stations`, `check` and `export`, work on it)";

/// Whether SQLite said it cannot open or write a file (as opposed to a file
/// it read and did not like).
fn cannot_write(e: &StoreError) -> bool {
    matches!(
        e.sqlite_code(),
        Some(ErrorCode::ReadOnly | ErrorCode::CannotOpen)
    )
}

impl Store {
    /// Opens the station log at `path`, creating it if it does not exist.
    ///
    /// When another program is setting the same file up at this moment
    /// (the daemon and `hedgehog station` started together), waits for it
    /// (up to 5 s) instead of failing.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(5);
        loop {
            match Self::open_once(path) {
                Err(e) if e.is_transient() && std::time::Instant::now() < give_up => {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                r => return r,
            }
        }
    }

    fn open_once(path: &Path) -> Result<Store, StoreError> {
        let existed = path.exists();
        let not_writable = |why: String| StoreError::NotWritable {
            path: path.to_path_buf(),
            why,
        };
        let conn = Connection::open(path).map_err(|source| {
            if existed {
                StoreError::Corrupt {
                    path: path.to_path_buf(),
                    what: Corruption::File,
                    source: Box::new(source.into()),
                }
            } else {
                not_writable(format!("it cannot be made there ({source})"))
            }
        })?;
        // SQLite opens a file it may only read read-only, silently.
        if conn.is_readonly(MAIN_DB)? {
            return Err(not_writable(format!("the file is read-only{READERS}")));
        }
        // Before anything else: another program may be setting the file
        // up at this moment (switching to WAL takes an exclusive lock).
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let mut store = Store {
            conn,
            path: path.to_path_buf(),
            migration_notes: Vec::new(),
            _scratch: None,
        };
        // The first reads and writes: a folder SQLite cannot write its
        // `-wal` and `-shm` in says so here (the file itself may be
        // writable).
        let folder = |e: StoreError| {
            if cannot_write(&e) {
                not_writable(format!(
                    "SQLite cannot make or write its -wal and -shm files beside it (is {} read-only?){READERS}",
                    match path.parent() {
                        Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
                        _ => "the current folder".to_string(),
                    },
                ))
            } else {
                e
            }
        };
        store.check().map_err(folder)?;
        store
            .conn
            .execute_batch("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;")
            .map_err(|e| folder(e.into()))?;
        // Off while a migration rebuilds a table (the bundled SQLite turns
        // them on by default); checked before each migration commits.
        store.conn.execute_batch("PRAGMA foreign_keys=OFF;")?;
        store.migrate().map_err(folder)?;
        store.conn.execute_batch("PRAGMA foreign_keys=ON;")?;
        Ok(store)
    }

    /// Opens an existing station log for reading (the live view, export,
    /// `hedgehog stations` and `check`), with SQLite's read-only flag: a
    /// read-only file or folder is fine (see the module docs for the one
    /// case read from a private copy).
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        match Self::open_read_only_at(path, path) {
            Err(e) if cannot_write(&e) && path.exists() && !beside(path, "-shm").exists() => {
                let (scratch, copy) = Scratch::copy(path).map_err(|io| StoreError::Invalid(format!(
                    "{}: SQLite needs a {}-shm file beside it to read a WAL log, and cannot make one there; copying the log to a temporary folder failed too: {io}",
                    path.display(),
                    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
                )))?;
                let mut store = Self::open_read_only_at(&copy, path)?;
                store._scratch = Some(scratch);
                Ok(store)
            }
            r => r,
        }
    }

    /// Opens `file` read-only, calling it `path` in messages.
    fn open_read_only_at(file: &Path, path: &Path) -> Result<Store, StoreError> {
        let conn = Connection::open_with_flags(
            file,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|source| StoreError::Corrupt {
            path: path.to_path_buf(),
            what: Corruption::File,
            source: Box::new(source.into()),
        })?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let store = Store {
            conn,
            path: path.to_path_buf(),
            migration_notes: Vec::new(),
            _scratch: None,
        };
        store.check()?;
        let v = store.user_version()?;
        if v < schema::VERSION {
            return Err(StoreError::Outdated {
                path: path.to_path_buf(),
                found: v,
                known: schema::VERSION,
            });
        }
        Ok(store)
    }

    fn corrupt(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Corrupt {
            path: self.path.clone(),
            what: Corruption::File,
            source: Box::new(source.into()),
        }
    }

    fn user_version(&self) -> Result<i32, StoreError> {
        self.conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(|e| self.corrupt(e))
    }

    fn check(&self) -> Result<(), StoreError> {
        // One statement, one snapshot: a program setting the file up at
        // this moment commits its first step whole or not at all.
        let (app, tables): (i32, i64) = self
            .conn
            .query_row(
                "SELECT (SELECT application_id FROM pragma_application_id),
                        (SELECT count(*) FROM sqlite_master)",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .map_err(|e| self.corrupt(e))?;
        if app == 0 && tables == 0 {
            // A new (or empty) file: ours to set up.
            return Ok(());
        }
        if app != schema::APPLICATION_ID {
            return Err(StoreError::NotOurs {
                path: self.path.clone(),
                found: app,
            });
        }
        let v = self.user_version()?;
        if v > schema::VERSION {
            return Err(StoreError::TooNew {
                path: self.path.clone(),
                found: v,
                known: schema::VERSION,
            });
        }
        Ok(())
    }

    /// Runs the migrations the file lacks, each in one transaction, with
    /// foreign keys off (a table is rebuilt) and checked before commit.
    ///
    /// The version is read again inside each step's exclusive transaction:
    /// two programs opening a new log at once (the daemon and `hedgehog
    /// station`) do not both run a step.
    fn migrate(&mut self) -> Result<(), StoreError> {
        loop {
            let tx = self
                .conn
                .transaction_with_behavior(TransactionBehavior::Exclusive)?;
            let v: i32 = tx.query_row("PRAGMA user_version", [], |r| r.get(0))?;
            let i = v.max(0) as usize;
            let Some(step) = schema::MIGRATIONS.get(i) else {
                return Ok(());
            };
            match step {
                schema::Migration::Sql(sql) => tx.execute_batch(sql)?,
                schema::Migration::Code(f) => self.migration_notes.extend(f(&tx)?),
            }
            let broken: i64 =
                tx.query_row("SELECT count(*) FROM pragma_foreign_key_check", [], |r| {
                    r.get(0)
                })?;
            if broken > 0 {
                // Rolled back when `tx` drops: the file stays as it was.
                return Err(StoreError::Invalid(format!(
                    "{}: migrating to schema version {} left {broken} broken references; the file is left as it was",
                    self.path.display(),
                    i + 1
                )));
            }
            tx.pragma_update(None, "application_id", schema::APPLICATION_ID)?;
            tx.pragma_update(None, "user_version", (i + 1) as i32)?;
            tx.commit()?;
        }
    }

    /// What the migrations run by this opening did that the surveyor
    /// should hear about (also kept in the file's `migration_notes`).
    pub fn migration_notes(&self) -> &[schema::MigrationNote] {
        &self.migration_notes
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Changes whenever another connection commits: poll it cheaply, then
    /// read only the rows after the last id seen.
    pub fn data_version(&self) -> Result<i64, StoreError> {
        Ok(self
            .conn
            .query_row("PRAGMA data_version", [], |r| r.get(0))?)
    }
}
