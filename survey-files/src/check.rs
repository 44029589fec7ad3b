//! What every reader does to a row's reading before it keeps it: the range
//! checks that refuse it, and the fold of an inclination beyond ±90° into
//! the direction it describes (the crate's docs say why).

use std::path::Path;

use crate::error::{SurveyError, err};
use crate::survey::SurveyShot;

/// The largest distance a DistoX sends, in metres.
pub(crate) const MAX_DISTANCE_M: f64 = 1310.71;

/// Checks a shot's reading: a negative distance, one beyond what a DistoX
/// sends, or an empty from station is an error. An inclination beyond ±90°
/// is folded into the direction it describes ([`fold_direction`]): the shot
/// is changed, and the reading as written, `(azimuth, inclination)`, is
/// returned for [`crate::Survey::folded`].
pub(crate) fn check_shot(
    path: &Path,
    line: usize,
    s: &mut SurveyShot,
) -> Result<Option<(f64, f64)>, SurveyError> {
    if s.distance_m < 0.0 {
        return Err(err(
            path,
            line,
            format!("negative distance {}", s.distance_m),
        ));
    }
    if s.distance_m > MAX_DISTANCE_M {
        return Err(err(
            path,
            line,
            format!(
                "distance {} m is beyond what a DistoX can send",
                s.distance_m
            ),
        ));
    }
    if s.from.is_empty() {
        return Err(err(path, line, "empty from station"));
    }
    let written = (s.azimuth_deg, s.inclination_deg);
    Ok(
        fold_direction(s.azimuth_deg, s.inclination_deg).map(|(azimuth, inclination)| {
            s.azimuth_deg = azimuth;
            s.inclination_deg = inclination;
            written
        }),
    )
}

/// The reading `(azimuth, inclination)` of the direction an inclination
/// beyond ±90° describes: the inclination taken round the circle into
/// ±90° and the azimuth turned by 180° when it passes the vertical
/// (95° at 10° is 85° at 190°; −179.69° at 10° is −0.31° at 190°).
/// `None` when the inclination is within ±90° already. Both finite.
///
/// The folded angles are rounded to 10⁻⁹°, so that −179.69° reads as
/// −0.31°, as a surveyor would fold it, and not as the
/// −0.31000000000000227° of binary arithmetic (10⁻⁹° is a million times
/// finer than any instrument reads).
fn fold_direction(azimuth_deg: f64, inclination_deg: f64) -> Option<(f64, f64)> {
    if (-90.0..=90.0).contains(&inclination_deg) {
        return None;
    }
    let tidy = |v: f64| {
        let r = (v * 1e9).round() / 1e9;
        if r == 0.0 { 0.0 } else { r }
    };
    // Into [-180°, 180°): the same direction.
    let r = (inclination_deg + 180.0).rem_euclid(360.0) - 180.0;
    if (-90.0..=90.0).contains(&r) {
        // A whole number of turns away (450° is 90°): the azimuth stays.
        return Some((azimuth_deg, tidy(r)));
    }
    let inclination = if r > 90.0 { 180.0 - r } else { -180.0 - r };
    let azimuth = (azimuth_deg + 180.0).rem_euclid(360.0);
    Some((tidy(azimuth), tidy(inclination)))
}
