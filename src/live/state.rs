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
    /// What the 3D view shows once a model is reconstructed.
    pub shown: Shown,
    /// How fine *Reconstruct* works.
    pub detail: Detail,
}

/// What the 3D view shows of the cave's walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Shown {
    /// The turtles only.
    #[default]
    Turtles,
    /// The reconstructed model instead of the turtles.
    Model,
    /// Both.
    Both,
}

impl Shown {
    /// Whether the turtles are drawn.
    pub fn turtles(self) -> bool {
        self != Shown::Model
    }

    /// Whether the reconstructed model is drawn (when there is one).
    pub fn model(self) -> bool {
        self != Shown::Turtles
    }
}

/// How fine *Reconstruct* works: its voxel sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Detail {
    /// 20 cm voxels: a look in seconds.
    #[default]
    Quick,
    /// 12 cm, then 10 cm.
    Field,
    /// PMLS's 4 cm, then 3 cm (a minute or more).
    Pmls,
}

impl Detail {
    /// Every choice, coarse to fine.
    pub const ALL: [Detail; 3] = [Detail::Quick, Detail::Field, Detail::Pmls];

    /// The voxel sizes, m, coarse to fine.
    pub fn voxels(self) -> Vec<f64> {
        match self {
            Detail::Quick => vec![0.2],
            Detail::Field => vec![0.12, 0.1],
            Detail::Pmls => vec![0.04, 0.03],
        }
    }

    /// Its name in the menu.
    pub fn words(self) -> &'static str {
        match self {
            Detail::Quick => "Quick look (20 cm voxels)",
            Detail::Field => "Field (12 cm, then 10 cm)",
            Detail::Pmls => "PMLS (4 cm, then 3 cm)",
        }
    }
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
            shown: Shown::Turtles,
            detail: Detail::Quick,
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
