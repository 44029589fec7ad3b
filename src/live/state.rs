//! What the live view remembers between runs (eframe storage): the camera,
//! the station being looked at, the UI scale and panel choices. Plain serde
//! data, apart from everything drawn.

use serde::{Deserialize, Serialize};

use super::camera::Camera;
use super::scene::Scene;

/// The persisted part of the live view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LiveState {
    /// The 3D camera.
    pub camera: Camera,
    /// The station whose shots and findings are shown (none: follow the
    /// current station).
    pub selected: Option<String>,
    /// Show the findings of every station, not only near the focus.
    pub all_findings: bool,
    /// UI scale (egui zoom factor).
    pub zoom: f32,
    /// Have the daemon drive scans (X310 ≥ 2.3, DistoX-BLE).
    pub drive_scan: bool,
    /// Seconds between driven scan shots.
    pub drive_interval_s: f32,
    /// The surveyor has moved the camera: the view no longer frames the
    /// trip by itself as it grows ("Fit trip" gives that back).
    pub framed: bool,
    /// In portrait, the panel shown under the 3D view.
    pub below: Below,
}

/// The panel under the 3D view in portrait (one tap swaps them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Below {
    /// The warnings of the field checks.
    #[default]
    Warnings,
    /// The shot table.
    Shots,
    /// The device panel.
    Device,
}

impl Default for LiveState {
    fn default() -> Self {
        LiveState {
            camera: Camera::default(),
            selected: None,
            all_findings: false,
            zoom: 1.25,
            drive_scan: false,
            drive_interval_s: 1.5,
            framed: false,
            below: Below::Warnings,
        }
    }
}

impl LiveState {
    /// The station the panels are about: the selected one while it is in
    /// the scene, else the trip's current station.
    pub fn focus(&self, scene: &Scene) -> Option<String> {
        self.selected
            .clone()
            .filter(|s| scene.station(s).is_some())
            .or_else(|| scene.current_station.clone())
    }
}
