//! Opening the station log: creating a new file, checking that an existing
//! one is ours and not too new, migrating an older one forward (each step in
//! one transaction), and the read-only opening of the readers.

use std::path::Path;

use rusqlite::{Connection, OpenFlags, TransactionBehavior};

use super::{Corruption, Store, StoreError, schema};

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
        let conn = Connection::open(path).map_err(|source| StoreError::Corrupt {
            path: path.to_path_buf(),
            what: Corruption::File,
            source: Box::new(source.into()),
        })?;
        // Before anything else: another program may be setting the file
        // up at this moment (switching to WAL takes an exclusive lock).
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let mut store = Store {
            conn,
            path: path.to_path_buf(),
            migration_notes: Vec::new(),
        };
        store.check()?;
        store
            .conn
            .execute_batch("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;")?;
        // Off while a migration rebuilds a table (the bundled SQLite turns
        // them on by default); checked before each migration commits.
        store.conn.execute_batch("PRAGMA foreign_keys=OFF;")?;
        store.migrate()?;
        store.conn.execute_batch("PRAGMA foreign_keys=ON;")?;
        Ok(store)
    }

    /// Opens an existing station log for reading (the live view, export).
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        let conn = Connection::open_with_flags(
            path,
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
