//! From a shot committed to the live scene that shows it, on the
//! Bányász-scale synthetic cave (`CaveSpec::banyasz()`: 197 stations,
//! 61,070 splays, imported into a real station log), each shot against
//! one Qhull rebuild of that station's turtle with the shot in it, timed
//! back to back in the same run (which goes first alternates), so the
//! ratio holds on any machine.
//!
//! The live view's model worker (`hedgehog::live::worker`, as the window
//! runs it) follows the log; the bench commits one splay (one
//! transaction), starts the clock when the commit returns, and stops it
//! when the worker publishes a scene holding the shot (its wake call).
//! The held-back splays are the last 10 of every twentieth station (100
//! shots).
//!
//! Four figures: before each next shot the bench waits until the check
//! of the last one has finished, as a surveyor's next shot comes seconds
//! later, with the worker's own interval between looks at the log
//! (`ModelOptions::new`: 30 ms, the window's) and with a 1 ms interval,
//! which leaves the worker's work alone (reading the change, the model
//! taking the splay, the scene); and, with the worker's own interval,
//! shots that keep coming while the check thread is busy: each next shot
//! is committed as soon as the scene showing the last one is out (a
//! scan's pace), so the check thread checks while the worker takes the
//! next shots, and takes their splays before its next report, with the
//! worker's own interval and with 1 ms. Those runs say how many shots
//! came while a check ran.
//!
//! Run: `cargo bench --bench live_shot --features qhull-reference` (the
//! feature builds the qhull crate, which needs libclang). Without the
//! feature the absolute times are printed and no ratio.

use std::hint::black_box;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "support/mod.rs"]
mod support;
#[path = "../tests/synthetic_support/mod.rs"]
mod synthetic_support;
use distox_sim::scenario::ScenarioShot;
use distox_sim::synthetic::CaveSpec;
use hedgehog::cave::{CaveModel, TripPick};
use hedgehog::geometry::checks::CheckOptions;
use hedgehog::live::worker::{ModelHandle, ModelOptions, Update, spawn};
use hedgehog::store::{ImportedShot, NewTrip, Store, TripId};
use support::{ms, qhull, quantile};

/// The log of the cave without the held-back splays, and those splays
/// with their station's turtle points (before the shot).
struct Setup {
    db: std::path::PathBuf,
    trip: TripId,
    held: Vec<(ScenarioShot, Vec<[f64; 3]>)>,
    total: usize,
}

fn setup(name: &str) -> Setup {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-bench-live-shot-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("banyasz.sqlite");
    let cave = CaveSpec::banyasz()
        .generate()
        .expect("the Bányász-scale cave");
    let hh = synthetic_support::hedgehogs(&cave);
    let stations: Vec<String> = hh.stations.keys().step_by(20).cloned().collect();
    let mut keep_back: Vec<usize> = Vec::new();
    for s in &stations {
        let of: Vec<usize> = (0..cave.shots.len())
            .filter(|&i| &cave.shots[i].from == s && cave.shots[i].to.is_none())
            .collect();
        keep_back.extend_from_slice(&of[of.len().saturating_sub(10)..]);
    }
    let held_set: std::collections::HashSet<usize> = keep_back.iter().copied().collect();
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "banyasz".into(),
            ..Default::default()
        })
        .unwrap();
    let shots: Vec<ImportedShot> = (0..cave.shots.len())
        .filter(|i| !held_set.contains(i))
        .map(|i| synthetic_support::imported_shot(&cave.shots[i]))
        .collect();
    store.import_shots(trip, "x310", &shots).unwrap();
    // Each held shot with its station's turtle points as Qhull gets them
    // with the shot in it: the station's point and every unit splay
    // direction (what `Turtle::new` hands to our hull).
    let mut points: std::collections::BTreeMap<String, Vec<[f64; 3]>> = hh
        .stations
        .values()
        .map(|h| {
            let mut pts = vec![h.zero_shot.unwrap_or_default().to_array()];
            pts.extend(
                h.splays
                    .iter()
                    .filter(|sp| !held_set.contains(&(sp.shot.0 as usize)))
                    .filter_map(|sp| sp.vector.try_normalize())
                    .map(|d| d.to_array()),
            );
            (h.station.clone(), pts)
        })
        .collect();
    let held = keep_back
        .iter()
        .map(|&i| {
            let s = cave.shots[i].clone();
            let pts = points.get_mut(&s.from).expect("a station of the cave");
            if let Some(sp) = hh.stations[&s.from]
                .splays
                .iter()
                .find(|sp| sp.shot.0 as usize == i)
                && let Some(d) = sp.vector.try_normalize()
            {
                pts.push(d.to_array());
            }
            (s, pts.clone())
        })
        .collect();
    Setup {
        db,
        trip,
        held,
        total: shots.len(),
    }
}

/// The model worker and the scenes it publishes, taken as they come.
struct Live {
    handle: ModelHandle,
    woken: mpsc::Receiver<()>,
    latest: Option<Arc<hedgehog::live::scene::Scene>>,
}

impl Live {
    fn start(db: &std::path::Path, poll: Duration) -> Live {
        let (tx, woken) = mpsc::channel();
        let tx = Mutex::new(tx);
        let mut opts = ModelOptions::new(db.to_path_buf());
        opts.poll = poll;
        let handle = spawn(
            opts,
            Arc::new(move || {
                if let Ok(tx) = tx.lock() {
                    let _ = tx.send(());
                }
            }),
        );
        Live {
            handle,
            woken,
            latest: None,
        }
    }

    /// Waits (at most `limit`) until a scene satisfies `done`; says what
    /// it last saw when it gives up.
    fn until(
        &mut self,
        what: &str,
        limit: Duration,
        done: impl Fn(&hedgehog::live::scene::Scene) -> bool,
    ) {
        let end = Instant::now() + limit;
        loop {
            for u in self.handle.poll() {
                if let Update::Scene(s) = u {
                    self.latest = Some(s);
                }
            }
            if self.latest.as_deref().is_some_and(&done) {
                return;
            }
            let left = end.saturating_duration_since(Instant::now());
            assert!(
                !left.is_zero(),
                "waited {limit:?} for {what}; the last scene: {:?}; the worker: {:?}",
                self.latest
                    .as_ref()
                    .map(|s| (s.generation, s.shot_count, s.error.clone())),
                self.handle.progress()
            );
            let _ = self
                .woken
                .recv_timeout(left.min(Duration::from_millis(100)));
        }
    }
}

fn checked_through(s: &hedgehog::live::scene::Scene, shots: usize) -> bool {
    s.shot_count == shots
        && s.check
            .as_ref()
            .is_some_and(|c| c.last_shot.0 as usize >= shots)
}

/// When the next shot is committed.
#[derive(Clone, Copy, PartialEq)]
enum Pace {
    /// After the last shot's check has finished.
    AfterItsCheck,
    /// As soon as the scene showing the last shot is out.
    WhileChecking,
}

/// Commits every held shot in turn and times it to its scene, each
/// against one Qhull rebuild of its station's turtle.
fn run(label: &str, poll: Duration, pace: Pace) -> Vec<f64> {
    let Setup {
        db,
        trip,
        held,
        total,
    } = setup(label);
    let mut live = Live::start(&db, poll);
    let t0 = Instant::now();
    live.until("the first scene, checked", Duration::from_secs(1800), |s| {
        checked_through(s, total)
    });
    eprintln!(
        "{label}: the cave loaded and checked in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let mut store = Store::open(&db).unwrap();
    let before = live.handle.progress();
    let (mut ours, mut rebuild, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for (k, (shot, points)) in held.iter().enumerate() {
        let want = total + k + 1;
        let reference = || {
            let t = Instant::now();
            black_box(qhull(points));
            t.elapsed()
        };
        let q_first = k % 2 == 1;
        let q = q_first.then(reference);
        store
            .import_shots(trip, "x310", &[synthetic_support::imported_shot(shot)])
            .unwrap();
        let t = Instant::now();
        live.until(
            "the scene with the new shot",
            Duration::from_secs(60),
            |s| s.shot_count == want,
        );
        let o = t.elapsed();
        let q = q.unwrap_or_else(reference);
        let s = live.latest.as_ref().expect("a scene");
        assert_eq!(s.model_rebuilds, 0, "a new splay rebuilt the cave model");
        ours.push(ms(o));
        if cfg!(feature = "qhull-reference") {
            rebuild.push(ms(q));
            ratio.push(o.as_secs_f64() / q.as_secs_f64());
        }
        // The surveyor's next shot comes after this one's check, or at
        // once.
        if pace == Pace::AfterItsCheck {
            live.until("the check of the new shot", Duration::from_secs(600), |s| {
                checked_through(s, want)
            });
        }
    }
    if pace == Pace::WhileChecking {
        live.until("the check of every shot", Duration::from_secs(1800), |s| {
            checked_through(s, total + held.len())
        });
        let after = live.handle.progress();
        eprintln!(
            "{label}: {} of {} shots came while a check ran; the check thread's fields built {} time(s) (the first), {} splays given one by one, {} checks",
            after.splays_while_checking - before.splays_while_checking,
            held.len(),
            after.field_builds,
            after.splays_added - before.splays_added,
            after.checks - before.checks,
        );
        assert_eq!(
            after.field_builds, before.field_builds,
            "shots that came while a check ran built the check's fields again"
        );
    }
    let after = live.handle.progress();
    eprintln!(
        "{label}: scene parts made per shot: {:.2} stations, {:.2} turtle meshes (of {} stations)",
        (after.parts_made - before.parts_made) as f64 / held.len() as f64,
        (after.meshes_made - before.meshes_made) as f64 / held.len() as f64,
        live.latest.as_ref().map_or(0, |s| s.stations.len()),
    );
    ours.sort_by(f64::total_cmp);
    let n = ours.len();
    eprintln!(
        "{label}: shot committed to the scene showing it: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms ({n} shots)",
        quantile(&ours, 0.5),
        quantile(&ours, 0.99),
        ours[n - 1],
    );
    if !ratio.is_empty() {
        rebuild.sort_by(f64::total_cmp);
        ratio.sort_by(f64::total_cmp);
        eprintln!(
            "{label}: one Qhull rebuild of that station's turtle: p50 {:.3} ms, p99 {:.3} ms",
            quantile(&rebuild, 0.5),
            quantile(&rebuild, 0.99),
        );
        eprintln!(
            "{label}: shot to scene / one Qhull rebuild, shot by shot: p50 {:.1}×, p99 {:.1}×, max {:.1}×",
            quantile(&ratio, 0.5),
            quantile(&ratio, 0.99),
            ratio[n - 1],
        );
    }
    let _ = std::fs::remove_dir_all(db.parent().unwrap());
    ours
}

fn live_shot(c: &mut Criterion) {
    if std::env::var_os("LIVE_SHOT_LOOK_ONLY").is_none() {
        let own = ModelOptions::new("x".into()).poll;
        run("worker's own interval (30 ms)", own, Pace::AfterItsCheck);
        run(
            "1 ms interval",
            Duration::from_millis(1),
            Pace::AfterItsCheck,
        );
        run(
            "shots while the check runs, worker's own interval (30 ms)",
            own,
            Pace::WhileChecking,
        );
        run(
            "shots while the check runs, 1 ms interval",
            Duration::from_millis(1),
            Pace::WhileChecking,
        );
    }
    // Criterion times what the worker does at every look while nothing
    // changed (the read of what changed since), and the reference.
    let Setup { db, held, .. } = setup("criterion");
    let mut reader = Store::open_read_only(&db).unwrap();
    let mut model =
        CaveModel::load(&mut reader, TripPick::Newest, Some(CheckOptions::default())).unwrap();
    let mut g = c.benchmark_group("banyasz live");
    g.sample_size(20);
    g.bench_function("a look at the unchanged log (CaveModel::refresh)", |b| {
        b.iter(|| black_box(model.refresh(&mut reader).unwrap()))
    });
    if cfg!(feature = "qhull-reference") {
        let points = &held[0].1;
        g.bench_function("one Qhull rebuild of a held shot's station's turtle", |b| {
            b.iter(|| black_box(qhull(points)))
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(db.parent().unwrap());
}

criterion_group!(benches, live_shot);
criterion_main!(benches);
