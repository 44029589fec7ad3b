//! Exports from the window: where they go (a folder beside the station
//! log, one name per trip or day and format) and the thread that writes
//! one, so a big export never holds back the scenes. The export itself is
//! `crate::export::export`, the same call as `hedgehog export`.

use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;

use super::messages::{Update, Wake};
use crate::export::{Format, Selection};
use crate::live::commands::CommandError;
use crate::store::NewTrip;

/// Where the live view's exports go: a folder beside the station log.
pub fn export_dir(db: &Path) -> PathBuf {
    let stem = db
        .file_stem()
        .map_or("hedgehog".into(), |s| s.to_string_lossy().into_owned());
    db.with_file_name(format!("{stem}-exports"))
}

/// A file or folder name for an export: the trip's (or day's) name with
/// anything that is not a letter, digit, `-`, `_` or `.` made `_`.
pub fn export_target(dir: &Path, what: &str, format: Format) -> PathBuf {
    let safe: String = what
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let name = if format.writes_folder() {
        format!("{safe}-{}", format.name())
    } else {
        format!("{safe}-{}.{}", format.name(), format.extension())
    };
    dir.join(name)
}

/// Starts exporting `trip` (or every trip of its day) in `format` on its
/// own thread; says what it started, and sends what came of it to `out`
/// (then wakes the window).
pub(super) fn start(
    db: &Path,
    trip: &NewTrip,
    format: Format,
    day: bool,
    out: Sender<Update>,
    wake: Wake,
) -> Result<String, CommandError> {
    let (selection, what) = if day {
        (Selection::Day(trip.date.clone()), trip.date.clone())
    } else {
        (Selection::Trip(trip.name.clone()), trip.name.clone())
    };
    let dir = export_dir(db);
    std::fs::create_dir_all(&dir).map_err(|source| CommandError::ExportFolder {
        dir: dir.clone(),
        source,
    })?;
    let target = export_target(&dir, &what, format);
    let db = db.to_path_buf();
    let started = format!(
        "exporting {what} as {} to {}…",
        format.name(),
        target.display()
    );
    std::thread::Builder::new()
        .name("export".into())
        .spawn(move || {
            let msg = match crate::export::export(&db, &selection, format, &target, true) {
                Ok(sum) => Update::Done(format!(
                    "exported {what} as {}: {} shots, {} stations, {} file(s) in {}{}",
                    format.name(),
                    sum.shots,
                    sum.stations,
                    sum.files.len(),
                    target.display(),
                    sum.untied
                        .iter()
                        .map(|u| format!("; {u}"))
                        .collect::<String>()
                )),
                Err(e) => Update::Failed(format!("export failed: {e}")),
            };
            let _ = out.send(msg);
            wake();
        })
        .map_err(CommandError::ExportThread)?;
    Ok(started)
}
