//! Export of the cave from the station log: the PMLS input for surface
//! reconstruction, hedgehogs, turtles and point clouds for 3D tools, and
//! the survey files of Survex, Therion, Compass, TopoDroid and PocketTopo.
//!
//! What it does:
//!
//! - [`export`] opens the station log read-only, picks the trips
//!   ([`Selection`]), reads the whole cave once (every trip's shots that
//!   are not deleted, the stations, the origin) and builds its survey
//!   model ([`Snapshot`](crate::survey::snapshot::Snapshot), [`Hedgehogs`](crate::geometry::hedgehog::Hedgehogs), [`Turtle`]): one network over
//!   every trip, each trip's shots turned by its own declination, the
//!   cave's origin at (0, 0, 0), or in a georeferenced cave (fixed points)
//!   the stations placed by the fixes. It renders the whole export in memory,
//!   then writes it: each file to a temporary file beside its destination,
//!   synced, then renamed over it. If anything fails before the renames,
//!   every temporary file is removed and no destination is touched;
//!   nothing half-written is ever left under a destination name.
//! - Station names belong to the cave: a station two trips name is one
//!   station in every format. `--all` is one network: the Survex and
//!   Therion files hold one block per trip (its date, team, declination)
//!   with the shared stations equated, which cavern and therion read as one
//!   connected cave; Compass gets one survey per trip in one `.dat` under
//!   the same names; PMLS every trip in `main.csv`, names as they are.
//! - `--trip`/`--day` write those trips' shots plus what places them where
//!   the whole cave does: the stations they share with trips not exported
//!   are fixed at their cave coordinates (Survex `*fix`, Therion `fix`,
//!   PocketTopo `FIX`; PMLS ties them to station `0` with a leg of their
//!   cave coordinates; Compass, which fixes nothing, ties them to the first
//!   with legs of their coordinate differences). With every shared station
//!   where the whole network puts it, the tools' least squares over the
//!   exported legs alone gives the other stations their cave positions.
//! - Readings are written as read (azimuth without declination; the trip's
//!   declination is stated so the tool applies it), with every digit the
//!   station log holds: numbers are printed in the shortest form that reads
//!   back to the same `f64`. Where a format has no metres (Compass stores
//!   feet) or only single precision (STL), the conversion is the only loss.
//! - Coordinates (hedgehogs, turtles, points, fixed stations) are the
//!   cave's: east, north, up in metres, declination applied, the cave's
//!   origin at (0, 0, 0) or the fixes' frame: the coordinates `hedgehog
//!   stations` prints.
//! - Fixed points (georeferencing): each format writes the cave's fixes
//!   as far as it can hold them: Survex `*fix`, Therion `fix` and
//!   PocketTopo `FIX` at the fix (no origin fixed at 0 then); Compass's
//!   `.dat` holds none (a project's `.mak` does, not written here), so the
//!   first survey's header comment lists them for the `.mak`; PMLS reads
//!   no coordinates, so its files are in the cave's frame moved to put
//!   station `0` at PMLS's origin, and `main.csv`'s first comment says
//!   where that origin is. The other formats' coordinates are the fixes'.
//! - Hedgehogs, turtles and points are per station of the cave: a station
//!   is one hedgehog, one turtle, one file (named by the station), its
//!   splays from every trip that shot them. `--trip`/`--day` write the
//!   stations those trips' shots name, each with its whole-cave turtle.
//! - Legs are written as their individual shots, in the order taken (PMLS,
//!   which places the stations itself in file order and closes no loop,
//!   gets by default each leg as the vector between its stations as
//!   Hedgehog places them: see `pmls`; [`PmlsLegs::Measured`] writes its
//!   shots as read). A
//!   backsight shot (the reverse bit of an X310) is written from the station
//!   it was read at, so every format sees the reading as a foresight.
//!   Zero-shots (a shot from a station to itself: the wall normal) go into
//!   the formats that know them (PMLS, TopoDroid, PocketTopo, JSON) and are
//!   comments elsewhere. Shots not yet placed at any station, and readings
//!   that are not finite numbers, are left out, as the survey model leaves
//!   them out.
//! - A piece of the cave's network with no leg to the origin's piece and no
//!   station shared with it (a trip logged without saying where it
//!   started; a station with splays and no leg is one too) is *untied*:
//!   where it lies in the cave is unknown
//!   ([`crate::survey::coords::Pieces`]). PMLS gets no tie for it (a leg
//!   from `0` would say its place is known); Survex and Therion, which
//!   refuse a survey not connected to a fixed station, fix its first
//!   station at 0, 0, 0 with a comment saying its place is unknown and the
//!   fix is no place; Compass ties it to the first fixed station, saying
//!   so in the tie's comment; the coordinate formats write its piece's own
//!   frame. The summary ([`ExportSummary::untied`]) names each such piece
//!   and how the format wrote it.
//! - Station names are case-sensitive everywhere (`A1` and `a1` are two
//!   stations). Each survey tool's name rules are in its module: `survex`
//!   and `therion` keep names such as `1.10` as they are and escape other
//!   characters reversibly as `+XX`; `compass` refuses names over 12
//!   characters with an error naming the station.
//!
//! What it does not do: no reconstruction (the PMLS pipeline does that from
//! the `pmls` export), no extended hedgehogs as points (PMLS finds which
//! stations see which splays by ray casting; the JSON lists each station's
//! neighbours instead), no LRUD (the formats' passage columns are left
//! empty or marked missing). TopoDroid CSV holds one trip per file. A
//! `--trip` export does not carry the other trips' shots: where a trip
//! closes a loop through stations of other trips, the tools keep those
//! stations where the whole cave's adjustment put them, they do not
//! re-adjust the loop.
//!
//! The parts: `format` (the format registry, the selection, the summary
//! and the error), `load` (the cave read from the station log, the trips
//! a selection picks), `text` (numbers, dates, names, the provenance
//! header), `centreline` (the lines Survex and Therion write alike),
//! `commit` (the guards on the output path and the write itself), and
//! one module per format. This module renders and ties them together.

mod centreline;
mod commit;
mod compass;
mod format;
mod hedgehogs;
mod load;
mod mesh;
mod model;
mod pmls;
mod pockettopo;
mod points;
mod survex;
mod text;
mod therion;
mod topodroid;

use std::path::Path;

use crate::cave::{CaveModel, TripPick};
use crate::store::Store;

use commit::{check_names, check_output, commit};
pub use format::{ExportError, ExportOptions, ExportSummary, Format, PmlsLegs, Selection};
pub use load::select;
pub(crate) use load::{
    Cave, ShotKind, TripData, first_trip_naming, shared_stations, tool_order, vector_reading,
};
pub use model::{ModelFormat, check_model_output, write_model};
pub use text::unescape_name;
pub(crate) use text::{
    Header, decimal, escape_name, file_stem, one_line, parse_date, quoted, survey_id,
};

#[cfg(doc)]
use crate::geometry::turtle::Turtle;

/// Opens the station log read-only and writes the export (temp file + rename: nothing half-done).
///
/// `out` is never the station log nor any SQLite database; an existing
/// file, or a folder that holds files, is replaced only with `replace`
/// (`--force`): then the summary lists what was replaced.
pub fn export(
    db: &Path,
    selection: &Selection,
    format: Format,
    out: &Path,
    replace: bool,
) -> Result<ExportSummary, ExportError> {
    export_with(
        db,
        selection,
        format,
        out,
        replace,
        &ExportOptions::default(),
    )
}

/// [`export`] with [`ExportOptions`] (`hedgehog export --legs measured`).
pub fn export_with(
    db: &Path,
    selection: &Selection,
    format: Format,
    out: &Path,
    replace: bool,
    options: &ExportOptions,
) -> Result<ExportSummary, ExportError> {
    let store_err = |source| ExportError::Store {
        path: db.to_path_buf(),
        source,
    };
    if !db.exists() {
        return Err(ExportError::NoStationLog(db.to_path_buf()));
    }
    let mut store = Store::open_read_only(db).map_err(store_err)?;
    // One read transaction (the cave model's): the trips, shots and
    // stations as of one moment, so a leg the daemon makes meanwhile is
    // wholly in or wholly out.
    let model = CaveModel::load(&mut store, TripPick::Cave, None).map_err(store_err)?;
    let trips = select(&model.rows().trips, db, selection)?;
    let cave = Cave::of_model(model, &trips);
    if cave.trips.is_empty() {
        return Err(match selection {
            Selection::Trip(name) => ExportError::EmptyTrip(name.clone()),
            _ => ExportError::EmptySelection(quoted(&cave.empty)),
        });
    }
    check_output(out, format, db, replace)?;
    let rendered = render(&cave, format, db, options)?;
    check_names(&rendered.files)?;
    let (files, replaced) = commit(out, format.writes_folder(), &rendered.files, db)?;
    let untied = cave
        .untied_pieces()
        .into_iter()
        .map(|(root, stations)| {
            format!(
                "untied from {root} ({}): no leg or shared station ties it to the cave, so its place in the cave is unknown; {}",
                stations.join(", "),
                format.untied_words()
            )
        })
        .collect();
    Ok(ExportSummary {
        files,
        replaced,
        untied,
        notes: rendered.notes,
        trips: cave.trips.len(),
        stations: rendered.stations,
        shots: rendered.shots,
        splays: rendered.splays,
    })
}

/// An export rendered in memory.
pub(crate) struct Rendered {
    /// File names (relative to the output folder; "" for a single file) and
    /// their bytes.
    pub files: Vec<(String, Vec<u8>)>,
    pub stations: usize,
    pub shots: usize,
    pub splays: usize,
    /// What the format says of how it wrote the cave, for the summary.
    pub notes: Vec<String>,
}

impl Rendered {
    /// One file, counting the shots and stations of the survey formats
    /// (a station shared by two trips once).
    fn survey_file(bytes: Vec<u8>, cave: &Cave) -> Rendered {
        Rendered {
            files: vec![(String::new(), bytes)],
            stations: cave.stations.len(),
            shots: cave.trips.iter().map(|t| t.shots.len()).sum(),
            splays: cave.trips.iter().map(|t| t.splay_count()).sum(),
            notes: Vec::new(),
        }
    }
}

fn render(
    cave: &Cave,
    format: Format,
    db: &Path,
    options: &ExportOptions,
) -> Result<Rendered, ExportError> {
    let header = Header::new(db);
    let trips = &cave.trips;
    let one = |format| -> Result<&TripData, ExportError> {
        match trips.as_slice() {
            [t] => Ok(t),
            _ => Err(ExportError::ManyTrips {
                format,
                n: trips.len(),
                trips: cave.what(),
            }),
        }
    };
    Ok(match format {
        Format::Pmls => pmls::render(cave, options.pmls_legs)?,
        Format::HedgehogsJson => hedgehogs::json(cave, &header),
        Format::HedgehogsOff => hedgehogs::off(cave, &header),
        Format::TurtlesPly | Format::TurtlesObj | Format::TurtlesStl => {
            mesh::render(cave, format, &header)?
        }
        Format::PointsPly | Format::PointsXyz | Format::PointsLas => {
            points::render(cave, format, &header)?
        }
        Format::Survex => Rendered::survey_file(survex::render(cave, &header)?, cave),
        Format::Therion => Rendered::survey_file(therion::render(cave, &header)?, cave),
        Format::Compass => Rendered::survey_file(compass::render(cave, &header)?, cave),
        Format::TopodroidCsv => {
            let t = one(format)?;
            Rendered::survey_file(topodroid::render(t, &header)?, cave)
        }
        Format::PockettopoTxt => Rendered::survey_file(pockettopo::render(cave, &header)?, cave),
    })
}

#[cfg(test)]
mod tests {
    use super::load::{FixReason, NamedShot};
    use super::*;
    use crate::store::{ShotRowId, Trip};

    #[test]
    fn names_escape_reversibly_and_keep_dots_and_case() {
        for n in [
            "1.10", "A1", "a1", "-1", "-", "Plöm 1", "a+b", "x_y", "%", "é@,",
        ] {
            let e = escape_name(n);
            assert!(
                e.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"_-.+".contains(&b)),
                "{e}"
            );
            assert_eq!(unescape_name(&e).as_deref(), Some(n), "{n} -> {e}");
        }
        assert_eq!(escape_name("1.10"), "1.10");
        assert_eq!(escape_name("-"), "+2d");
        assert_ne!(escape_name("A1"), escape_name("a1"));
    }

    #[test]
    fn numbers_keep_every_digit() {
        for x in [
            3.246,
            90.0,
            0.1 + 0.2,
            1e-7,
            123456.789,
            -12.34,
            71.19873046875,
        ] {
            assert_eq!(decimal(x).parse::<f64>().unwrap(), x);
            assert!(!decimal(x).contains('e'), "{}", decimal(x));
        }
        assert_eq!(decimal(-0.0), "0");
    }

    #[test]
    fn dates_as_surveyors_write_them() {
        assert_eq!(parse_date("2022.01.29"), Some((2022, 1, 29)));
        assert_eq!(parse_date("2008-01-01 "), Some((2008, 1, 1)));
        assert_eq!(parse_date("2026-12-13T04:12:00.000Z"), Some((2026, 12, 13)));
        assert_eq!(parse_date("2023-02-29"), None);
        assert_eq!(parse_date("yesterday"), None);
        assert_eq!(parse_date("29.01.2022"), None);
    }

    #[test]
    fn a_vector_as_a_reading_reads_back_to_the_vector() {
        for v in [
            [3.0, 4.0, 12.0],
            [-2.5, 0.5, -1.0],
            [0.0, -7.0, 0.0],
            [1e-3, 0.0, 0.0],
        ] {
            for decl in [0.0, 3.0, -4.25, 359.0] {
                let (d, az, inc) = vector_reading(v, decl);
                assert!((0.0..360.0).contains(&az), "{az}");
                let back = crate::survey::coords::reading_vector(d, az, inc, decl);
                for k in 0..3 {
                    assert!((back[k] - v[k]).abs() < 1e-12, "{v:?} {decl}: {back:?}");
                }
            }
        }
        assert_eq!(vector_reading([0.0; 3], 3.0), (0.0, 0.0, 0.0));
    }

    /// A cave of three trips: A goes 0-1-2, B goes on 2-3-4 with a splay
    /// at 1, C is a piece of its own (9-10) and E a station with splays
    /// only.
    fn three_trips() -> (std::path::PathBuf, Store, Vec<Trip>) {
        let dir = std::env::temp_dir().join(format!("hedgehog-export-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("log.sqlite");
        let mut store = Store::open(&db).unwrap();
        let leg = |f: &str, t: Option<&str>, az: f64| crate::store::ImportedShot {
            from: f.into(),
            to: t.map(Into::into),
            distance_m: 5.0,
            azimuth_deg: az,
            inclination_deg: 1.0,
            ..Default::default()
        };
        for (name, decl, shots) in [
            (
                "A",
                0.0,
                vec![leg("0", Some("1"), 10.0), leg("1", Some("2"), 80.0)],
            ),
            (
                "B",
                3.0,
                vec![
                    leg("2", Some("3"), 170.0),
                    leg("3", Some("4"), 200.0),
                    leg("1", None, 0.0),
                ],
            ),
            (
                "C",
                0.0,
                vec![leg("9", Some("10"), 45.0), leg("E", None, 0.0)],
            ),
        ] {
            let t = store
                .create_trip(&crate::store::NewTrip {
                    name: name.into(),
                    declination_deg: decl,
                    ..Default::default()
                })
                .unwrap();
            store.import_shots(t, "test", &shots).unwrap();
        }
        let trips = store.trips().unwrap();
        (db, store, trips)
    }

    #[test]
    fn the_stations_to_fix_come_from_the_survey_model_and_the_trips_left_out() {
        let (_db, mut store, trips) = three_trips();
        let by = |names: &[&str]| -> Vec<Trip> {
            trips
                .iter()
                .filter(|t| names.contains(&t.details.name.as_str()))
                .cloned()
                .collect()
        };
        let fixes = |names: &[&str], store: &mut Store| -> Vec<(String, FixReason)> {
            Cave::load(store, &by(names))
                .unwrap()
                .fixed
                .into_iter()
                .map(|f| (f.station, f.why))
                .collect()
        };
        // The whole cave: the origin, the untied piece of C, and E with no
        // leg, an untied piece of its own.
        assert_eq!(
            fixes(&["A", "B", "C"], &mut store),
            vec![
                ("0".to_string(), FixReason::Origin),
                ("9".to_string(), FixReason::Piece),
                ("E".to_string(), FixReason::Piece),
            ]
        );
        let cave = Cave::load(&mut store, &by(&["A", "B", "C"])).unwrap();
        let untied: Vec<(&str, bool)> = cave
            .fixed
            .iter()
            .map(|f| (f.station.as_str(), f.untied))
            .collect();
        assert_eq!(untied, [("0", false), ("9", true), ("E", true)]);
        assert_eq!(
            cave.untied_pieces(),
            [("9", vec!["9", "10"]), ("E", vec!["E"])]
        );
        // B alone: where it joins A (2, and 1 where it shot a splay), at
        // the cave's coordinates.
        let cave = Cave::load(&mut store, &by(&["B"])).unwrap();
        let joins: Vec<&str> = cave.fixed.iter().map(|f| f.station.as_str()).collect();
        assert_eq!(joins, vec!["2", "1"]);
        for f in &cave.fixed {
            assert_eq!(f.why, FixReason::Joins(vec!["A".to_string()]));
            assert_eq!(f.position, cave.snapshot.coordinates.positions[&f.station]);
            assert_ne!(f.position, [0.0; 3]);
        }
        // The stations B names, each once, B's shots only.
        assert_eq!(cave.stations, ["1", "2", "3", "4"].map(String::from).into());
        assert_eq!(cave.trips.len(), 1);
        assert_eq!(cave.trips[0].shots.len(), 3);
        // A and B: the origin only.
        assert_eq!(
            fixes(&["A", "B"], &mut store),
            vec![("0".to_string(), FixReason::Origin)]
        );
        // Shared stations of A and B, by trip index.
        let cave = Cave::load(&mut store, &by(&["A", "B"])).unwrap();
        assert_eq!(
            shared_stations(&cave.trips),
            vec![("1".to_string(), vec![0, 1]), ("2".to_string(), vec![0, 1])]
        );
    }

    fn shot(id: i64, from: &str, to: Option<&str>) -> NamedShot {
        NamedShot {
            id: ShotRowId(id),
            from: from.into(),
            to: to.map(Into::into),
            kind: match to {
                None => ShotKind::Splay,
                Some(t) if t == from => ShotKind::ZeroShot,
                Some(_) => ShotKind::Leg,
            },
            distance_m: 1.0,
            azimuth_deg: 0.0,
            inclination_deg: 0.0,
        }
    }

    #[test]
    fn tool_order_never_puts_a_leg_shot_after_the_same_leg() {
        let shots = vec![
            shot(1, "A", Some("B")),
            shot(2, "A", Some("B")),
            shot(3, "A", Some("B")),
            shot(4, "B", None),
            shot(5, "B", None),
            shot(6, "B", Some("C")),
            shot(7, "B", Some("C")),
            shot(8, "C", None),
        ];
        let order: Vec<i64> = tool_order(&shots).iter().map(|s| s.id.0).collect();
        assert_eq!(order, vec![1, 4, 2, 5, 3, 6, 8, 7]);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (1..=8).collect::<Vec<_>>(), "every shot once");
        // A leg repeated at the very end goes between earlier lines.
        let shots = vec![
            shot(1, "A", None),
            shot(2, "A", Some("B")),
            shot(3, "B", None),
            shot(4, "B", Some("C")),
            shot(5, "B", Some("C")),
            shot(6, "B", Some("C")),
            shot(7, "C", Some("C")),
        ];
        let order: Vec<i64> = tool_order(&shots).iter().map(|s| s.id.0).collect();
        assert_eq!(order.len(), 7);
        assert_eq!(order.last(), Some(&7), "the zero-shot last");
        let legs: Vec<Option<(&str, &str)>> = order
            .iter()
            .map(|id| {
                let s = &shots[*id as usize - 1];
                (s.kind == ShotKind::Leg).then(|| (s.from.as_str(), s.to.as_deref().unwrap()))
            })
            .collect();
        for w in legs.windows(2) {
            assert!(w[0].is_none() || w[0] != w[1], "{order:?}");
        }
    }
}
