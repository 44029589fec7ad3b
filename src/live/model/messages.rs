//! What the worker and the window say to each other: the model's
//! settings ([`ModelOptions`]), the updates it sends ([`Update`]) and how
//! it wakes the window ([`Wake`]). Shared by the worker, the scene read
//! (`load`) and the export jobs, so that none of them imports another for
//! these. Plain values.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use super::scene::Scene;
use crate::geometry::checks::CheckOptions;

/// Something that wakes the UI when a new scene is ready (egui's
/// `request_repaint`, or nothing in tests).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

/// What the worker tells the UI.
#[derive(Debug, Clone)]
pub enum Update {
    /// A new scene.
    Scene(Arc<Scene>),
    /// A command was carried out.
    Done(String),
    /// A command failed.
    Failed(String),
}

/// Settings of the model.
#[derive(Debug, Clone)]
pub struct ModelOptions {
    /// The station log.
    pub db: PathBuf,
    /// The trip (default: the newest).
    pub trip: Option<String>,
    /// Watch only: no edits.
    pub read_only: bool,
    /// Check settings.
    pub check: CheckOptions,
    /// How often to look for changes.
    pub poll: Duration,
    /// The logging session's store thread, for the edits (`None`: the
    /// editor starts its own at the first edit).
    pub writer: Option<crate::store::writer::StoreWriter>,
}

impl ModelOptions {
    /// Defaults for a log.
    pub fn new(db: PathBuf) -> Self {
        ModelOptions {
            db,
            trip: None,
            read_only: false,
            check: CheckOptions::default(),
            poll: Duration::from_millis(30),
            writer: None,
        }
    }
}
