//! Survey files as the simulated device plays them: read by the
//! `survey-files` crate (PMLS, TopoDroid CSV, PocketTopo text, Polygon
//! `.cave`, told apart by [`survey_files::read_survey`]), each shot turned
//! into the [`ScenarioShot`] a device would have taken, in file order.
//!
//! Every shot is played, those the source marks deleted too: the device
//! took them; TopoDroid deleted them afterwards. A shot's roll is the
//! file's (TopoDroid's `roll` column), 0 when the file gives none; no shot
//! from a file is a backsight. What this module does not do: read files
//! (`survey-files` does), or apply a trip's declination (the device reads
//! magnetic azimuths).

use std::path::Path;

pub use survey_files::{Survey, SurveyError};

use crate::scenario::ScenarioShot;

/// The shots of `survey` as the device takes them, in file order, deleted
/// ones included.
pub fn scenario(survey: &Survey) -> Vec<ScenarioShot> {
    survey
        .records()
        .map(|r| ScenarioShot {
            from: r.shot.from.clone(),
            to: r.shot.to.clone(),
            distance_m: r.shot.distance_m,
            azimuth_deg: r.shot.azimuth_deg,
            inclination_deg: r.shot.inclination_deg,
            roll_deg: r.details.roll_deg.unwrap_or(0.0),
            backsight: false,
        })
        .collect()
}

/// Reads any survey file [`survey_files::read_survey`] reads, as the
/// device plays it ([`scenario`]).
pub fn read_scenario(path: &Path) -> Result<Vec<ScenarioShot>, SurveyError> {
    Ok(scenario(&survey_files::read_survey(path)?))
}
