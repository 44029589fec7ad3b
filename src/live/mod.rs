//! `hedgehog live`: the window at the station. Turtles grow shot by shot in
//! a 3D view, the field checks' findings say where to aim next, the shot
//! table edits the log through the store's reversible edits, and the
//! device panel drives the device the window's own daemon logs.
//!
//! - [`model`]: everything computed without egui, on the worker's
//!   threads: the [`scene`] the window draws, the [`worker`] and its check
//!   thread, the scene read from the log, the turtle meshes, where each
//!   piece of the leg network is drawn, and exports and *Reconstruct*
//!   (the PMLS model, on a thread of its own) from the window;
//! - [`commands`]: the panels' commands and the edits they make;
//! - [`view`]: the 3D view ([`view3d`] its input and labels, [`camera`]
//!   its camera, its glow renderer; the turtles, the reconstructed model
//!   or both);
//! - [`panels`]: the panels (`*_ui`) and the theme; they read the scene
//!   and push actions, which the app carries out;
//! - [`device`]: what the window knows of each device of its daemon;
//! - [`state`]: what is remembered between runs (serde, no drawing);
//! - [`app`]: the eframe app tying them together.
//!
//! Nothing here blocks the UI thread: the log is read and written by the
//! model worker, shots come in through the daemon threads.

pub mod app;
pub mod commands;
pub mod device;
pub mod model;
pub mod panels;
pub mod state;
pub mod view;

pub use app::{DeviceLink, LiveApp, LiveConfig};
pub use model::export::{export_dir, export_target};
pub use model::{scene, worker};
pub use view::{camera, labels, view3d};

/// Why the window could not open.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// No display to open a window on.
    #[error(
        "hedgehog live needs a display (no DISPLAY or WAYLAND_DISPLAY is set); use `hedgehog log` for a headless logger"
    )]
    NoDisplay,
    /// eframe failed.
    #[error("opening the window: {0}")]
    Window(String),
}

/// Whether there is a display to open a window on (Linux: `DISPLAY` or
/// `WAYLAND_DISPLAY`); checked before a daemon is started for nothing.
pub fn check_display() -> Result<(), LiveError> {
    let has_display = ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()));
    if cfg!(target_os = "linux") && !has_display {
        return Err(LiveError::NoDisplay);
    }
    Ok(())
}

/// Opens the window and runs until it is closed.
pub fn run(config: LiveConfig) -> Result<(), LiveError> {
    check_display()?;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Hedgehog")
            .with_app_id("hedgehog-live")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([480.0, 360.0]),
        depth_buffer: 24,
        ..Default::default()
    };
    let mut config = Some(config);
    eframe::run_native(
        "hedgehog-live",
        options,
        Box::new(move |cc| {
            let Some(config) = config.take() else {
                return Err("the window was created twice".into());
            };
            Ok(Box::new(LiveApp::from_eframe(cc, config)))
        }),
    )
    .map_err(|e| LiveError::Window(e.to_string()))
}

/// The default station log: `$XDG_DATA_HOME/hedgehog/live.sqlite`, else
/// `~/.local/share/hedgehog/live.sqlite` (created folder included).
pub fn default_db() -> std::path::PathBuf {
    let base = std::env::var_os("XDG_DATA_HOME")
        .filter(|s| !s.is_empty())
        .map(std::path::PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".local/share"))
        })
        .unwrap_or_else(|| std::path::PathBuf::from("."));
    let dir = base.join("hedgehog");
    let _ = std::fs::create_dir_all(&dir);
    dir.join("live.sqlite")
}
