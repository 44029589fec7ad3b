//! `survey-files`: readers of the survey files other programs write —
//! PMLS input (`main.csv` plus one `<id>.csv` per trip, [`pmls`]),
//! TopoDroid's CSV export ([`topodroid`]), PocketTopo's text export
//! ([`pockettopo`]) and Polygon `.cave` centrelines ([`polygon`]) — and
//! [`read_survey`], which tells them apart and reads any of them.
//!
//! One shot per row, in file order: legs appear as the shots the surveyor
//! took, exactly as the table holds them. Values are the readings as
//! taken; a trip's declination is kept on the trip and applied only when
//! positions are computed, never here. Errors ([`SurveyError`]) name the
//! file, the line and what is wrong.
//!
//! What this crate does not do: it stores nothing, joins nothing across
//! trips (station names are returned as written; a later trip that shoots
//! from `4` means station `4` of the survey, which the importer resolves),
//! computes no coordinates, and plays nothing: the logger's importer turns
//! the shots into station-log rows, the simulator into the readings a
//! device sends. It depends on neither.
//!
//! # What a reader returns
//!
//! A [`Survey`]: its [`SurveyTrip`]s, and three lists in step, one entry per shot:
//! [`Survey::shots`] (the reading, [`SurveyShot`], with the index of its
//! trip), [`Survey::details`] (what the file says besides the reading:
//! [`ShotDetails`]) and [`Survey::sources`] (file, line, the line's text:
//! [`Source`]). [`Survey::records`] walks the three together. A shot is a
//! leg when its `to` is set, a splay when it is not ([`SurveyShot::is_leg`]).
//! The fixed points a file gives are [`FixedPoint`]s.
//!
//! # What refuses a row, and inclinations beyond ±90°
//!
//! Every reader refuses a row whose reading is not a reading: a field that
//! is not a finite number (`nan` and `inf` included), a negative distance
//! or one beyond what a DistoX sends (1310.71 m), an empty from station.
//! Such an error names the file and line, and the whole file is refused.
//!
//! An inclination beyond ±90° is not refused. A real survey has a few (a
//! TopoDroid file with −179.69°), and PMLS takes each as the direction
//! its angles describe (it turns the angles into a vector with sines and
//! cosines). So do these readers, in every format (PMLS, TopoDroid CSV,
//! PocketTopo text, Polygon): the inclination is taken round the circle
//! into ±90° and the azimuth turned by 180° when it passes the vertical
//! (95° at azimuth 10° is read as 85° at 190°, −179.69° at 10° as −0.31°
//! at 190°, −90.0001° at 10° as −89.9999° at 190°), the same unit
//! vector. This is stored as the reading rather than the row flagged
//! suspect because it is not suspect: it is a direction, and what every
//! consumer of a reading (station coordinates, turtles, the simulated
//! device's packets, Survex and Therion exports that take only ±90°)
//! needs is that direction within range. Nothing of the row is lost: the
//! line's text stays in [`Survey::sources`] (the importer keeps it as the
//! shot's raw record), and each folded row is listed in
//! [`Survey::folded`] ([`Folded`]) with its file, line and the angles as
//! written, for the importer to say.
//!
//! # The parts
//!
//! - [`pmls`], [`topodroid`], [`pockettopo`], [`polygon`]: one reader per
//!   format, each with its layout in its docs.
//! - `lines` (private): the shared line reader — a file's bytes as UTF-8
//!   text without a byte order mark, its numbered lines, the numbers in
//!   them — and `check` (private), the range checks and the fold every
//!   reader applies to a row's reading.
//! - [`SurveyError`]: the one error type, file, line and what.

#![warn(missing_docs)]

mod check;
mod error;
mod lines;
pub mod pmls;
pub mod pockettopo;
pub mod polygon;
mod survey;
pub mod topodroid;

use std::path::Path;

pub use error::{ErrorKind, SurveyError};
pub use survey::{
    FixedPoint, Folded, ShotDetails, ShotRecord, Source, Survey, SurveyShot, SurveyTrip,
};

/// Reads any supported survey file: a Polygon `.cave` (by its extension or
/// its first line), a PMLS `main.csv` (or a `|`-separated table whose
/// header starts `id|`), a PocketTopo text export, or a TopoDroid CSV
/// export. `hedgehog sim --survey` plays what this reads.
pub fn read_survey(path: &Path) -> Result<Survey, SurveyError> {
    let bytes = lines::read_bytes(path)?;
    if polygon::looks_like_polygon(path, &bytes) {
        return polygon::parse_polygon(path, &bytes);
    }
    let text = lines::utf8(path, bytes)?;
    let first = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .unwrap_or("");
    if first.starts_with("id|") || path.file_name().is_some_and(|n| n == "main.csv") {
        pmls::read_pmls(path)
    } else if matches!(first.trim(), "FIX" | "TRIP" | "DATA") {
        pockettopo::read_pockettopo_txt(path)
    } else {
        topodroid::read_topodroid_csv(path)
    }
}
