//! Therion `.th`: one `survey` per trip holding a `centreline` with its
//! date, team, instruments, units, declination, legs as their individual
//! shots and splays (`-`, the anonymous station, inside `flags splay`).
//! Compiled by `therion` with a `thconfig` that sources the file. The
//! trips are one cave: a station several exported trips name is equated
//! after the surveys (`equate 4@day_1 4@day_2`).
//!
//! Station names are written as for Survex (see [`super::survex`]):
//! Therion is case-sensitive and takes `1.10` as a name, and characters
//! outside letters, digits, `_ - .` are written `+XX`. Survey identifiers
//! are the trip name with other characters as `_` (the title keeps the
//! name). Comments are `#`; zero-shots are comments.
//!
//! Positions: Therion computes them with Survex's engine, so the file
//! takes the same care as the `.svx` (equal weight for every leg shot: tiny
//! `sd` for length, compass and clino, and no shot of a leg right after
//! another of the same leg; the origin fixed at (0, 0, 0), or in a
//! georeferenced cave each fixed station at its fix (`fix A0 1000 2000
//! 300`), and for
//! `--trip`/`--day` the stations shared with trips not exported fixed at
//! their cave coordinates): its `.3d` matches cavern's and Hedgehog's
//! coordinates. The first station of an untied piece (no leg to the
//! origin's piece, no station shared with it) is fixed at (0, 0, 0) too,
//! since Therion's `fix` needs coordinates and refuses a survey it cannot
//! connect to a fixed station; its comment says that its place in the cave
//! is unknown and the fix is no place.
//!
//! A team member Therion would not read as a person (its `team` takes one
//! or two words, or `First/Surname`; Polygon's team is `Club: member
//! (role)`) is written as a comment, since therion refuses the file
//! otherwise.

use std::collections::BTreeSet;

use super::centreline::{
    THERION, equates, fixes_in, quoted_text, readings_setup, shots, trip_details,
};
use super::{Cave, ExportError, Header, escape_name, one_line, shared_stations, survey_id};

pub(crate) fn render(cave: &Cave, header: &Header) -> Result<Vec<u8>, ExportError> {
    let trips = &cave.trips;
    let mut out = String::from("encoding utf-8\n");
    out.push_str(&format!("# {}\n", header.line()));
    out.push_str(&format!("# Trips: {}\n", cave.what()));
    let mut taken = BTreeSet::new();
    let ids: Vec<String> = trips
        .iter()
        .map(|t| survey_id(&t.trip.details.name, &mut taken))
        .collect();
    for (k, t) in trips.iter().enumerate() {
        let d = &t.trip.details;
        let id = &ids[k];
        out.push('\n');
        out.push_str(&format!(
            "survey {id} -title \"{}\"\n",
            quoted_text(&d.name)
        ));
        if !d.comment.trim().is_empty() {
            out.push_str(&format!("  # {}\n", one_line(&d.comment)));
        }
        out.push_str("  centreline\n");
        trip_details(&mut out, t, &THERION);
        readings_setup(&mut out, t, &THERION);
        for (f, [x, y, z]) in fixes_in(cave, k) {
            out.push_str(&format!(
                "    # {} is {}\n    fix {} {x} {y} {z}\n",
                one_line(&f.station),
                f.why_text(),
                escape_name(&f.station)
            ));
        }
        shots(&mut out, t, &THERION);
        out.push_str("  endcentreline\nendsurvey\n");
    }
    let shared = shared_stations(trips);
    equates(&mut out, &shared, &ids, &THERION);
    Ok(out.into_bytes())
}
