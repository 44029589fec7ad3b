//! One cave model kept current: the cave's rows as the store reads them
//! in one read transaction ([`crate::store::CaveRows`]), the survey model
//! built from them ([`Snapshot`]), the whole cave's hedgehogs, and, when
//! asked for, what the field checks of the trip in view look at (the
//! scope, its hedgehogs and one field per piece of the network,
//! [`PieceChecks`]). The live view, `hedgehog check` and the exports read
//! the cave through it.
//!
//! The fields are kept by one keeper, never shared ([`CheckFields`]): the model
//! itself ([`CaveModel::fields`], for `hedgehog check` and the exports),
//! or whoever takes the model's [`FieldChange`]s
//! ([`CaveModel::take_field_changes`]: the live view's check thread, which
//! owns its fields and gives them the splays that came while it checked
//! before its next report). So a new splay never copies a field, however
//! long a check runs.
//!
//! [`CaveModel::refresh`] follows the log. It reads, in one read
//! transaction, the shots after the last row it holds, the rows it holds
//! that may still change without an edit (see below), the trip's state
//! and the [`CaveStamp`], and then either takes the change in place or
//! builds the model again from a fresh read of the whole cave
//! ([`CaveModel::rebuilds`] counts those).
//!
//! **Taken in place** (no rebuild):
//! - a new splay (a shot from a station already placed, to none, not
//!   deleted, a finite reading) of a trip that already has a shot at that
//!   station: it is appended to the snapshot and the hedgehog, and, when
//!   the station is in the check's scope, handed to the fields' keeper,
//!   which gives it to its piece's field through
//!   [`crate::geometry::field::Field::add_splay`] — as long as the scope
//!   stays the same (a longer splay can widen it);
//! - a new shot that places nothing (deleted, not a finite number, not
//!   placed at a station yet), when the trip in view's stations stay the
//!   same;
//! - a held shot whose vector packet came after it (an X310's: the vector,
//!   the roll and the backsight flag change; a splay's place does not);
//! - the trip's current station, next station name or scan state changed,
//!   when the stations the trip uses stay the same.
//!
//! **Rebuilt** from a fresh read:
//! - any edit other than setting the current or next station (a shot
//!   deleted or moved, a leg made, unmade or marked, a station renamed or
//!   joined, a fix set, a trip's details, a scan marked), and any undo of
//!   one;
//! - a station, fix or trip added (or removed), the origin chosen;
//! - a new shot that is a leg or a zero-shot, a splay from a station with
//!   no position yet (a new piece of the network), the first shot of a
//!   trip at a station (it names the piece's trips), and a new splay that
//!   changes the check's scope;
//! - a held shot placed at another station without an edit (leg
//!   detection's first placement, which the model may have read before it
//!   was stored), or changed in any way but its vector;
//! - the stations the trip in view uses changed (its current station set
//!   to a station it had not used).
//!
//! The rows that may change without an edit, and are read again on every
//! refresh, are a device's shots after the last one whose leg decisions
//! are stored ([`crate::store::Decided`]), and each device's newest shot
//! while it has no vector packet. Everything else changes only through an
//! edit, which moves the stamp.
//!
//! It reads the log only through the store's two reads and writes nothing.

mod fields;

use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;

pub use fields::{CheckFields, FieldChange, FieldCounts, NewSplay};

use crate::geometry::checks::{
    CheckOptions, CheckReport, Finding, PieceChecks, magnetic_notes, pmls_notes,
};
use crate::geometry::hedgehog::{Hedgehogs, MIN_SPLAY_M, SplayVector};
use crate::geometry::scope::trip_scope;
use crate::ids::{DeviceId, ShotRowId, TripId};
use crate::store::{CaveRows, CaveStamp, ShotRow, Store, StoreError, Trip, TripRows};
use crate::survey::coords::reading_vector;
use crate::survey::snapshot::{Snapshot, Splay, trip_stations};

/// Which trip a model has in view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TripPick {
    /// None: the whole cave.
    Cave,
    /// The newest trip.
    Newest,
    /// The trip of that name (none while there is no such trip).
    Named(String),
    /// The trip of that id.
    Id(TripId),
}

impl TripPick {
    fn pick(&self, trips: &[Trip]) -> Option<TripId> {
        match self {
            TripPick::Cave => None,
            TripPick::Newest => trips.last().map(|t| t.id),
            TripPick::Named(n) => trips.iter().find(|t| &t.details.name == n).map(|t| t.id),
            TripPick::Id(id) => trips.iter().find(|t| t.id == *id).map(|t| t.id),
        }
    }
}

/// What a [`CaveModel::refresh`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refresh {
    /// Nothing changed.
    Unchanged,
    /// Changes taken in place: this many new shots, of which this many
    /// splays reached a hedgehog.
    InPlace {
        /// New shot rows.
        shots: usize,
        /// Of them, splays added to a hedgehog.
        splays: usize,
    },
    /// The model was built again from a fresh read.
    Rebuilt(Why),
}

/// Why a model was built again (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Why {
    /// An edit, an undo, a station, fix or trip added, the origin chosen.
    Stamp,
    /// A held shot changed without an edit.
    HeldShot,
    /// A new shot that changes more than one hedgehog.
    NewShot,
    /// The stations the trip in view uses changed.
    TripStations,
    /// The check's scope changed.
    Scope,
}

/// What the field checks of the trip in view look at.
#[derive(Debug, Clone)]
pub struct Checks {
    /// The settings.
    pub opts: CheckOptions,
    /// The stations in scope (`geometry::scope`).
    pub scope: BTreeSet<String>,
    /// The hedgehogs of the scope.
    pub hedgehogs: Hedgehogs,
    /// Who keeps the fields (one per piece of the scope's network).
    keeper: Keeper,
    /// The `pmls` notes of the scope's stations.
    pub pmls: Vec<Finding>,
}

/// Who keeps the fields of a model's check (see [`CheckFields`]).
#[derive(Debug, Clone)]
enum Keeper {
    /// No one yet: not asked for.
    Nobody,
    /// The model itself ([`CaveModel::fields`]).
    Here(Box<CheckFields>),
    /// Whoever takes the model's changes ([`CaveModel::take_field_changes`]):
    /// the new splays it has not taken yet.
    Away(Vec<NewSplay>),
}

/// The cave model (see the module docs).
#[derive(Debug, Clone)]
pub struct CaveModel {
    pick: TripPick,
    opts: Option<CheckOptions>,
    rows: CaveRows,
    snapshot: Snapshot,
    hedgehogs: Hedgehogs,
    checks: Option<Checks>,
    /// The held rows that may change without an edit.
    open: Vec<ShotRowId>,
    /// Each device's newest row held.
    newest: BTreeMap<DeviceId, ShotRowId>,
    counts: Counts,
    /// Which build of the model this is (see [`CaveModel::build`]).
    build: u64,
    /// Per station, the revision its rows or hedgehog last changed at in
    /// place (see [`CaveModel::station_revision`]).
    revisions: BTreeMap<String, u64>,
    /// The revision the rows placed at no station last changed at.
    unplaced_revision: u64,
    /// The last revision given out.
    revision: u64,
}

/// The last build number given to a model in this process.
static BUILDS: AtomicU64 = AtomicU64::new(0);

/// What a model has done since it was loaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Whole reads of the cave after the first (see [`Why`]).
    pub rebuilds: u64,
    /// Fields the model kept itself built from their hedgehogs
    /// ([`PieceChecks::new`]): the first, after each rebuild, and after a
    /// burst of splays (fields kept elsewhere count where they are kept).
    pub field_builds: u64,
    /// Splays given to the model's own fields one by one
    /// ([`PieceChecks::add_splay`]).
    pub splays_added: u64,
}

impl CaveModel {
    /// Reads the cave and builds the model, with `pick` in view and, with
    /// `checks`, what the trip's field checks look at.
    pub fn load(
        store: &mut Store,
        pick: TripPick,
        checks: Option<CheckOptions>,
    ) -> Result<CaveModel, StoreError> {
        let rows = store.read_cave(|t| pick.pick(t))?;
        Ok(Self::from_rows(rows, pick, checks))
    }

    /// Builds the model of rows already read.
    pub fn from_rows(rows: CaveRows, pick: TripPick, checks: Option<CheckOptions>) -> CaveModel {
        let snapshot = Snapshot::from_cave(&rows);
        let hedgehogs = Hedgehogs::from_snapshot(&snapshot);
        let checks = checks.map(|opts| {
            let scope = trip_scope(&hedgehogs, &snapshot.trip_stations, opts.min_splays);
            Checks {
                hedgehogs: hedgehogs.scoped(&scope),
                pmls: pmls_notes(&snapshot, Some(&scope)),
                scope,
                keeper: Keeper::Nobody,
                opts,
            }
        });
        let mut m = CaveModel {
            opts: checks.as_ref().map(|c| c.opts.clone()),
            pick,
            rows,
            snapshot,
            hedgehogs,
            checks,
            open: Vec::new(),
            newest: BTreeMap::new(),
            counts: Counts::default(),
            build: BUILDS.fetch_add(1, Ordering::Relaxed) + 1,
            revisions: BTreeMap::new(),
            unplaced_revision: 0,
            revision: 0,
        };
        Self::newest_of(m.rows.shots.iter(), &mut m.newest);
        m.open = m.open_rows();
        m
    }

    /// The trip it has in view.
    pub fn pick(&self) -> &TripPick {
        &self.pick
    }

    /// The rows as read (and followed since).
    pub fn rows(&self) -> &CaveRows {
        &self.rows
    }

    /// The survey model.
    pub fn snapshot(&self) -> &Snapshot {
        &self.snapshot
    }

    /// The whole cave's hedgehogs.
    pub fn hedgehogs(&self) -> &Hedgehogs {
        &self.hedgehogs
    }

    /// The trip in view, if any.
    pub fn trip(&self) -> Option<&Trip> {
        let id = self.rows.trip.as_ref()?.trip;
        self.rows.trips.iter().find(|t| t.id == id)
    }

    /// The state of the trip in view.
    pub fn trip_rows(&self) -> Option<&TripRows> {
        self.rows.trip.as_ref()
    }

    /// What the field checks look at (when the model was asked for them).
    pub fn checks(&self) -> Option<&Checks> {
        self.checks.as_ref()
    }

    /// Which build of the model this is: a number new at every load and
    /// every rebuild (no two models of the process share one). What a
    /// reader keeps per station of one build (the live view's scene
    /// parts) is to be made again for another.
    pub fn build(&self) -> u64 {
        self.build
    }

    /// The revision at which a station's rows (the shots from it and the
    /// legs to it) or its hedgehog last changed in place since the model
    /// was built: 0 while they have not, and a new, higher number each time
    /// they do (a new shot of the station, its vector packet come).
    pub fn station_revision(&self, station: &str) -> u64 {
        self.revisions.get(station).copied().unwrap_or(0)
    }

    /// The revision at which the rows placed at no station last changed
    /// in place (as [`CaveModel::station_revision`]).
    pub fn unplaced_revision(&self) -> u64 {
        self.unplaced_revision
    }

    /// Marks a row's stations (or the unplaced rows) changed.
    fn touch(&mut self, r: &ShotRow) {
        self.revision += 1;
        let revision = self.revision;
        let name = |id: Option<_>| id.and_then(|i| self.rows.stations.get(&i)).cloned();
        match (name(r.from_station), name(r.to_station)) {
            (None, _) => self.unplaced_revision = revision,
            (Some(from), to) => {
                for n in std::iter::once(from).chain(to) {
                    self.revisions.insert(n, revision);
                }
            }
        }
    }

    /// The newest shot row held.
    pub fn last_shot(&self) -> ShotRowId {
        self.rows.shots.last().map_or(ShotRowId(0), |r| r.id)
    }

    /// How many times the model was built again since it was loaded.
    pub fn rebuilds(&self) -> u64 {
        self.counts.rebuilds
    }

    /// What the model has done since it was loaded (its own fields'
    /// builds and splays included).
    pub fn counts(&self) -> Counts {
        let mut c = self.counts;
        if let Some(Checks {
            keeper: Keeper::Here(k),
            ..
        }) = &self.checks
        {
            let f = k.counts();
            c.field_builds += f.builds;
            c.splays_added += f.splays_added;
        }
        c
    }

    /// The fields of the checks' scope, kept by the model itself and up to
    /// date (none without checks): built now if they were not, else given
    /// the new splays one by one ([`CheckFields::fields`], which says when
    /// a burst builds them anew). Fields that were kept elsewhere
    /// ([`CaveModel::take_field_changes`]) are built here anew.
    pub fn fields(&mut self) -> Option<&PieceChecks> {
        if !matches!(self.checks.as_ref()?.keeper, Keeper::Here(_)) {
            let fresh = self.fresh_fields()?;
            self.checks.as_mut()?.keeper = Keeper::Here(Box::new(fresh));
        }
        match &mut self.checks.as_mut()?.keeper {
            Keeper::Here(k) => Some(k.fields()),
            Keeper::Nobody | Keeper::Away(_) => None,
        }
    }

    /// What changed for the check's fields since the last call, for a
    /// keeper of the fields other than the model (the live view's check
    /// thread, which owns them and brings them up to date itself): the
    /// first call, and the first after a rebuild, starts it from the
    /// scope's hedgehogs ([`FieldChange::Start`]); each later one gives the
    /// splays taken since ([`FieldChange::Splays`]; nothing when none
    /// came). The model keeps no fields of its own from then on. Empty
    /// without checks.
    pub fn take_field_changes(&mut self) -> Vec<FieldChange> {
        if let Some(Checks {
            keeper: Keeper::Away(pending),
            ..
        }) = &mut self.checks
        {
            let splays = std::mem::take(pending);
            return if splays.is_empty() {
                Vec::new()
            } else {
                vec![FieldChange::Splays(splays)]
            };
        }
        let Some(fresh) = self.fresh_fields() else {
            return Vec::new();
        };
        if let Some(c) = &mut self.checks {
            c.keeper = Keeper::Away(Vec::new());
        }
        vec![FieldChange::Start(Box::new(fresh))]
    }

    /// New fields of the scope's hedgehogs (not built yet), the model's
    /// own ones, if any, dropped and counted.
    fn fresh_fields(&mut self) -> Option<CheckFields> {
        let c = self.checks.as_mut()?;
        if let Keeper::Here(k) = &c.keeper {
            let f = k.counts();
            self.counts.field_builds += f.builds;
            self.counts.splays_added += f.splays_added;
        }
        c.keeper = Keeper::Nobody;
        Some(CheckFields::new(c.hedgehogs.clone(), c.opts.clone()))
    }

    /// The checks' report: every piece's findings and the notes
    /// ([`CaveModel::notes`]), alarms first (none without checks).
    pub fn report(&mut self) -> Option<CheckReport> {
        let notes = self.notes()?;
        Some(report_of(self.fields()?, notes))
    }

    /// The notes the check adds to its fields' findings (when the model was
    /// asked for checks): the `pmls` notes of the scope's stations, then the
    /// `magnetic` notes of the trip in view's shots (every trip's, with the
    /// whole cave in view).
    pub fn notes(&self) -> Option<Vec<Finding>> {
        let c = self.checks.as_ref()?;
        let trip = self.rows.trip.as_ref().map(|t| t.trip);
        let mut notes = c.pmls.clone();
        notes.extend(magnetic_notes(
            &self.rows.shots,
            &self.rows.stations,
            trip,
            &c.opts.magnetic,
        ));
        Some(notes)
    }

    /// Follows the log: takes what changed since the last read in place,
    /// or builds the model again (see the module docs).
    pub fn refresh(&mut self, store: &mut Store) -> Result<Refresh, StoreError> {
        let trip = self.rows.trip.as_ref().map(|t| t.trip);
        let ch = store.read_cave_changes(self.last_shot(), &self.open, trip)?;
        let why = self.take(ch.stamp, ch.reread, ch.trip, ch.shots.iter());
        let n = ch.shots.len();
        match why {
            Err(why) => {
                self.rebuild(store)?;
                Ok(Refresh::Rebuilt(why))
            }
            Ok(splays) => {
                self.rows.decided = ch.decided;
                Self::newest_of(ch.shots.iter(), &mut self.newest);
                self.rows.shots.extend(ch.shots);
                self.open = self.open_rows();
                Ok(if n == 0 && splays == 0 {
                    Refresh::Unchanged
                } else {
                    Refresh::InPlace { shots: n, splays }
                })
            }
        }
    }

    /// Builds the model again from a fresh read.
    pub fn rebuild(&mut self, store: &mut Store) -> Result<(), StoreError> {
        let mut counts = self.counts();
        counts.rebuilds += 1;
        *self = Self::load(store, self.pick.clone(), self.opts.clone())?;
        self.counts = counts;
        Ok(())
    }

    /// Takes a change in place, or says why it cannot; the new shots are
    /// appended to the rows by the caller. Returns the splays added.
    fn take<'a>(
        &mut self,
        stamp: CaveStamp,
        reread: Vec<ShotRow>,
        trip: Option<TripRows>,
        shots: impl Iterator<Item = &'a ShotRow>,
    ) -> Result<usize, Why> {
        if stamp != self.rows.stamp {
            return Err(Why::Stamp);
        }
        for r in reread {
            let Ok(k) = self.rows.shots.binary_search_by_key(&r.id, |h| h.id) else {
                return Err(Why::HeldShot);
            };
            let held = &mut self.rows.shots[k];
            if *held == r {
                continue;
            }
            if !only_its_vector_came(held, &r) {
                return Err(Why::HeldShot);
            }
            *held = r.clone();
            self.touch(&r);
        }
        if trip != self.rows.trip {
            if let Some(t) = &trip {
                let used = trip_stations(t, &self.rows.shots, &self.rows.stations);
                if used != self.snapshot.trip_stations {
                    return Err(Why::TripStations);
                }
            }
            self.rows.trip = trip;
        }
        let mut splays = 0;
        for r in shots {
            if self.add_shot(r)? {
                splays += 1;
            }
        }
        Ok(splays)
    }

    /// Takes one new shot in place; whether it was a splay added to a
    /// hedgehog.
    fn add_shot(&mut self, r: &ShotRow) -> Result<bool, Why> {
        self.touch(r);
        let name = |id: Option<_>| id.and_then(|i| self.rows.stations.get(&i));
        let (from, to) = (name(r.from_station), name(r.to_station));
        let viewed = self.rows.trip.as_ref().is_some_and(|t| t.trip == r.trip);
        if viewed
            && from
                .iter()
                .chain(to.iter())
                .any(|n| !self.snapshot.trip_stations.contains(*n))
        {
            return Err(Why::TripStations);
        }
        self.snapshot.last_shot = self.snapshot.last_shot.max(r.id);
        let finite = [r.distance_m, r.azimuth_deg, r.inclination_deg]
            .iter()
            .all(|v| v.is_finite());
        let from = match (from, to) {
            _ if r.deleted || !finite => return Ok(false),
            (None, _) => return Ok(false),
            (Some(f), None) => f.clone(),
            (Some(_), Some(_)) => return Err(Why::NewShot),
        };
        let Some(position) = self.snapshot.coordinates.positions.get(&from).copied() else {
            return Err(Why::NewShot);
        };
        if !self
            .snapshot
            .station_trips
            .get(&from)
            .is_some_and(|t| t.contains(&r.trip))
        {
            return Err(Why::NewShot);
        }
        let declination_deg = self
            .snapshot
            .declinations
            .get(&r.trip)
            .copied()
            .unwrap_or(0.0);
        self.snapshot
            .splays
            .entry(from.clone())
            .or_default()
            .push(Splay {
                shot: r.id,
                trip: r.trip,
                distance_m: r.distance_m,
                azimuth_deg: r.azimuth_deg,
                inclination_deg: r.inclination_deg,
                declination_deg,
                scan_run: r.scan_run,
            });
        if r.distance_m < MIN_SPLAY_M {
            return Ok(false);
        }
        let v = reading_vector(
            r.distance_m,
            r.azimuth_deg,
            r.inclination_deg,
            declination_deg,
        );
        let splay = SplayVector {
            shot: r.id,
            vector: DVec3::from_array(v),
        };
        let Some(h) = self.hedgehogs.stations.get_mut(&from) else {
            return Err(Why::NewShot);
        };
        h.splays.push(splay);
        if let Some(c) = &mut self.checks {
            let scope = trip_scope(
                &self.hedgehogs,
                &self.snapshot.trip_stations,
                c.opts.min_splays,
            );
            if scope != c.scope {
                return Err(Why::Scope);
            }
            if c.scope.contains(&from) {
                let Some(h) = c.hedgehogs.stations.get_mut(&from) else {
                    return Err(Why::Scope);
                };
                h.splays.push(splay);
                let new = || NewSplay {
                    station: from.clone(),
                    position: DVec3::from_array(position),
                    splay,
                };
                // Given to the fields when they are next asked for.
                match &mut c.keeper {
                    Keeper::Here(k) => k.add(new()),
                    Keeper::Away(pending) => pending.push(new()),
                    Keeper::Nobody => {}
                }
            } else if c.hedgehogs.stations.contains_key(&from) {
                // Kept only as a station to walk through (it had no
                // splays); with one it leaves the scoped hedgehogs.
                return Err(Why::Scope);
            }
        }
        Ok(true)
    }

    /// The held rows that may change without an edit (see the module docs).
    /// Only the rows after the earliest last-decided shot are looked at,
    /// and each device's newest row (`newest`): not every row
    /// held, on every look.
    fn open_rows(&self) -> Vec<ShotRowId> {
        let mut open = BTreeSet::new();
        let shots = &self.rows.shots;
        if let Some(from) = self.rows.decided.iter().map(|d| d.through).min() {
            for r in shots.iter().rev().take_while(|r| r.id > from) {
                let Some(device) = r.device else { continue };
                let undecided = self
                    .rows
                    .decided
                    .iter()
                    .any(|d| d.trip == r.trip && d.device == device && r.id > d.through);
                if undecided {
                    open.insert(r.id);
                }
            }
        }
        for id in self.newest.values() {
            if let Ok(k) = shots.binary_search_by_key(id, |r| r.id)
                && shots[k].vector_raw.is_none()
            {
                open.insert(*id);
            }
        }
        open.into_iter().collect()
    }

    /// Each device's newest row of `rows`, by row id (rows in id order).
    fn newest_of<'a>(
        rows: impl Iterator<Item = &'a ShotRow>,
        newest: &mut BTreeMap<DeviceId, ShotRowId>,
    ) {
        for r in rows {
            if let Some(device) = r.device {
                let n = newest.entry(device).or_insert(r.id);
                *n = (*n).max(r.id);
            }
        }
    }
}

/// Whether `now` is `held` with its vector packet added: only the vector,
/// the roll, the |G|, |M| and dip and, for a shot that is not a leg, the
/// backsight flag differ.
fn only_its_vector_came(held: &ShotRow, now: &ShotRow) -> bool {
    let mut was = held.clone();
    was.vector_raw.clone_from(&now.vector_raw);
    was.roll_deg = now.roll_deg;
    was.abs_g = now.abs_g;
    was.abs_m = now.abs_m;
    was.dip_deg = now.dip_deg;
    if now.to_station.is_none() {
        was.backsight = now.backsight;
    }
    was == *now
}

/// The report of fields and the `pmls` notes, alarms first: what
/// `hedgehog check` writes and the live view shows.
pub fn report_of(fields: &PieceChecks, notes: Vec<Finding>) -> CheckReport {
    let mut report = fields.report();
    report.findings.extend(notes);
    report.findings.sort_by_key(|f| f.kind.class());
    report
}

/// The survey model of the cave read now, with trip `trip` in view (none:
/// the whole cave).
pub fn snapshot(store: &mut Store, trip: Option<TripId>) -> Result<Snapshot, StoreError> {
    let pick = trip.map_or(TripPick::Cave, TripPick::Id);
    Ok(Snapshot::from_cave(&store.read_cave(|t| pick.pick(t))?))
}
