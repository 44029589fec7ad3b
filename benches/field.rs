//! The field checks at the size of the PMLS paper's Bányász Cave survey
//! (197 stations, 61,070 splays; the simulator's synthetic cave of that
//! size, `CaveSpec::banyasz()`), each figure also as a ratio to a
//! reference measured in the same run, so that it holds on any machine:
//!
//! - **the reference**: Qhull (the `qhull` crate, behind the
//!   `qhull-reference` feature) building every turtle of the cave (the hull
//!   of each station's unit splay directions and the station's own point,
//!   as [`Turtle::new`] builds it);
//! - every turtle of the trip built from scratch, one core and both cores;
//! - the field ([`Field::new`]: turtles, locators, BVHs, overlap graph);
//! - every finding ([`Field::report`]) and the extended hedgehogs
//!   ([`Field::extended`]) of a built field;
//! - all checks plus the extended hedgehogs, from the hedgehogs (goal:
//!   ≤ 5× the reference);
//! - one new shot end to end ([`Field::add_splay`]: its turtle, its
//!   locator and BVH, its overlaps, the findings for the station and its
//!   neighbours, the shot's visibility), over 650 real shots (the last 50
//!   splays of 13 stations, each added in order), each against one Qhull
//!   rebuild of that station's turtle (goal: p99 ≤ 1 rebuild).
//!
//! Pair by pair: each repetition times ours and the reference back to back
//! (which goes first alternates), so drift in the machine's load cancels in
//! their ratio; the median ratio of the repetitions is the figure, printed
//! with the absolute times beside it. Criterion then times the quicker
//! figures on their own (absolute, with confidence intervals).
//!
//! The run also prints a fingerprint of the report and of the extended
//! hedgehogs (counts and a hash of every value), so that a change meant to
//! be faster only can be seen to give the same results; the second of its
//! two hashes is the one `tests/fingerprints.rs` pins for this cave.
//!
//! Run: `cargo bench --bench field --features qhull-reference`. Without
//! the feature the ratios are left out (absolute times only), and the
//! bench needs no libclang. `FIELD_ONLY=<part of a label>` runs only the
//! pairwise figures whose label holds it (and criterion's as usual);
//! `FIELD_BREAKDOWN=1` prints instead where one station's share of the
//! time goes (empty caps, spikes, splays inside other turtles, a solid
//! rebuilt, a station's findings, one splay's visibility).

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "../tests/fingerprint_support/mod.rs"]
mod fingerprint_support;
#[path = "support/mod.rs"]
mod support;
#[path = "../tests/synthetic_support/mod.rs"]
mod synthetic_support;
use support::{ms, qhull, quantile};

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use distox_sim::synthetic::CaveSpec;
use hedgehog::geometry::checks::CheckOptions;
use hedgehog::geometry::field::Field;
use hedgehog::geometry::hedgehog::{Hedgehog, Hedgehogs};
use hedgehog::geometry::turtle::Turtle;

fn banyasz() -> Hedgehogs {
    let cave = CaveSpec::banyasz()
        .generate()
        .expect("the Bányász-scale cave");
    let hh = synthetic_support::hedgehogs(&cave);
    let splays: usize = hh.stations.values().map(|h| h.splays.len()).sum();
    eprintln!(
        "Bányász-scale cave: {} stations, {splays} splays",
        hh.stations.len()
    );
    hh
}

/// The points of a station's turtle as Qhull gets them: the station's own
/// point (the origin, or its zero-shot direction) and every unit splay
/// direction (what `Turtle::new` hands to our hull).
#[cfg_attr(not(feature = "qhull-reference"), allow(dead_code))]
fn turtle_points(h: &Hedgehog) -> Vec<[f64; 3]> {
    let mut pts = vec![h.zero_shot.unwrap_or_default().to_array()];
    pts.extend(
        h.splays
            .iter()
            .filter_map(|s| s.vector.try_normalize())
            .map(|d| d.to_array()),
    );
    pts
}

/// Times `f` once.
fn time<R>(f: impl FnOnce() -> R) -> Duration {
    let t = Instant::now();
    black_box(f());
    t.elapsed()
}

/// The CPU time of the whole process so far (every thread; zero where it
/// cannot be read).
fn cpu_now() -> Duration {
    #[cfg(target_os = "linux")]
    {
        use nix::time::{ClockId, clock_gettime};
        if let Ok(t) = clock_gettime(ClockId::CLOCK_PROCESS_CPUTIME_ID) {
            return Duration::new(t.tv_sec() as u64, t.tv_nsec() as u32);
        }
    }
    Duration::ZERO
}

/// Wall-clock and CPU time of `f`, run once.
fn timed(f: impl FnOnce()) -> (Duration, Duration) {
    let (c, t) = (cpu_now(), Instant::now());
    f();
    (t.elapsed(), cpu_now().saturating_sub(c))
}

/// The reference: Qhull builds every turtle of the cave (one core).
/// Wall-clock and CPU time; `None` without the feature.
fn reference(points: &[Vec<[f64; 3]>]) -> Option<(Duration, Duration)> {
    if cfg!(not(feature = "qhull-reference")) {
        return None;
    }
    Some(timed(|| {
        for p in points {
            black_box(qhull(p));
        }
    }))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Whether a figure is asked for: all of them, or those whose label holds
/// `FIELD_ONLY`.
fn wanted(label: &str) -> bool {
    std::env::var("FIELD_ONLY").map_or(true, |only| label.contains(&only))
}

/// Times `ours` and the reference pair by pair, `reps` times (the first
/// of each pair alternates), and prints the median ratio with the
/// absolute medians beside it: of wall-clock time (the figure), and of CPU
/// time (every thread's, so a figure on both cores counts both; less moved
/// by other programs on the machine).
fn paired(label: &str, reps: usize, refs: &[Vec<[f64; 3]>], mut ours: impl FnMut()) {
    if !wanted(label) {
        return;
    }
    let (mut a, mut q, mut r, mut cpu_r, mut cpu_a) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..reps {
        let (o, reference) = if k % 2 == 0 {
            let o = timed(&mut ours);
            (o, reference(refs))
        } else {
            let q = reference(refs);
            (timed(&mut ours), q)
        };
        a.push(ms(o.0));
        cpu_a.push(ms(o.1));
        if let Some((wall, cpu)) = reference {
            q.push(ms(wall));
            r.push(o.0.as_secs_f64() / wall.as_secs_f64());
            if !cpu.is_zero() {
                cpu_r.push(o.1.as_secs_f64() / cpu.as_secs_f64());
            }
        }
    }
    let ours_ms = median(&mut a);
    let cpu_ms = median(&mut cpu_a);
    if r.is_empty() {
        eprintln!(
            "{label}: median {ours_ms:.2} ms, CPU {cpu_ms:.2} ms ({reps} runs; no reference without --features qhull-reference)"
        );
        return;
    }
    let ratio = median(&mut r);
    let cpu = if cpu_r.is_empty() {
        String::new()
    } else {
        format!("; CPU time {:.3}× ({cpu_ms:.2} ms)", median(&mut cpu_r))
    };
    eprintln!(
        "{label}: {ratio:.3}× Qhull (ratios {:.3}–{:.3}); median {ours_ms:.2} ms against Qhull's {:.2} ms ({reps} pairs){cpu}",
        r[0],
        r[r.len() - 1],
        median(&mut q),
    );
}

/// Counts and a hash of every value, to show a faster version gives the
/// same results: `DefaultHasher` over the `Debug` text, as BENCHMARKS.md
/// has quoted it since issue 11 (exact to the bit, but Rust does not keep
/// that hasher between releases), then the fingerprint that
/// `tests/fingerprints.rs` pins (`tests/fingerprint_support`).
fn fingerprint(label: &str, count: usize, value: &impl std::fmt::Debug) {
    let mut h = DefaultHasher::new();
    format!("{value:?}").hash(&mut h);
    eprintln!(
        "{label}: {count}, fingerprint {:016x} (pinned: {})",
        h.finish(),
        fingerprint_support::fingerprint(value)
    );
}

/// The pairwise figures (see the module docs).
fn ratios(hh: &Hedgehogs, opts: &CheckOptions) {
    let refs: Vec<Vec<[f64; 3]>> = hh.stations.values().map(turtle_points).collect();
    let built = Field::new(hh.clone(), opts.clone());
    if std::env::var_os("FIELD_ONLY").is_none() {
        let report = built.report();
        fingerprint("report: findings", report.findings.len(), &report);
        let ext = built.extended();
        fingerprint("extended hedgehogs: points added", ext.added(), &ext);
    }
    if let Some((t, _)) = reference(&refs) {
        eprintln!(
            "reference: Qhull builds the {} turtles in {:.2} ms (one core)",
            refs.len(),
            ms(t)
        );
    }
    paired("all turtles, one core", 15, &refs, || {
        for h in hh.stations.values() {
            black_box(Turtle::new(h).ok());
        }
    });
    paired(
        "field (turtles, locators, BVHs, overlap graph), both cores",
        15,
        &refs,
        || {
            black_box(Field::new(hh.clone(), opts.clone()));
        },
    );
    paired("report (all findings) of a built field", 7, &refs, || {
        black_box(built.report());
    });
    paired("extended hedgehogs of a built field", 5, &refs, || {
        black_box(built.extended());
    });
    paired("all checks plus extended hedgehogs", 5, &refs, || {
        let field = Field::new(hh.clone(), opts.clone());
        black_box(field.report());
        black_box(field.extended());
    });
    if wanted("one new shot") {
        shots(hh, opts);
    }
}

/// One new shot end to end over 650 real shots, each against one Qhull
/// rebuild of that station's turtle with the shot in it.
fn shots(hh: &Hedgehogs, opts: &CheckOptions) {
    let stations: Vec<String> = hh.stations.keys().step_by(16).cloned().collect();
    let mut start = hh.clone();
    let mut held = Vec::new();
    for s in &stations {
        let h = start.stations.get_mut(s).expect("a station of the cave");
        let keep = h.splays.len().saturating_sub(50);
        held.push((s.clone(), h.position, h.splays.split_off(keep)));
    }
    let mut field = Field::new(start, opts.clone());
    let (mut ours, mut rebuild, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let mut k = 0;
    for (s, p, splays) in held {
        for sp in splays {
            let mut h = field.hedgehogs().stations[&s].clone();
            h.splays.push(sp);
            let points = turtle_points(&h);
            let (o, q) = if k % 2 == 0 {
                let o = time(|| field.add_splay(&s, p, sp));
                (o, time(|| qhull(&points)))
            } else {
                let q = time(|| qhull(&points));
                (time(|| field.add_splay(&s, p, sp)), q)
            };
            k += 1;
            ours.push(ms(o));
            if cfg!(not(feature = "qhull-reference")) {
                continue;
            }
            rebuild.push(ms(q));
            ratio.push(o.as_secs_f64() / q.as_secs_f64());
        }
    }
    ours.sort_by(f64::total_cmp);
    let n = ours.len();
    eprintln!(
        "one new shot end to end: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({n} shots)",
        quantile(&ours, 0.5),
        quantile(&ours, 0.99),
        ours[n - 1],
    );
    if ratio.is_empty() {
        return;
    }
    rebuild.sort_by(f64::total_cmp);
    ratio.sort_by(f64::total_cmp);
    eprintln!(
        "one Qhull rebuild of that station's turtle: p50 {:.3} ms, p99 {:.3} ms",
        quantile(&rebuild, 0.5),
        quantile(&rebuild, 0.99),
    );
    eprintln!(
        "one new shot / one Qhull rebuild, shot by shot: p50 {:.3}×, p99 {:.3}×, max {:.3}×; p99 of ours / p50 of Qhull's {:.3}×",
        quantile(&ratio, 0.5),
        quantile(&ratio, 0.99),
        ratio[n - 1],
        quantile(&ours, 0.99) / quantile(&rebuild, 0.5),
    );
}

fn field_benches(c: &mut Criterion) {
    let hh = banyasz();
    let opts = CheckOptions::default();
    if std::env::var_os("FIELD_BREAKDOWN").is_some() {
        breakdown(&hh, &opts);
        return;
    }
    ratios(&hh, &opts);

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
    let built = Field::new(hh.clone(), opts.clone());
    g.bench_function("report (all findings) of a built field", |b| {
        b.iter(|| black_box(built.report()))
    });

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
            // The field is handed back so that dropping it is not timed.
            |mut f| {
                let update = black_box(f.add_splay(station, position, last));
                (f, update)
            },
            BatchSize::LargeInput,
        )
    });
    #[cfg(feature = "qhull-reference")]
    {
        let points = turtle_points(&hh.stations[station]);
        g.bench_function("one Qhull rebuild of that station's turtle", |b| {
            b.iter(|| black_box(qhull(&points)))
        });
        let refs: Vec<Vec<[f64; 3]>> = hh.stations.values().map(turtle_points).collect();
        g.bench_function("Qhull: every turtle, one core", |b| {
            b.iter(|| {
                for p in &refs {
                    black_box(qhull(p));
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, field_benches);
criterion_main!(benches);

/// Where the time goes (one core, summed over every station): printed
/// when `FIELD_BREAKDOWN` is set.
fn breakdown(hh: &Hedgehogs, opts: &CheckOptions) {
    use hedgehog::geometry::field::Solid;
    use hedgehog::geometry::outliers::{inside_other_turtles, spikes};
    let built = Field::new(hh.clone(), opts.clone());
    let solids: Vec<(&str, &Solid)> = built.solids().collect();
    let near = |me: &Solid| -> Vec<(&Turtle, &hedgehog::geometry::turtle::Locator)> {
        solids
            .iter()
            .filter(|(_, s)| {
                s.position() != me.position()
                    && s.position().distance(me.position()) <= s.reach + me.reach
            })
            .map(|(_, s)| (&s.turtle, &s.locator))
            .collect()
    };
    let (mut caps, mut spk, mut ins, mut solid, mut findings, mut vis) = (
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
    );
    for (name, s) in &solids {
        let h = &hh.stations[*name];
        caps += time(|| s.turtle.empty_caps(3));
        let n = near(s);
        spk += time(|| spikes(h, &s.turtle, &n, &opts.spikes));
        ins += time(|| {
            inside_other_turtles(
                h,
                &n,
                opts.inside_margin_m,
                opts.inside_ratio,
                opts.inside_face_sr,
            )
        });
        solid += time(|| Solid::new(s.turtle.clone()));
        findings += time(|| built.station_findings(name));
        let end = h.position + h.splays[0].vector;
        vis += time(|| built.visible_from(name, end));
    }
    let n = solids.len() as f64;
    eprintln!(
        "breakdown, all stations: empty caps {:.1} ms, spikes {:.1} ms, inside {:.1} ms",
        ms(caps),
        ms(spk),
        ms(ins)
    );
    eprintln!(
        "breakdown, per station: Solid::new {:.3} ms, station findings {:.3} ms, visible_from {:.3} ms, caps {:.3}, spikes {:.3}, inside {:.3}",
        ms(solid) / n,
        ms(findings) / n,
        ms(vis) / n,
        ms(caps) / n,
        ms(spk) / n,
        ms(ins) / n
    );
}
