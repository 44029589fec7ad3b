//! `hedgehog export` on real station logs, checked without outside tools:
//! round trips through our own importers (PMLS, TopoDroid CSV), what is
//! left out and what is refused, the binary formats read back, and the
//! command line. The survey tools themselves read the exports in
//! `tests/export_tools.rs`.

mod export_support;

use std::path::Path;

use export_support::*;
use hedgehog::export::{
    ExportError, ExportOptions, Format, PmlsLegs, Selection, export, export_with,
};
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::store::edit::Edit;
use hedgehog::store::{NewTrip, Store};

fn import(db: &Path, format: hedgehog::import::SurveyFormat, path: &Path) {
    let mut s = Store::open(db).unwrap();
    hedgehog::import::import(&mut s, format, path, None).unwrap();
}

fn station_set(shots: &[ShotTuple]) -> std::collections::BTreeSet<String> {
    shots
        .iter()
        .flat_map(|s| std::iter::once(s.0.clone()).chain(s.1.clone()))
        .collect()
}

#[test]
fn pmls_round_trip_gives_back_every_ferenc_shot_to_full_precision() {
    let dir = temp("pmls-rt");
    let db = ferenc_db(&dir);
    let out = dir.join("pmls");
    // As measured: every shot as read. (The default writes each leg of
    // two disagreeing shots as one row, the vector between its stations.)
    let s = export_with(
        &db,
        &Selection::Trip("ferenc".into()),
        Format::Pmls,
        &out,
        false,
        &ExportOptions {
            pmls_legs: PmlsLegs::Measured,
        },
    )
    .unwrap();
    assert_eq!(s.shots, 9494);
    assert_eq!(s.splays, 9381);
    assert_eq!(s.stations, 53);
    assert!(out.join("main.csv").exists() && out.join("1.csv").exists());
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    assert_eq!(
        main.lines().nth(1),
        Some(
            "1|ferenc|1900.01.01||legs as measured (--legs measured): PMLS places each station from the first leg it reads to it, closing no loop|0|0"
        ),
        "{main}"
    );
    let back = dir.join("back.sqlite");
    import(
        &back,
        hedgehog::import::SurveyFormat::Pmls,
        &out.join("main.csv"),
    );
    let (a, b) = (trip_shots(&db, "ferenc"), trip_shots(&back, "ferenc"));
    assert_eq!(a.len(), b.len());
    // ferenc's first row, 1.2 -> 1.1, is one PMLS cannot read before
    // 1.1 -> 0 has placed 1.1: it is written after it, so the order moves.
    assert_ne!(a, b, "written in an order PMLS can read");
    let sorted = |mut v: Vec<ShotTuple>| {
        v.sort_by(|x, y| format!("{x:?}").cmp(&format!("{y:?}")));
        v
    };
    assert_eq!(
        sorted(a.clone()),
        sorted(b.clone()),
        "same shots, every digit"
    );
    assert_eq!(station_set(&a), station_set(&b));
    let (ca, cb) = (coordinates(&db, "ferenc"), coordinates(&back, "ferenc"));
    assert_eq!(ca.len(), cb.len());
    for (name, p) in &ca {
        let q = cb[name];
        assert!(
            (0..3).all(|k| (p[k] - q[k]).abs() < 1e-9),
            "{name}: {p:?} {q:?}: same stations at the same places"
        );
    }
}

#[test]
fn pmls_ties_a_trip_without_station_0_to_the_origin() {
    let dir = temp("pmls-tie");
    let (db, _) = synthetic_db(&dir);
    let out = dir.join("pmls");
    export(&db, &Selection::All, Format::Pmls, &out, false).unwrap();
    let csv = std::fs::read_to_string(out.join("1.csv")).unwrap();
    // First, so that PMLS (which places each station from one already
    // placed, in file order) meets A0 before the shots from it.
    let first = csv.lines().next().unwrap();
    assert!(first.ends_with("|0|A0|0|0|0"), "{first}");
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    assert!(
        main.contains("|4.5|0\n"),
        "declination and init station 0: {main}"
    );
    // PMLS (and our importer) put station 0 at the origin: A0 stays there,
    // every other station where Hedgehog has it.
    let back = dir.join("back.sqlite");
    import(
        &back,
        hedgehog::import::SurveyFormat::Pmls,
        &out.join("main.csv"),
    );
    let (ca, cb) = (
        coordinates(&db, "synthetic"),
        coordinates(&back, "synthetic"),
    );
    for (name, p) in &ca {
        let q = cb[name];
        assert!(
            (0..3).all(|k| (p[k] - q[k]).abs() < 1e-9),
            "{name}: {p:?} {q:?}"
        );
    }
    assert_eq!(cb["0"], [0.0; 3]);
}

#[test]
fn topodroid_csv_round_trip_keeps_what_the_device_measured() {
    let dir = temp("td-rt");
    // A small file with more digits than TopoDroid writes.
    let src = dir.join("fine.csv");
    std::fs::write(
        &src,
        "# name: fine\n# date: 2025.03.04\n# team: Zs\n# declination: 4.123456\n\
         A1@fine,a1@fine,3.1234567,123.456789,-12.3456789,1,,\"\"\n\
         a1@fine,-,1.23456789,0.0001,89.99999,,,\"\"\n\
         a1@fine,a1@fine,0,45.5,0.5,,,\"\"\n",
    )
    .unwrap();
    let mut cases = vec![(src, "fine".to_string())];
    {
        let p = testdata("topodroid-csv/plomplom.csv");
        cases.push((p, "plomplom".into()));
    }
    {
        let p = testdata("topodroid-csv/Laci_Fogadalom.csv");
        cases.push((p, "Laci_Fogadalom".into()));
    }
    for (k, (src, trip)) in cases.iter().enumerate() {
        let db = dir.join(format!("{k}.sqlite"));
        import(&db, hedgehog::import::SurveyFormat::TopodroidCsv, src);
        let out = dir.join(format!("{k}.csv"));
        export(
            &db,
            &Selection::Trip(trip.clone()),
            Format::TopodroidCsv,
            &out,
            false,
        )
        .unwrap();
        let back = dir.join(format!("{k}-back.sqlite"));
        import(&back, hedgehog::import::SurveyFormat::TopodroidCsv, &out);
        let (a, b) = (trip_shots(&db, trip), trip_shots(&back, trip));
        assert!(!a.is_empty());
        assert_eq!(a, b, "{trip}: same shots to every digit");
        let (ta, tb) = {
            let sa = Store::open_read_only(&db).unwrap();
            let sb = Store::open_read_only(&back).unwrap();
            (
                sa.trip_by_name(trip).unwrap().unwrap().details,
                sb.trip_by_name(trip).unwrap().unwrap().details,
            )
        };
        assert_eq!(
            (ta.date, ta.team, ta.declination_deg),
            (tb.date, tb.team, tb.declination_deg),
            "{trip}"
        );
    }
    let text = std::fs::read_to_string(dir.join("0.csv")).unwrap();
    assert!(
        text.contains("A1@fine,a1@fine,3.1234567,123.456789,-12.3456789,"),
        "{text}"
    );
}

#[test]
fn pockettopo_text_reads_back_through_our_importer() {
    let dir = temp("pt-rt");
    let db = awkward_db(&dir);
    let out = dir.join("awkward.txt");
    export(&db, &Selection::All, Format::PockettopoTxt, &out, false).unwrap();
    let back = dir.join("back.sqlite");
    import(&back, hedgehog::import::SurveyFormat::PockettopoTxt, &out);
    let a = trip_shots(&db, "Awkward names");
    let b = trip_shots(&back, "awkward");
    assert_eq!(a, b);
    let t = Store::open_read_only(&back)
        .unwrap()
        .trip_by_name("awkward")
        .unwrap()
        .unwrap();
    assert_eq!(t.details.declination_deg, -3.25);
    assert_eq!(t.details.date, "2025-07-14");
}

#[test]
fn a_deleted_shot_is_left_out_of_every_format() {
    let dir = temp("deleted");
    let db = awkward_db(&dir);
    // Delete the 1.6 m splay of A1 (the sixth shot).
    let mut s = Store::open(&db).unwrap();
    let rows = s.all_shots().unwrap();
    let victim = rows.iter().find(|r| r.distance_m == 1.6).unwrap().id;
    s.edit(&Edit::DeleteShot(victim)).unwrap();
    drop(s);
    for f in Format::ALL {
        if matches!(
            f,
            Format::TurtlesPly | Format::TurtlesObj | Format::TurtlesStl
        ) {
            continue; // no turtle closes here; see below
        }
        let out = dir.join(format!("out-{}", f.name()));
        if f == Format::Compass {
            // "Plöm 2" is written Pl+c3+b6m+202: over Compass's 12 characters.
            let e = export(&db, &Selection::All, f, &out, false).unwrap_err();
            assert!(e.to_string().contains("\"Plöm 2\""), "{e}");
            continue;
        }
        let summary = export(&db, &Selection::All, f, &out, false).unwrap();
        assert!(summary.shots > 0, "{f}");
        let mut text = String::new();
        for file in &summary.files {
            text.push_str(&String::from_utf8_lossy(&std::fs::read(file).unwrap()));
        }
        if !matches!(f, Format::PointsPly | Format::PointsLas) {
            assert!(
                !text.contains("1.6 "),
                "{f}: the deleted splay is written:\n{text}"
            );
            assert!(!text.contains(",1.6,") && !text.contains("|1.6|"), "{f}");
        }
        match f {
            Format::Survex | Format::Therion | Format::TopodroidCsv | Format::PockettopoTxt => {
                assert_eq!(summary.shots, 14, "{f}");
                assert_eq!(summary.splays, 4, "{f}");
            }
            Format::Pmls => {
                // Every leg is in the loop, so each is one row, the vector
                // between its stations (the leg shot three times too): 7
                // legs, the zero-shot and 4 splays.
                assert_eq!(summary.shots, 12, "{f}");
                assert_eq!(summary.splays, 4, "{f}");
                let measured = export_with(
                    &db,
                    &Selection::All,
                    f,
                    &dir.join("out-pmls-measured"),
                    false,
                    &ExportOptions {
                        pmls_legs: PmlsLegs::Measured,
                    },
                )
                .unwrap();
                assert_eq!((measured.shots, measured.splays), (14, 4), "{f} measured");
            }
            _ => assert_eq!(summary.splays, 4, "{f}"),
        }
    }
}

#[test]
fn an_empty_trip_says_so_and_writes_nothing() {
    let dir = temp("empty");
    let db = dir.join("log.sqlite");
    let mut s = Store::open(&db).unwrap();
    s.create_trip(&NewTrip {
        name: "nothing yet".into(),
        ..Default::default()
    })
    .unwrap();
    drop(s);
    let out = dir.join("x.svx");
    std::fs::write(&out, "old contents").unwrap();
    let e = export(
        &db,
        &Selection::Trip("nothing yet".into()),
        Format::Survex,
        &out,
        false,
    )
    .unwrap_err();
    assert!(matches!(e, ExportError::EmptyTrip(_)), "{e}");
    assert!(
        e.to_string().contains("\"nothing yet\" has no shots"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old contents");
    let e = export(&db, &Selection::All, Format::Pmls, &dir.join("p"), false).unwrap_err();
    assert!(e.to_string().contains("no shots"), "{e}");
    assert!(!dir.join("p").exists());
    let (code, text) = cli_export(&db, &["--format", "survex", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("has no shots to export"), "{text}");
}

#[test]
fn unknown_format_lists_the_formats_and_writes_nothing() {
    let e = "svx".parse::<Format>().unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("\"svx\""), "{msg}");
    for f in Format::ALL {
        assert!(msg.contains(f.name()), "{msg}");
        assert_eq!(f.name().parse::<Format>().unwrap(), f);
        assert_eq!(f.extension().is_empty(), f.writes_folder(), "{f}");
    }
    assert_eq!(Format::Survex.extension(), "svx");
    assert_eq!(Format::PointsLas.extension(), "las");
    assert!(Format::Pmls.writes_folder() && Format::TurtlesStl.writes_folder());
    let dir = temp("unknown");
    let db = awkward_db(&dir);
    let out = dir.join("x.svx");
    let (code, text) = cli_export(
        &db,
        &["--all", "--format", "svx", "--out", out.to_str().unwrap()],
    );
    assert_eq!(code, 2);
    assert!(text.contains("unknown export format \"svx\""), "{text}");
    assert!(!out.exists());
}

#[test]
fn an_unwritable_path_is_a_clear_error_and_leaves_no_temporary_file() {
    let dir = temp("unwritable");
    let db = awkward_db(&dir);
    // A path under a file, and a folder that does not exist.
    let file = dir.join("plain-file");
    std::fs::write(&file, "x").unwrap();
    for out in [file.join("x.svx"), dir.join("no-such-folder/x.svx")] {
        let e = export(&db, &Selection::All, Format::Survex, &out, false).unwrap_err();
        assert!(
            e.to_string().contains("cannot be used") || e.to_string().contains("not a folder"),
            "{e}"
        );
    }
    // A folder where a file is wanted, and a file where a folder is.
    let e = export(&db, &Selection::All, Format::Survex, &dir, false).unwrap_err();
    assert!(e.to_string().contains("is a folder"), "{e}");
    let e = export(&db, &Selection::All, Format::Pmls, &file, false).unwrap_err();
    assert!(e.to_string().contains("writes a folder"), "{e}");
    // A destination that cannot be replaced even when asked: a non-empty folder in the
    // way of the file rename.
    let blocked = dir.join("blocked");
    std::fs::create_dir_all(blocked.join("main.csv/inside")).unwrap();
    let e = export(&db, &Selection::All, Format::Pmls, &blocked, true).unwrap_err();
    assert!(matches!(e, ExportError::BadOutput { .. }), "{e}");
    assert!(e.to_string().contains("main.csv: is a folder"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&blocked)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        left,
        vec!["main.csv".to_string()],
        "no temporary files left"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_missing_or_foreign_station_log_is_named_once() {
    let dir = temp("no-db");
    let db = dir.join("nope.sqlite");
    let e = export(
        &db,
        &Selection::All,
        Format::Survex,
        &dir.join("x.svx"),
        false,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{}: no such station log", db.display())
    );
    assert!(!db.exists(), "not created");
    let junk = dir.join("junk.sqlite");
    std::fs::write(
        &junk,
        "not sqlite at all, just text that is long enough to be a page",
    )
    .unwrap();
    let e = export(
        &junk,
        &Selection::All,
        Format::Survex,
        &dir.join("x.svx"),
        false,
    )
    .unwrap_err();
    let msg = e.to_string();
    assert_eq!(msg.matches("junk.sqlite").count(), 1, "{msg}");
    assert!(msg.contains("not a readable SQLite database"), "{msg}");
}

#[test]
fn selection_by_trip_day_and_all() {
    let dir = temp("select");
    let db = awkward_db(&dir);
    let mut s = Store::open(&db).unwrap();
    let t = s
        .create_trip(&NewTrip {
            name: "second".into(),
            date: "2025-07-14".into(),
            ..Default::default()
        })
        .unwrap();
    let shot = |f: &str, to: Option<&str>| hedgehog::store::ImportedShot {
        from: f.into(),
        to: to.map(Into::into),
        distance_m: 2.0,
        azimuth_deg: 1.0,
        inclination_deg: 0.0,
        raw: vec![],
        comment: String::new(),
        ..Default::default()
    };
    s.import_shots(t, "test", &[shot("X", Some("Y")), shot("Y", None)])
        .unwrap();
    drop(s);
    let out = dir.join("day.svx");
    let sum = export(
        &db,
        &Selection::Day("2025-07-14".into()),
        Format::Survex,
        &out,
        false,
    )
    .unwrap();
    assert_eq!(sum.trips, 2, "2025.07.14 and 2025-07-14 are the same day");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("*begin Awkward_names") && text.contains("*begin second"),
        "{text}"
    );
    let e = export(
        &db,
        &Selection::Day("2025-07-15".into()),
        Format::Survex,
        &out,
        false,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no trip on 2025-07-15"), "{e}");
    let e = export(
        &db,
        &Selection::Day("14.07.2025".into()),
        Format::Survex,
        &out,
        false,
    )
    .unwrap_err();
    assert!(matches!(e, ExportError::BadDay(_)), "{e}");
    let e = export(
        &db,
        &Selection::Trip("third".into()),
        Format::Survex,
        &out,
        false,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no trip named \"third\""), "{e}");
    // One-trip formats say so when given two.
    let e = export(
        &db,
        &Selection::All,
        Format::TopodroidCsv,
        &dir.join("x.csv"),
        false,
    )
    .unwrap_err();
    assert!(matches!(e, ExportError::ManyTrips { n: 2, .. }), "{e}");
    // The command line exports the newest trip by default.
    // (Over the day's export: replacing it is asked for.)
    let (code, text) = cli_export(
        &db,
        &[
            "--format",
            "survex",
            "--out",
            out.to_str().unwrap(),
            "--force",
        ],
    );
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("survex: 1 trip(s), 2 station(s), 2 shot(s) of which 1 splay(s)"),
        "{text}"
    );
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("*begin second")
    );
}

#[test]
fn compass_refuses_names_it_cannot_hold() {
    let dir = temp("compass-names");
    let db = dir.join("log.sqlite");
    let mut s = Store::open(&db).unwrap();
    let t = s
        .create_trip(&NewTrip {
            name: "long".into(),
            ..Default::default()
        })
        .unwrap();
    let shot = hedgehog::store::ImportedShot {
        from: "entrance".into(),
        to: Some("far-away-station".into()),
        distance_m: 2.0,
        azimuth_deg: 1.0,
        inclination_deg: 0.0,
        raw: vec![],
        comment: String::new(),
        ..Default::default()
    };
    s.import_shots(t, "test", &[shot]).unwrap();
    drop(s);
    let e = export(
        &db,
        &Selection::All,
        Format::Compass,
        &dir.join("x.dat"),
        false,
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("\"far-away-station\"") && msg.contains("12 characters"),
        "{msg}"
    );
    assert!(!dir.join("x.dat").exists());
}

#[test]
fn las_header_and_points_read_back() {
    let dir = temp("las");
    let (db, _) = synthetic_db(&dir);
    let out = dir.join("p.las");
    let sum = export(&db, &Selection::All, Format::PointsLas, &out, false).unwrap();
    let b = std::fs::read(&out).unwrap();
    let u16_at = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let f64_at = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
    assert_eq!(&b[0..4], b"LASF");
    assert_eq!((b[24], b[25]), (1, 2), "LAS 1.2");
    assert_eq!(u16_at(94), 227, "header size");
    assert_eq!(u32_at(96), 227, "offset to points");
    assert_eq!(b[104], 0, "point format 0");
    assert_eq!(u16_at(105), 20);
    let n = u32_at(107) as usize;
    assert_eq!(n, sum.splays);
    assert_eq!(b.len(), 227 + 20 * n);
    let scale = [f64_at(131), f64_at(139), f64_at(147)];
    let offset = [f64_at(155), f64_at(163), f64_at(171)];
    assert_eq!(scale, [0.0001; 3]);
    let (max, min) = (
        [f64_at(179), f64_at(195), f64_at(211)],
        [f64_at(187), f64_at(203), f64_at(219)],
    );
    // The points are the hedgehogs' splay ends, within 0.05 mm.
    let mut store = Store::open_read_only(&db).unwrap();
    let trip = store.trip_by_name("synthetic").unwrap().unwrap();
    let hh =
        Hedgehogs::from_snapshot(&hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap());
    let ends: Vec<[f64; 3]> = hh
        .stations
        .values()
        .flat_map(|h| h.endpoints().map(|e| e.to_array()).collect::<Vec<_>>())
        .collect();
    assert_eq!(ends.len(), n);
    for (i, e) in ends.iter().enumerate() {
        let o = 227 + 20 * i;
        for k in 0..3 {
            let raw = i32::from_le_bytes(b[o + 4 * k..o + 4 * k + 4].try_into().unwrap());
            let v = offset[k] + raw as f64 * scale[k];
            assert!(
                (v - e[k]).abs() <= 0.00005 + 1e-12,
                "point {i} axis {k}: {v} vs {}",
                e[k]
            );
            assert!(v >= min[k] && v <= max[k], "inside the header's bounds");
        }
    }
    for k in 0..3 {
        let lo = ends.iter().map(|e| e[k]).fold(f64::INFINITY, f64::min);
        let hi = ends.iter().map(|e| e[k]).fold(f64::NEG_INFINITY, f64::max);
        assert!((lo - min[k]).abs() < 0.0001 && (hi - max[k]).abs() < 0.0001);
    }
}

/// Equal but for serde_json's reading, which (without its
/// `float_roundtrip` feature) may miss the written number by an ulp; the
/// file itself holds the shortest exact form (see the XYZ check below).
fn same(a: &[f64], b: &[f64; 3]) -> bool {
    a.len() == 3 && (0..3).all(|k| (a[k] - b[k]).abs() <= 2.0 * f64::EPSILON * b[k].abs().max(1.0))
}

#[test]
fn hedgehogs_json_and_point_files_hold_every_splay_end() {
    let dir = temp("hh");
    let (db, _) = synthetic_db(&dir);
    let mut store = Store::open_read_only(&db).unwrap();
    let trip = store.trip_by_name("synthetic").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap();
    let hh = Hedgehogs::from_snapshot(&snap);
    let n_splays: usize = hh.stations.values().map(|h| h.splays.len()).sum();

    let out = dir.join("h.json");
    export(&db, &Selection::All, Format::HedgehogsJson, &out, false).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let stations = v["stations"].as_array().unwrap();
    assert_eq!(stations.len(), hh.stations.len());
    for st in stations {
        let name = st["station"].as_str().unwrap();
        let h = &hh.stations[name];
        let p: Vec<f64> = st["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(same(&p, &h.position.to_array()), "{name}: {p:?}");
        let ends = st["splays"].as_array().unwrap();
        assert_eq!(ends.len(), h.splays.len());
        let e0: Vec<f64> = ends[0]["end"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            same(&e0, &(h.position + h.splays[0].vector).to_array()),
            "{e0:?}"
        );
        let nb: Vec<String> = st["neighbours"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_string())
            .collect();
        assert_eq!(nb, hh.neighbours(name, 1));
    }
    assert_eq!(v["origin"], "A0");
    assert_eq!(v["trips"][0]["trip"], "synthetic");
    assert_eq!(stations[0]["trips"][0], "synthetic");
    // The extended hedgehogs are the field model's.
    let field = hedgehog::geometry::field::Field::new(hh.clone(), Default::default());
    let by_station = field.extended().by_station();
    assert!(!by_station.is_empty());
    for st in stations {
        let name = st["station"].as_str().unwrap();
        let got: Vec<i64> = st["extended"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["shot"].as_i64().unwrap())
            .collect();
        let want: Vec<i64> = by_station
            .get(name)
            .map(|v| v.iter().map(|(s, _)| s.0).collect())
            .unwrap_or_default();
        assert_eq!(got, want, "{name}");
        for e in st["extended"].as_array().unwrap() {
            assert_ne!(e["from"], name, "another station's splay");
        }
    }

    let out = dir.join("h.off");
    export(&db, &Selection::All, Format::HedgehogsOff, &out, false).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let body: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(body[0], "OFF");
    assert_eq!(body[1], format!("{} 0 0", hh.stations.len() + n_splays));
    assert_eq!(body.len(), 2 + hh.stations.len() + n_splays);

    let out = dir.join("p.xyz");
    export(&db, &Selection::All, Format::PointsXyz, &out, false).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), n_splays);
    let first: Vec<f64> = text
        .lines()
        .next()
        .unwrap()
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    let h0 = hh.stations.values().find(|h| !h.splays.is_empty()).unwrap();
    assert_eq!(
        first,
        (h0.position + h0.splays[0].vector).to_array().to_vec(),
        "every digit"
    );

    let out = dir.join("p.ply");
    export(&db, &Selection::All, Format::PointsPly, &out, false).unwrap();
    let b = std::fs::read(&out).unwrap();
    let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let head = String::from_utf8_lossy(&b[..end]);
    assert!(
        head.contains(&format!("element vertex {n_splays}\n")),
        "{head}"
    );
    assert_eq!(b.len() - end, n_splays * (3 * 8 + 4 + 4));
}

#[test]
fn survex_text_keeps_names_case_and_splays_apart() {
    let dir = temp("svx-text");
    let db = awkward_db(&dir);
    let out = dir.join("a.svx");
    export(&db, &Selection::All, Format::Survex, &out, false).unwrap();
    let t = std::fs::read_to_string(&out).unwrap();
    for line in [
        "*case preserve",
        "*set separator !",
        "*alias station - ..",
        "*declination -3.25 degrees",
        "*date 2025.07.14",
        "*team \"Kata\"",
        "*team \"Zsolt\"",
        "1.10 A1 4.123 95.5 -10.25",
        "A1 a1 3 180 0",
        "a1 -1 2.5 300 30",
        "-1 Plöm+202 6 280 1".replace("ö", "+c3+b6").as_str(),
        "A1 - 1.5 0 0",
        "*flags splay",
        "; zero-shot (wall normal) at a1: 0 270 0",
    ] {
        assert!(t.lines().any(|l| l == line), "missing {line:?} in\n{t}");
    }
    // No shot of a leg right after another shot of the same leg.
    let legs: Vec<&str> = t.lines().filter(|l| l.starts_with("1.10 A1 ")).collect();
    assert_eq!(legs.len(), 3);
    let lines: Vec<&str> = t.lines().collect();
    for w in lines.windows(2) {
        assert!(
            !(w[0].starts_with("1.10 A1 ") && w[1].starts_with("1.10 A1 ")),
            "{w:?}"
        );
    }
}

#[test]
fn pmls_ties_the_origin_to_0_and_writes_untied_pieces_without_a_tie() {
    let dir = temp("pmls-pieces");
    let db = pieces_db(&dir);
    let out = dir.join("pmls");
    let summary = export(&db, &Selection::All, Format::Pmls, &out, false).unwrap();
    let csv = std::fs::read_to_string(out.join("1.csv")).unwrap();
    let ties: Vec<&str> = csv
        .lines()
        .filter(|l| l.split('|').nth(2) == Some("0"))
        .collect();
    // The origin A (the cave has no 0) is tied to 0 with a zero-length
    // leg; C–D and E (no leg) are untied: no tie places them at 0.
    assert_eq!(ties.len(), 1, "{csv}");
    assert!(ties[0].ends_with("|0|A|0|0|0"), "{}", ties[0]);
    for untied in ["C", "D", "E"] {
        assert!(
            !csv.lines()
                .any(|l| l.split('|').nth(3) == Some(untied) && l.split('|').nth(2) == Some("0")),
            "no leg from 0 to {untied}: {csv}"
        );
    }
    assert!(
        csv.contains("|C|D|6|200|-20\n"),
        "C's own leg as shot: {csv}"
    );
    assert!(csv.contains("|B|B|0|90|0\n"), "the zero-shot: {csv}");
    // main.csv's comment and the summary say so.
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    assert!(
        main.contains("untied: stations C D (from C) have no leg to the cave")
            && main.contains("untied: stations E (from E)"),
        "{main}"
    );
    assert_eq!(summary.untied.len(), 2, "{:?}", summary.untied);
    assert!(
        summary.untied[0].starts_with("untied from C (C, D)")
            && summary.untied[0].contains("written without a tie to station 0"),
        "{:?}",
        summary.untied
    );
    // Read back: the same pieces, untied again, each in its own frame
    // where Hedgehog had it.
    let back = dir.join("back.sqlite");
    import(
        &back,
        hedgehog::import::SurveyFormat::Pmls,
        &out.join("main.csv"),
    );
    let c = coordinates(&back, "pieces");
    assert_eq!(c.len(), 6, "A, B, C, D, E and 0: {c:?}");
    let mut s = Store::open_read_only(&back).unwrap();
    let t = s.trip_by_name("pieces").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut s, Some(t.id)).unwrap();
    assert_eq!(
        snap.coordinates.disconnected,
        ["C", "D", "E"],
        "{:?}",
        snap.coordinates.pieces
    );
    for (name, p) in coordinates(&db, "pieces") {
        let q = c[&name];
        assert!(
            (0..3).all(|k| (q[k] - p[k]).abs() < 1e-9),
            "{name}: {q:?} {p:?}"
        );
    }
}

#[test]
fn hedgehogs_json_says_which_stations_are_untied() {
    let dir = temp("json-pieces");
    let db = pieces_db(&dir);
    let out = dir.join("h.json");
    let summary = export(&db, &Selection::All, Format::HedgehogsJson, &out, false).unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let of: std::collections::BTreeMap<String, serde_json::Value> = doc["stations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["station"].as_str().unwrap().to_string(),
                s["untied_from"].clone(),
            )
        })
        .collect();
    let want = serde_json::json!({"A": null, "B": null, "C": "C", "D": "C", "E": "E"});
    assert_eq!(serde_json::to_value(&of).unwrap(), want);
    assert_eq!(summary.untied.len(), 2, "{:?}", summary.untied);
    assert!(
        summary.untied[1].starts_with("untied from E (E)")
            && summary.untied[1].contains("in its piece's own coordinates"),
        "{:?}",
        summary.untied
    );
}

#[test]
fn stations_command_still_prints_coordinates() {
    let dir = temp("stations");
    let db = awkward_db(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["stations", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("trip,station,east_m,north_m,up_m,piece\n"),
        "{text}"
    );
    assert!(
        text.contains("Awkward names,0,0.0000,0.0000,0.0000"),
        "{text}"
    );
    assert!(text.contains("Awkward names,Plöm 2,"), "{text}");
}
