//! The field checks that decide whether a trip can be reconstructed
//! (PMLS Condition 3): every turtle must overlap a neighbouring turtle, and
//! the turtles' overlap graph must be one piece.
//!
//! - **isolated**: a station's turtle shares no volume with any neighbour's
//!   (neighbours: joined by legs, walking through stations without a
//!   turtle). The alarm that matters.
//! - **split**: the overlap graph (turtles joined when they share volume,
//!   neighbours or not) falls into several components; each is listed.
//! - **reach** (guidance, not an alarm: good surveys are full of it): how
//!   far a turtle gets toward a neighbour station, and where to aim.
//! - **hole** (guidance): the largest empty caps of splay directions, with
//!   the direction to aim at.
//! - **sparse**: a station with splays, but too few for a turtle.
//!
//! - **untied** (an alarm): a piece of the leg network with no leg to the
//!   cave and no station shared with it (a trip logged without saying
//!   where it started, a station with splays and no leg): where it lies is
//!   unknown, so reconstruction cannot join it; says how to tie it.
//!
//! - **outlier** (a note): a spike, much longer or shorter than the wall
//!   its neighbours describe, or a splay ending deep inside another turtle
//!   (PMLS Condition 4); names the shot and its distance.
//!
//! - **pmls** (a note): PMLS places the stations of its input itself, in
//!   file order and closing no loop ([`crate::survey::pmls`]); where its
//!   placement of a `--legs measured` PMLS export of the whole cave puts a
//!   station more than [`PMLS_NOTE_M`] from the cave's coordinates, says
//!   how far ([`pmls_notes`]). The default PMLS export closes the loops,
//!   so this says what `--legs measured` would cost.
//!
//! - **magnetic** (a note): a shot whose |M| or dip departs from its
//!   device's other shots in the trip ([`crate::survey::magnetic`]): read
//!   beside steel, its azimuth is wrong ([`magnetic_notes`]).
//!
//! Findings are values with a message a caver understands
//! ([`super::findings`] words them). The work is done by [`Field`], which
//! also follows a trip shot by shot; this module is the one call that
//! checks a whole trip.
//!
//! Each piece of the leg network is checked alone, as if it were its own
//! cave ([`PieceChecks`]: one [`Field`] per piece): no turtle of one piece
//! is ever said to overlap, hold a splay of, or see a turtle of another,
//! since their positions are in different frames. No I/O.

use super::field::Field;
use super::findings;
use super::hedgehog::Hedgehogs;
use super::visibility::Extended;

pub use super::findings::{Aim, CheckOptions, CheckReport, Finding, FindingKind};

use std::collections::BTreeSet;

use crate::survey::snapshot::Snapshot;

/// A station PMLS would place further than this from its coordinates
/// (from a `--legs measured` export) gets a `pmls` note, metres.
pub const PMLS_NOTE_M: f64 = 0.03;

/// The `pmls` notes of the stations in `scope` (every station when
/// `None`): where PMLS's placement of the whole cave's PMLS export
/// written with `--legs measured` is more than [`PMLS_NOTE_M`] from the
/// cave's coordinates, the farthest first. Stations of untied pieces are
/// left out (their place in the cave is unknown; the `untied` alarm says
/// so), and so are stations PMLS cannot place.
pub fn pmls_notes(snap: &Snapshot, scope: Option<&BTreeSet<String>>) -> Vec<Finding> {
    let c = &snap.coordinates;
    let mut off: Vec<(f64, String)> = crate::survey::pmls::measured_placement(snap)
        .into_iter()
        .filter(|(s, _)| scope.is_none_or(|sc| sc.contains(s)) && c.pieces.is_tied(s))
        .filter_map(|(s, p)| {
            let q = c.positions.get(&s)?;
            let d = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
            (d > PMLS_NOTE_M).then_some((d, s))
        })
        .collect();
    off.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    off.into_iter()
        .map(|(d, s)| findings::pmls(&s, d))
        .collect()
}

/// The `magnetic` notes of the shots `rows` (in id order) of trip `trip`
/// (every trip when `None`), in row order; `stations` names the stations
/// the shots are placed at.
pub fn magnetic_notes(
    rows: &[crate::store::ShotRow],
    stations: &std::collections::BTreeMap<crate::ids::StationId, String>,
    trip: Option<crate::ids::TripId>,
    rules: &crate::survey::magnetic::MagneticRules,
) -> Vec<Finding> {
    let of_trip = rows.iter().filter(|r| trip.is_none_or(|t| r.trip == t));
    crate::survey::magnetic::disturbed(of_trip, rules)
        .iter()
        .map(|d| {
            // Rows are in id order.
            let station = rows
                .binary_search_by_key(&d.shot, |r| r.id)
                .ok()
                .and_then(|k| rows[k].from_station)
                .and_then(|s| stations.get(&s))
                .map(String::as_str);
            findings::magnetic(station, d.shot.0, d, rules)
        })
        .collect()
}

/// Runs the checks on a trip's hedgehogs, each piece of the network alone
/// (see [`PieceChecks`]).
pub fn check(hh: &Hedgehogs, opts: &CheckOptions) -> CheckReport {
    PieceChecks::new(hh, opts).report()
}

/// The checks of hedgehogs that may span several pieces of the leg
/// network: one [`Field`] per piece, and the `untied` alarm for each piece
/// not tied to the cave.
#[derive(Debug, Clone)]
pub struct PieceChecks {
    /// Each piece's index (in the hedgehogs' pieces) and its field, the
    /// cave's piece first.
    fields: Vec<(usize, Field)>,
    /// The untied alarms.
    untied: Vec<Finding>,
}

impl PieceChecks {
    /// Builds the field of every piece the hedgehogs hold.
    pub fn new(hh: &Hedgehogs, opts: &CheckOptions) -> PieceChecks {
        let parts = hh.by_piece();
        let untied = parts
            .iter()
            .filter_map(|(i, _)| hh.pieces.list().get(*i).filter(|p| !p.tied))
            .map(|p| findings::untied(&p.root, &p.stations, &p.trips))
            .collect();
        let fields = parts
            .into_iter()
            .map(|(i, part)| (i, Field::new(part, opts.clone())))
            .collect();
        PieceChecks { fields, untied }
    }

    /// Adds one splay to the station's piece's field
    /// ([`Field::add_splay`]); `None` when no field holds that piece.
    pub fn add_splay(
        &mut self,
        station: &str,
        position: glam::DVec3,
        splay: super::hedgehog::SplayVector,
    ) -> Option<super::field::ShotUpdate> {
        let (_, field) = self
            .fields
            .iter_mut()
            .find(|(_, f)| f.hedgehogs().stations.contains_key(station))?;
        Some(field.add_splay(station, position, splay))
    }

    /// Each piece's index and field.
    pub fn fields(&self) -> impl Iterator<Item = (usize, &Field)> {
        self.fields.iter().map(|(i, f)| (*i, f))
    }

    /// The findings of every piece: alarms (the untied ones first), then
    /// guidance, then notes, each piece's in its order; the counts summed.
    pub fn report(&self) -> CheckReport {
        let mut out = CheckReport {
            findings: self.untied.clone(),
            ..CheckReport::default()
        };
        for (_, f) in &self.fields {
            let r = f.report();
            out.findings.extend(r.findings);
            out.turtles += r.turtles;
            out.overlap_components += r.overlap_components;
            out.pieces += r.pieces;
            out.overlaps.extend(r.overlaps);
        }
        out.findings.sort_by_key(|f| f.kind.class());
        out
    }

    /// The extended hedgehogs of every piece (sight lines never leave a
    /// piece).
    pub fn extended(&self) -> Extended {
        Extended {
            extensions: self
                .fields
                .iter()
                .flat_map(|(_, f)| f.extended().extensions)
                .collect(),
        }
    }
}
