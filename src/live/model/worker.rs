//! The live view's worker: a thread that owns the station log's read
//! connection and the [`CaveModel`], notices new shots and edits
//! (`data_version`), brings the model up to date ([`CaveModel::refresh`]:
//! a new splay goes to its station's field through `Field::add_splay`,
//! an edit builds the model again), makes the scene of it (`super::load`)
//! and publishes each as an immutable [`Scene`] in a one-scene slot the
//! window takes at its next frame; a second thread, the check thread,
//! owns the fields of the check's scope and reports their checks, so a
//! slow check never holds back a shot. The shot is in the scene before its
//! field is touched: after publishing, the worker hands the check thread
//! what changed for its fields ([`CaveModel::take_field_changes`]: the
//! new splays, or a fresh start after the model was read again), merged
//! with a job not started yet; the check thread gives its fields the
//! splays that came while it was checking before its next report
//! (`crate::cave::CheckFields`). No field is shared between the threads,
//! so none is ever copied. Commands from the panels
//! arrive on a channel: edits go to the [`Editor`], a trip
//! choice, an export and a reconstruction are answered here (the
//! finished model of a reconstruction comes back here and is put in every
//! scene after it, `super::reconstruct`). Nothing here draws, and the UI
//! thread never waits on anything here.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::load::{self, CheckInput};
pub use super::messages::{ModelOptions, Update, Wake};
use super::parts::PartCache;
use super::reconstruct::{ReconstructShared, ReconstructStatus, Reconstructed};
use super::scene::{CheckView, ReconstructedView, Scene, with_status};
use crate::cave::{CaveModel, CheckFields, FieldChange, TripPick, report_of};
use crate::live::commands::{CommandError, Editor, LiveCommand};
use crate::store::Store;

/// How many of the trip's edits a scene lists (the history's rows).
const HISTORY: usize = 100;

/// What reaches the worker: the panels' commands and the check thread's
/// results.
enum Message {
    LiveCommand(LiveCommand),
    Checked(CheckView),
    /// The window took the newest scene: changes that waited for it can
    /// be shown now.
    Taken,
}

/// The newest scene, waiting for the window: one slot, not a queue, so a
/// window that does not draw (minimised, busy) never has scenes pile up.
type SceneSlot = Arc<Mutex<Option<Arc<Scene>>>>;

/// What the worker has done so far, counted as it goes (for tests and
/// benchmarks to wait on states, not on time).
#[derive(Debug, Default)]
struct Counters {
    /// Changes to the log the worker noticed (`data_version` moved).
    noticed: AtomicU64,
    /// Scenes made from the cave model (the check's recolourings not
    /// counted).
    made: AtomicU64,
    /// The generation of the newest scene published.
    published: AtomicU64,
    /// Checks the check thread finished.
    checks: AtomicU64,
    /// The check thread is bringing its fields up to date or checking.
    checking: std::sync::atomic::AtomicBool,
    /// The check thread's fields built from their hedgehogs.
    field_builds: AtomicU64,
    /// Splays the check thread gave its fields one by one.
    splays_added: AtomicU64,
    /// New splays handed to the check thread while it was checking.
    splays_while_checking: AtomicU64,
    /// Stations' scene parts made (`super::parts`).
    parts_made: AtomicU64,
    /// Turtle meshes made for the scenes.
    meshes_made: AtomicU64,
}

/// What the worker has done so far (see [`ModelHandle::progress`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    /// Changes to the log it noticed (each look that found the log
    /// changed counts once, however many commits it found).
    pub noticed: u64,
    /// Scenes it made from the cave model (after a change, or a command).
    pub made: u64,
    /// The generation of the newest scene it published (a check's result
    /// publishes one too).
    pub published: u64,
    /// Checks the check thread finished.
    pub checks: u64,
    /// Fields the check thread built from their hedgehogs (the first, one
    /// after each read of the whole cave, and after a burst of splays
    /// that would cost more one by one).
    pub field_builds: u64,
    /// Splays the check thread gave its fields one by one
    /// (`Field::add_splay`).
    pub splays_added: u64,
    /// New splays handed to the check thread while it was checking (it
    /// takes them before its next report).
    pub splays_while_checking: u64,
    /// Stations' parts of the scenes made (the shot table rows, splays and
    /// mesh of a station that changed; every station's after the model
    /// was read whole): the rest each scene shares with the one before.
    pub parts_made: u64,
    /// Turtle meshes made for the scenes.
    pub meshes_made: u64,
}

/// The UI's end of the model.
pub struct ModelHandle {
    tx: Sender<Message>,
    rx: Receiver<Update>,
    scene: SceneSlot,
    counters: Arc<Counters>,
    reconstruct: Arc<ReconstructShared>,
}

impl ModelHandle {
    /// Sends a command (never blocks).
    pub fn send(&self, c: LiveCommand) {
        let _ = self.tx.send(Message::LiveCommand(c));
    }

    /// The updates that arrived since the last call: the newest scene
    /// (older ones the window never took are skipped), then the messages.
    pub fn poll(&self) -> Vec<Update> {
        let scene = self.take_scene();
        scene
            .map(Update::Scene)
            .into_iter()
            .chain(self.rx.try_iter())
            .collect()
    }

    /// Takes the newest scene waiting for the window, and tells the worker
    /// so (a change that came while the window was behind waits for that).
    fn take_scene(&self) -> Option<Arc<Scene>> {
        let scene = self.scene.lock().ok().and_then(|mut g| g.take());
        if scene.is_some() {
            let _ = self.tx.send(Message::Taken);
        }
        scene
    }

    /// The newest scene waiting for the window, left there (tests and
    /// benchmarks: what the next frame will take).
    pub fn peek(&self) -> Option<Arc<Scene>> {
        self.scene.lock().ok().and_then(|g| g.clone())
    }

    /// Where the window's reconstruction stands (a copy; never waits on
    /// it).
    pub fn reconstruction(&self) -> ReconstructStatus {
        self.reconstruct.status()
    }

    /// Asks the running reconstruction to stop (it stops at its next
    /// report: *Cancel*).
    pub fn cancel_reconstruction(&self) {
        self.reconstruct.cancel();
    }

    /// What the worker has done so far.
    pub fn progress(&self) -> Progress {
        let c = &self.counters;
        Progress {
            noticed: c.noticed.load(Ordering::SeqCst),
            made: c.made.load(Ordering::SeqCst),
            published: c.published.load(Ordering::SeqCst),
            checks: c.checks.load(Ordering::SeqCst),
            field_builds: c.field_builds.load(Ordering::SeqCst),
            splays_added: c.splays_added.load(Ordering::SeqCst),
            splays_while_checking: c.splays_while_checking.load(Ordering::SeqCst),
            parts_made: c.parts_made.load(Ordering::SeqCst),
            meshes_made: c.meshes_made.load(Ordering::SeqCst),
        }
    }

    /// Waits up to `timeout` for an update (tests and benchmarks).
    pub fn wait(&self, timeout: Duration) -> Option<Update> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.take_scene() {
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

impl Drop for ModelHandle {
    /// The window is gone: a reconstruction under way stops.
    fn drop(&mut self) {
        self.reconstruct.cancel();
    }
}

/// Starts the worker and its check thread.
pub fn spawn(opts: ModelOptions, wake: Wake) -> ModelHandle {
    let (tx, inbox) = mpsc::channel();
    let (out, rx) = mpsc::channel();
    let scene: SceneSlot = Arc::default();
    let job: Arc<CheckSlot> = Arc::new((Mutex::new(None), Condvar::new()));
    let counters = Arc::new(Counters::default());
    let reconstruct = Arc::new(ReconstructShared::default());
    {
        let job = job.clone();
        let tx = tx.clone();
        let counters = counters.clone();
        std::thread::Builder::new()
            .name("live-check".into())
            .spawn(move || check_loop(&job, &tx, &counters))
            .ok();
    }
    let slot = scene.clone();
    let mine = counters.clone();
    let shared = reconstruct.clone();
    std::thread::Builder::new()
        .name("live-model".into())
        .spawn(move || {
            let mut w = Worker {
                wake,
                out,
                scene: slot,
                counters: mine,
                job,
                reconstruct: shared,
                reconstructed: None,
                reconstructed_view: None,
                editor: Editor::new(&opts.db, opts.read_only, opts.writer.clone()),
                opts,
                read: None,
                model: None,
                trip: None,
                version: None,
                generation: 0,
                parts: PartCache::default(),
                history: None,
                check: None,
                last: None,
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
    ModelHandle {
        tx,
        rx,
        scene,
        counters,
        reconstruct,
    }
}

enum CheckJob {
    Run(CheckInput),
    Quit,
}
/// The check thread's next job: one slot; a job handed over before the
/// last one was taken is merged into it (its field changes appended).
type CheckSlot = (Mutex<Option<CheckJob>>, Condvar);

/// The check thread: owns the fields of the check's scope, takes each
/// job's field changes and reports.
fn check_loop(slot: &CheckSlot, tx: &Sender<Message>, counters: &Counters) {
    let (lock, cv) = slot;
    let mut fields: Option<CheckFields> = None;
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
        let CheckJob::Run(CheckInput {
            changes,
            last_shot,
            scope,
            notes,
        }) = job
        else {
            return;
        };
        counters.checking.store(true, Ordering::SeqCst);
        let t0 = Instant::now();
        for change in changes {
            match (&mut fields, change) {
                (Some(f), change) => f.take(change),
                (None, FieldChange::Start(fresh)) => fields = Some(*fresh),
                // Splays before any start: the model starts every keeper
                // first, so there is nothing they could belong to.
                (None, FieldChange::Splays(_)) => {}
            }
        }
        let Some(f) = fields.as_mut() else {
            counters.checking.store(false, Ordering::SeqCst);
            continue;
        };
        let report = report_of(f.fields(), notes);
        let done = f.counts();
        counters.field_builds.store(done.builds, Ordering::SeqCst);
        counters
            .splays_added
            .store(done.splays_added, Ordering::SeqCst);
        counters.checks.fetch_add(1, Ordering::SeqCst);
        counters.checking.store(false, Ordering::SeqCst);
        let view = CheckView {
            report,
            last_shot,
            took: t0.elapsed(),
            scope,
        };
        if tx.send(Message::Checked(view)).is_err() {
            return;
        }
    }
}

/// The model thread's state.
struct Worker {
    opts: ModelOptions,
    wake: Wake,
    out: Sender<Update>,
    scene: SceneSlot,
    counters: Arc<Counters>,
    job: Arc<CheckSlot>,
    /// Where the window's reconstruction stands, shared with the window.
    reconstruct: Arc<ReconstructShared>,
    /// The newest reconstructed model, and as last drawn.
    reconstructed: Option<Reconstructed>,
    reconstructed_view: Option<Arc<ReconstructedView>>,
    /// The read connection, once the log exists.
    read: Option<Store>,
    /// The cave model of the trip in view, once read.
    model: Option<CaveModel>,
    /// The writable end, for edits.
    editor: Editor,
    /// The trip asked for (none: the newest).
    trip: Option<String>,
    /// The log's `data_version` at the last look.
    version: Option<i64>,
    /// The last published scene's generation.
    generation: u64,
    /// Each station's part of the last scene.
    parts: PartCache,
    /// The trip's edits as last read, with the trip and the newest edit
    /// row they were read at.
    history: Option<(
        (crate::store::TripId, i64),
        Arc<crate::store::edit::EditHistory>,
    )>,
    /// The newest finished check.
    check: Option<Arc<CheckView>>,
    /// The last published scene.
    last: Option<Arc<Scene>>,
    /// A rebuild is owed (a command ran, or the window was behind).
    dirty: bool,
}

impl Worker {
    fn run(&mut self, inbox: &Receiver<Message>) {
        self.trip = self.opts.trip.clone();
        loop {
            match inbox.recv_timeout(self.opts.poll) {
                Ok(Message::LiveCommand(c)) => {
                    let r = self.command(c);
                    let _ = self.out.send(match r {
                        Ok(msg) => Update::Done(msg),
                        Err(e) => Update::Failed(e.to_string()),
                    });
                    self.dirty = true;
                }
                Ok(Message::Checked(view)) => self.checked(view),
                Ok(Message::Taken) => {}

                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
            // A reconstruction finished: the last scene again, with its
            // model.
            if let Some(r) = self.reconstruct.take_finished() {
                self.reconstructed = Some(r);
                self.reconstructed_view = None;
                if let Some(last) = self.last.clone() {
                    self.republish(&last);
                }
            }
            // While the window has not taken the last scene, the log's
            // changes wait (coalesced into one rebuild when it has: its
            // taking the scene wakes the worker, `Message::Taken`).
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
                if changed {
                    self.counters.noticed.fetch_add(1, Ordering::SeqCst);
                }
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

    fn publish(&mut self, mut scene: Scene) {
        // The model as drawn, moved with the cave's piece.
        if let Some(r) = &self.reconstructed {
            let offset = scene
                .pieces
                .iter()
                .find(|p| p.tied)
                .map_or([0.0; 3], |p| p.offset);
            let view = match &self.reconstructed_view {
                Some(v) if v.job == r.job && v.offset == offset => v.clone(),
                _ => Arc::new(r.view(offset)),
            };
            self.reconstructed_view = Some(view.clone());
            scene.reconstructed = Some(view);
        }
        self.counters
            .published
            .store(scene.generation, Ordering::SeqCst);
        let scene = Arc::new(scene);
        self.last = Some(scene.clone());
        if let Ok(mut g) = self.scene.lock() {
            *g = Some(scene);
        }
        (self.wake)();
    }

    /// Carries out a command: a trip choice and an export here, an edit
    /// through the editor.
    fn command(&mut self, c: LiveCommand) -> Result<String, CommandError> {
        let trip = self.last.as_ref().and_then(|s| s.trip.as_ref());
        match c {
            LiveCommand::SelectTrip(name) => {
                let msg = format!("showing trip {name:?}");
                self.trip = Some(name);
                Ok(msg)
            }
            LiveCommand::Reconstruct { scope, voxels } => {
                let settings = crate::reconstruction::Settings {
                    voxels,
                    min_splays: self.opts.check.min_splays,
                    ..Default::default()
                };
                super::reconstruct::start(
                    &self.opts.db,
                    scope,
                    settings,
                    &self.reconstruct,
                    self.wake.clone(),
                )
            }
            LiveCommand::Export { format, day } => {
                let trip = trip.ok_or(CommandError::NoTrip)?;
                super::export::start(
                    &self.opts.db,
                    &trip.details,
                    format,
                    day,
                    self.out.clone(),
                    self.wake.clone(),
                )
            }
            edit => {
                let done = self.editor.apply(edit, trip.map(|t| t.id))?;
                if let Some(name) = done.renamed_trip {
                    self.trip = Some(name);
                }
                Ok(done.message)
            }
        }
    }

    /// A check finished: its findings colour the last scene. Findings of an
    /// older scene still colour the current one: a station checked before
    /// stays as it was until the next check.
    fn checked(&mut self, view: CheckView) {
        let view = Arc::new(view);
        self.check = Some(view.clone());
        let Some(last) = self.last.clone() else {
            return;
        };
        self.republish(&last);
    }

    /// The last scene again as a new generation, with the newest check and
    /// reconstructed model.
    fn republish(&mut self, last: &Scene) {
        let view = self.check.clone();
        self.generation += 1;
        let stations = with_status(&last.stations, view.as_deref());
        let scene = Scene {
            generation: self.generation,
            db: last.db.clone(),
            trip: last.trip.clone(),
            trips: last.trips.clone(),
            stations,
            current_station: last.current_station.clone(),
            next_station: last.next_station.clone(),
            named_next: last.named_next.clone(),
            scan: last.scan,
            shots: last.shots.clone(),
            unplaced: last.unplaced.clone(),
            shot_count: last.shot_count,
            latest_shot: last.latest_shot,
            neighbours: last.neighbours.clone(),
            pieces: last.pieces.clone(),
            geometry: last.geometry.clone(),
            check: view,
            undoable: self.editor.undoable(),
            edits: last.edits.clone(),
            error: None,
            read_only: self.opts.read_only,
            model_rebuilds: last.model_rebuilds,
            reconstructed: None,
        };
        self.publish(scene);
    }

    /// Brings the model up to date (reading it whole the first time, or
    /// when another trip is asked for), publishes its scene and hands the
    /// check its job (replacing one not started yet).
    fn rebuild(&mut self) {
        let Some(store) = self.read.as_mut() else {
            return;
        };
        let pick = match &self.trip {
            Some(n) => TripPick::Named(n.clone()),
            None => TripPick::Newest,
        };
        let wanted = |m: &CaveModel| {
            // A named trip that appeared, or a newer trip: the model
            // rebuilds itself when trips are added.
            m.pick() == &pick
        };
        let r = match self.model.as_mut().filter(|m| wanted(m)) {
            Some(m) => m.refresh(store).map(|_| ()),
            None => CaveModel::load(store, pick, Some(self.opts.check.clone()))
                .map(|m| self.model = Some(m)),
        };
        if let Err(e) = r {
            self.model = None;
            self.publish_error(format!("reading the station log: {e}"));
            return;
        }
        let Some(mut model) = self.model.take() else {
            return;
        };
        self.generation += 1;
        let cx = load::Context {
            opts: &self.opts,
            trip: self.trip.as_deref(),
            generation: self.generation,
            check: self.check.as_ref(),
            undoable: self.editor.undoable(),
        };
        let mut scene = load::scene(&model, &mut self.parts, &cx);
        let made = self.parts.take_made();
        let count = |c: &AtomicU64, n: usize| c.fetch_add(n as u64, Ordering::SeqCst);
        count(&self.counters.parts_made, made.stations);
        count(&self.counters.meshes_made, made.meshes);
        // The trip's edits, whoever made them (the status bar's *Undo*),
        // read again only when an edit was made or undone (each adds a
        // row), not at every shot.
        if let (Some(t), Some(store)) = (model.trip(), self.read.as_ref()) {
            let read = store.last_edit_id().and_then(|last| {
                if let Some((key, h)) = &self.history
                    && *key == (t.id, last)
                {
                    return Ok(h.clone());
                }
                let h = Arc::new(store.edit_history(t.id, HISTORY)?);
                self.history = Some(((t.id, last), h.clone()));
                Ok(h)
            });
            match read {
                Ok(h) => scene.edits = h,
                Err(e) => scene.error = Some(format!("reading the edits: {e}")),
            }
        }
        self.counters.made.fetch_add(1, Ordering::SeqCst);
        self.publish(scene);
        // After the scene is out: what changed for the fields, to the
        // check thread.
        if let Some(input) = load::check_input(&mut model) {
            self.hand_over(input);
        }
        self.model = Some(model);
    }

    /// Hands the check thread its next job, merged into one it has not
    /// started yet (the field changes in order, the rest the newest).
    fn hand_over(&self, input: CheckInput) {
        let splays: usize = input
            .changes
            .iter()
            .map(|c| match c {
                FieldChange::Splays(v) => v.len(),
                FieldChange::Start(_) => 0,
            })
            .sum();
        if self.counters.checking.load(Ordering::SeqCst) {
            self.counters
                .splays_while_checking
                .fetch_add(splays as u64, Ordering::SeqCst);
        }
        let (lock, cv) = &*self.job;
        if let Ok(mut g) = lock.lock() {
            let input = match g.take() {
                Some(CheckJob::Run(mut waiting)) => {
                    waiting.changes.extend(input.changes);
                    CheckInput {
                        changes: waiting.changes,
                        ..input
                    }
                }
                _ => input,
            };
            *g = Some(CheckJob::Run(input));
        }
        cv.notify_all();
    }
}
