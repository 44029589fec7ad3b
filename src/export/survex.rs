//! Survex `.svx`: one `*begin`/`*end` block per trip, with its title,
//! date, team, instruments, units and declination, its legs as their
//! individual shots and its splays, read by `cavern` (Survex 1.4). The
//! trips are one cave: a station several exported trips name is
//! `*export`ed from each of their blocks and `*equate`d after the blocks
//! (`*equate day_1!4 day_2!4`), so cavern reads one connected network.
//!
//! Station names. Survex lowercases names and reads `.` as its survey
//! separator, while Hedgehog's names are case-sensitive and often dotted
//! (`1.10`, `2.601`). Each block therefore says `*case preserve` (the file says it before the first
//! block, for the block names too), moves the
//! separator to `!` (`*set separator !`) and lets names hold `_ - . +`
//! (`*set names _-.+`), so `1.10`, `A1` and `a1` are written as they are.
//! Any other character (`!`, spaces, non-ASCII, `+` itself) is written
//! `+XX`, the hex of each UTF-8 byte, and a station named `-` is `+2d`:
//! reversible, see [`super::unescape_name`]. The `.3d` file cavern writes
//! names stations `<block>.<name>` (its output separator is `.`); a shared
//! station has one position under each of its blocks' names.
//!
//! Splays go to anonymous wall stations: a bare `-` is one after
//! `*alias station - ..` (without it, `-` would be one named station and
//! every splay would end there), inside `*flags splay` … `*flags not splay`.
//! Comments are `; ` on a line of their own. Zero-shots are comments (cavern
//! refuses a leg from a station to itself).
//!
//! Positions. Hedgehog's coordinates are the least-squares fit of every leg
//! shot, each with the same weight in every direction. So that cavern
//! computes the same positions, the block sets the tape, compass and clino
//! standard deviations to 1 µm and 1 µ° (each shot's error is then Survex's
//! default position error alone, the same for every shot), and shots of
//! one leg are not on consecutive lines (cavern would average them into a
//! single leg with one shot's weight): a repeated shot comes after the next
//! splay or other leg, or between two earlier lines (only a trip holding
//! nothing but one leg's shots keeps them together, and then their average
//! is what Hedgehog computes too). Zero-shots, comments, come last. Delete the `*sd` lines to have cavern weigh
//! the shots by its own instrument errors instead. The origin is fixed at
//! (0, 0, 0) in a cave with no fixed point. A georeferenced cave (fixed
//! points imported or set with `hedgehog station --fix`) has each fixed
//! station its trips name fixed at its fix instead (`*fix A0 1000 2000
//! 300`, a comment saying where the fix came from), with no standard
//! deviation, so cavern holds every fix exactly, as Hedgehog's adjustment
//! does, and spreads what the legs between two fixes miss over them as
//! Hedgehog does (every shot weighed alike). The first station of each untied piece of the network (no
//! leg to the origin's piece, no station shared with it; a station with
//! shots but no leg is one) is fixed at (0, 0, 0) too, with a comment
//! saying that its place in the cave is unknown and the fix is no place:
//! cavern refuses a survey not connected to a fixed station, and takes
//! only one `*fix` with no coordinates (Survex's spelling for "anywhere")
//! in a whole survey, so a cave with two untied pieces could not use it. A `--trip`/`--day` export
//! also fixes each station its trips share with trips not exported at its
//! cave coordinates (`*fix 12 3.2 -4.75 1.5`), in the block of the first
//! trip naming it, with a comment saying why: cavern then places the
//! trip's stations where the whole cave's adjustment does.

use std::collections::BTreeSet;

use super::centreline::{
    SURVEX, equates, fixes_in, quoted_text, readings_setup, shots, trip_details,
};
use super::{Cave, ExportError, Header, escape_name, one_line, shared_stations, survey_id};

pub(crate) fn render(cave: &Cave, header: &Header) -> Result<Vec<u8>, ExportError> {
    let trips = &cave.trips;
    let mut out = String::new();
    out.push_str(&format!("; {}\n", header.line()));
    out.push_str(&format!("; Trips: {}\n", cave.what()));
    out.push_str(
        "; Station names as in the station log (case kept, dots kept); other characters as +XX.\n",
    );
    // Before the first *begin, so that the survey names keep their case
    // too, and the *equate lines below read names as the blocks do.
    out.push_str("*case preserve\n*set separator !\n*set names _-.+\n");
    let mut taken = BTreeSet::new();
    let ids: Vec<String> = trips
        .iter()
        .map(|t| survey_id(&t.trip.details.name, &mut taken))
        .collect();
    let shared = shared_stations(trips);
    for (k, t) in trips.iter().enumerate() {
        let d = &t.trip.details;
        let id = &ids[k];
        out.push('\n');
        out.push_str(&format!("*begin {id}\n"));
        out.push_str(&format!("*title \"{}\"\n", quoted_text(&d.name)));
        out.push_str("*set separator !\n*set names _-.+\n*alias station - ..\n");
        let exported: Vec<String> = shared
            .iter()
            .filter(|(_, by)| by.contains(&k))
            .map(|(n, _)| escape_name(n))
            .collect();
        for chunk in exported.chunks(8) {
            out.push_str(&format!("*export {}\n", chunk.join(" ")));
        }
        trip_details(&mut out, t, &SURVEX);
        if !d.comment.trim().is_empty() {
            out.push_str(&format!("; {}\n", one_line(&d.comment)));
        }
        readings_setup(&mut out, t, &SURVEX);
        for (f, [x, y, z]) in fixes_in(cave, k) {
            out.push_str(&format!(
                "*fix {} {x} {y} {z}\n; {} is {}\n",
                escape_name(&f.station),
                one_line(&f.station),
                f.why_text()
            ));
        }
        shots(&mut out, t, &SURVEX);
        out.push_str(&format!("*end {id}\n"));
    }
    equates(&mut out, &shared, &ids, &SURVEX);
    Ok(out.into_bytes())
}
