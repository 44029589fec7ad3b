//! The field checks at the size of the PMLS paper's Bányász Cave survey
//! (197 stations, 61,070 splays; the simulator's synthetic cave of that
//! size, `CaveSpec::banyasz()`):
//!
//! - every turtle of the trip built from scratch, one core, and on all
//!   cores as [`Field::new`] does (goal: ≤ 50 ms);
//! - all checks plus the extended hedgehogs: [`Field::new`], then
//!   [`Field::report`] and [`Field::extended`] (goal: ≤ 5 s);
//! - one new shot end to end: [`Field::add_splay`] (its turtle, its
//!   locator and BVH, its overlaps, the findings for the station and its
//!   neighbours, the shot's visibility) (goal: ≤ 5 ms).
//!
//! The run also prints p50/p99/max of `add_splay` over 600 real shots
//! (the last 50 splays of 12 stations, each added in order).
//!
//! Run: `cargo bench --bench field`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use distox_sim::synthetic::CaveSpec;
use hedgehog::geometry::checks::CheckOptions;
use hedgehog::geometry::field::Field;
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::geometry::turtle::Turtle;

fn banyasz() -> Hedgehogs {
    let cave = CaveSpec::banyasz()
        .generate()
        .expect("the Bányász-scale cave");
    let hh = Hedgehogs::from_synthetic(&cave);
    let splays: usize = hh.stations.values().map(|h| h.splays.len()).sum();
    eprintln!(
        "Bányász-scale cave: {} stations, {splays} splays",
        hh.stations.len()
    );
    hh
}

fn percentiles(label: &str, mut samples: Vec<Duration>) {
    samples.sort();
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
    eprintln!(
        "{label}: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} shots)",
        at(0.5).as_secs_f64() * 1e3,
        at(0.99).as_secs_f64() * 1e3,
        samples.last().unwrap().as_secs_f64() * 1e3,
        samples.len()
    );
}

fn field_benches(c: &mut Criterion) {
    let hh = banyasz();
    let opts = CheckOptions::default();
    let mut g = c.benchmark_group("banyasz");
    g.sample_size(10);
    g.bench_function("all turtles, one core", |b| {
        b.iter(|| {
            for h in hh.stations.values() {
                black_box(Turtle::new(h).ok());
            }
        })
    });
    g.bench_function(
        "field (turtles, locators, BVHs, overlap graph), all cores",
        |b| b.iter(|| black_box(Field::new(hh.clone(), opts.clone()))),
    );
    g.bench_function("all turtles, all cores", |b| {
        let stations: Vec<&hedgehog::geometry::hedgehog::Hedgehog> = hh.stations.values().collect();
        b.iter(|| {
            std::thread::scope(|scope| {
                let (left, right) = stations.split_at(stations.len() / 2);
                let build = |part: &[&hedgehog::geometry::hedgehog::Hedgehog]| {
                    let mut faces = 0;
                    for h in part {
                        if let Ok(t) = Turtle::new(h) {
                            faces += black_box(t.hull().face_count());
                        }
                    }
                    faces
                };
                let l = scope.spawn(move || build(left));
                let r = build(right);
                black_box(l.join().expect("the other half") + r)
            })
        })
    });
    let built = Field::new(hh.clone(), opts.clone());
    g.bench_function("report (all findings) of a built field", |b| {
        b.iter(|| black_box(built.report()))
    });
    g.bench_function("extended hedgehogs of a built field", |b| {
        b.iter(|| black_box(built.extended()))
    });
    g.measurement_time(Duration::from_secs(30));
    g.bench_function("all checks plus extended hedgehogs", |b| {
        b.iter(|| {
            let field = Field::new(hh.clone(), opts.clone());
            black_box(field.report());
            black_box(field.extended());
        })
    });
    g.measurement_time(Duration::from_secs(5));

    // One new shot: the field without the last splay of a station in the
    // middle of the cave, then that splay.
    let station = "A100";
    let mut without = hh.clone();
    let h = without.stations.get_mut(station).expect("station A100");
    let last = h.splays.pop().expect("splays");
    let position = h.position;
    let field = Field::new(without, opts.clone());
    g.bench_function("one new shot end to end", |b| {
        b.iter_batched(
            || field.clone(),
            |mut f| black_box(f.add_splay(station, position, last)),
            BatchSize::LargeInput,
        )
    });
    g.finish();

    // The distribution over many shots.
    let stations: Vec<String> = hh.stations.keys().step_by(16).cloned().collect();
    let mut start = hh.clone();
    let mut held = Vec::new();
    for s in &stations {
        let h = start.stations.get_mut(s).unwrap();
        let keep = h.splays.len().saturating_sub(50);
        held.push((s.clone(), h.position, h.splays.split_off(keep)));
    }
    let mut field = Field::new(start, opts);
    let mut samples = Vec::new();
    for (s, p, splays) in held {
        for sp in splays {
            let t = Instant::now();
            black_box(field.add_splay(&s, p, sp));
            samples.push(t.elapsed());
        }
    }
    percentiles("one new shot end to end", samples);
}

criterion_group!(benches, field_benches);
criterion_main!(benches);
