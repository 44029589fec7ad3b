//! Undoing an edit: reads an edit's row back (its `kind` and `before`
//! columns, as [`super::Before`]), turns it into the values its undo
//! writes (`super::cells`) and writes them in one transaction, marking the
//! row undone; the undo is itself an edit, an `undo` row holding what it
//! replaced, so undoing that (a `redo`, an edit too) puts the edit back.
//! An edit already undone is left as it is; a row whose `before` cannot be
//! read is a typed corruption error, never a default.
//!
//! It does not make the other edits or choose which edit to undo (that is
//! [`super`] and `super::history`).

use rusqlite::{OptionalExtension, TransactionBehavior};

use super::cells::{write_all, writes_of};
use super::history::{Undid, trip_of};
use super::{Before, EditId, record};
use crate::store::{Corruption, Store, StoreError, now_utc};

impl Store {
    /// Undoes an edit: puts back the values it replaced, and records the
    /// undo as an edit of its own (an `undo` row; the undo of an `undo`
    /// row is a `redo` row), which it returns. An edit already undone is
    /// left as it is (`None`).
    pub fn undo(&mut self, edit: EditId) -> Result<Option<EditId>, StoreError> {
        let path = self.path().to_path_buf();
        let tx = self
            .conn()
            .transaction_with_behavior(TransactionBehavior::Immediate)?;
        let (kind, target, before, after, undone): (String, i64, String, String, bool) = tx
            .query_row(
                "SELECT kind, target, before, after, undone FROM edits WHERE id = ?1",
                [edit.0],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
            )
            .optional()?
            .ok_or(StoreError::NotFound {
                what: "edit",
                id: edit.0,
            })?;
        if undone {
            return Ok(None);
        }
        let before = read_before(&kind, &before).map_err(|source| StoreError::Corrupt {
            path,
            what: Corruption::Edit {
                edit,
                kind: kind.clone(),
            },
            source: Box::new(source.into()),
        })?;
        let redo = matches!(before, Before::Undo(_));
        let writes = writes_of(&tx, edit.0, target, before)?;
        let was = write_all(&tx, &writes)?;
        tx.execute("UPDATE edits SET undone = 1 WHERE id = ?1", [edit.0])?;
        let after: serde_json::Value = serde_json::from_str(&after).unwrap_or_default();
        let trip = trip_of(&tx, &kind, target, &after)?;
        let kept = if redo {
            Before::Redo(was)
        } else {
            Before::Undo(was)
        };
        let id = record(
            &tx,
            &now_utc(),
            edit.0,
            &kept,
            &Undid {
                undoes: edit.0,
                trip,
            },
        )?;
        tx.commit()?;
        Ok(Some(id))
    }
}

/// Reads an edit's `kind` and `before` columns back; an unknown kind or a
/// `before` of the wrong shape is an error, never a default.
fn read_before(kind: &str, before: &str) -> Result<Before, serde_json::Error> {
    let before: serde_json::Value = serde_json::from_str(before)?;
    serde_json::from_value(serde_json::json!({ "kind": kind, "before": before }))
}
