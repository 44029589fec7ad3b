//! TopoDroid's CSV export of a trip: `#` header lines (`name:`, `date:`,
//! `team:`, `declination:`), then one shot a line, comma-separated
//! `from, to, tape, compass, clino, ...`; `-` as `to` marks a splay, and a
//! station written `NAME@SURVEY` is `NAME`. The file is one trip, whose
//! initial station is the first one shot from. A file with no shot row (an
//! empty file, or its `#` header lines alone) is an error: there is no
//! trip in it. Not read: the columns after `clino` (they stay in the
//! shot's source line), and any other `#` line.

use std::path::Path;

use crate::check::check_shot;
use crate::error::{SurveyError, err};
use crate::lines::{number, numbered, read};
use crate::survey::{ShotDetails, Source, Survey, SurveyShot, SurveyTrip};

/// A TopoDroid station name without its `@SURVEY`.
fn station(name: &str) -> String {
    match name.split_once('@') {
        Some((s, _)) => s.to_string(),
        None => name.to_string(),
    }
}

/// Reads a TopoDroid CSV export (`from, to, tape, compass, clino, ...`;
/// `-` as `to` marks a splay; `#` lines are headers).
pub fn read_topodroid_csv(path: &Path) -> Result<Survey, SurveyError> {
    let text = read(path)?;
    parse_topodroid_csv(path, &text)
}

/// [`read_topodroid_csv`] on text already read (`path` names it in errors
/// and gives the trip's name when the header has none).
pub fn parse_topodroid_csv(path: &Path, text: &str) -> Result<Survey, SurveyError> {
    let mut trip = SurveyTrip::new(
        "1",
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    let mut survey = Survey::default();
    for (n, line) in numbered(text) {
        if let Some(h) = line.strip_prefix('#') {
            let h = h.trim();
            if let Some(v) = h.strip_prefix("name:") {
                trip.name = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("date:") {
                trip.day = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("team:") {
                trip.team = v.trim().to_string();
            } else if let Some(v) = h.strip_prefix("declination:") {
                // TopoDroid writes `undefined` when none was set (read as
                // 0); anything else must be a finite number, not nan/inf.
                let v = v.trim();
                if !v.is_empty() && v != "undefined" {
                    trip.declination_deg = number(path, n, "declination", v)?;
                }
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            return Err(err(
                path,
                n,
                format!(
                    "expected at least 5 comma-separated fields, found {}",
                    f.len()
                ),
            ));
        }
        let to = station(f[1].trim());
        let mut shot = SurveyShot {
            from: station(f[0].trim()),
            to: (!to.is_empty() && to != "-").then_some(to),
            distance_m: number(path, n, "tape", f[2])?,
            azimuth_deg: number(path, n, "compass", f[3])?,
            inclination_deg: number(path, n, "clino", f[4])?,
        };
        let folded = check_shot(path, n, &mut shot)?;
        if trip.init_station.is_empty() {
            trip.init_station = shot.from.clone();
        }
        survey.push(
            0,
            shot,
            ShotDetails::default(),
            Source::new(path, n, line),
            folded,
        );
    }
    if survey.shots.is_empty() {
        let what = if text.lines().all(|l| l.trim().is_empty()) {
            "empty file"
        } else {
            "only header lines"
        };
        return Err(err(
            path,
            0,
            format!("{what}, no shot rows: a TopoDroid CSV export of a trip has at least one"),
        ));
    }
    survey.trips.push(trip);
    Ok(survey)
}
