//! Issue 33's numbers on a big cave (900 stations of an earlier trip and
//! a trip of three in view, `tests/big_cave_support`):
//!
//! - **an edit shows in the window within a second**: from an edit
//!   committed by another connection (as `hedgehog station` in a terminal
//!   makes it) to the live view's model worker publishing a scene whose
//!   history names it, for a *Stand at* (a trip-state edit) and for the
//!   undo of it (an edit of its own, which reads the cave again);
//! - **finding a station per keystroke**: the scene's stations made a
//!   finder and the candidates for `pf7` ranked, as *Stand at…* does at
//!   each frame of a new scene.
//!
//! Run: `cargo bench --bench live_undo`.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/big_cave_support/mod.rs"]
mod big_cave_support;
#[path = "support/mod.rs"]
mod support;

use hedgehog::live::panels::finder_of;
use hedgehog::live::scene::Scene;
use hedgehog::live::worker::{ModelHandle, ModelOptions, Update, spawn};
use hedgehog::store::Store;
use hedgehog::store::edit::Edit;
use support::{ms, quantile};

/// Waits for a scene that `done` accepts; the newest one.
fn scene_where(model: &ModelHandle, done: impl Fn(&Scene) -> bool) -> Arc<Scene> {
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(Update::Scene(s)) = model.wait(Duration::from_millis(50))
            && done(&s)
        {
            return s;
        }
        assert!(Instant::now() < end, "no such scene within 60 s");
    }
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("hedgehog-bench-live-undo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("big.sqlite");
    let (_, today) = big_cave_support::big_cave(&db, 900);
    let model = spawn(ModelOptions::new(db.clone()), Arc::new(|| {}));
    let first = scene_where(&model, |s| s.stations.len() >= 902 && s.check.is_some());

    // An edit by another connection, and its undo, each until the scene
    // names it.
    let mut other = Store::open(&db).unwrap();
    let stations: Vec<_> = ["Pf7", "Pf449", "T1"]
        .iter()
        .map(|n| other.find_station(n).unwrap().unwrap())
        .collect();
    let mut stand = Vec::new();
    let mut undo = Vec::new();
    let mut k = 0;
    let mut timed = |other: &mut Store, stand: &mut Vec<f64>, undo: &mut Vec<f64>| {
        k += 1;
        let e = other
            .edit(&Edit::SetCurrentStation {
                trip: today,
                station: Some(stations[k % stations.len()]),
            })
            .unwrap();
        let t0 = Instant::now();
        scene_where(&model, |s| s.edits.last().is_some_and(|r| r.id == e));
        let d = t0.elapsed();
        stand.push(ms(d));
        let u = other.undo(e).unwrap().unwrap();
        let t1 = Instant::now();
        scene_where(&model, |s| s.edits.last().is_some_and(|r| r.id == u));
        let du = t1.elapsed();
        undo.push(ms(du));
        d + du
    };
    c.bench_function(
        "an edit and its undo reach the window (900 stations)",
        |b| {
            b.iter_custom(|n| {
                (0..n)
                    .map(|_| timed(&mut other, &mut stand, &mut undo))
                    .sum()
            })
        },
    );
    for (what, v) in [("stand at", &mut stand), ("its undo", &mut undo)] {
        v.sort_by(f64::total_cmp);
        println!(
            "{what}: {} edits; p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
            v.len(),
            quantile(v, 0.5),
            quantile(v, 0.99),
            v.last().copied().unwrap_or(0.0)
        );
    }

    c.bench_function("finder of a 902-station scene and pf7's candidates", |b| {
        b.iter(|| {
            let f = finder_of(black_box(&first));
            black_box(f.candidates("pf7", 40))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(10));
    targets = bench
}
criterion_main!(benches);
