//! The live view's model: a worker thread that owns the station log
//! connections, notices new shots and edits (`data_version`), rebuilds the
//! trip's snapshot, hedgehogs and turtle meshes, and publishes each result
//! as an immutable [`Scene`] the UI swaps in at its next frame. The field
//! checks run on a second thread so a slow check never holds back a shot.
//!
//! Edits come in as [`Command`]s and go through the store's reversible
//! edit API on a writable connection of the worker's own (WAL lets it write
//! beside the logging daemon). Nothing here draws, and the UI thread never
//! waits on anything here.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::hash::{Hash, Hasher};
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use glam::DVec3;

use crate::geometry::checks::{CheckOptions, CheckReport, Finding, FindingKind, check};
use crate::geometry::hedgehog::{Hedgehog, Hedgehogs};
use crate::geometry::scope::trip_scope;
use crate::geometry::turtle::Turtle;
use crate::store::edit::{Edit, EditId};
use crate::store::{ShotRow, ShotRowId, StationId, Store, StoreError, Trip, TripId};
use crate::survey::coords::reading_vector;
use crate::survey::snapshot::Snapshot;

/// Something that wakes the UI when a new scene is ready (egui's
/// `request_repaint`, or nothing in tests).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

/// What the surveyor asks of the model (from the panels).
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Show this trip.
    SelectTrip(String),
    /// Mark a shot deleted.
    DeleteShot(ShotRowId),
    /// Clear a shot's deleted mark.
    UndeleteShot(ShotRowId),
    /// Move shots to a station (created if new).
    MoveShots {
        /// The shots.
        shots: Vec<ShotRowId>,
        /// The station.
        station: String,
    },
    /// Make a shot a leg to a station (created if new).
    MarkLeg {
        /// The shot.
        shot: ShotRowId,
        /// The station it reaches.
        to: String,
    },
    /// Make a leg shot a splay again.
    MarkSplay(ShotRowId),
    /// Set the trip's current station (created if new).
    SetCurrentStation(String),
    /// Rename a station.
    RenameStation {
        /// Its name now.
        station: String,
        /// The new name.
        name: String,
    },
    /// Open a scan run; with an interval, the daemon drives it.
    StartScan {
        /// Milliseconds between triggered shots.
        drive_ms: Option<u32>,
    },
    /// Close the scan run.
    StopScan,
    /// Undo the newest edit made from this window.
    Undo,
    /// Change the trip's name, team and declination.
    SetTripDetails {
        /// Its name.
        name: String,
        /// Its team.
        team: String,
        /// Declination, degrees east.
        declination_deg: f64,
    },
    /// Export the trip in view (or every trip of its day) in a format,
    /// into the export folder beside the log (`<log>-exports/`).
    Export {
        /// The format.
        format: crate::export::Format,
        /// Every trip of the trip's day, not only the trip.
        day: bool,
    },
}

/// Where the live view's exports go: a folder beside the station log.
pub fn export_dir(db: &std::path::Path) -> PathBuf {
    let stem = db
        .file_stem()
        .map_or("hedgehog".into(), |s| s.to_string_lossy().into_owned());
    db.with_file_name(format!("{stem}-exports"))
}

/// A file or folder name for an export: the trip's (or day's) name with
/// anything that is not a letter, digit, `-`, `_` or `.` made `_`.
pub fn export_target(dir: &std::path::Path, what: &str, format: crate::export::Format) -> PathBuf {
    let safe: String = what
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let name = if format.writes_folder() {
        format!("{safe}-{}", format.name())
    } else {
        format!("{safe}-{}.{}", format.name(), format.extension())
    };
    dir.join(name)
}

/// What the worker tells the UI.
#[derive(Debug, Clone)]
pub enum Update {
    /// A new scene.
    Scene(Arc<Scene>),
    /// A command was carried out.
    Done(String),
    /// A command failed.
    Failed(String),
}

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
    /// Name.
    pub name: String,
    /// Id in the log.
    pub id: StationId,
    /// East, north, up (none when not joined to the origin).
    pub position: Option<[f64; 3]>,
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

/// The kind of a shot in the table.
#[derive(Debug, Clone, PartialEq)]
pub enum ShotKind {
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
    pub kind: ShotKind,
    /// Scan run.
    pub scan_run: Option<i64>,
    /// Suspect (device flags).
    pub suspect: bool,
    /// Deleted.
    pub deleted: bool,
    /// A backsight leg.
    pub backsight: bool,
}

/// The GPU-ready geometry of a scene; rebuilt only when shots or
/// coordinates change (not when a check finishes).
#[derive(Debug, Default)]
pub struct Geometry {
    /// Bumps on every rebuild: the renderer re-uploads when it changes.
    pub generation: u64,
    /// Turtle triangles, non-indexed: position (3) + normal (3) floats per
    /// vertex, world coordinates.
    pub turtle_vertices: Vec<f32>,
    /// Per station (index into [`Scene::stations`]): first vertex, count.
    pub turtle_ranges: Vec<(usize, u32, u32)>,
    /// Splay endpoints: x, y, z per point.
    pub splay_points: Vec<f32>,
    /// Per station: first point, count.
    pub splay_ranges: Vec<(usize, u32, u32)>,
    /// Legs: two points of x, y, z each.
    pub leg_lines: Vec<f32>,
    /// Bounding box of everything (min, max).
    pub bounds: Option<([f64; 3], [f64; 3])>,
    /// Bounding box of the trip in view's stations and their splay ends
    /// (what *Fit trip* frames).
    pub trip_bounds: Option<([f64; 3], [f64; 3])>,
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
    /// A name for the next new station.
    pub next_station: String,
    /// The open scan run and its drive interval.
    pub scan: Option<(i64, Option<u32>)>,
    /// Shots by station (from it, and legs to it), newest first, deleted
    /// ones included.
    pub shots: BTreeMap<String, Vec<ShotView>>,
    /// Shots not placed at any station yet.
    pub unplaced: Vec<ShotView>,
    /// Shots in the trip (deleted ones too).
    pub shot_count: usize,
    /// The newest shot and where it points: (id, from, to).
    pub latest_shot: Option<(ShotRowId, [f64; 3], [f64; 3])>,
    /// Stations joined by legs.
    pub neighbours: BTreeMap<String, BTreeSet<String>>,
    /// Drawing data.
    pub geometry: Arc<Geometry>,
    /// The newest finished check (may be of an older scene).
    pub check: Option<Arc<CheckView>>,
    /// Edits made from this window that can be undone.
    pub undoable: usize,
    /// What went wrong reading the log, if anything.
    pub error: Option<String>,
    /// The log is being watched read-only.
    pub read_only: bool,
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
                if f.kind == FindingKind::Split {
                    // It lists every station of the trip: shown where it matters.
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

/// Settings of the model.
#[derive(Debug, Clone)]
pub struct ModelOptions {
    /// The station log.
    pub db: PathBuf,
    /// The trip (default: the newest).
    pub trip: Option<String>,
    /// Watch only: no edits.
    pub read_only: bool,
    /// Check settings.
    pub check: CheckOptions,
    /// How often to look for changes.
    pub poll: Duration,
}

impl ModelOptions {
    /// Defaults for a log.
    pub fn new(db: PathBuf) -> Self {
        ModelOptions {
            db,
            trip: None,
            read_only: false,
            check: CheckOptions::default(),
            poll: Duration::from_millis(30),
        }
    }
}

enum Inbox {
    Command(Command),
    Checked(u64, CheckView),
}

/// The newest scene, waiting for the window: one slot, not a queue, so a
/// window that does not draw (minimised, busy) never has scenes pile up.
type SceneSlot = Arc<Mutex<Option<Arc<Scene>>>>;

/// The UI's end of the model.
pub struct ModelHandle {
    tx: Sender<Inbox>,
    rx: Receiver<Update>,
    scene: SceneSlot,
}

impl ModelHandle {
    /// Sends a command (never blocks).
    pub fn send(&self, c: Command) {
        let _ = self.tx.send(Inbox::Command(c));
    }

    /// The updates that arrived since the last call: the newest scene
    /// (older ones the window never took are skipped), then the messages.
    pub fn poll(&self) -> Vec<Update> {
        let scene = self.scene.lock().ok().and_then(|mut g| g.take());
        scene
            .map(Update::Scene)
            .into_iter()
            .chain(self.rx.try_iter())
            .collect()
    }

    /// Waits up to `timeout` for an update (tests and benchmarks).
    pub fn wait(&self, timeout: Duration) -> Option<Update> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.scene.lock().ok().and_then(|mut g| g.take()) {
                return Some(Update::Scene(s));
            }
            if let Ok(u) = self.rx.try_recv() {
                return Some(u);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Starts the worker and its check thread.
pub fn spawn(opts: ModelOptions, wake: Wake) -> ModelHandle {
    let (tx, inbox) = mpsc::channel();
    let (out, rx) = mpsc::channel();
    let scene: SceneSlot = Arc::default();
    let job: Arc<CheckSlot> = Arc::new((Mutex::new(None), Condvar::new()));
    {
        let job = job.clone();
        let tx = tx.clone();
        let opts = opts.check.clone();
        std::thread::Builder::new()
            .name("live-check".into())
            .spawn(move || check_loop(&job, &tx, &opts))
            .ok();
    }
    let slot = scene.clone();
    std::thread::Builder::new()
        .name("live-model".into())
        .spawn(move || {
            let mut w = Worker {
                opts,
                wake,
                out,
                scene: slot,
                job,
                read: None,
                write: None,
                trip: None,
                version: None,
                generation: 0,
                meshes: HashMap::new(),
                check: None,
                last: None,
                undo: Vec::new(),
                dirty: true,
            };
            w.run(&inbox);
            // Wake the check thread so it sees the model is gone.
            let (lock, cv) = &*w.job;
            if let Ok(mut g) = lock.lock() {
                *g = Some(CheckJob::Quit);
            }
            cv.notify_all();
        })
        .ok();
    ModelHandle { tx, rx, scene }
}

enum CheckJob {
    Run(u64, Arc<Hedgehogs>, ShotRowId, BTreeSet<String>),
    Quit,
}
type CheckSlot = (Mutex<Option<CheckJob>>, Condvar);

fn check_loop(slot: &CheckSlot, tx: &Sender<Inbox>, opts: &CheckOptions) {
    let (lock, cv) = slot;
    loop {
        let job = {
            let Ok(mut g) = lock.lock() else { return };
            loop {
                if let Some(j) = g.take() {
                    break j;
                }
                g = match cv.wait(g) {
                    Ok(g) => g,
                    Err(_) => return,
                };
            }
        };
        let CheckJob::Run(generation, hh, last_shot, scope) = job else {
            return;
        };
        let t0 = Instant::now();
        let report = check(&hh, opts);
        let view = CheckView {
            report,
            last_shot,
            took: t0.elapsed(),
            scope,
        };
        if tx.send(Inbox::Checked(generation, view)).is_err() {
            return;
        }
    }
}

/// A turtle mesh relative to its station, cached by its splays.
struct TurtleMesh {
    key: u64,
    /// Position + normal per vertex, relative to the station.
    vertices: Vec<[f32; 6]>,
    closed: bool,
    wall: bool,
    volume_m3: f64,
}

struct Worker {
    opts: ModelOptions,
    wake: Wake,
    out: Sender<Update>,
    scene: SceneSlot,
    job: Arc<CheckSlot>,
    read: Option<Store>,
    write: Option<Store>,
    trip: Option<String>,
    version: Option<i64>,
    generation: u64,
    meshes: HashMap<String, TurtleMesh>,
    check: Option<Arc<CheckView>>,
    last: Option<Arc<Scene>>,
    undo: Vec<EditId>,
    dirty: bool,
}

impl Worker {
    fn run(&mut self, inbox: &Receiver<Inbox>) {
        self.trip = self.opts.trip.clone();
        loop {
            match inbox.recv_timeout(self.opts.poll) {
                Ok(Inbox::Command(c)) => {
                    let r = self.apply(c);
                    let _ = self.out.send(match r {
                        Ok(msg) => Update::Done(msg),
                        Err(msg) => Update::Failed(msg),
                    });
                    self.dirty = true;
                }
                Ok(Inbox::Checked(generation, view)) => {
                    self.checked(generation, view);
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
            // While the window has not taken the last scene, the log's
            // changes wait (coalesced into one rebuild when it has).
            if self.changed() {
                if self.window_behind() {
                    self.dirty = true;
                } else {
                    self.rebuild();
                }
            }
        }
    }

    /// Whether the log changed since the last rebuild (opens it when it
    /// appears).
    fn changed(&mut self) -> bool {
        if self.read.is_none() {
            match Store::open_read_only(&self.opts.db) {
                Ok(s) => {
                    self.read = Some(s);
                    self.dirty = true;
                }
                Err(e) => {
                    let msg = if self.opts.db.exists() {
                        format!("cannot read the station log: {e}")
                    } else {
                        format!(
                            "waiting for the station log {} to appear",
                            self.opts.db.display()
                        )
                    };
                    if self.last.as_ref().and_then(|s| s.error.as_deref()) != Some(&msg) {
                        self.publish_error(msg);
                    }
                    return false;
                }
            }
        }
        let Some(store) = &self.read else {
            return false;
        };
        match store.data_version() {
            Ok(v) => {
                let changed = self.version != Some(v);
                self.version = Some(v);
                std::mem::take(&mut self.dirty) || changed
            }
            Err(e) => {
                self.publish_error(format!("reading the station log: {e}"));
                false
            }
        }
    }

    /// Whether the window has not yet taken the newest scene.
    fn window_behind(&self) -> bool {
        self.scene.lock().map(|g| g.is_some()).unwrap_or(false)
    }

    fn publish_error(&mut self, msg: String) {
        self.generation += 1;
        let scene = Scene {
            generation: self.generation,
            db: self.opts.db.clone(),
            error: Some(msg),
            read_only: self.opts.read_only,
            ..Default::default()
        };
        self.publish(scene);
    }

    fn publish(&mut self, scene: Scene) {
        let scene = Arc::new(scene);
        self.last = Some(scene.clone());
        if let Ok(mut g) = self.scene.lock() {
            *g = Some(scene);
        }
        (self.wake)();
    }

    fn writable(&mut self) -> Result<&mut Store, String> {
        if self.opts.read_only {
            return Err(
                "watching read-only (--watch): edits are made where the log is written".into(),
            );
        }
        if self.write.is_none() {
            self.write = Some(Store::open(&self.opts.db).map_err(|e| e.to_string())?);
        }
        self.write
            .as_mut()
            .ok_or_else(|| "no station log".to_string())
    }

    fn trip_id(&mut self) -> Result<TripId, String> {
        self.last
            .as_ref()
            .and_then(|s| s.trip.as_ref())
            .map(|t| t.id)
            .ok_or_else(|| "no trip yet".to_string())
    }

    /// Starts an export on its own thread (a big one takes seconds; the
    /// scene keeps coming); its result arrives as a message.
    fn export(&mut self, format: crate::export::Format, day: bool) -> Result<String, String> {
        use crate::export::Selection;
        let trip = self
            .last
            .as_ref()
            .and_then(|s| s.trip.as_ref())
            .map(|t| t.details.clone())
            .ok_or_else(|| "no trip yet".to_string())?;
        let (selection, what) = if day {
            (Selection::Day(trip.date.clone()), trip.date.clone())
        } else {
            (Selection::Trip(trip.name.clone()), trip.name.clone())
        };
        let dir = export_dir(&self.opts.db);
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("cannot make the export folder {}: {e}", dir.display()))?;
        let out = export_target(&dir, &what, format);
        let db = self.opts.db.clone();
        let tx = self.out.clone();
        let wake = self.wake.clone();
        let started = format!(
            "exporting {what} as {} to {}…",
            format.name(),
            out.display()
        );
        std::thread::Builder::new()
            .name("export".into())
            .spawn(move || {
                let msg = match crate::export::export(&db, &selection, format, &out, true) {
                    Ok(sum) => Update::Done(format!(
                        "exported {what} as {}: {} shots, {} stations, {} file(s) in {}",
                        format.name(),
                        sum.shots,
                        sum.stations,
                        sum.files.len(),
                        out.display()
                    )),
                    Err(e) => Update::Failed(format!("export failed: {e}")),
                };
                let _ = tx.send(msg);
                wake();
            })
            .map_err(|e| format!("cannot start the export: {e}"))?;
        Ok(started)
    }

    fn apply(&mut self, c: Command) -> Result<String, String> {
        let e = |e: StoreError| e.to_string();
        if let Command::SelectTrip(name) = c {
            self.trip = Some(name.clone());
            return Ok(format!("showing trip {name:?}"));
        }
        if let Command::Export { format, day } = c {
            return self.export(format, day);
        }
        let trip = self.trip_id()?;
        let edit = |w: &mut Worker, edit: Edit| -> Result<(), String> {
            let s = w.writable()?;
            let id = s.edit(&edit).map_err(e)?;
            w.undo.push(id);
            Ok(())
        };
        match c {
            // Answered above, before a trip is needed.
            Command::SelectTrip(_) | Command::Export { .. } => {
                Err("not an edit of the trip in view".into())
            }
            Command::DeleteShot(id) => {
                edit(self, Edit::DeleteShot(id))?;
                Ok(format!("shot {} deleted", id.0))
            }
            Command::UndeleteShot(id) => {
                edit(self, Edit::UndeleteShot(id))?;
                Ok(format!("shot {} restored", id.0))
            }
            Command::MoveShots { shots, station } => {
                let st = self.writable()?.station(trip, &station).map_err(e)?;
                let n = shots.len();
                edit(self, Edit::MoveShots { shots, station: st })?;
                Ok(format!("{n} shot(s) moved to {station}"))
            }
            Command::MarkLeg { shot, to } => {
                let st = self.writable()?.station(trip, &to).map_err(e)?;
                edit(self, Edit::SetLeg { shot, to: Some(st) })?;
                Ok(format!("shot {} is a leg to {to}", shot.0))
            }
            Command::MarkSplay(shot) => {
                edit(self, Edit::SetLeg { shot, to: None })?;
                Ok(format!("shot {} is a splay", shot.0))
            }
            Command::SetCurrentStation(name) => {
                let st = self.writable()?.station(trip, &name).map_err(e)?;
                edit(
                    self,
                    Edit::SetCurrentStation {
                        trip,
                        station: Some(st),
                    },
                )?;
                Ok(format!("current station is {name}"))
            }
            Command::RenameStation { station, name } => {
                let s = self.writable()?;
                let id = s
                    .find_station(&station)
                    .map_err(e)?
                    .ok_or_else(|| format!("no station {station:?} in the cave"))?;
                edit(
                    self,
                    Edit::RenameStation {
                        station: id,
                        name: name.clone(),
                    },
                )?;
                Ok(format!("station {station} renamed {name}"))
            }
            Command::StartScan { drive_ms } => {
                let run = self.writable()?.start_scan(trip, drive_ms).map_err(e)?;
                Ok(match drive_ms {
                    Some(ms) => format!(
                        "scan run {run} open, a shot every {:.1} s",
                        ms as f64 / 1000.0
                    ),
                    None => format!("scan run {run} open: every shot is a splay"),
                })
            }
            Command::SetTripDetails {
                name,
                team,
                declination_deg,
            } => {
                edit(
                    self,
                    Edit::SetTripDetails {
                        trip,
                        name: name.clone(),
                        team,
                        declination_deg,
                    },
                )?;
                self.trip = Some(name.clone());
                Ok(format!("trip {name:?}: declination {declination_deg:+.2}°"))
            }
            Command::StopScan => match self.writable()?.stop_scan(trip).map_err(e)? {
                Some(run) => Ok(format!("scan run {run} closed")),
                None => Ok("no scan run was open".into()),
            },
            Command::Undo => {
                let id = self.undo.pop().ok_or("nothing to undo")?;
                let r = self.writable()?.undo(id).map_err(e);
                if r.is_err() {
                    self.undo.push(id);
                }
                r?;
                Ok(format!("edit {} undone", id.0))
            }
        }
    }

    fn checked(&mut self, generation: u64, view: CheckView) {
        let view = Arc::new(view);
        self.check = Some(view.clone());
        let Some(last) = self.last.clone() else {
            return;
        };
        // Findings of an older scene still colour the current one: a
        // station checked before stays as it was until the next check.
        let _ = generation;
        self.generation += 1;
        let stations = with_status(&last.stations, Some(&view));
        let scene = Scene {
            generation: self.generation,
            db: last.db.clone(),
            trip: last.trip.clone(),
            trips: last.trips.clone(),
            stations,
            current_station: last.current_station.clone(),
            next_station: last.next_station.clone(),
            scan: last.scan,
            shots: last.shots.clone(),
            unplaced: last.unplaced.clone(),
            shot_count: last.shot_count,
            latest_shot: last.latest_shot,
            neighbours: last.neighbours.clone(),
            geometry: last.geometry.clone(),
            check: Some(view),
            undoable: self.undo.len(),
            error: None,
            read_only: self.opts.read_only,
        };
        self.publish(scene);
    }

    fn rebuild(&mut self) {
        match self.load() {
            Ok(Some(scene)) => self.publish(scene),
            Ok(None) => {}
            Err(e) => self.publish_error(format!("reading the station log: {e}")),
        }
    }

    fn load(&mut self) -> Result<Option<Scene>, StoreError> {
        let Some(store) = self.read.as_mut() else {
            return Ok(None);
        };
        let trips = store.trips()?;
        let trip = match &self.trip {
            Some(name) => trips.iter().find(|t| &t.details.name == name).cloned(),
            None => trips.last().cloned(),
        };
        let names: Vec<String> = trips.iter().map(|t| t.details.name.clone()).collect();
        self.generation += 1;
        let Some(trip) = trip else {
            return Ok(Some(Scene {
                generation: self.generation,
                db: self.opts.db.clone(),
                trips: names,
                error: Some(match &self.trip {
                    Some(n) => format!("no trip named {n:?} in the log yet"),
                    None => "no trip in the log yet: waiting for the first shot".into(),
                }),
                read_only: self.opts.read_only,
                ..Default::default()
            }));
        };
        // The whole cave, with the trip in view: its stations are the ones
        // it uses; the others are drawn behind them and checked where
        // their turtles can meet the trip's.
        let trip_used: BTreeSet<String> = store
            .station_names(trip.id)?
            .into_iter()
            .map(|(_, n)| n)
            .collect();
        let station_names: BTreeMap<StationId, String> =
            store.cave_station_names()?.into_iter().collect();
        let current = match store.current_station(trip.id)? {
            Some(c) => station_names.get(&c).cloned(),
            None => None,
        };
        let scan = store.scan_state(trip.id)?;
        let declinations: BTreeMap<TripId, f64> = trips
            .iter()
            .map(|t| (t.id, t.details.declination_deg))
            .collect();
        let origin = store.cave_origin()?;
        let rows = store.shots_after(None, ShotRowId(0))?;
        let mut snap = Snapshot::from_rows(
            None,
            &declinations,
            station_names.clone(),
            origin.as_deref(),
            &rows,
        );
        snap.view_trip(trip.id, trip_used);
        let hh = Arc::new(Hedgehogs::from_snapshot(&snap));
        let scope = trip_scope(&hh, &snap.trip_stations, self.opts.check.min_splays);
        let checked = Arc::new(hh.scoped(&scope));
        let (shots, unplaced) = shot_table(&rows, &station_names);
        let trip_rows: Vec<&ShotRow> = rows.iter().filter(|r| r.trip == trip.id).collect();
        let latest_shot = latest(&trip_rows, &station_names, &snap);
        let mut stations: Vec<StationView> = station_names
            .iter()
            .map(|(id, name)| {
                let h = hh.stations.get(name);
                StationView {
                    name: name.clone(),
                    id: *id,
                    position: snap.coordinates.positions.get(name).copied(),
                    splays: h.map_or(0, |h| h.splays.len()),
                    turtle: false,
                    wall: false,
                    volume_m3: 0.0,
                    status: TurtleStatus::Unchecked,
                    last_shot: shots
                        .get(name)
                        .and_then(|s| s.first())
                        .map_or(0, |s| s.id.0),
                    in_trip: snap.trip_stations.contains(name),
                }
            })
            .collect();
        stations.sort_by(|a, b| a.name.cmp(&b.name));
        let geometry = self.geometry(&hh, &mut stations);
        let stations = with_status(&stations, self.check.as_deref());
        let next_station = next_name(station_names.values(), current.as_deref());
        // Hand the check its job (replacing one not started yet).
        {
            let (lock, cv) = &*self.job;
            if let Ok(mut g) = lock.lock() {
                *g = Some(CheckJob::Run(
                    self.generation,
                    checked,
                    snap.last_shot,
                    scope,
                ));
            }
            cv.notify_all();
        }
        Ok(Some(Scene {
            generation: self.generation,
            db: self.opts.db.clone(),
            trip: Some(trip),
            trips: names,
            stations,
            current_station: current,
            next_station,
            scan,
            shot_count: trip_rows.len(),
            shots,
            unplaced,
            latest_shot,
            neighbours: hh.legs.clone(),
            geometry: Arc::new(geometry),
            check: self.check.clone(),
            undoable: self.undo.len(),
            error: None,
            read_only: self.opts.read_only,
        }))
    }

    /// Builds the drawing data, reusing the turtle meshes of stations whose
    /// splays did not change.
    fn geometry(&mut self, hh: &Hedgehogs, stations: &mut [StationView]) -> Geometry {
        let mut g = Geometry {
            generation: self.generation,
            ..Default::default()
        };
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let (mut trip_lo, mut trip_hi) = (lo, hi);
        let min_splays = self.opts.check.min_splays;
        let mut seen = BTreeSet::new();
        for (i, st) in stations.iter_mut().enumerate() {
            let Some(h) = hh.stations.get(&st.name) else {
                continue;
            };
            seen.insert(st.name.clone());
            lo = lo.min(h.position);
            hi = hi.max(h.position);
            if st.in_trip {
                trip_lo = trip_lo.min(h.position);
                trip_hi = trip_hi.max(h.position);
            }
            let first = (g.splay_points.len() / 3) as u32;
            for e in h.endpoints() {
                lo = lo.min(e);
                hi = hi.max(e);
                if st.in_trip {
                    trip_lo = trip_lo.min(e);
                    trip_hi = trip_hi.max(e);
                }
                g.splay_points
                    .extend_from_slice(&[e.x as f32, e.y as f32, e.z as f32]);
            }
            g.splay_ranges
                .push((i, first, (g.splay_points.len() / 3) as u32 - first));
            if h.splays.len() < min_splays {
                self.meshes.remove(&st.name);
                continue;
            }
            let key = splay_key(h);
            let fresh = self.meshes.get(&st.name).is_none_or(|m| m.key != key);
            if fresh && let Some(m) = turtle_mesh(h, key) {
                self.meshes.insert(st.name.clone(), m);
            }
            let Some(m) = self.meshes.get(&st.name) else {
                continue;
            };
            st.turtle = m.closed;
            st.wall = m.wall;
            st.volume_m3 = m.volume_m3;
            if !m.closed {
                continue;
            }
            let first = (g.turtle_vertices.len() / 6) as u32;
            let p = h.position;
            for v in &m.vertices {
                g.turtle_vertices.extend_from_slice(&[
                    (v[0] as f64 + p.x) as f32,
                    (v[1] as f64 + p.y) as f32,
                    (v[2] as f64 + p.z) as f32,
                    v[3],
                    v[4],
                    v[5],
                ]);
            }
            g.turtle_ranges
                .push((i, first, (g.turtle_vertices.len() / 6) as u32 - first));
        }
        self.meshes.retain(|k, _| seen.contains(k));
        for (a, bs) in &hh.legs {
            for b in bs {
                if a < b
                    && let (Some(pa), Some(pb)) = (hh.stations.get(a), hh.stations.get(b))
                {
                    for p in [pa.position, pb.position] {
                        g.leg_lines
                            .extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
                    }
                }
            }
        }
        if lo.x.is_finite() {
            g.bounds = Some((lo.to_array(), hi.to_array()));
        }
        if trip_lo.x.is_finite() {
            g.trip_bounds = Some((trip_lo.to_array(), trip_hi.to_array()));
        }
        g
    }
}

/// A hash of a hedgehog's splays, relative to its station.
fn splay_key(h: &Hedgehog) -> u64 {
    let mut s = std::collections::hash_map::DefaultHasher::new();
    for sp in &h.splays {
        sp.shot.0.hash(&mut s);
        for c in sp.vector.to_array() {
            c.to_bits().hash(&mut s);
        }
    }
    h.zero_shot
        .map(|z| z.to_array().map(f64::to_bits))
        .hash(&mut s);
    s.finish()
}

/// The turtle of a hedgehog as flat-shaded triangles around its station.
fn turtle_mesh(h: &Hedgehog, key: u64) -> Option<TurtleMesh> {
    let t = Turtle::new(h).ok()?;
    let closed = t.is_closed();
    let (verts, faces) = t.mesh();
    let p = h.position;
    let mut vertices = Vec::with_capacity(faces.len() * 3);
    for f in &faces {
        let [a, b, c] = f.map(|i| verts[i] - p);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [a, b, c] {
            vertices.push([
                v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32,
            ]);
        }
    }
    Some(TurtleMesh {
        key,
        vertices,
        closed,
        wall: closed && t.is_wall_station(),
        volume_m3: if closed { t.volume() } else { 0.0 },
    })
}

/// The stations with their standing in a check.
fn with_status(stations: &[StationView], check: Option<&CheckView>) -> Vec<StationView> {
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

/// Shots by station, newest first, and the unplaced ones.
fn shot_table(
    rows: &[ShotRow],
    names: &BTreeMap<StationId, String>,
) -> (BTreeMap<String, Vec<ShotView>>, Vec<ShotView>) {
    let mut by: BTreeMap<String, Vec<ShotView>> = BTreeMap::new();
    let mut unplaced = Vec::new();
    let name = |id: Option<StationId>| id.and_then(|i| names.get(&i).cloned());
    for r in rows.iter().rev() {
        let view = |kind| ShotView {
            id: r.id,
            distance_m: r.distance_m,
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            kind,
            scan_run: r.scan_run,
            suspect: r.suspect,
            deleted: r.deleted,
            backsight: r.backsight,
        };
        match (name(r.from_station), name(r.to_station)) {
            (Some(f), Some(t)) if f == t => by.entry(f).or_default().push(view(ShotKind::Zero)),
            (Some(f), Some(t)) => {
                by.entry(t.clone())
                    .or_default()
                    .push(view(ShotKind::LegFrom(f.clone())));
                by.entry(f).or_default().push(view(ShotKind::Leg(t)));
            }
            (Some(f), None) => by.entry(f).or_default().push(view(ShotKind::Splay)),
            _ => unplaced.push(view(ShotKind::Splay)),
        }
    }
    (by, unplaced)
}

/// The newest shot that is not deleted, from its station to its end.
fn latest(
    rows: &[&ShotRow],
    names: &BTreeMap<StationId, String>,
    snap: &Snapshot,
) -> Option<(ShotRowId, [f64; 3], [f64; 3])> {
    let r = rows.iter().rev().find(|r| !r.deleted)?;
    let from = names.get(&r.from_station?)?;
    let p = snap.coordinates.positions.get(from)?;
    let v = reading_vector(
        r.distance_m,
        r.azimuth_deg,
        r.inclination_deg,
        snap.declination_deg,
    );
    Some((r.id, *p, [p[0] + v[0], p[1] + v[1], p[2] + v[2]]))
}

/// A name for the next station: the current one's number plus one, or
/// the highest number plus one, kept new.
pub fn next_name<'a>(names: impl Iterator<Item = &'a String>, current: Option<&str>) -> String {
    let names: BTreeSet<&str> = names.map(String::as_str).collect();
    let bump = |s: &str| -> Option<String> {
        let digits = s.len() - s.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        if digits == 0 {
            return None;
        }
        let (stem, num) = s.split_at(s.len() - digits);
        // A number too long for u64, or u64::MAX itself, has no successor
        // here: the caller appends a digit instead.
        let n: u64 = num.parse().ok()?;
        Some(format!("{stem}{}", n.checked_add(1)?))
    };
    let mut candidate = current
        .and_then(bump)
        .or_else(|| {
            names
                .iter()
                .filter_map(|n| n.parse::<u64>().ok())
                .max()
                .and_then(|m| m.checked_add(1))
                .map(|m| m.to_string())
        })
        .unwrap_or_else(|| "1".to_string());
    while names.contains(candidate.as_str()) {
        candidate = bump(&candidate).unwrap_or_else(|| format!("{candidate}1"));
    }
    candidate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_station_name_follows_the_current_one_and_stays_new() {
        let names: Vec<String> = ["0", "1", "2", "A3", "A4"].map(String::from).to_vec();
        assert_eq!(next_name(names.iter(), Some("2")), "3");
        assert_eq!(next_name(names.iter(), Some("A3")), "A5");
        assert_eq!(next_name(names.iter(), None), "3");
        assert_eq!(next_name(std::iter::empty(), Some("entrance")), "1");
    }

    #[test]
    fn next_station_name_does_not_overflow_on_the_largest_number() {
        let max = u64::MAX.to_string();
        let names = [max.clone()].to_vec();
        let next = next_name(names.iter(), Some(&max));
        assert!(!names.contains(&next), "{next} is new");
        let next = next_name(names.iter(), None);
        assert!(!names.contains(&next), "{next} is new");
        let long = "9".repeat(40);
        assert_ne!(next_name([long.clone()].iter(), Some(&long)), long);
    }
}
