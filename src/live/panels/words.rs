//! How findings are said: compass words, where to aim in words and as the
//! device reads it, and the severity word and colour of a finding kind.
//! Words only; the findings' own texts are `geometry::findings`'.

use egui::Color32;

use crate::geometry::checks::{Aim, FindingKind};

/// A compass word for an azimuth.
pub fn compass(azimuth_deg: f64) -> &'static str {
    const P: [&str; 16] = [
        "north",
        "north-north-east",
        "north-east",
        "east-north-east",
        "east",
        "east-south-east",
        "south-east",
        "south-south-east",
        "south",
        "south-south-west",
        "south-west",
        "west-south-west",
        "west",
        "west-north-west",
        "north-west",
        "north-north-west",
    ];
    P[((azimuth_deg.rem_euclid(360.0) / 22.5).round() as usize) % 16]
}

/// Where to aim, in words: "aim north-east, 20° up (read 043° on the
/// device)".
pub fn aim_words(aim: &Aim, declination_deg: f64) -> String {
    let tilt = if aim.inclination_deg.abs() < 8.0 {
        "level".to_string()
    } else if aim.inclination_deg > 80.0 {
        "straight up".to_string()
    } else if aim.inclination_deg < -80.0 {
        "straight down".to_string()
    } else if aim.inclination_deg > 0.0 {
        format!("{:.0}° up", aim.inclination_deg)
    } else {
        format!("{:.0}° down", -aim.inclination_deg)
    };
    format!(
        "aim {}, {tilt} (device {:03.0}° {:+.0}°)",
        compass(aim.azimuth_deg),
        (aim.azimuth_deg - declination_deg).rem_euclid(360.0),
        aim.inclination_deg
    )
}

/// Alarm, guidance or note.
pub fn severity(kind: FindingKind) -> (&'static str, Color32) {
    if kind.is_alarm() {
        ("ALARM", Color32::from_rgb(255, 90, 80))
    } else if kind.is_guidance() {
        ("guidance", Color32::from_rgb(250, 200, 80))
    } else {
        ("note", Color32::from_rgb(170, 180, 200))
    }
}

/// Where an aim points, as a unit vector east, north, up
/// ([`distox_protocol::shot::unit_direction`]).
pub(super) fn direction(aim: &Aim) -> [f64; 3] {
    distox_protocol::shot::unit_direction(aim.azimuth_deg, aim.inclination_deg)
}
