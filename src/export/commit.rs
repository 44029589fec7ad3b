//! Writing a rendered export to disk, and the guards before it: the
//! output is never the station log (any spelling of its path, its WAL
//! files) nor any SQLite file; an existing file or a folder holding files
//! is replaced only when asked; two files that are one where letter case
//! does not count are refused. Then the commit: temporary files synced and
//! renamed into place, folders synced after.
//!
//! It knows nothing of formats beyond whether one writes a folder.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{ExportError, Format, quoted, unescape_name};

/// Whether `path` is `db` or one of its WAL files (the same file by
/// canonical path, whatever way it is spelt).
fn is_station_log(path: &Path, db: &Path) -> bool {
    let Ok(p) = std::fs::canonicalize(path) else {
        return false;
    };
    let Ok(d) = std::fs::canonicalize(db) else {
        return false;
    };
    let mut wal = d.clone().into_os_string();
    wal.push("-wal");
    let mut shm = d.clone().into_os_string();
    shm.push("-shm");
    p == d || p.as_os_str() == wal || p.as_os_str() == shm
}

/// Whether the file at `path` starts as a SQLite database does.
fn is_sqlite(path: &Path) -> bool {
    let mut head = [0u8; 16];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok_and(|()| &head == b"SQLite format 3\0")
}

/// Refuses an output that is the station log or a database, and a file
/// that is there already unless `replace`.
fn guard_target(path: &Path, db: &Path, replace: bool) -> Result<(), ExportError> {
    guard_database(path, db)?;
    if path.exists() && !path.is_dir() && !replace {
        return Err(ExportError::Exists {
            path: path.to_path_buf(),
            what: "a file".into(),
        });
    }
    Ok(())
}

/// Refuses an output that is the station log or any SQLite database.
fn guard_database(path: &Path, db: &Path) -> Result<(), ExportError> {
    if is_station_log(path, db) {
        return Err(ExportError::Database {
            path: path.to_path_buf(),
            why: format!("is the station log {} being exported", db.display()),
        });
    }
    if path.is_file() && is_sqlite(path) {
        return Err(ExportError::Database {
            path: path.to_path_buf(),
            why: "is a SQLite database (a station log?)".into(),
        });
    }
    Ok(())
}

pub(super) fn check_output(
    out: &Path,
    format: Format,
    db: &Path,
    replace: bool,
) -> Result<(), ExportError> {
    let bad = |why: String| ExportError::BadOutput {
        path: out.to_path_buf(),
        why,
    };
    guard_database(out, db)?;
    match std::fs::metadata(out) {
        Ok(m) if format.writes_folder() && !m.is_dir() => Err(bad(format!(
            "{format} writes a folder of files, and this is a file"
        ))),
        Ok(m) if !format.writes_folder() && m.is_dir() => Err(bad(format!(
            "is a folder; {format} writes one file: give its name"
        ))),
        Ok(_) if !format.writes_folder() => guard_target(out, db, replace),
        Ok(_) => {
            let n = std::fs::read_dir(out).map_or(0, |d| d.count());
            if n > 0 && !replace {
                return Err(ExportError::Exists {
                    path: out.to_path_buf(),
                    what: format!("a folder holding {n} file(s)"),
                });
            }
            Ok(())
        }
        _ => {
            let parent = parent_dir(out);
            match std::fs::metadata(&parent) {
                Ok(m) if m.is_dir() => Ok(()),
                Ok(_) => Err(bad(format!("{} is not a folder", parent.display()))),
                Err(e) => Err(bad(format!(
                    "folder {} cannot be used: {e}",
                    parent.display()
                ))),
            }
        }
    }
}

/// The guards of a one-file output that is no export format's (the
/// reconstructed model, `super::model`): never the station log nor a
/// database, a file there already only with `replace`, not a folder, in a
/// folder that is there.
pub(super) fn check_file(out: &Path, db: &Path, replace: bool) -> Result<(), ExportError> {
    let bad = |why: String| ExportError::BadOutput {
        path: out.to_path_buf(),
        why,
    };
    guard_database(out, db)?;
    match std::fs::metadata(out) {
        Ok(m) if m.is_dir() => Err(bad("is a folder: give the model file's name".into())),
        Ok(_) => guard_target(out, db, replace),
        Err(_) => {
            let parent = parent_dir(out);
            match std::fs::metadata(&parent) {
                Ok(m) if m.is_dir() => Ok(()),
                Ok(_) => Err(bad(format!("{} is not a folder", parent.display()))),
                Err(e) => Err(bad(format!(
                    "folder {} cannot be used: {e}",
                    parent.display()
                ))),
            }
        }
    }
}

/// Refuses file names that are one file where letter case does not count
/// (`A1.ply`, `a1.ply`), naming the stations.
pub(super) fn check_names(files: &[(String, Vec<u8>)]) -> Result<(), ExportError> {
    let mut seen: std::collections::HashMap<String, &str> = Default::default();
    for (name, _) in files {
        let folded = name.to_lowercase();
        if let Some(first) = seen.insert(folded, name) {
            let station = |f: &str| {
                let stem = f.rsplit_once('.').map_or(f, |(s, _)| s);
                unescape_name(stem).unwrap_or_else(|| stem.to_string())
            };
            return Err(ExportError::NameClash {
                stations: quoted(&[station(first), station(name)]),
                file: name.clone(),
            });
        }
    }
    Ok(())
}

/// Makes a folder's entries durable (Linux: fsync on the directory).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

fn parent_dir(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes the files, durable before any is in place. One file: a temporary
/// file beside it, synced, renamed over it. A folder that is not there (or
/// is empty): every file in a staging folder beside it, synced, and the
/// staging folder renamed into place, so it appears whole or not at all. A
/// folder that holds files (only with `replace`): staged the same way, then
/// each file renamed in; the files replaced are returned. The folders are
/// synced after the renames.
pub(super) fn commit(
    out: &Path,
    folder: bool,
    files: &[(String, Vec<u8>)],
    db: &Path,
) -> Result<(Vec<PathBuf>, Vec<PathBuf>), ExportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ExportError::Io { path, source }
    };
    let write = |path: &Path, bytes: &[u8]| -> std::io::Result<()> {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)?;
        f.write_all(bytes)?;
        f.sync_all()
    };
    let parent = parent_dir(out);
    let name = out
        .file_name()
        .map_or("export".into(), |n| n.to_string_lossy().into_owned());
    if !folder {
        let (_, bytes) = &files[0];
        let replaced = out.exists();
        let temp = parent.join(format!(".{name}.hedgehog-{}.tmp", std::process::id()));
        if let Err(e) = write(&temp, bytes) {
            let _ = std::fs::remove_file(&temp);
            return Err(io(out)(e));
        }
        if let Err(e) = std::fs::rename(&temp, out) {
            let _ = std::fs::remove_file(&temp);
            return Err(io(out)(e));
        }
        sync_dir(&parent).map_err(io(&parent))?;
        let replaced = if replaced {
            vec![out.to_path_buf()]
        } else {
            Vec::new()
        };
        return Ok((vec![out.to_path_buf()], replaced));
    }
    let stage = parent.join(format!(".{name}.hedgehog-{}.tmp", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir(&stage).map_err(io(&stage))?;
    let staged = (|| -> std::io::Result<()> {
        for (f, bytes) in files {
            write(&stage.join(f), bytes)?;
        }
        sync_dir(&stage)
    })();
    if let Err(e) = staged {
        let _ = std::fs::remove_dir_all(&stage);
        return Err(io(out)(e));
    }
    let targets: Vec<PathBuf> = files.iter().map(|(f, _)| out.join(f)).collect();
    let empty = std::fs::read_dir(out).map_or(true, |mut d| d.next().is_none());
    if empty {
        // Whole or not at all.
        if out.exists() {
            let _ = std::fs::remove_dir(out);
        }
        if let Err(e) = std::fs::rename(&stage, out) {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(io(out)(e));
        }
        sync_dir(&parent).map_err(io(&parent))?;
        return Ok((targets, Vec::new()));
    }
    // Into a folder that holds files (asked to replace): nothing is in
    // the way that is a folder, the station log or a database.
    for t in &targets {
        let refused = if t.is_dir() {
            Some(ExportError::BadOutput {
                path: t.clone(),
                why: "is a folder: it cannot be replaced by the exported file".into(),
            })
        } else {
            guard_target(t, db, true).err()
        };
        if let Some(e) = refused {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e);
        }
    }
    let mut replaced = Vec::new();
    for ((f, _), t) in files.iter().zip(&targets) {
        let existed = t.exists();
        if let Err(source) = std::fs::rename(stage.join(f), t) {
            let _ = std::fs::remove_dir_all(&stage);
            let _ = sync_dir(out);
            return Err(ExportError::PartlyWritten {
                path: t.clone(),
                source,
                done: replaced.len(),
                total: targets.len(),
            });
        }
        if existed {
            replaced.push(t.clone());
        }
    }
    let _ = std::fs::remove_dir(&stage);
    sync_dir(out).map_err(io(out))?;
    Ok((targets, replaced))
}
