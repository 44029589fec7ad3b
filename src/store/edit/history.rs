//! The edits of a trip, newest first, in words ([`EditHistory`]): every
//! edit whoever made it (the live view, `hedgehog station` in a terminal,
//! leg detection's legs and their revisions, an undo, a redo), with the
//! one *Undo* takes back and the one *Redo* takes back.
//!
//! Which trip an edit is of: its target's (a trip's state, a shot's trip,
//! the shots it moved); an edit of a station (a name, a join, a fix) is
//! the cave's and shown with every trip's; an undo or a redo is of the
//! trip of the edit it took back. *Undo* takes back the newest edit not
//! undone that is not itself an undo; *Redo* the newest undo while only
//! redos and undone edits came after it (a new edit ends what can be
//! redone). Reads only; undoing is `super::undo`.

use rusqlite::{Connection, OptionalExtension};
use serde::Serialize;

use super::EditId;
use crate::ids::{StationId, TripId};
use crate::store::{Store, StoreError};

/// How many of the newest edits are looked through for a trip's.
const LOOKED_AT: usize = 400;

/// One edit as the history shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct EditRow {
    /// Its row.
    pub id: EditId,
    /// When (UTC, as stored).
    pub at: String,
    /// Its kind as stored (`current_station`, `make_leg`, `undo`, …).
    pub kind: String,
    /// Its trip (none: an edit of the cave's stations).
    pub trip: Option<TripId>,
    /// Taken back by a later undo (or, for an undo, by a redo).
    pub undone: bool,
    /// The edit an undo or redo took back.
    pub undoes: Option<EditId>,
    /// What it did, in words: "current station Pf7", "leg detection: leg
    /// 3 to 4", "undo: shot 12 deleted".
    pub words: String,
}

/// A trip's edits, newest first, and what *Undo* and *Redo* take back.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EditHistory {
    /// Newest first.
    pub rows: Vec<EditRow>,
    /// The edit *Undo* takes back.
    pub undo: Option<EditId>,
    /// The undo *Redo* takes back.
    pub redo: Option<EditId>,
}

impl EditHistory {
    /// The newest edit, whoever made it.
    pub fn last(&self) -> Option<&EditRow> {
        self.rows.first()
    }

    /// The row of an edit, if listed.
    pub fn row(&self, id: EditId) -> Option<&EditRow> {
        self.rows.iter().find(|r| r.id == id)
    }
}

/// The `after` column of an undo or redo row.
#[derive(Serialize)]
pub(super) struct Undid {
    /// The edit taken back.
    pub undoes: i64,
    /// Its trip.
    pub trip: Option<i64>,
}

/// A shot's trip.
fn shot_trip(c: &Connection, shot: i64) -> Result<Option<i64>, StoreError> {
    Ok(
        c.query_row("SELECT trip_id FROM shots WHERE id = ?1", [shot], |r| {
            r.get(0)
        })
        .optional()?,
    )
}

/// The trip of an edit of `kind` on `target` that set `after` (none: the
/// cave's stations).
pub(super) fn trip_of(
    c: &Connection,
    kind: &str,
    target: i64,
    after: &serde_json::Value,
) -> Result<Option<i64>, StoreError> {
    Ok(match kind {
        "current_station" | "next_station" | "make_leg" | "mark_scan" | "trip_details" => {
            Some(target)
        }
        "deleted" | "to_station" => shot_trip(c, target)?,
        "from_station" => match after.get(0).and_then(|s| s.get(0)).and_then(|s| s.as_i64()) {
            Some(shot) => shot_trip(c, shot)?,
            None => None,
        },
        "undo" | "redo" => after.get("trip").and_then(|t| t.as_i64()),
        _ => None,
    })
}

/// A station's name, or its row id when it has none.
fn name(c: &Connection, id: Option<i64>) -> String {
    match id {
        Some(id) => crate::store::stations::name_of(c, StationId(id))
            .unwrap_or_else(|_| format!("station #{id}")),
        None => "none".into(),
    }
}

/// An edit in words.
fn words(
    c: &Connection,
    kind: &str,
    target: i64,
    before: &serde_json::Value,
    after: &serde_json::Value,
) -> String {
    let id = |v: &serde_json::Value| v.as_i64();
    match kind {
        "deleted" => match after.as_bool() {
            Some(true) => format!("shot {target} deleted"),
            _ => format!("shot {target} restored"),
        },
        "from_station" => {
            let n = after.as_array().map_or(0, Vec::len);
            let to = after.get(0).and_then(|s| s.get(1)).and_then(id);
            format!("{n} shot(s) moved to {}", name(c, to))
        }
        "station_name" => format!(
            "station {} renamed {}",
            before.as_str().unwrap_or("?"),
            after.as_str().unwrap_or("?")
        ),
        "to_station" => match id(after) {
            Some(to) => format!("shot {target} a leg to {}", name(c, Some(to))),
            None => format!("shot {target} a splay"),
        },
        "join_stations" => format!(
            "station {} joined into {}",
            name(c, Some(target)),
            name(c, after.get("into").and_then(id))
        ),
        "mark_scan" => format!(
            "shots marked a scan (run {})",
            after.get("run").and_then(id).unwrap_or(0)
        ),
        "make_leg" => {
            let first = after.get("shots").and_then(|s| s.get(0));
            let from = first.and_then(|s| s.get(1)).and_then(id);
            match first.and_then(|s| s.get(2)).and_then(id) {
                Some(to) => format!(
                    "leg detection: leg {} to {}",
                    name(c, from),
                    name(c, Some(to))
                ),
                None => format!("leg detection: leg taken back, splays of {}", name(c, from)),
            }
        }
        "current_station" => match id(after) {
            Some(s) => format!("current station {}", name(c, Some(s))),
            None => "no current station".into(),
        },
        "next_station" => match after.as_str() {
            Some(n) => format!("the next leg reaches {n}"),
            None => "the next leg's station numbered".into(),
        },
        "fix" => match after.is_null() {
            true => format!("station {} unfixed", name(c, Some(target))),
            false => format!("station {} fixed", name(c, Some(target))),
        },
        "trip_details" => format!(
            "trip details: {}",
            after.get("name").and_then(|n| n.as_str()).unwrap_or("?")
        ),
        k => format!("{k} (edit of {target})"),
    }
}

impl Store {
    /// The newest edit row (0: none). Every edit and every undo and redo
    /// adds a row, so an equal number means the history is as it was.
    pub fn last_edit_id(&self) -> Result<i64, StoreError> {
        Ok(self
            .conn_ref()
            .query_row("SELECT coalesce(max(id), 0) FROM edits", [], |r| r.get(0))?)
    }

    /// The kind of an edit's row (none: no such edit).
    pub fn edit_kind(&self, edit: EditId) -> Result<Option<String>, StoreError> {
        Ok(self
            .conn_ref()
            .query_row("SELECT kind FROM edits WHERE id = ?1", [edit.0], |r| {
                r.get(0)
            })
            .optional()?)
    }

    /// The edits of `trip` (and of the cave's stations), newest first, at
    /// most `limit`, and what *Undo* and *Redo* take back.
    pub fn edit_history(&self, trip: TripId, limit: usize) -> Result<EditHistory, StoreError> {
        let c = self.conn_ref();
        let mut st = c.prepare_cached(
            "SELECT id, at, kind, target, before, after, undone FROM edits ORDER BY id DESC LIMIT ?1",
        )?;
        let raw = st
            .query_map([LOOKED_AT as i64], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, i64>(3)?,
                    r.get::<_, String>(4)?,
                    r.get::<_, String>(5)?,
                    r.get::<_, bool>(6)?,
                ))
            })?
            .collect::<Result<Vec<_>, _>>()?;
        let mut rows: Vec<EditRow> = Vec::new();
        for (id, at, kind, target, before, after, undone) in raw {
            let before: serde_json::Value = serde_json::from_str(&before).unwrap_or_default();
            let after: serde_json::Value = serde_json::from_str(&after).unwrap_or_default();
            let of = trip_of(c, &kind, target, &after)?;
            if of.is_some_and(|t| t != trip.0) {
                continue;
            }
            let undoes = matches!(kind.as_str(), "undo" | "redo").then_some(EditId(target));
            let words = match undoes {
                Some(_) => String::new(),
                None => words(c, &kind, target, &before, &after),
            };
            rows.push(EditRow {
                id: EditId(id),
                at,
                kind,
                trip: of.map(TripId),
                undone,
                undoes,
                words,
            });
        }
        // An undo's words are those of what it took back (oldest first,
        // so a redo of an undo finds the undo's words).
        for k in (0..rows.len()).rev() {
            if let Some(of) = rows[k].undoes {
                let what = rows
                    .iter()
                    .find(|r| r.id == of)
                    .map_or(format!("edit {}", of.0), |r| r.words.clone());
                // An undo of a redo says what it undoes again, a redo of
                // an undo what it does again.
                let what = what
                    .strip_prefix("undo: ")
                    .or_else(|| what.strip_prefix("redo: "))
                    .map(str::to_string)
                    .unwrap_or(what);
                rows[k].words = format!("{}: {what}", rows[k].kind);
            }
        }
        let undo = rows
            .iter()
            .find(|r| !r.undone && r.kind != "undo")
            .map(|r| r.id);
        let redo = rows
            .iter()
            .find(|r| !(r.undone || r.kind == "redo"))
            .filter(|r| r.kind == "undo")
            .map(|r| r.id);
        rows.truncate(limit);
        Ok(EditHistory { rows, undo, redo })
    }
}
