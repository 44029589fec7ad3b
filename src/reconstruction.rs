//! One reconstruction of the cave's walls (PMLS's watertight model), as
//! `hedgehog reconstruct` and the live view's *Reconstruct* both run it:
//! [`prepare`] picks the stations of a [`Scope`] as `hedgehog check` does
//! (a trip's own and every station of the cave whose turtle can meet its
//! turtles; a day's trips and theirs; the whole cave), checks them (the
//! outliers the checks find are left out and listed), builds the extended
//! turtles of the cave's piece of the network
//! (`geometry::reconstruction`) and checks the options and every pass's
//! memory estimate with the `reconstruct` crate, so a scope with no usable
//! station or a voxel too small for the memory limit is a typed error
//! before any long work; [`run`] then runs the crate, timing each stage
//! and noting the process's peak memory ([`Tracker`]), lets its caller
//! stop it through the callback, checks the model closed and says which
//! stations it holds ([`Finished`]).
//!
//! It writes nothing (the command writes the model through
//! `export::write_model`, the live view draws it), starts no thread and
//! reads no clock but to time the stages. A piece of the network not tied
//! to the cave is in a frame of its own: it is left out and named.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;

use reconstruct::{Flow, MeshQuery, Progress, ReconstructError, Stage};

use crate::cave::CaveModel;
use crate::export::{ExportError, Selection, select};
use crate::geometry::checks::{CheckOptions, FindingKind, PieceChecks};
use crate::geometry::reconstruction::{LeftOut, Reconstruction, reconstruction_input};
use crate::geometry::scope::trip_scope;
use crate::ids::{ShotRowId, TripId};

/// Which stations a reconstruction takes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Scope {
    /// A trip's stations (none: the newest trip) and every station of the
    /// cave whose turtle can meet its turtles.
    Trip(Option<String>),
    /// Every trip of that day (YYYY-MM-DD), with the stations around them.
    Day(String),
    /// Every station of the cave with splays.
    All,
}

/// How to reconstruct.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Voxel sizes in metres, coarse to fine, one pass each.
    pub voxels: Vec<f64>,
    /// Stations with at least this many splays get a turtle.
    pub min_splays: usize,
    /// The most memory a pass may be estimated to need, MiB.
    pub memory_limit_mib: u64,
}

impl Default for Settings {
    /// PMLS's 4 cm then 3 cm, 20 splays, 4 GiB (the command's defaults).
    fn default() -> Settings {
        Settings {
            voxels: vec![0.04, 0.03],
            min_splays: 20,
            memory_limit_mib: 4096,
        }
    }
}

/// Why a reconstruction did not give a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReconstructionError {
    /// The trip or day asked for is not in the log (or the log has no
    /// trip).
    #[error(transparent)]
    Select(#[from] ExportError),
    /// No station of the scope has splays.
    #[error("{scope}: no station with splays to reconstruct")]
    NoStation {
        /// The scope, in words.
        scope: String,
    },
    /// No station of the scope has enough splays and a closed turtle.
    #[error(
        "{scope}: no station has {min_splays} splays or more and a closed turtle: nothing to reconstruct"
    )]
    NothingUsable {
        /// The scope, in words.
        scope: String,
        /// The minimum asked for.
        min_splays: usize,
    },
    /// The caller stopped it (Ctrl-C, *Cancel*).
    #[error("stopped during {stage}")]
    Stopped {
        /// The stage that was running.
        stage: Stage,
    },
    /// The `reconstruct` crate refused the input or the options (a voxel
    /// too small for the memory limit, before any work), or failed.
    #[error("{scope}: {error}")]
    Reconstruct {
        /// The scope, in words.
        scope: String,
        /// The crate's error (in the words, not a source: said once).
        error: ReconstructError,
    },
    /// The model came out not closed (a fault of the reconstruction).
    #[error("the model is not a closed surface ({0}): nothing written")]
    NotClosed(String),
}

/// The work checked and ready to run: the crate's input, the options,
/// and what was left out of it.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The scope, in words ("trip \"1\"", "the trips of 2024-05-01",
    /// "the whole cave").
    pub label: String,
    /// The crate's input with what each part of it is.
    pub rec: Reconstruction,
    /// The crate's options.
    pub options: reconstruct::Options,
    /// What was left out and why, one line each (untied pieces, sparse
    /// and flat stations, the checks' outliers), as the command prints
    /// them.
    pub notes: Vec<String>,
    /// The minimum splays of a station with a turtle.
    pub min_splays: usize,
}

impl Prepared {
    /// One line on what goes in: turtles, splays, extended ends, voxels.
    pub fn line(&self) -> String {
        format!(
            "{}: {} turtles, {} splays, {} splay ends seen from other stations; voxels {:?} m",
            self.label,
            self.rec.input.stations.len(),
            self.rec.input.splays.len(),
            self.rec.extended,
            self.options.voxels
        )
    }
}

/// Picks, checks and builds the input of `scope` from the whole cave's
/// `model` (loaded with `TripPick::Cave`) of the log at `db`, and checks
/// the options and the memory of every pass: every refusal comes here,
/// before the long work.
pub fn prepare(
    model: &CaveModel,
    db: &Path,
    scope: &Scope,
    settings: &Settings,
) -> Result<Prepared, ReconstructionError> {
    let min_splays = settings.min_splays;
    let rows = model.rows();
    let hh = model.hedgehogs();
    let (label, stations) = match scope {
        Scope::All => {
            let every: BTreeSet<String> = hh
                .stations
                .iter()
                .filter(|(_, h)| !h.splays.is_empty())
                .map(|(n, _)| n.clone())
                .collect();
            ("the whole cave".to_string(), every)
        }
        Scope::Trip(_) | Scope::Day(_) => {
            let selection = match scope {
                Scope::Day(d) => Selection::Day(d.clone()),
                Scope::Trip(Some(t)) => Selection::Trip(t.clone()),
                _ => Selection::Trip(
                    rows.trips
                        .last()
                        .map(|t| t.details.name.clone())
                        .ok_or_else(|| ExportError::NoTrips(db.to_path_buf()))?,
                ),
            };
            let trips = select(&rows.trips, db, &selection)?;
            let ids: BTreeSet<TripId> = trips.iter().map(|t| t.id).collect();
            let names: BTreeSet<String> = rows
                .shots
                .iter()
                .filter(|s| ids.contains(&s.trip) && !s.deleted)
                .flat_map(|s| [s.from_station, s.to_station])
                .flatten()
                .filter_map(|id| rows.stations.get(&id).cloned())
                .collect();
            let label = match &selection {
                Selection::Day(d) => format!("the trips of {d}"),
                _ => format!("trip {:?}", trips[0].details.name),
            };
            (label, trip_scope(hh, &names, min_splays))
        }
    };
    let opts = CheckOptions {
        min_splays,
        ..Default::default()
    };
    let checks = PieceChecks::new(&hh.scoped(&stations), &opts);
    let report = checks.report();
    let check_outliers: Vec<_> = report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Outlier && f.shot.is_some())
        .collect();
    let outliers: BTreeSet<ShotRowId> = check_outliers
        .iter()
        .filter_map(|f| f.shot.map(ShotRowId))
        .collect();
    let mut fields = checks
        .fields()
        .filter(|(_, f)| f.hedgehogs().stations.keys().any(|s| stations.contains(s)));
    let Some((_, field)) = fields.next() else {
        return Err(ReconstructionError::NoStation { scope: label });
    };
    let mut notes = Vec::new();
    for (_, other) in fields {
        let names: Vec<&str> = other
            .hedgehogs()
            .stations
            .keys()
            .map(|s| s.as_str())
            .collect();
        notes.push(format!(
            "left out: stations {} are a piece of the network not tied to the cave (a frame of their own); reconstruct their trip alone",
            names.join(", ")
        ));
    }
    let rec = reconstruction_input(field, &stations, &outliers, min_splays);
    for l in &rec.left_out {
        notes.push(match l {
            LeftOut::Sparse { station, splays } => {
                format!("left out: station {station}: {splays} splays, fewer than {min_splays}")
            }
            LeftOut::Flat { station } => {
                format!("left out: station {station}: its turtle encloses no volume")
            }
        });
    }
    for f in &check_outliers {
        notes.push(format!("outlier   {} (left out)", f.message));
    }
    if rec.input.stations.is_empty() {
        return Err(ReconstructionError::NothingUsable {
            scope: label,
            min_splays,
        });
    }
    let options = reconstruct::Options {
        voxels: settings.voxels.clone(),
        memory_limit: settings.memory_limit_mib << 20,
        ..reconstruct::Options::default()
    };
    reconstruct::check(&rec.input, &options).map_err(|error| ReconstructionError::Reconstruct {
        scope: label.clone(),
        error,
    })?;
    Ok(Prepared {
        label,
        rec,
        options,
        notes,
        min_splays,
    })
}

/// The process's peak resident memory, MiB (Linux; `None` elsewhere).
pub fn peak_mib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}

/// A stage that ended: its time and memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageTime {
    /// The stage.
    pub stage: Stage,
    /// How long it took, s.
    pub seconds: f64,
    /// About how much memory what it built holds, bytes.
    pub bytes: u64,
    /// The process's peak memory when it ended, MiB.
    pub peak_mib: Option<u64>,
}

impl std::fmt::Display for StageTime {
    /// "voxelising (pass 1): 0.4 s, 12 MiB built, peak 230 MiB".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {:.1} s, {} MiB built, peak {} MiB",
            self.stage,
            self.seconds,
            self.bytes >> 20,
            self.peak_mib.map_or("?".into(), |m| m.to_string())
        )
    }
}

/// The stage under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnderWay {
    /// The stage.
    pub stage: Stage,
    /// When it started.
    pub since: Instant,
    /// Its steps (done, total), where it reports them.
    pub steps: Option<(u64, u64)>,
}

/// Where a reconstruction stands: the stages done with their times, the
/// one running and its steps, and about how much of the whole is done.
#[derive(Debug, Clone)]
pub struct Tracker {
    /// The stages that ended, in order.
    pub done: Vec<StageTime>,
    /// The stage running.
    pub current: Option<UnderWay>,
    /// About how many stages the whole has: three per pass (voxelise,
    /// mesh, constrain), the last pass's solves and its untangling.
    pub stages: usize,
    /// When the run started.
    pub started: Instant,
}

impl Tracker {
    /// A tracker for a run with these options.
    pub fn new(options: &reconstruct::Options) -> Tracker {
        Tracker {
            done: Vec::new(),
            current: None,
            stages: options.voxels.len() * 3 + 1 + options.sight_line_rounds + 1,
            started: Instant::now(),
        }
    }

    /// Takes a report of the crate's.
    pub fn take(&mut self, p: &Progress) {
        let under_way = |stage, steps| UnderWay {
            stage,
            since: Instant::now(),
            steps,
        };
        match *p {
            Progress::Started(stage) => self.current = Some(under_way(stage, None)),
            Progress::Step { stage, done, total } => match &mut self.current {
                Some(u) if u.stage == stage => u.steps = Some((done, total)),
                _ => self.current = Some(under_way(stage, Some((done, total)))),
            },
            Progress::Finished { stage, bytes } => {
                let seconds = match self.current.take() {
                    Some(u) if u.stage == stage => u.since.elapsed().as_secs_f64(),
                    _ => 0.0,
                };
                self.done.push(StageTime {
                    stage,
                    seconds,
                    bytes,
                    peak_mib: peak_mib(),
                });
            }
            _ => {}
        }
    }

    /// About how much of the whole is done, 0 to 1 (below 1 until the
    /// last stage ended: the solves may be fewer than planned).
    pub fn fraction(&self) -> f32 {
        let steps = match self.current.and_then(|u| u.steps) {
            Some((d, t)) if t > 0 => d as f32 / t as f32,
            _ => 0.0,
        };
        ((self.done.len() as f32 + steps) / self.stages.max(1) as f32).min(0.99)
    }

    /// What runs now, in words: "stage 2 of 8: meshing (pass 1), 40 %".
    pub fn now(&self) -> String {
        let n = (self.done.len() + 1).min(self.stages);
        match self.current {
            Some(UnderWay {
                stage,
                steps: Some((d, t)),
                ..
            }) if t > 0 => {
                format!("stage {n} of {}: {stage}, {} %", self.stages, d * 100 / t)
            }
            Some(u) => format!("stage {n} of {}: {}", self.stages, u.stage),
            None => format!("stage {n} of {}", self.stages),
        }
    }

    /// A text progress bar `width` characters wide inside its brackets,
    /// with [`Tracker::now`] and the time so far.
    pub fn bar(&self, width: usize) -> String {
        let filled = ((self.fraction() * width as f32) as usize).min(width);
        format!(
            "[{}{}] {} ({:.0} s)",
            "#".repeat(filled),
            "-".repeat(width - filled),
            self.now(),
            self.started.elapsed().as_secs_f64()
        )
    }
}

/// A finished reconstruction.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The crate's model (its mesh closed, faces outward).
    pub model: reconstruct::Model,
    /// The stations of the input outside the model (none is the goal).
    pub outside: Vec<String>,
    /// The splays no vertex chose (the reconstruction's outliers).
    pub unassigned: Vec<ShotRowId>,
    /// Each stage's time and memory.
    pub stages: Vec<StageTime>,
    /// The whole run, s.
    pub seconds: f64,
}

impl Finished {
    /// How many of the input's stations are inside.
    pub fn inside(&self, prepared: &Prepared) -> usize {
        prepared.rec.stations.len() - self.outside.len()
    }
}

/// Runs the reconstruction `prepared` holds. `on` hears every report of
/// the crate's with the [`Tracker`] after it, and its answer goes back to
/// the crate: [`Flow::Stop`] ends the run at that report, as
/// [`ReconstructionError::Stopped`].
pub fn run(
    prepared: &Prepared,
    on: &mut dyn FnMut(&Progress, &Tracker) -> Flow,
) -> Result<Finished, ReconstructionError> {
    let mut tracker = Tracker::new(&prepared.options);
    let rec = &prepared.rec;
    let result = reconstruct::reconstruct(&rec.input, &prepared.options, &mut |p: Progress| {
        tracker.take(&p);
        on(&p, &tracker)
    });
    let m = match result {
        Ok(m) => m,
        Err(ReconstructError::Cancelled { stage }) => {
            return Err(ReconstructionError::Stopped { stage });
        }
        Err(error) => {
            return Err(ReconstructionError::Reconstruct {
                scope: prepared.label.clone(),
                error,
            });
        }
    };
    m.mesh
        .check_closed()
        .map_err(|f| ReconstructionError::NotClosed(format!("{f:?}")))?;
    let query = MeshQuery::new(&m.mesh);
    let outside: Vec<String> = rec
        .input
        .stations
        .iter()
        .zip(&rec.stations)
        .filter(|(s, _)| !query.contains(s.position))
        .map(|(_, n)| n.clone())
        .collect();
    let unassigned = m.outliers.iter().map(|&k| rec.shots[k]).collect();
    Ok(Finished {
        model: m,
        outside,
        unassigned,
        stages: tracker.done.clone(),
        seconds: tracker.started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tracker_times_each_stage_and_fills_its_bar_as_the_stages_end() {
        let options = reconstruct::Options {
            voxels: vec![0.2],
            ..Default::default()
        };
        let mut t = Tracker::new(&options);
        // One pass: voxelise, mesh, constrain, two solves, untangle.
        assert_eq!(t.stages, 6);
        assert_eq!(t.bar(12), format!("[------------] stage 1 of 6 (0 s)"));
        let v = Stage::Voxelise { pass: 0 };
        t.take(&Progress::Started(v));
        t.take(&Progress::Step {
            stage: v,
            done: 1,
            total: 2,
        });
        assert_eq!(t.now(), "stage 1 of 6: voxelising (pass 1), 50 %");
        assert!((t.fraction() - 0.5 / 6.0).abs() < 1e-6);
        t.take(&Progress::Finished {
            stage: v,
            bytes: 3 << 20,
        });
        assert_eq!(t.done.len(), 1);
        assert_eq!(t.done[0].stage, v);
        assert!(
            t.done[0]
                .to_string()
                .starts_with("voxelising (pass 1): 0.0 s, 3 MiB built, peak ")
        );
        t.take(&Progress::Started(Stage::Mesh { pass: 0 }));
        assert!(
            t.bar(12)
                .starts_with("[##----------] stage 2 of 6: meshing (pass 1)")
        );
    }
}
