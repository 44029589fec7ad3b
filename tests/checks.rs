//! The field checks on the PMLS team's ferenc survey (`testdata/`): its 38 turtles make one overlap component with no alarm. And on
//! a constructed passage, a station whose splays stop short of its
//! neighbours is reported isolated, with the survey split around it.

mod synthetic_support;
mod testdata_support;

use testdata_support::testdata;

use hedgehog::geometry::checks::{CheckOptions, Finding, FindingKind, check};
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::import::SurveyFormat;
use hedgehog::store::Store;

fn ferenc() -> Hedgehogs {
    let main = testdata("pmls-ferenc/main.csv");
    let dir = std::env::temp_dir().join(format!("hedgehog-checks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut store = Store::open(&dir.join("log.sqlite")).unwrap();
    hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    let trip = store.trip_by_name("ferenc").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap();
    Hedgehogs::from_snapshot(&snap)
}

#[test]
fn ferenc_is_one_piece_with_no_alarm() {
    let hh = ferenc();
    let report = check(&hh, &CheckOptions::default());
    assert_eq!(report.turtles, 38);
    assert_eq!(report.overlap_components, 1, "{:?}", report.findings);
    assert!(
        !report
            .findings
            .iter()
            .any(|f| f.kind == FindingKind::Isolated || f.kind == FindingKind::Split),
        "{:?}",
        report.findings
    );
}

/// Four stations 4 m apart along a passage; each shoots a 3 m hedgehog,
/// except `short`, whose splays are all under a metre.
fn passage(short: Option<&str>) -> Hedgehogs {
    use glam::DVec3;
    use hedgehog::geometry::hedgehog::{Hedgehog, SplayVector};
    use hedgehog::geometry::turtle::sphere_directions;
    use hedgehog::store::ShotRowId;
    let mut hh = Hedgehogs::default();
    let names = ["A", "B", "C", "D"];
    for (k, n) in names.iter().enumerate() {
        let r = if Some(*n) == short { 0.8 } else { 3.0 };
        let splays = sphere_directions(60)
            .into_iter()
            .enumerate()
            .map(|(i, d)| SplayVector {
                shot: ShotRowId((k * 100 + i) as i64),
                vector: d * r,
            })
            .collect();
        hh.stations.insert(
            n.to_string(),
            Hedgehog {
                station: n.to_string(),
                position: DVec3::new(4.0 * k as f64, 0.0, 0.0),
                splays,
                zero_shot: None,
            },
        );
    }
    for (a, b) in [("A", "B"), ("B", "C"), ("C", "D")] {
        hh.legs.entry(a.into()).or_default().insert(b.into());
        hh.legs.entry(b.into()).or_default().insert(a.into());
    }
    hh
}

#[test]
fn a_turtle_short_of_its_neighbours_is_isolated_and_splits_the_survey() {
    let mut good = check(&passage(None), &CheckOptions::default());
    // Balls 4 m apart are no real cave: each holds splay ends of the next
    // (PMLS Condition 4 notes). Not what this test is about.
    good.findings.retain(|f| f.kind != FindingKind::Outlier);
    assert_eq!(good.overlap_components, 1);
    assert!(
        good.findings.iter().all(|f| f.kind == FindingKind::Reach),
        "no alarm on the good passage: {:?}",
        good.findings
    );
    // 3 m turtles 4 m apart overlap, yet none contains its neighbour station:
    // guidance, about a metre short each way.
    assert_eq!(good.findings.len(), 6);
    assert!(
        good.findings
            .iter()
            .all(|f| (0.9..1.3).contains(&f.shortfall_m.unwrap()))
    );
    assert!(good.overlaps.iter().all(|(_, _, v)| *v > 0.0));

    let bad = check(&passage(Some("B")), &CheckOptions::default());
    let isolated: Vec<&str> = bad
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Isolated)
        .map(|f| f.stations[0].as_str())
        .collect();
    // B reaches neither neighbour; A's only neighbour is B, so A is cut off
    // too; C still overlaps D.
    assert_eq!(isolated, vec!["A", "B"], "{:?}", bad.findings);
    let b = bad
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::Isolated && f.stations[0] == "B")
        .unwrap();
    assert_eq!(b.stations, vec!["B", "A", "C"]);
    assert!(
        b.message.contains("shoot splays toward them"),
        "{}",
        b.message
    );
    let split = bad
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::Split)
        .expect("split");
    assert!(
        split.message.contains("3 separate pieces: [A] [B] [C D]"),
        "{}",
        split.message
    );
    assert_eq!(bad.findings[0].kind, FindingKind::Isolated, "alarms first");
    assert_eq!(bad.overlap_components, 3);
    // Reach: B's 0.8 m turtle falls 3.2 m short of A (due west) and of C (east).
    let reach: Vec<_> = bad
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Reach && f.stations[0] == "B")
        .collect();
    assert_eq!(reach.len(), 2, "{:?}", bad.findings);
    for f in reach {
        let aim = f.aim.unwrap();
        let want = if f.stations[1] == "A" { 270.0 } else { 90.0 };
        assert!(
            (aim.azimuth_deg - want).abs() < 1e-6 && aim.inclination_deg.abs() < 1e-6,
            "{aim:?}"
        );
        assert!((f.shortfall_m.unwrap() - 3.2).abs() < 0.1, "{f:?}");
    }
}

#[test]
fn check_command_prints_json_findings_and_a_summary() {
    let main = testdata("pmls-ferenc/main.csv");
    let dir = std::env::temp_dir().join(format!("hedgehog-check-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("log.sqlite");
    let bin = env!("CARGO_BIN_EXE_hedgehog");
    let out = std::process::Command::new(bin)
        .args([
            "import",
            "--db",
            db.to_str().unwrap(),
            "--format",
            "pmls",
            main.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = std::process::Command::new(bin)
        .args(["check", "--db", db.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "no alarm on ferenc: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(last["kind"], "summary");
    assert_eq!(last["turtles"], 38);
    assert_eq!(last["overlap_components"], 1);
    assert_eq!(last["counts"]["isolated"], 0);
    assert_eq!(last["counts"]["split"], 0);
    assert!(last["extended_points"].as_u64().unwrap() > 1000);
    let mut outliers = 0;
    for l in text.lines() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert!(v["kind"].is_string());
        if v["kind"] == "outlier" {
            outliers += 1;
            assert!(
                v["shot"].as_i64().is_some() && v["distance_m"].as_f64().is_some(),
                "{v}"
            );
            assert!(v["stations"][0].is_string());
        }
    }
    assert_eq!(last["counts"]["outlier"], outliers);
}

/// The hedgehogs of a synthetic cave, at the simulator's true station
/// positions.
fn synthetic(
    quality: distox_sim::synthetic::Quality,
) -> (Hedgehogs, distox_sim::synthetic::SyntheticCave) {
    let cave = distox_sim::synthetic::CaveSpec {
        seed: 5,
        quality,
        ..Default::default()
    }
    .generate()
    .unwrap();
    (synthetic_support::hedgehogs(&cave), cave)
}

#[test]
fn synthetic_caves_good_is_one_piece_and_bad_shows_its_unsampled_hemisphere() {
    use distox_sim::synthetic::Quality;
    let (hh, _) = synthetic(Quality::Good);
    let good = check(&hh, &CheckOptions::default());
    assert_eq!(good.overlap_components, 1, "{:?}", good.findings);
    assert!(
        !good
            .findings
            .iter()
            .any(|f| f.kind == FindingKind::Isolated || f.kind == FindingKind::Split),
        "{:?}",
        good.findings
    );

    let (hh, cave) = synthetic(Quality::Bad);
    let bad = check(&hh, &CheckOptions::default());
    let up = cave.unsampled_up_station.clone().unwrap();
    let hole = bad
        .findings
        .iter()
        .find(|f| f.kind == FindingKind::Hole && f.stations[0] == up)
        .unwrap_or_else(|| panic!("no hole at {up}: {:?}", bad.findings));
    assert!(hole.aim.unwrap().inclination_deg > 30.0, "aim up: {hole:?}");
    // The crawl station only shot the near floor and nobody shot into the
    // crawl from either side: its turtle shares no volume with its
    // neighbours' (Condition 3 fails), and it falls short of both.
    let short = cave.short_station.clone().unwrap();
    let isolated: Vec<&Finding> = bad
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Isolated)
        .collect();
    assert_eq!(isolated.len(), 1, "{isolated:?}");
    let mut want = vec![short.clone()];
    want.extend(cave.turned_away_stations.iter().cloned());
    assert_eq!(isolated[0].stations, want);
    let severe = |r: &hedgehog::geometry::checks::CheckReport, hh: &Hedgehogs| -> Vec<String> {
        r.findings
            .iter()
            .filter(|f| f.kind == FindingKind::Reach && f.stations[0] == short)
            .filter(|f| {
                let d = hh.stations[&f.stations[0]]
                    .position
                    .distance(hh.stations[&f.stations[1]].position);
                f.shortfall_m.unwrap() > 0.5 * d
            })
            .map(|f| f.stations[1].clone())
            .collect()
    };
    let mut far = severe(&bad, &hh);
    far.sort();
    assert_eq!(
        far,
        hh.neighbours(&short, 20),
        "{short} falls short of every neighbour"
    );
    let (good_hh, _) = synthetic(Quality::Good);
    assert!(
        severe(&good, &good_hh).is_empty(),
        "the good survey's {short} reaches its neighbours"
    );
    assert!(
        !good.findings.iter().any(|f| f.kind == FindingKind::Hole
            && f.stations[0] == up
            && f.aim.unwrap().inclination_deg > 30.0),
        "the good survey sampled that hemisphere"
    );
}

#[test]
fn ferenc_with_one_station_not_shooting_toward_its_neighbour_reports_it_isolated() {
    let mut hh = ferenc();
    let opts = CheckOptions::default();
    // 1.101 hangs off 1.2 alone. Drop its splays into the half of the
    // sphere facing 1.2, as if the surveyor had never turned that way.
    assert_eq!(
        hh.neighbours("1.101", opts.min_splays),
        vec!["1.2".to_string()]
    );
    let toward = (hh.stations["1.2"].position - hh.stations["1.101"].position).normalize();
    let h = hh.stations.get_mut("1.101").unwrap();
    let before = h.splays.len();
    h.splays.retain(|s| s.vector.normalize().dot(toward) < 0.0);
    assert!(h.splays.len() >= opts.min_splays && h.splays.len() < before);
    let report = check(&hh, &opts);
    let isolated: Vec<&Finding> = report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Isolated)
        .collect();
    assert_eq!(isolated.len(), 1, "{isolated:?}");
    assert_eq!(isolated[0].stations, vec!["1.101", "1.2"]);
    // The aim points back at 1.2.
    let aim = isolated[0].aim.unwrap();
    let want = hedgehog::geometry::checks::Aim::along(toward);
    assert!((aim.azimuth_deg - want.azimuth_deg).abs() < 1e-6);
    assert_eq!(report.turtles, 38, "its turtle is still there");
}

/// A finely sampled passage A–B (1,000 splays of 3 m each, 4 m apart),
/// and a second piece P–Q of 60 splays of 1 m each, 1.5 m apart, whose
/// positions in its own frame are inside A's turtle: placed as one
/// network, P's splays would end 2 m inside A's turtle.
fn two_pieces() -> (Hedgehogs, hedgehog::survey::coords::Pieces) {
    use glam::DVec3;
    use hedgehog::geometry::hedgehog::{Hedgehog, SplayVector};
    use hedgehog::geometry::turtle::sphere_directions;
    use hedgehog::store::ShotRowId;
    use hedgehog::survey::coords::{LegObservation, adjust_network};
    use hedgehog::survey::legs::LegReading;
    let mut hh = Hedgehogs::default();
    for (k, (n, x, r, count)) in [
        ("A", 0.0, 3.0, 1000),
        ("B", 4.0, 3.0, 1000),
        ("P", 0.0, 1.0, 60),
        ("Q", 1.5, 1.0, 60),
    ]
    .into_iter()
    .enumerate()
    {
        let splays = sphere_directions(count)
            .into_iter()
            .enumerate()
            .map(|(i, d)| SplayVector {
                shot: ShotRowId((k * 10_000 + i) as i64),
                vector: d * r,
            })
            .collect();
        hh.stations.insert(
            n.to_string(),
            Hedgehog {
                station: n.to_string(),
                position: DVec3::new(x, 0.0, 0.0),
                splays,
                zero_shot: None,
            },
        );
    }
    let leg = |from: &str, to: &str, distance_m: f64| LegObservation {
        from: from.into(),
        to: to.into(),
        reading: LegReading {
            distance_m,
            azimuth_deg: 90.0,
            inclination_deg: 0.0,
        },
        backsight: false,
        declination_deg: 0.0,
    };
    for (a, b) in [("A", "B"), ("P", "Q")] {
        hh.legs.entry(a.into()).or_default().insert(b.into());
        hh.legs.entry(b.into()).or_default().insert(a.into());
    }
    let c = adjust_network(&[leg("A", "B", 4.0), leg("P", "Q", 1.5)], &[], "A");
    let q = c.positions["Q"];
    assert!(
        (q[0] - 1.5).abs() < 1e-9 && q[1].abs() < 1e-9 && c.positions["P"] == [0.0; 3],
        "P–Q in a frame of its own: {q:?}"
    );
    (hh, c.pieces)
}

#[test]
fn an_untied_piece_is_checked_alone_and_said_to_be_untied() {
    let (mut hh, pieces) = two_pieces();
    let opts = CheckOptions::default();
    // As one network (what the check did before): P's splays end inside
    // A's turtle, and P's turtle overlaps A's.
    let one = check(&hh, &opts);
    let relates = |f: &Finding| {
        let caves = f.stations.iter().any(|s| s == "A" || s == "B");
        let trips = f.stations.iter().any(|s| s == "P" || s == "Q");
        caves && trips
    };
    assert!(
        one.findings
            .iter()
            .any(|f| f.kind == FindingKind::Outlier && f.stations == ["P", "A"]),
        "placed together, P's splays are inside A's turtle: {:?}",
        one.findings
    );
    assert!(one.findings.iter().all(|f| f.kind != FindingKind::Untied));
    // With the pieces said: P–Q is its own piece, untied, checked alone.
    hh.pieces = pieces;
    let two = check(&hh, &opts);
    assert!(
        !two.findings.iter().any(relates),
        "nothing relates the pieces: {:?}",
        two.findings
    );
    assert!(
        !two.overlaps
            .iter()
            .any(|(a, b, _)| (a < &"P".to_string()) != (b < &"P".to_string())),
        "{:?}",
        two.overlaps
    );
    let untied: Vec<&Finding> = two
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Untied)
        .collect();
    assert_eq!(untied.len(), 1, "{:?}", two.findings);
    assert_eq!(untied[0].stations, ["P", "Q"]);
    assert!(untied[0].kind.is_alarm());
    assert!(
        untied[0]
            .message
            .contains("hedgehog station --join P --into NAME"),
        "{}",
        untied[0].message
    );
    assert_eq!(two.findings[0].kind, FindingKind::Untied, "alarms first");
    // Each piece is one overlap component of its own: no split alarm.
    assert_eq!((two.pieces, two.overlap_components), (2, 2));
    assert!(two.findings.iter().all(|f| f.kind != FindingKind::Split));
    assert_eq!(two.turtles, 4);
}
