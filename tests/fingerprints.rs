//! The results pinned: for the PMLS team's ferenc survey, the synthetic
//! caves `hedgehog sim --synthetic good|bad` play (seed 1) and the
//! Bányász-scale cave of the field benchmark, every finding of the field
//! checks and the extended hedgehogs ([`Field::report`], [`Field::extended`],
//! as `benches/field.rs` computes and prints them) are counted and
//! fingerprinted (`tests/fingerprint_support`), and the fingerprints are
//! asserted. A change meant only to be faster, or tidier, must leave them
//! as they are; one splay changed changes them (tested below).
//!
//! **Renewing them** when a change is meant to alter results (a finding
//! worded otherwise, a new kind of finding, a different threshold): run
//! `cargo test --test fingerprints`; each failing case prints its new
//! `Pinned { .. }` line, ready to paste over the old one here. Say in the
//! commit which results changed and why, and put the new values in
//! BENCHMARKS.md's "Results pinned" beside the change. Never renew a
//! fingerprint for a change that was meant to keep results.

mod fingerprint_support;
mod synthetic_support;
mod testdata_support;

use distox_sim::synthetic::{CaveSpec, Quality};
use fingerprint_support::{fingerprint, rounded};
use hedgehog::geometry::checks::{CheckOptions, FindingKind};
use hedgehog::geometry::field::Field;
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::import::SurveyFormat;
use hedgehog::store::Store;
use testdata_support::testdata;

/// What is pinned of one cave.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Pinned {
    /// Findings of the report.
    findings: usize,
    /// Fingerprint of the report.
    report: String,
    /// Points the extended hedgehogs add.
    added: usize,
    /// Fingerprint of the extended hedgehogs.
    extended: String,
}

/// The pinned values, as `Pinned { .. }` lines print.
fn pinned(findings: usize, report: &str, added: usize, extended: &str) -> Pinned {
    Pinned {
        findings,
        report: report.into(),
        added,
        extended: extended.into(),
    }
}

/// The field of `hh` built at once, its report and extended hedgehogs, as
/// the field benchmark computes them.
fn results(hh: &Hedgehogs) -> (Pinned, hedgehog::geometry::checks::CheckReport) {
    let field = Field::new(hh.clone(), CheckOptions::default());
    let report = field.report();
    let ext = field.extended();
    (
        Pinned {
            findings: report.findings.len(),
            report: fingerprint(&report),
            added: ext.added(),
            extended: fingerprint(&ext),
        },
        report,
    )
}

fn assert_pinned(cave: &str, got: &Pinned, want: &Pinned) {
    assert!(
        got == want,
        "{cave}: the results changed.\n  pinned: {want:?}\n  now:    {got:?}\n\
         If the change was meant to alter results, renew the pin (module docs): \
         pinned({}, \"{}\", {}, \"{}\")",
        got.findings,
        got.report,
        got.added,
        got.extended
    );
}

/// ferenc imported as `hedgehog import --format pmls` imports it.
fn ferenc() -> Hedgehogs {
    let main = testdata("pmls-ferenc/main.csv");
    let dir = std::env::temp_dir().join(format!("hedgehog-fingerprints-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut store = Store::open(&dir.join("log.sqlite")).unwrap();
    hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    let trip = store.trip_by_name("ferenc").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    Hedgehogs::from_snapshot(&snap)
}

/// `hedgehog sim --synthetic QUALITY` at its default seed.
fn synthetic(quality: Quality) -> Hedgehogs {
    let cave = CaveSpec {
        seed: 1,
        quality,
        ..Default::default()
    }
    .generate()
    .unwrap();
    synthetic_support::hedgehogs(&cave)
}

fn ferenc_pinned() -> Pinned {
    pinned(611, "cbb1aecc00dbbad1", 22243, "a4e4578a7180882a")
}

#[test]
fn ferenc_results_are_pinned() {
    let (got, report) = results(&ferenc());
    // What the README says of ferenc, independent of the fingerprint: 38
    // turtles, one piece, no alarm.
    assert_eq!((report.turtles, report.pieces), (38, 1));
    assert!(
        report.findings.iter().all(|f| !f.kind.is_alarm()),
        "{:?}",
        report.findings
    );
    assert_pinned("ferenc", &got, &ferenc_pinned());
}

#[test]
fn synthetic_good_results_are_pinned() {
    let (got, _) = results(&synthetic(Quality::Good));
    assert_pinned(
        "synthetic good",
        &got,
        &pinned(23, "a5fb098057c7a175", 5127, "31ceaa47976de978"),
    );
}

#[test]
fn synthetic_bad_results_are_pinned() {
    let (got, report) = results(&synthetic(Quality::Bad));
    // The bad survey's crawl station is isolated (what it was made for).
    assert!(
        report
            .findings
            .iter()
            .any(|f| f.kind == FindingKind::Isolated),
        "{:?}",
        report.findings
    );
    assert_pinned(
        "synthetic bad",
        &got,
        &pinned(33, "30e6cfa4941d5a2d", 3667, "cbc1bec0a926c07b"),
    );
}

/// The field benchmark's cave (197 stations, 61,070 splays): about 6 s in
/// the debug test build on the 2-core development VM. Its values are the
/// benchmark's (BENCHMARKS.md, "Results pinned"): 1,645 findings and
/// 687,542 extended points, the same results the benchmark's `DefaultHasher`
/// fingerprints `a48786ca445ae3e1` and `a72c096737ea119b` stood for.
#[test]
fn banyasz_scale_results_are_pinned() {
    let cave = CaveSpec::banyasz().generate().unwrap();
    let (got, _) = results(&synthetic_support::hedgehogs(&cave));
    assert_pinned(
        "Bányász-scale",
        &got,
        &pinned(1645, "97becab9e231e797", 687542, "a14bba38de2edbd1"),
    );
}

/// One splay changed in a copy of ferenc changes the fingerprints: 1 cm
/// on a splay another station sees changes the extended hedgehogs'; the
/// same splay made a spike changes the findings, and the report's.
#[test]
fn one_splay_changed_changes_the_pinned_fingerprints() {
    let hh = ferenc();
    let want = ferenc_pinned();
    // A splay another station sees: the first station's, in name order,
    // whose splay ends inside a neighbour's turtle.
    let field = Field::new(hh.clone(), CheckOptions::default());
    let ext = field.extended();
    let seen = ext.extensions.first().expect("ferenc has extended points");
    let (station, shot) = (seen.station.to_string(), seen.shot);
    let outliers_at = |r: &hedgehog::geometry::checks::CheckReport| {
        r.findings
            .iter()
            .filter(|f| f.kind == FindingKind::Outlier && f.stations[0] == station)
            .count()
    };
    let before = outliers_at(&field.report());
    drop(field);

    let mut moved = hh.clone();
    let s = moved
        .stations
        .get_mut(&station)
        .unwrap()
        .splays
        .iter_mut()
        .find(|s| s.shot == shot)
        .unwrap();
    s.vector *= 1.0 + 0.01 / s.vector.length();
    let (got, _) = results(&moved);
    assert_ne!(
        got.extended, want.extended,
        "1 cm on splay {shot:?} of {station} must change the extended hedgehogs' fingerprint"
    );

    let mut spiked = hh;
    let s = spiked
        .stations
        .get_mut(&station)
        .unwrap()
        .splays
        .iter_mut()
        .find(|s| s.shot == shot)
        .unwrap();
    s.vector *= 4.0;
    let (got, report) = results(&spiked);
    assert_eq!(
        outliers_at(&report),
        before + 1,
        "the spike is found: {:?}",
        report.findings
    );
    assert_ne!(
        got.report, want.report,
        "a finding more must change the report's fingerprint"
    );
}

#[test]
fn the_fingerprint_rounds_numbers_and_keeps_names() {
    // Last-bit differences of a platform's libm are rounded away.
    assert_eq!(rounded("x: 0.30000000000000004"), rounded("x: 0.3"));
    assert_eq!(
        fingerprint(&[0.1 + 0.2, 1e-20 * 3.0]),
        fingerprint(&[0.3, 3e-20])
    );
    // A millimetre in a kilometre does not.
    assert_ne!(fingerprint(&1000.0), fingerprint(&1000.001));
    // Station names and other strings are kept as written, though they
    // look like numbers; integers too.
    assert_ne!(fingerprint(&"1.10"), fingerprint(&"1.1"));
    assert_eq!(
        rounded("\"1.10\" A1.5 ShotRowId(12)"),
        "\"1.10\" A1.5 ShotRowId(12)"
    );
    assert_eq!(rounded("-2.5e-3"), "-2.500000000e-3");
    assert_eq!(
        rounded("\"a \\\"1.5\\\" b\" 1.5"),
        "\"a \\\"1.5\\\" b\" 1.500000000e0"
    );
}
