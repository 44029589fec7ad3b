//! What the field checks report, in words a caver understands: the
//! [`Finding`] values, the [`CheckReport`] of a trip, the [`CheckOptions`]
//! the checks run with, and the one place each finding's message is
//! written.
//!
//! The constructors here only word a finding from what the field measured
//! (which stations, how far, where to aim); deciding whether there is a
//! finding at all is [`super::field::Field`]'s. No geometry, no I/O.

use serde::Serialize;

use super::outliers::{Inside, Spike, SpikeRules};

/// Settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckOptions {
    /// Stations with at least this many splays get a turtle.
    pub min_splays: usize,
    /// Directions sampled per turtle for overlap estimates.
    pub samples: usize,
    /// An empty cap of directions larger than this many steradians is a
    /// hole (0.5 sr: a cone of about 23° half-angle).
    pub hole_sr: f64,
    /// When a splay is a spike.
    pub spikes: SpikeRules,
    /// A splay end counts as inside another turtle (Condition 4) when it is
    /// deeper than this, metres...
    pub inside_margin_m: f64,
    /// ...and deeper than this share of its distance from that station...
    pub inside_ratio: f64,
    /// ...where that turtle's face is at most this many steradians (a finely
    /// sampled wall, not a guess across a gap).
    pub inside_face_sr: f64,
    /// When a shot's magnetic field counts as disturbed (`magnetic`).
    pub magnetic: crate::survey::magnetic::MagneticRules,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            min_splays: 20,
            samples: 256,
            hole_sr: 0.5,
            spikes: SpikeRules::default(),
            inside_margin_m: 0.5,
            inside_ratio: 0.25,
            inside_face_sr: 0.01,
            magnetic: Default::default(),
        }
    }
}

/// Where to aim from the first station of a finding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aim {
    /// Azimuth in degrees from grid north (declination already applied to
    /// positions: subtract it to read it on the device).
    pub azimuth_deg: f64,
    /// Inclination in degrees.
    pub inclination_deg: f64,
}

impl Aim {
    /// The aim along a world direction.
    pub fn along(d: glam::DVec3) -> Aim {
        let h = (d.x * d.x + d.y * d.y).sqrt();
        Aim {
            azimuth_deg: d.x.atan2(d.y).to_degrees().rem_euclid(360.0),
            inclination_deg: d.z.atan2(h).to_degrees(),
        }
    }
}

/// What a finding is about. Serialised in lowercase (`"isolated"`), as
/// `hedgehog check --json` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FindingKind {
    /// A turtle that meets none of its leg neighbours' turtles.
    #[default]
    Isolated,
    /// The turtles fall apart into pieces that do not meet.
    Split,
    /// A piece of the leg network with no leg to the cave and no station
    /// shared with it: where it lies in the cave is unknown.
    Untied,
    /// A station's splays fall short of a neighbour.
    Reach,
    /// A direction left unsampled.
    Hole,
    /// A splay far off the wall the others describe.
    Outlier,
    /// Too few splays for a turtle.
    Sparse,
    /// PMLS's own placement of a `--legs measured` PMLS export (in file
    /// order, no loop closed) puts a station more than a few centimetres
    /// from the cave's coordinates (a note: the default PMLS export closes
    /// the loops).
    Pmls,
    /// A shot whose |M| or dip departs from the trip's other shots: read
    /// beside steel, its azimuth is not to be trusted (a note).
    Magnetic,
}

impl FindingKind {
    /// Every kind, alarms first.
    pub const ALL: [FindingKind; 9] = [
        FindingKind::Isolated,
        FindingKind::Split,
        FindingKind::Untied,
        FindingKind::Reach,
        FindingKind::Hole,
        FindingKind::Outlier,
        FindingKind::Sparse,
        FindingKind::Pmls,
        FindingKind::Magnetic,
    ];

    /// The word `hedgehog check` prints.
    pub fn name(self) -> &'static str {
        match self {
            FindingKind::Isolated => "isolated",
            FindingKind::Split => "split",
            FindingKind::Untied => "untied",
            FindingKind::Reach => "reach",
            FindingKind::Hole => "hole",
            FindingKind::Outlier => "outlier",
            FindingKind::Sparse => "sparse",
            FindingKind::Pmls => "pmls",
            FindingKind::Magnetic => "magnetic",
        }
    }

    /// An alarm: reconstruction fails unless the surveyor acts (isolated,
    /// split, untied).
    pub fn is_alarm(self) -> bool {
        matches!(
            self,
            FindingKind::Isolated | FindingKind::Split | FindingKind::Untied
        )
    }

    /// Where it comes in a report: alarms (0), guidance (1), notes (2).
    pub fn class(self) -> u8 {
        if self.is_alarm() {
            0
        } else if self.is_guidance() {
            1
        } else {
            2
        }
    }

    /// Guidance: where to shoot next (reach, hole).
    pub fn is_guidance(self) -> bool {
        matches!(self, FindingKind::Reach | FindingKind::Hole)
    }
}

impl std::fmt::Display for FindingKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Finding {
    /// What it is about.
    pub kind: FindingKind,
    /// The stations it concerns.
    pub stations: Vec<String>,
    /// What to tell the surveyor.
    pub message: String,
    /// Where to shoot, from the first station.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aim: Option<Aim>,
    /// How far the turtle falls short, metres (reach).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortfall_m: Option<f64>,
    /// The shot concerned (outlier): its id in the trip.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shot: Option<i64>,
    /// That shot's distance reading, metres (outlier).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_m: Option<f64>,
    /// How far from the station's coordinates PMLS would place it, metres
    /// (pmls).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pmls_off_m: Option<f64>,
    /// The pieces the turtles fall into, each its stations (split; its
    /// `stations` are these, flattened).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pieces: Vec<Vec<String>>,
}

/// The result for a trip.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckReport {
    /// The findings, alarms first.
    pub findings: Vec<Finding>,
    /// Stations with a turtle.
    pub turtles: usize,
    /// Components of the overlap graph, over every piece of the network
    /// checked (each piece's turtles are joined only among themselves).
    pub overlap_components: usize,
    /// Pieces of the leg network checked (each alone): 1 for a trip tied
    /// to the cave, one more for each untied piece.
    pub pieces: usize,
    /// Neighbouring turtle pairs and their shared volume, m³.
    pub overlaps: Vec<(String, String, f64)>,
}

/// Station `name`'s turtle meets none of its `neighbours`' turtles.
pub(super) fn isolated(name: &str, neighbours: &[String], aim: Option<Aim>) -> Finding {
    Finding {
        aim,
        kind: FindingKind::Isolated,
        stations: std::iter::once(name.to_string())
            .chain(neighbours.iter().cloned())
            .collect(),
        message: format!(
            "station {name}: its turtle does not reach the turtle of {} — shoot splays toward {}",
            neighbours.join(", "),
            if neighbours.len() == 1 { "it" } else { "them" }
        ),
        ..Finding::default()
    }
}

/// The overlap graph falls into `parts` (two or more).
pub(super) fn split(parts: &[Vec<String>]) -> Finding {
    let text: Vec<String> = parts.iter().map(|p| format!("[{}]", p.join(" "))).collect();
    Finding {
        kind: FindingKind::Split,
        stations: parts.iter().flatten().cloned().collect(),
        message: format!(
            "the turtles fall into {} separate pieces: {} — the model will not be one cave",
            parts.len(),
            text.join(" ")
        ),
        pieces: parts.to_vec(),
        ..Finding::default()
    }
}

/// How many station names a message lists before it says how many more.
const LISTED: usize = 8;

/// The stations of an untied piece of the network (`stations`, its first
/// station `root` first), with shots of `trips`: where they lie in the cave
/// is unknown, and how to tie them.
pub(super) fn untied(root: &str, stations: &[String], trips: &[String]) -> Finding {
    let shown = stations
        .iter()
        .take(LISTED)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    let more = stations.len().saturating_sub(LISTED);
    let list = if more > 0 {
        format!("{shown} and {more} more")
    } else {
        shown
    };
    let (what, they, them, start) = if stations.len() == 1 {
        (format!("station {list}"), "it", "it", "where it is")
    } else {
        (
            format!("stations {list}"),
            "they",
            "them",
            "where they start",
        )
    };
    let be = if stations.len() == 1 { "is" } else { "are" };
    let of = match trips {
        [] => String::new(),
        [t] => format!(" of trip {t:?}"),
        ts => format!(
            " of trips {}",
            ts.iter()
                .map(|t| format!("{t:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let message = format!(
        "{what}{of} {be} not tied to the cave: no leg joins {them} to its other stations and no station is shared, so where {they} lie in the cave is unknown; drawn apart and checked alone. To tie {them}: if {root} ({start}) is a station of the cave under another name, join it (hedgehog station --join {root} --into NAME); else Stand at… the cave's station beside {root} (hedgehog station --current NAME --next {root}) and shoot the leg to {root}"
    );
    Finding {
        kind: FindingKind::Untied,
        stations: stations.to_vec(),
        message,
        ..Finding::default()
    }
}

/// Station `name`'s turtle reaches `reach` metres of the `dist` metres
/// toward neighbour `nb`, along `aim`.
pub(super) fn reach(name: &str, nb: &str, reach: f64, dist: f64, aim: Aim) -> Finding {
    Finding {
        kind: FindingKind::Reach,
        stations: vec![name.to_string(), nb.to_string()],
        message: format!(
            "station {name}: the turtle reaches {reach:.1} m of the {dist:.1} m toward {nb}; aim at {:.0}° {:+.0}° to reach it",
            aim.azimuth_deg, aim.inclination_deg
        ),
        aim: Some(aim),
        shortfall_m: Some(dist - reach),
        ..Finding::default()
    }
}

/// Station `name` has no shot over `sr` steradians around `aim`.
pub(super) fn hole(name: &str, sr: f64, aim: Aim) -> Finding {
    let message = format!(
        "station {name}: no shot over {sr:.2} sr ({:.0}% of the sphere) around {:.0}° {:+.0}°; aim there",
        100.0 * sr / (4.0 * std::f64::consts::PI),
        aim.azimuth_deg,
        aim.inclination_deg
    );
    Finding {
        aim: Some(aim),
        ..at_station(FindingKind::Hole, name, message)
    }
}

/// A spike among station `name`'s splays.
pub(super) fn spike(name: &str, s: &Spike, aim: Option<Aim>) -> Finding {
    let what = if s.is_long() {
        "longer than the wall around it (a water drop?)"
    } else {
        "shorter than the wall around it (a rope, a person?)"
    };
    let message = format!(
        "station {name}: shot {} reads {:.2} m, {what}; the wall there is about {:.2} m",
        s.shot.0, s.distance_m, s.expected_m
    );
    outlier(vec![name.to_string()], message, aim, s.shot.0, s.distance_m)
}

/// A splay of station `name` ends deep inside another station's turtle.
pub(super) fn inside(name: &str, s: &Inside, aim: Option<Aim>) -> Finding {
    let message = format!(
        "station {name}: shot {} ({:.2} m) ends {:.2} m inside the turtle of {}, not on the cave wall; check it",
        s.shot.0, s.distance_m, s.depth_m, s.within
    );
    let stations = vec![name.to_string(), s.within.clone()];
    outlier(stations, message, aim, s.shot.0, s.distance_m)
}

/// An outlier finding about shot `shot` of `distance_m` metres.
fn outlier(
    stations: Vec<String>,
    message: String,
    aim: Option<Aim>,
    shot: i64,
    distance_m: f64,
) -> Finding {
    Finding {
        kind: FindingKind::Outlier,
        stations,
        message,
        aim,
        shot: Some(shot),
        distance_m: Some(distance_m),
        ..Finding::default()
    }
}

/// Station `name` has `n` splays, fewer than the `min_splays` a turtle
/// needs.
pub(super) fn sparse(name: &str, n: usize, min_splays: usize) -> Finding {
    let message = format!(
        "station {name}: only {n} splays, fewer than the {min_splays} a turtle needs; shoot more or it is left out"
    );
    at_station(FindingKind::Sparse, name, message)
}

/// PMLS's placement of a `--legs measured` export puts station `name`
/// `off_m` metres from its coordinates.
pub(super) fn pmls(name: &str, off_m: f64) -> Finding {
    let message = format!(
        "station {name}: PMLS will place {name} {off_m:.2} m from here unless the export closes the loops (the PMLS export does; one written with --legs measured does not)"
    );
    Finding {
        pmls_off_m: Some(off_m),
        ..at_station(FindingKind::Pmls, name, message)
    }
}

/// Shot `shot` (of station `station`, when it is placed at one) read a
/// magnetic field `d` off the trip's other shots.
pub(super) fn magnetic(
    station: Option<&str>,
    shot: i64,
    d: &crate::survey::magnetic::Disturbed,
    rules: &crate::survey::magnetic::MagneticRules,
) -> Finding {
    let mut off = Vec::new();
    if d.abs_m_off {
        off.push(format!(
            "|M| {:.1}% {} (more than {}%)",
            d.abs_m_pct.abs(),
            if d.abs_m_pct > 0.0 {
                "stronger"
            } else {
                "weaker"
            },
            rules.abs_m_pct
        ));
    }
    if d.dip_off {
        off.push(format!(
            "dip {:+.1}° off (more than {}°)",
            d.dip_deg, rules.dip_deg
        ));
    }
    let at = station.map_or("(no station yet) ".to_string(), |s| {
        format!("at station {s} ")
    });
    let message = format!(
        "shot {shot} {at}read a magnetic field unlike the trip's other shots: {}; steel nearby (a ladder, a lamp, a karabiner)? Its azimuth is not to be trusted: move the steel away and shoot it again",
        off.join(", ")
    );
    Finding {
        kind: FindingKind::Magnetic,
        stations: station.map(str::to_string).into_iter().collect(),
        message,
        shot: Some(shot),
        ..Finding::default()
    }
}

/// A finding of `kind` about station `name` alone.
fn at_station(kind: FindingKind, name: &str, message: String) -> Finding {
    Finding {
        kind,
        stations: vec![name.to_string()],
        message,
        ..Finding::default()
    }
}
