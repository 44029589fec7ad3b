//! What the Survex and Therion files write alike, once: a trip's date,
//! team and instruments, and its shots (legs as their individual shots,
//! splays inside splay flags, zero-shots as comments), in each tool's
//! spelling ([`SURVEX`], [`THERION`]).
//!
//! Also the stations the block of trip `k` fixes ([`fixes_in`]).
//!
//! Only the lines both tools share: each format module writes its own
//! file frame (blocks, units, declination, fixes, equates).

use super::load::Fix;
use super::{Cave, Kind, TripData, escape_name, first_trip_naming, num, one_line, tool_order};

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
}

/// Survex `.svx`.
pub(crate) const SURVEX: Dialect = Dialect {
    command: "*",
    data: "",
    comment: "; ",
    instrument: "instrument insts",
};

/// Therion `.th`, inside a `centreline`.
pub(crate) const THERION: Dialect = Dialect {
    command: "    ",
    data: "    ",
    comment: "    # ",
    instrument: "instrument length compass clino",
};

/// The trip's date (or, if it is not one, a comment quoting it), one team
/// line per member and its instruments, if any.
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
        out.push_str(&format!("{command}team \"{}\"\n", text(&member)));
    }
    if !d.instruments.trim().is_empty() {
        out.push_str(&format!(
            "{command}{} \"{}\"\n",
            dialect.instrument,
            text(&d.instruments)
        ));
    }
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
            num(s.distance_m),
            num(s.azimuth_deg),
            num(s.inclination_deg)
        );
        match s.kind {
            Kind::Splay => {
                if !in_splays {
                    out.push_str(&format!("{command}flags splay\n"));
                    in_splays = true;
                }
                out.push_str(&format!("{data}{} - {reading}\n", escape_name(&s.from)));
            }
            Kind::Leg => {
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
            Kind::ZeroShot => out.push_str(&format!(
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
pub(crate) fn text(s: &str) -> String {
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
        .map(|f| (f, f.position.map(num)))
}
