//! `hedgehog import`: a survey file read first (a bad one neither makes
//! nor touches the log), then stored by `hedgehog::import`. Prints each
//! trip stored under another name than the file's (trips of the file that
//! share a name), each row whose inclination beyond ±90° was read as the
//! direction it describes (file, line, the angles as written and read),
//! then each trip with its shot count, then each fixed point the file
//! gives (stored as the cave's fix of that station).

use std::process::ExitCode;

use super::open_log;
use crate::cli::{ImportArgs, ImportFormat};

/// Runs `hedgehog import`.
pub fn run(args: ImportArgs) -> anyhow::Result<ExitCode> {
    let ImportArgs {
        db,
        format,
        trip,
        path,
    } = args;
    use hedgehog::import::{SurveyFormat, read, store_survey};
    let format = match format {
        ImportFormat::Pmls => SurveyFormat::Pmls,
        ImportFormat::TopodroidCsv => SurveyFormat::TopodroidCsv,
        ImportFormat::Polygon => SurveyFormat::Polygon,
        ImportFormat::PockettopoTxt => SurveyFormat::PockettopoTxt,
    };
    // The file first: a bad one neither makes nor touches the log.
    let survey = read(format, &path)?;
    let mut store = open_log(&db)?;
    let summary = store_survey(&mut store, format, &path, &survey, trip.as_deref())?;
    for r in &summary.renamed {
        println!(
            "trip id {} of the file is named {:?} like another of its trips: imported as {:?}",
            r.id, r.name, r.stored_as
        );
    }
    for f in &summary.folded {
        println!("{f}");
    }
    for (name, _, n) in summary.trips {
        println!("imported trip {name:?}: {n} shots");
    }
    for f in &summary.fixes {
        println!(
            "fixed station {} at east {} north {} up {} m ({})",
            f.station, f.position[0], f.position[1], f.position[2], f.source
        );
    }
    Ok(ExitCode::SUCCESS)
}
