//! PocketTopo's text export: `FIX`, `TRIP` (with `DATE` and `DECLINATION`)
//! and `DATA` sections, tab-separated; [`read_pockettopo_txt`] says the
//! layout. Each `TRIP` starts a trip, named after the file (the second
//! `NAME 2`, and so on), whose initial station is the first one shot from.
//! Not read: the drawings (`PLAN`, `ELEVATION`), a data line's `extend`
//! and anything after it (they stay in the shot's source line).

use std::path::Path;

use crate::check::check_shot;
use crate::error::{SurveyError, err};
use crate::lines::{number, numbered, read};
use crate::survey::{FixedPoint, ShotDetails, Source, Survey, SurveyShot, SurveyTrip};

/// Reads a PocketTopo text export: `FIX`, `TRIP` (with `DATE` and
/// `DECLINATION`) and `DATA` sections; data lines are tab-separated
/// `from to azimuth inclination distance extend`, an empty `to` for a splay.
/// Each `TRIP` starts a new trip. The drawing sections after the data
/// (`PLAN`, `ELEVATION` and what they hold) are skipped.
///
/// `FIX` lines are tab-separated `station east north altitude` (metres;
/// `503.0⇥600123.000⇥200456.000⇥777.770`, ⇥ a tab, in PocketTopo's own
/// `Demo.txt`, which its Therion export writes as `fix 503.0 600123.000
/// 200456.000 777.770`): each is a [`FixedPoint`] of the survey
/// ([`Survey::fixed`]). Fields after the fourth are not read. A `FIX`
/// line with fewer than four fields, an empty station or a coordinate
/// that is not a finite number is an error naming the line; a station
/// fixed twice in one file at different coordinates is an error naming
/// both lines (the same coordinates twice are one fix).
pub fn read_pockettopo_txt(path: &Path) -> Result<Survey, SurveyError> {
    let text = read(path)?;
    parse_pockettopo_txt(path, &text)
}

/// [`read_pockettopo_txt`] on text already read (`path` names it in errors
/// and gives the trip's default name).
pub fn parse_pockettopo_txt(path: &Path, text: &str) -> Result<Survey, SurveyError> {
    let mut survey = Survey::default();
    let mut section = "";
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (n, line) in numbered(text) {
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        match t {
            "FIX" => {
                section = "fix";
                continue;
            }
            "DATA" => {
                section = "data";
                continue;
            }
            "PLAN" | "ELEVATION" => {
                section = "drawing";
                continue;
            }
            "TRIP" => {
                section = "trip";
                let k = survey.trips.len() + 1;
                let name = if k == 1 {
                    stem.clone()
                } else {
                    format!("{stem} {k}")
                };
                survey.trips.push(SurveyTrip::new(k.to_string(), name));
                continue;
            }
            _ => {}
        }
        match section {
            "fix" => {
                let f: Vec<&str> = line.split('\t').collect();
                if f.len() < 4 {
                    return Err(err(
                        path,
                        n,
                        format!(
                            "FIX line: expected station, east, north and altitude, tab-separated; found {} field(s)",
                            f.len()
                        ),
                    ));
                }
                let station = f[0].trim();
                if station.is_empty() {
                    return Err(err(path, n, "FIX line: no station name"));
                }
                let fixed = FixedPoint {
                    station: station.to_string(),
                    east_m: number(path, n, "FIX east", f[1])?,
                    north_m: number(path, n, "FIX north", f[2])?,
                    up_m: number(path, n, "FIX altitude", f[3])?,
                    path: path.to_path_buf(),
                    line: n,
                };
                if let Some(old) = survey.fixed.iter().find(|o| o.station == fixed.station) {
                    if (old.east_m, old.north_m, old.up_m)
                        != (fixed.east_m, fixed.north_m, fixed.up_m)
                    {
                        return Err(err(
                            path,
                            n,
                            format!(
                                "FIX line: station {station:?} is fixed at {} {} {} on line {} and at {} {} {} here",
                                old.east_m,
                                old.north_m,
                                old.up_m,
                                old.line,
                                fixed.east_m,
                                fixed.north_m,
                                fixed.up_m
                            ),
                        ));
                    }
                    continue;
                }
                survey.fixed.push(fixed);
            }
            "trip" => {
                let Some(trip) = survey.trips.last_mut() else {
                    continue;
                };
                if let Some(d) = t.strip_prefix("DATE") {
                    trip.day = d.trim().to_string();
                } else if let Some(d) = t.strip_prefix("DECLINATION") {
                    trip.declination_deg = number(path, n, "declination", d)?;
                }
            }
            "data" => {
                if survey.trips.is_empty() {
                    return Err(err(path, n, "data before any TRIP section"));
                }
                let f: Vec<&str> = line.split('\t').collect();
                if f.len() < 5 {
                    return Err(err(
                        path,
                        n,
                        format!(
                            "expected at least 5 tab-separated fields, found {}",
                            f.len()
                        ),
                    ));
                }
                let to = f[1].trim();
                let mut shot = SurveyShot {
                    from: f[0].trim().to_string(),
                    to: (!to.is_empty()).then(|| to.to_string()),
                    azimuth_deg: number(path, n, "azimuth", f[2])?,
                    inclination_deg: number(path, n, "inclination", f[3])?,
                    distance_m: number(path, n, "distance", f[4])?,
                };
                let folded = check_shot(path, n, &mut shot)?;
                let k = survey.trips.len() - 1;
                if survey.trips[k].init_station.is_empty() {
                    survey.trips[k].init_station = shot.from.clone();
                }
                survey.push(
                    k,
                    shot,
                    ShotDetails::default(),
                    Source::new(path, n, line),
                    folded,
                );
            }
            _ => {}
        }
    }
    if survey.trips.is_empty() {
        return Err(err(
            path,
            0,
            "no TRIP section: not a PocketTopo text export",
        ));
    }
    Ok(survey)
}
