//! *Reconstruct* in the window: the PMLS model of the scope in view (the
//! trip, its day or the whole cave) built on a thread of its own, through
//! the same `crate::reconstruction` run as `hedgehog reconstruct` (its own
//! read of the log, its own cave model), so the scenes and the window go
//! on while it works. Where it stands is shared with the window
//! ([`ReconstructShared`]: the window copies [`ReconstructStatus`] each
//! frame, and *Cancel* sets its stop flag, which the run reads at each of
//! the crate's reports); the finished mesh waits there for the worker
//! (which looks at each turn of its loop), and the worker puts it in every
//! scene it publishes after ([`ReconstructedView`], drawn
//! beside or instead of the turtles). One at a time: another is refused
//! while one runs. Nothing here draws.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use glam::DVec3;
use reconstruct::{Flow, Mesh};

use super::messages::Wake;
use super::scene::ReconstructedView;
use crate::cave::{CaveModel, TripPick};
use crate::live::commands::CommandError;
use crate::reconstruction::{
    ReconstructionError, Scope, Settings, StageTime, Tracker, prepare, run,
};
use crate::store::Store;

/// How often a running reconstruction wakes the window at most.
const WAKE_EVERY: Duration = Duration::from_millis(50);

/// Where the window's reconstruction stands.
#[derive(Debug, Clone, Default)]
pub enum ReconstructState {
    /// None asked for yet.
    #[default]
    Idle,
    /// Reading the log, picking and checking the stations.
    Preparing,
    /// Running: where it stands.
    Running(Tracker),
    /// Finished: the model is in the scenes.
    Done {
        /// One line: triangles, stations inside, time.
        summary: String,
        /// Each stage's time and memory.
        stages: Vec<StageTime>,
    },
    /// Stopped by *Cancel*.
    Stopped {
        /// The stage it stopped in, in words.
        stage: String,
        /// The stages that had ended.
        stages: Vec<StageTime>,
    },
    /// Refused or failed: why, in words.
    Failed(String),
}

/// What the window shows of the reconstruction.
#[derive(Debug, Clone, Default)]
pub struct ReconstructStatus {
    /// Which reconstruction (the first is 1; 0 none yet).
    pub job: u64,
    /// The scope in words ("trip \"1\"", "the whole cave").
    pub label: String,
    /// Its voxel sizes, m.
    pub voxels: Vec<f64>,
    /// Where it stands.
    pub state: ReconstructState,
    /// What was left out of it, one line each.
    pub notes: Vec<String>,
    /// The crate's reports so far (tests wait on them).
    pub reports: u64,
}

impl ReconstructStatus {
    /// Whether a reconstruction is under way.
    pub fn running(&self) -> bool {
        matches!(
            self.state,
            ReconstructState::Preparing | ReconstructState::Running(_)
        )
    }
}

/// What the window and the reconstruction's thread share.
#[derive(Debug, Default)]
pub struct ReconstructShared {
    status: Mutex<ReconstructStatus>,
    stop: AtomicBool,
    running: AtomicBool,
    jobs: AtomicU64,
    finished: Mutex<Option<Reconstructed>>,
}

impl ReconstructShared {
    /// A copy of where it stands (the lock is held for the copy only).
    pub fn status(&self) -> ReconstructStatus {
        self.status.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Asks the running reconstruction to stop (it does at the crate's
    /// next report).
    pub fn cancel(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// The finished model not taken yet (the worker's).
    pub(super) fn take_finished(&self) -> Option<Reconstructed> {
        self.finished.lock().ok().and_then(|mut f| f.take())
    }

    fn set(&self, f: impl FnOnce(&mut ReconstructStatus)) {
        if let Ok(mut s) = self.status.lock() {
            f(&mut s);
        }
    }
}

/// A finished model, in the cave's coordinates.
#[derive(Debug)]
pub struct Reconstructed {
    /// Which reconstruction made it.
    pub job: u64,
    /// What it is of.
    pub label: String,
    /// The mesh (closed, faces outward).
    pub mesh: Mesh,
}

impl Reconstructed {
    /// The model as drawn, moved by the cave's display `offset` (see
    /// `super::pieces`): flat-shaded triangles, position and normal per
    /// vertex.
    pub fn view(&self, offset: [f64; 3]) -> ReconstructedView {
        let o = DVec3::from_array(offset);
        let mut vertices = Vec::with_capacity(self.mesh.triangles.len() * 18);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &self.mesh.triangles {
            let [a, b, c] = t.map(|i| self.mesh.vertices[i as usize] + o);
            let n = (b - a).cross(c - a).normalize_or_zero();
            for p in [a, b, c] {
                lo = lo.min(p);
                hi = hi.max(p);
                vertices.extend_from_slice(&[
                    p.x as f32, p.y as f32, p.z as f32, n.x as f32, n.y as f32, n.z as f32,
                ]);
            }
        }
        ReconstructedView {
            job: self.job,
            label: self.label.clone(),
            offset,
            triangles: self.mesh.triangles.len(),
            vertices,
            bounds: (lo.x <= hi.x).then(|| (lo.to_array(), hi.to_array())),
        }
    }
}

/// Starts reconstructing `scope` of the log at `db` on its own thread;
/// where it stands and the finished model go to `shared`, and each change
/// wakes the window. Refused while one runs.
pub(super) fn start(
    db: &Path,
    scope: Scope,
    settings: Settings,
    shared: &Arc<ReconstructShared>,
    wake: Wake,
) -> Result<String, CommandError> {
    if shared.running.swap(true, Ordering::SeqCst) {
        return Err(CommandError::Reconstructing);
    }
    shared.stop.store(false, Ordering::SeqCst);
    let job = shared.jobs.fetch_add(1, Ordering::SeqCst) + 1;
    let label = match &scope {
        Scope::Trip(Some(t)) => format!("trip {t:?}"),
        Scope::Trip(None) => "the newest trip".into(),
        Scope::Day(d) => format!("the trips of {d}"),
        Scope::All => "the whole cave".into(),
    };
    shared.set(|s| {
        *s = ReconstructStatus {
            job,
            label: label.clone(),
            voxels: settings.voxels.clone(),
            state: ReconstructState::Preparing,
            notes: Vec::new(),
            reports: 0,
        }
    });
    let started = format!(
        "started reconstructing {label} at {:?} m (its box is over the 3D view)",
        settings.voxels
    );
    let db = db.to_path_buf();
    let thread_shared = shared.clone();
    let spawned = std::thread::Builder::new()
        .name("reconstruct".into())
        .spawn(move || {
            let shared = thread_shared;
            let state = work(&db, &scope, &settings, &shared, &wake, job);
            shared.set(|s| s.state = state);
            shared.running.store(false, Ordering::SeqCst);
            wake();
        });
    if let Err(e) = spawned {
        shared.running.store(false, Ordering::SeqCst);
        shared.set(|s| s.state = ReconstructState::Failed(e.to_string()));
        return Err(CommandError::ReconstructThread(e));
    }
    Ok(started)
}

/// The thread's work: read, prepare, run; what it came to.
fn work(
    db: &Path,
    scope: &Scope,
    settings: &Settings,
    shared: &ReconstructShared,
    wake: &Wake,
    job: u64,
) -> ReconstructState {
    let model =
        Store::open_read_only(db).and_then(|mut s| CaveModel::load(&mut s, TripPick::Cave, None));
    let model = match model {
        Ok(m) => m,
        Err(e) => return ReconstructState::Failed(format!("reading the station log: {e}")),
    };
    let prepared = match prepare(&model, db, scope, settings) {
        Ok(p) => p,
        Err(e) => return ReconstructState::Failed(e.to_string()),
    };
    drop(model);
    shared.set(|s| {
        s.label = prepared.label.clone();
        s.notes = prepared.notes.clone();
        s.state = ReconstructState::Running(Tracker::new(&prepared.options));
    });
    wake();
    let mut woken = Instant::now();
    let mut last = Vec::new();
    let result = run(&prepared, &mut |_, tracker| {
        shared.set(|s| {
            s.state = ReconstructState::Running(tracker.clone());
            s.reports += 1;
        });
        last.clone_from(&tracker.done);
        if woken.elapsed() >= WAKE_EVERY {
            wake();
            woken = Instant::now();
        }
        if shared.stop.load(Ordering::SeqCst) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    });
    match result {
        Ok(done) => {
            let summary = format!(
                "model of {}: {} triangles, {} of {} stations inside, {} splays no vertex chose; {:.1} s",
                prepared.label,
                done.model.mesh.triangles.len(),
                done.inside(&prepared),
                prepared.rec.stations.len(),
                done.unassigned.len(),
                done.seconds
            );
            let stages = done.stages.clone();
            if let Ok(mut f) = shared.finished.lock() {
                *f = Some(Reconstructed {
                    job,
                    label: prepared.label.clone(),
                    mesh: done.model.mesh,
                });
            }
            ReconstructState::Done { summary, stages }
        }
        Err(ReconstructionError::Stopped { stage }) => ReconstructState::Stopped {
            stage: stage.to_string(),
            stages: last,
        },
        Err(e) => ReconstructState::Failed(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_as_drawn_is_moved_by_the_caves_offset_with_outward_normals() {
        // A tetrahedron, faces counter-clockwise seen from outside.
        let mesh = Mesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        let r = Reconstructed {
            job: 3,
            label: "trip \"1\"".into(),
            mesh,
        };
        let v = r.view([10.0, -5.0, 2.0]);
        assert_eq!((v.job, v.triangles, v.vertices.len()), (3, 4, 4 * 3 * 6));
        assert_eq!(v.bounds, Some(([10.0, -5.0, 2.0], [11.0, -4.0, 3.0])));
        let centre = glam::Vec3::new(10.25, -4.75, 2.25);
        for t in v.vertices.chunks_exact(18) {
            let p = glam::Vec3::new(t[0], t[1], t[2]);
            let n = glam::Vec3::new(t[3], t[4], t[5]);
            assert!((n.length() - 1.0).abs() < 1e-6);
            assert!(n.dot(p - centre) > 0.0, "normal {n} points inward at {p}");
        }
    }
}
