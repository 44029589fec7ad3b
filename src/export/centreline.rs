//! What the Survex and Therion files write alike, once: a trip's date,
//! team and instruments, and its shots (legs as their individual shots,
//! splays inside splay flags, zero-shots as comments), in each tool's
//! spelling ([`SURVEX`], [`THERION`]).
//!
//! Also the stations the block of trip `k` fixes ([`fixes_in`]) and the
//! equates after the blocks ([`equates`]).
//!
//! Only the lines both tools share: each format module writes its own
//! file frame (blocks, units, declination, fixes, equates).

use super::load::Fix;
use super::{
    Cave, ShotKind, TripData, decimal, escape_name, first_trip_naming, one_line, tool_order,
};

/// How one tool spells the lines both write.
pub(crate) struct Dialect {
    /// Before a command (`*` for Survex, an indent for Therion).
    command: &'static str,
    /// Before a data line.
    data: &'static str,
    /// Before a comment.
    comment: &'static str,
    /// The instrument command with its words, before the quoted text.
    instrument: &'static str,
    /// The tape's name (`tape`, `length`).
    tape: &'static str,
    /// How metres are spelt.
    metres: &'static str,
    /// Before a comment or a command outside the trips' blocks.
    outer_comment: &'static str,
    /// The equate command.
    equate: &'static str,
    /// Station `station` of the block of survey `id`.
    in_survey: fn(id: &str, station: &str) -> String,
    /// Whether the tool takes a team member's name as written (Therion's
    /// `team` takes a person: one or two words, or `First/Surname`).
    person: fn(&str) -> bool,
}

/// Survex `.svx`.
pub(crate) const SURVEX: Dialect = Dialect {
    command: "*",
    data: "",
    comment: "; ",
    instrument: "instrument insts",
    tape: "tape",
    metres: "metres",
    outer_comment: "; ",
    equate: "*equate",
    in_survey: |id, station| format!("{id}!{station}"),
    person: |_| true,
};

/// Therion `.th`, inside a `centreline`.
pub(crate) const THERION: Dialect = Dialect {
    command: "    ",
    data: "    ",
    comment: "    # ",
    instrument: "instrument length compass clino",
    tape: "length",
    metres: "meters",
    outer_comment: "# ",
    equate: "equate",
    in_survey: |id, station| format!("{station}@{id}"),
    person: |name| name.contains('/') || name.split_whitespace().count() <= 2,
};

/// The trip's date (or, if it is not one, a comment quoting it), one team
/// line per member (a member the tool would not read as a person's name,
/// such as Polygon's `Club: member (role)` in Therion, as a comment) and
/// its instruments, if any.
pub(crate) fn trip_details(out: &mut String, t: &TripData, dialect: &Dialect) {
    let Dialect {
        command, comment, ..
    } = dialect;
    let d = &t.trip.details;
    match t.date() {
        Some((y, m, day)) => out.push_str(&format!("{command}date {y:04}.{m:02}.{day:02}\n")),
        None if !d.date.trim().is_empty() => out.push_str(&format!(
            "{comment}date as written: {}\n",
            one_line(&d.date)
        )),
        None => {}
    }
    for member in team(&d.team) {
        if (dialect.person)(&member) {
            out.push_str(&format!("{command}team \"{}\"\n", quoted_text(&member)));
        } else {
            out.push_str(&format!(
                "{comment}team as written: {}\n",
                one_line(&member)
            ));
        }
    }
    if !d.instruments.trim().is_empty() {
        out.push_str(&format!(
            "{command}{} \"{}\"\n",
            dialect.instrument,
            quoted_text(&d.instruments)
        ));
    }
}

/// The units, the trip's declination, the equal weight of every leg shot
/// (tiny standard deviations, as in Hedgehog's adjustment) and the data
/// order `from to length compass clino`.
pub(crate) fn readings_setup(out: &mut String, t: &TripData, dialect: &Dialect) {
    let Dialect {
        command,
        comment,
        tape,
        metres,
        ..
    } = dialect;
    out.push_str(&format!(
        "{command}units {tape} {metres}\n{command}units compass clino degrees\n"
    ));
    out.push_str(&format!(
        "{command}declination {} degrees\n",
        decimal(t.trip.details.declination_deg)
    ));
    out.push_str(&format!(
        "{comment}Every leg shot weighs the same in every direction, as in Hedgehog's adjustment:\n"
    ));
    out.push_str(&format!(
        "{command}sd {tape} 0.000001 {metres}\n{command}sd compass clino 0.000001 degrees\n"
    ));
    out.push_str(&format!(
        "{command}data normal from to {tape} compass clino\n"
    ));
}

/// The trip's shots in the order the tools should read them
/// ([`tool_order`]): legs `from to length compass clino`, splays to `-`
/// inside `flags splay`, zero-shots as comments.
pub(crate) fn shots(out: &mut String, t: &TripData, dialect: &Dialect) {
    let Dialect {
        command,
        data,
        comment,
        ..
    } = dialect;
    let mut in_splays = false;
    for s in tool_order(&t.shots) {
        let reading = format!(
            "{} {} {}",
            decimal(s.distance_m),
            decimal(s.azimuth_deg),
            decimal(s.inclination_deg)
        );
        match s.kind {
            ShotKind::Splay => {
                if !in_splays {
                    out.push_str(&format!("{command}flags splay\n"));
                    in_splays = true;
                }
                out.push_str(&format!("{data}{} - {reading}\n", escape_name(&s.from)));
            }
            ShotKind::Leg => {
                if in_splays {
                    out.push_str(&format!("{command}flags not splay\n"));
                    in_splays = false;
                }
                out.push_str(&format!(
                    "{data}{} {} {reading}\n",
                    escape_name(&s.from),
                    escape_name(s.to.as_deref().unwrap_or_default())
                ));
            }
            ShotKind::ZeroShot => out.push_str(&format!(
                "{comment}zero-shot (wall normal) at {}: {reading}\n",
                escape_name(&s.from)
            )),
        }
    }
    if in_splays {
        out.push_str(&format!("{command}flags not splay\n"));
    }
}

/// Text for a quoted Survex or Therion string.
pub(crate) fn quoted_text(s: &str) -> String {
    one_line(s).replace(['"', '\\'], "'")
}

/// Team members: the team text split at commas and semicolons.
pub(crate) fn team(s: &str) -> Vec<String> {
    s.split([',', ';'])
        .map(str::trim)
        .filter(|m| !m.is_empty())
        .map(str::to_string)
        .collect()
}

/// The stations the block of trip `k` fixes (those whose first naming
/// trip is `k`), each with its coordinates as written.
pub(crate) fn fixes_in(cave: &Cave, k: usize) -> impl Iterator<Item = (&Fix, [String; 3])> {
    cave.fixed
        .iter()
        .filter(move |f| first_trip_naming(&cave.trips, &f.station) == k)
        .map(|f| (f, f.position.map(decimal)))
}

/// After the blocks: each station several trips name (`shared`, with the
/// trips by index into `ids`, the blocks' survey ids) equated across their
/// blocks, so the tool reads it as one station.
pub(crate) fn equates(
    out: &mut String,
    shared: &[(String, Vec<usize>)],
    ids: &[String],
    dialect: &Dialect,
) {
    if shared.is_empty() {
        return;
    }
    out.push_str(&format!(
        "\n{}Stations of the cave that several trips name: one station each.\n",
        dialect.outer_comment
    ));
    for (n, by) in shared {
        let e = escape_name(n);
        let names: Vec<String> = by
            .iter()
            .map(|&k| (dialect.in_survey)(&ids[k], &e))
            .collect();
        out.push_str(&format!("{} {}\n", dialect.equate, names.join(" ")));
    }
}
