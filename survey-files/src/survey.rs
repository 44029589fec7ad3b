//! What the readers return: a [`Survey`] of [`SurveyTrip`]s and shots, each shot
//! a [`SurveyShot`] (the reading) with its [`ShotDetails`] (the rest of
//! what the file says) and its [`Source`] (file, line, text); the
//! [`FixedPoint`]s the file gives; the [`Folded`] rows. Plain data: no
//! reading here, and nothing of the simulator's or the logger's types.

use std::fmt;
use std::path::PathBuf;

/// A shot's reading as the file holds it (after the fold of an
/// inclination beyond ±90°, see the crate's docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyShot {
    /// Station the shot was taken from (as the file names it).
    pub from: String,
    /// Station it was aimed at, for a leg; `None` for a splay.
    pub to: Option<String>,
    /// Distance in metres.
    pub distance_m: f64,
    /// Azimuth in degrees, as read (no declination applied).
    pub azimuth_deg: f64,
    /// Inclination in degrees, within ±90°.
    pub inclination_deg: f64,
}

impl SurveyShot {
    /// A leg (aimed at a station, possibly its own `from` for a zero-shot),
    /// not a splay.
    pub fn is_leg(&self) -> bool {
        self.to.is_some()
    }
}

/// Where a shot came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    /// The file.
    pub path: PathBuf,
    /// Its 1-based line.
    pub line: usize,
    /// The line's text, decoded to UTF-8, without its line end.
    pub text: String,
}

impl Source {
    /// Line `line` of `path`, reading `text`.
    pub(crate) fn new(path: &std::path::Path, line: usize, text: &str) -> Source {
        Source {
            path: path.to_path_buf(),
            line,
            text: text.to_string(),
        }
    }
}

/// A station whose coordinates the file gives.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPoint {
    /// The station.
    pub station: String,
    /// Easting in metres, as written.
    pub east_m: f64,
    /// Northing in metres, as written.
    pub north_m: f64,
    /// Altitude in metres, as written.
    pub up_m: f64,
    /// The file the coordinates are in.
    pub path: PathBuf,
    /// The 1-based line of the coordinates, in that file.
    pub line: usize,
}

/// A trip as its file describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyTrip {
    /// The trip id: PMLS's `<id>` (the `<id>.csv` file), the 1-based
    /// position of the trip in a Polygon, PocketTopo or TopoDroid file.
    pub id: String,
    /// Its name.
    pub name: String,
    /// Date as written (PMLS, TopoDroid, PocketTopo) or as `YYYY.MM.DD`
    /// (Polygon, whose files hold a day count).
    pub day: String,
    /// Team as written (Polygon: the club, then the members with their
    /// roles in parentheses).
    pub team: String,
    /// The trip's comment as written, else empty.
    pub comment: String,
    /// Magnetic declination in degrees (not applied to the shots).
    pub declination_deg: f64,
    /// PMLS: the station at the origin, when set. Polygon: the fixed
    /// point's station, when there is one. TopoDroid CSV and PocketTopo:
    /// the first station shot from.
    pub init_station: String,
    /// A station of the trip with known coordinates (Polygon's `Fix
    /// point:`), when the file gives one.
    pub fixed: Option<FixedPoint>,
    /// Instruments as the file lists them (Polygon), else empty.
    pub instruments: String,
}

impl SurveyTrip {
    pub(crate) fn new(id: impl Into<String>, name: impl Into<String>) -> SurveyTrip {
        SurveyTrip {
            id: id.into(),
            name: name.into(),
            day: String::new(),
            team: String::new(),
            comment: String::new(),
            declination_deg: 0.0,
            init_station: String::new(),
            fixed: None,
            instruments: String::new(),
        }
    }
}

/// What a file says about a shot besides its reading.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ShotDetails {
    /// How many `|`-separated fields the PMLS line had (0 for other
    /// formats): tells which layout the fields below were read in.
    pub fields: usize,
    /// The file's own id for the shot (PMLS field 2), as written.
    pub shot_id: Option<String>,
    /// Roll in degrees, when the file gives it.
    pub roll_deg: Option<f64>,
    /// TopoDroid's `acceleration` (the G magnitude, device units).
    pub acceleration: Option<f64>,
    /// TopoDroid's `magnetic` (the M magnitude, device units).
    pub magnetic: Option<f64>,
    /// Magnetic dip in degrees.
    pub dip_deg: Option<f64>,
    /// TopoDroid's `extend` (-1 left, 0 vertical, 1 right, 2 ignore, …).
    pub extend: Option<i64>,
    /// TopoDroid's `flag` (0 none, 1 surface, 2 duplicate, …).
    pub flag: Option<i64>,
    /// TopoDroid's `leg` (the block type: 0 normal, 1 extra leg shot, …).
    pub leg: Option<i64>,
    /// TopoDroid's `status` (0 normal, 1 deleted, 2 overshoot, 3 check,
    /// 4 blunder).
    pub status: Option<i64>,
    /// TopoDroid's `type` (0 DistoX, 1 manual, -1 DistoX backshot).
    pub shot_type: Option<i64>,
    /// The shot's comment (TopoDroid's `comment`, Polygon's `Note`), else
    /// empty.
    pub comment: String,
    /// Polygon's `Label` column, else empty.
    pub label: String,
    /// Polygon's `Left Right Up Down` at the leg's end, in metres.
    pub lrud_m: Option<[f64; 4]>,
    /// Deleted in the source (TopoDroid status 1). The shot is still in
    /// the survey: the importer stores it deleted.
    pub deleted: bool,
}

/// A survey read from a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Survey {
    /// Trips (one for a TopoDroid CSV).
    pub trips: Vec<SurveyTrip>,
    /// Every shot, in file order, with the trip index it belongs to. Shots
    /// deleted in the source are here too ([`ShotDetails::deleted`]).
    pub shots: Vec<(usize, SurveyShot)>,
    /// For each shot, what the file says besides the reading.
    pub details: Vec<ShotDetails>,
    /// For each shot, where it came from: file, 1-based line, the line's
    /// text.
    pub sources: Vec<Source>,
    /// The shots whose inclination was written beyond ±90° and which
    /// were read as the direction they describe (see the crate's docs),
    /// in file order.
    pub folded: Vec<Folded>,
    /// Stations whose coordinates the file gives for the whole survey,
    /// not for one trip (PocketTopo's `FIX` section), in file order; a
    /// Polygon survey's fixed point is its trip's [`SurveyTrip::fixed`].
    pub fixed: Vec<FixedPoint>,
}

impl Survey {
    /// Every fixed point the file gives: the survey's, then each trip's,
    /// in file order.
    pub fn fixed_points(&self) -> impl Iterator<Item = &FixedPoint> + '_ {
        self.fixed
            .iter()
            .chain(self.trips.iter().filter_map(|t| t.fixed.as_ref()))
    }
}

/// A row whose inclination is beyond ±90°, read as the direction it
/// describes: the shot holds the folded reading, this the one written.
#[derive(Debug, Clone, PartialEq)]
pub struct Folded {
    /// Index of the shot in [`Survey::shots`].
    pub shot: usize,
    /// The file.
    pub path: PathBuf,
    /// Its 1-based line.
    pub line: usize,
    /// The azimuth as written, in degrees.
    pub azimuth_written_deg: f64,
    /// The inclination as written, in degrees.
    pub inclination_written_deg: f64,
    /// The azimuth read (the written one turned by 180°, in [0°, 360°)).
    pub azimuth_deg: f64,
    /// The inclination read, within ±90°.
    pub inclination_deg: f64,
}

impl fmt::Display for Folded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}: inclination {}° is beyond ±90°: read as the direction it describes, inclination {}° at azimuth {}° (written {}°)",
            self.path.display(),
            self.line,
            self.inclination_written_deg,
            self.inclination_deg,
            self.azimuth_deg,
            self.azimuth_written_deg
        )
    }
}

/// One shot of a survey with everything known about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotRecord<'a> {
    /// Index of its trip in [`Survey::trips`].
    pub trip_index: usize,
    /// Its trip.
    pub trip: &'a SurveyTrip,
    /// The reading.
    pub shot: &'a SurveyShot,
    /// The rest.
    pub details: &'a ShotDetails,
    /// File, 1-based line, text.
    pub source: &'a Source,
}

impl Survey {
    /// Every shot with its trip, details and source, in order.
    pub fn records(&self) -> impl Iterator<Item = ShotRecord<'_>> + '_ {
        self.shots
            .iter()
            .zip(&self.details)
            .zip(&self.sources)
            .filter_map(|(((t, shot), details), source)| {
                Some(ShotRecord {
                    trip_index: *t,
                    trip: self.trips.get(*t)?,
                    shot,
                    details,
                    source,
                })
            })
    }

    /// Appends another survey's trips and shots after these (for example
    /// PMLS hedgehogs after the Polygon centreline they hang off), so the
    /// result reads as one survey; trip indices of `other` are shifted.
    pub fn extend(&mut self, other: Survey) {
        let base = self.trips.len();
        let shots = self.shots.len();
        self.trips.extend(other.trips);
        self.folded.extend(other.folded.into_iter().map(|f| Folded {
            shot: f.shot + shots,
            ..f
        }));
        self.shots
            .extend(other.shots.into_iter().map(|(t, s)| (t + base, s)));
        self.details.extend(other.details);
        self.sources.extend(other.sources);
        self.fixed.extend(other.fixed);
    }

    /// Adds a shot that `check::check_shot` passed; `folded` is what it
    /// returned (the reading as written, when the shot was folded).
    pub(crate) fn push(
        &mut self,
        trip: usize,
        shot: SurveyShot,
        details: ShotDetails,
        source: Source,
        folded: Option<(f64, f64)>,
    ) {
        if let Some((azimuth_written_deg, inclination_written_deg)) = folded {
            self.folded.push(Folded {
                shot: self.shots.len(),
                path: source.path.clone(),
                line: source.line,
                azimuth_written_deg,
                inclination_written_deg,
                azimuth_deg: shot.azimuth_deg,
                inclination_deg: shot.inclination_deg,
            });
        }
        self.shots.push((trip, shot));
        self.details.push(details);
        self.sources.push(source);
    }
}
