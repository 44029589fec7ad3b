//! What the window draws: the immutable [`Scene`] the worker publishes and
//! the UI swaps in whole, with its stations, shot table rows, drawing data
//! and the newest check. A station's shot table rows ([`StationShots`])
//! and drawing data ([`StationGeometry`]) are shared (`Arc`) with the
//! scenes before it while they stay the same, so a new scene copies only
//! what changed (see `super::parts`). Plain data and lookups; nothing here
//! reads the log, runs a check or draws.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crate::geometry::checks::{CheckReport, Finding, FindingKind};
use crate::store::{ShotRowId, StationId, Trip};

/// A turtle's standing in the field checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TurtleStatus {
    /// Overlaps its neighbours.
    Overlaps,
    /// Shares no volume with any neighbour.
    Isolated,
    /// Too few splays for a turtle.
    Sparse,
    /// No splays at all.
    Bare,
    /// Not checked yet (the check is still running).
    Unchecked,
    /// A station of other trips that no turtle of the trip in view can
    /// meet: left out of the trip's check.
    OutOfScope,
}

/// A station as the view shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct StationView {
    /// The station's name, as the log has it.
    pub name: String,
    /// Id in the log.
    pub id: StationId,
    /// East, north, up as drawn (none without a shot): the cave's
    /// coordinates, or, for a station of an untied piece, its piece's own
    /// moved beside the cave (see [`PieceView`]).
    pub position: Option<[f64; 3]>,
    /// In a piece of the network not tied to the cave: where it lies in
    /// the cave is unknown.
    pub untied: bool,
    /// Splays (not deleted).
    pub splays: usize,
    /// It has a closed turtle.
    pub turtle: bool,
    /// A wall station (the turtle does not enclose the station).
    pub wall: bool,
    /// Turtle volume, m³.
    pub volume_m3: f64,
    /// Check standing.
    pub status: TurtleStatus,
    /// The newest shot from it.
    pub last_shot: i64,
    /// The trip in view uses it (its shots' ends, its current station);
    /// the other stations of the cave are drawn behind the trip's.
    pub in_trip: bool,
}

/// What a shot of the table is to the station shown (its leg to or from
/// another station, a splay, a zero-shot).
#[derive(Debug, Clone, PartialEq)]
pub enum ShotRole {
    /// A splay.
    Splay,
    /// A leg to that station.
    Leg(String),
    /// A leg arriving from that station.
    LegFrom(String),
    /// A zero-shot (from == to).
    Zero,
}

/// One row of the shot table.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotView {
    /// Row id.
    pub id: ShotRowId,
    /// Distance.
    pub distance_m: f64,
    /// Azimuth as read.
    pub azimuth_deg: f64,
    /// Inclination.
    pub inclination_deg: f64,
    /// Leg, splay, zero.
    pub kind: ShotRole,
    /// Scan run.
    pub scan_run: Option<i64>,
    /// Suspect (device flags).
    pub suspect: bool,
    /// Deleted by an edit (kept, shown struck out; undo brings it back).
    pub deleted: bool,
    /// A backsight leg.
    pub backsight: bool,
}

/// A station's rows of the shot table (from it, and legs to it), newest
/// first, deleted ones included: shared between scenes while they stay
/// the same.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StationShots(pub Arc<[ShotView]>);

impl std::ops::Deref for StationShots {
    type Target = [ShotView];
    fn deref(&self) -> &[ShotView] {
        &self.0
    }
}

impl<'a> IntoIterator for &'a StationShots {
    type Item = &'a ShotView;
    type IntoIter = std::slice::Iter<'a, ShotView>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

/// One station's drawing data, where it is drawn: shared between scenes
/// while its splays and its place as drawn stay the same.
#[derive(Debug, Default, PartialEq)]
pub struct StationGeometry {
    /// Its turtle's triangles, non-indexed (none without a closed
    /// turtle): position (3) + normal (3) floats per vertex, as drawn.
    pub turtle_vertices: Vec<f32>,
    /// Its splay ends as drawn: x, y, z per point.
    pub splay_points: Vec<f32>,
}

/// The GPU-ready geometry of a scene, one part per station; made anew
/// only when shots or coordinates change (not when a check finishes), and
/// then only the parts of the stations that changed.
#[derive(Debug, Default)]
pub struct SceneGeometry {
    /// Bumps on every change: the renderer re-uploads when it changes.
    pub generation: u64,
    /// Per station with a position (index into [`Scene::stations`]), in
    /// that order, its drawing data. The renderer packs them in this
    /// order, one buffer of turtle vertices and one of splay ends.
    pub parts: Vec<(usize, Arc<StationGeometry>)>,
    /// Per station with a closed turtle: its first vertex in the packed
    /// turtle vertices, and how many.
    pub turtle_ranges: Vec<(usize, u32, u32)>,
    /// Per station with a position: its first point in the packed splay
    /// ends, and how many.
    pub splay_ranges: Vec<(usize, u32, u32)>,
    /// Legs: two points of x, y, z each.
    pub leg_lines: Vec<f32>,
    /// Bounding box of everything (min, max).
    pub bounds: Option<([f64; 3], [f64; 3])>,
    /// Bounding box of the trip in view's stations and their splay ends
    /// (what *Fit trip* frames).
    pub trip_bounds: Option<([f64; 3], [f64; 3])>,
}

/// A piece of the leg network as the view draws it.
#[derive(Debug, Clone, PartialEq)]
pub struct PieceView {
    /// Its first station (the origin, for the cave's piece).
    pub root: String,
    /// Its stations.
    pub stations: Vec<String>,
    /// The cave's piece; the others are untied: drawn apart, labelled.
    pub tied: bool,
    /// The trips with shots in it.
    pub trips: Vec<String>,
    /// What is added to its own coordinates to draw it (zero for the
    /// cave's): a display offset, nothing stored.
    pub offset: [f64; 3],
    /// Its bounding box as drawn (stations and splay ends; none without a
    /// placed station).
    pub bounds: Option<([f64; 3], [f64; 3])>,
}

impl PieceView {
    /// The label an untied piece is drawn with.
    pub fn label(&self) -> String {
        let trips = match self.trips.as_slice() {
            [] => String::new(),
            [t] => format!(" (trip {t})"),
            ts => format!(" (trips {})", ts.join(", ")),
        };
        format!(
            "untied from {}{trips}: position in the cave unknown",
            self.root
        )
    }
}

/// The field checks as of one scene.
#[derive(Debug, Default)]
pub struct CheckView {
    /// The report.
    pub report: CheckReport,
    /// The highest shot id the check saw.
    pub last_shot: ShotRowId,
    /// How long it took.
    pub took: Duration,
    /// The stations it looked at: the trip's own and every station of the
    /// cave whose turtle can meet one of them (`geometry::scope`).
    pub scope: BTreeSet<String>,
}

/// Everything the UI draws in one frame: immutable, swapped whole.
#[derive(Debug, Default)]
pub struct Scene {
    /// Bumps on every publish.
    pub generation: u64,
    /// The station log.
    pub db: PathBuf,
    /// The trip shown.
    pub trip: Option<Trip>,
    /// Every trip's name.
    pub trips: Vec<String>,
    /// Stations by name.
    pub stations: Vec<StationView>,
    /// The trip's current station.
    pub current_station: Option<String>,
    /// A name for the next new station (the one the caver named, else a
    /// suggestion: the current station's number plus one).
    pub next_station: String,
    /// The name the caver gave the station the trip's next leg reaches,
    /// waiting for that leg (none: the leg's station is numbered).
    pub named_next: Option<String>,
    /// The open scan run and its drive interval.
    pub scan: Option<(i64, Option<u32>)>,
    /// Shots by station (from it, and legs to it), newest first, deleted
    /// ones included.
    pub shots: BTreeMap<String, StationShots>,
    /// Shots not placed at any station yet.
    pub unplaced: StationShots,
    /// Shots in the trip (deleted ones too).
    pub shot_count: usize,
    /// The newest shot and where it points: (id, from, to).
    pub latest_shot: Option<(ShotRowId, [f64; 3], [f64; 3])>,
    /// Stations joined by legs.
    pub neighbours: BTreeMap<String, BTreeSet<String>>,
    /// The pieces of the leg network, the cave's first, each where it is
    /// drawn.
    pub pieces: Vec<PieceView>,
    /// Drawing data.
    pub geometry: Arc<SceneGeometry>,
    /// The newest finished check (may be of an older scene).
    pub check: Option<Arc<CheckView>>,
    /// Edits made from this window (undos and redos included).
    pub undoable: usize,
    /// The trip's edits, whoever made them, newest first, and what *Undo*
    /// and *Redo* take back.
    pub edits: Arc<crate::store::edit::EditHistory>,
    /// What went wrong reading the log, if anything.
    pub error: Option<String>,
    /// The log is being watched read-only.
    pub read_only: bool,
    /// How many times the worker's cave model was built again from a
    /// whole read of the log since it was first read (a new splay is taken
    /// in place; see `crate::cave`).
    pub model_rebuilds: u64,
    /// The newest model *Reconstruct* made, as drawn (none yet).
    pub reconstructed: Option<Arc<ReconstructedView>>,
}

/// The reconstructed model of the cave's walls as the 3D view draws it.
#[derive(Debug, Default, PartialEq)]
pub struct ReconstructedView {
    /// Which reconstruction made it (the renderer uploads when it
    /// changes).
    pub job: u64,
    /// What it is of ("trip \"1\"", "the whole cave").
    pub label: String,
    /// The cave's display offset it was moved by (see [`PieceView`]).
    pub offset: [f64; 3],
    /// Its triangles.
    pub triangles: usize,
    /// Its triangles, non-indexed: position (3) + normal (3) floats per
    /// vertex, as drawn.
    pub vertices: Vec<f32>,
    /// Its bounding box as drawn.
    pub bounds: Option<([f64; 3], [f64; 3])>,
}

impl SceneGeometry {
    /// The vertices of every turtle, packed (what [`Self::turtle_ranges`]
    /// count in).
    pub fn turtle_vertex_count(&self) -> usize {
        self.parts
            .iter()
            .map(|(_, p)| p.turtle_vertices.len() / 6)
            .sum()
    }

    /// The splay ends of every station, packed (what
    /// [`Self::splay_ranges`] count in).
    pub fn splay_point_count(&self) -> usize {
        self.parts
            .iter()
            .map(|(_, p)| p.splay_points.len() / 3)
            .sum()
    }
}

impl Scene {
    /// A station by name.
    pub fn station(&self, name: &str) -> Option<&StationView> {
        self.stations
            .binary_search_by(|s| s.name.as_str().cmp(name))
            .ok()
            .map(|i| &self.stations[i])
    }

    /// The findings that concern a station or its leg neighbours.
    pub fn findings_near<'a>(&'a self, station: &str) -> Vec<&'a Finding> {
        let Some(c) = &self.check else {
            return Vec::new();
        };
        let mut near: BTreeSet<&str> = BTreeSet::from([station]);
        if let Some(n) = self.neighbours.get(station) {
            near.extend(n.iter().map(String::as_str));
        }
        c.report
            .findings
            .iter()
            .filter(|f| {
                if matches!(f.kind, FindingKind::Split | FindingKind::Untied) {
                    // It lists a whole piece: shown at each of its stations.
                    f.stations.iter().any(|s| s == station)
                } else {
                    f.stations
                        .first()
                        .is_some_and(|s| near.contains(s.as_str()))
                }
            })
            .collect()
    }
}

/// The stations with their standing in a check: isolated and sparse from
/// its findings, unchecked while the check has not seen a station's newest
/// shot, out of scope when the check left it out.
pub(super) fn with_status(stations: &[StationView], check: Option<&CheckView>) -> Vec<StationView> {
    let mut isolated = BTreeSet::new();
    let mut sparse = BTreeSet::new();
    if let Some(c) = check {
        for f in &c.report.findings {
            match f.kind {
                FindingKind::Isolated => {
                    isolated.extend(f.stations.first().cloned());
                }
                FindingKind::Sparse => {
                    sparse.extend(f.stations.first().cloned());
                }
                _ => {}
            }
        }
    }
    stations
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.status = if s.splays == 0 {
                TurtleStatus::Bare
            } else if check.is_some_and(|c| !s.in_trip && !c.scope.contains(&s.name)) {
                TurtleStatus::OutOfScope
            } else if check.is_none() || check.is_some_and(|c| c.last_shot.0 < s.last_shot) {
                TurtleStatus::Unchecked
            } else if isolated.contains(&s.name) {
                TurtleStatus::Isolated
            } else if sparse.contains(&s.name) || !s.turtle {
                TurtleStatus::Sparse
            } else {
                TurtleStatus::Overlaps
            };
            s
        })
        .collect()
}
