//! The live view driven through egui_kittest, with the real model worker on
//! a real station log (and, for the scan, the real daemon and simulator):
//! the check findings appear for the right station, a deleted shot is
//! marked and its turtle rebuilt, a scan started and stopped from the
//! device panel flags the shots that came in between.

use std::path::PathBuf;
use std::time::{Duration, Instant};

mod synthetic_support;
mod testdata_support;

use distox_sim::synthetic::{CaveSpec, Quality, SyntheticCave};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use hedgehog::geometry::checks::{CheckOptions, Finding, FindingKind, check};
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::import::SurveyFormat;
use hedgehog::live::{LiveApp, LiveConfig};
use hedgehog::store::{ImportedShot, NewTrip, Store};
use testdata_support::testdata;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-live-ui-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

/// A small synthetic cave (6 stations, 60 splays each: a fraction of a
/// second to check in a debug build).
fn cave(quality: Quality) -> SyntheticCave {
    CaveSpec {
        seed: 1,
        quality,
        stations: 6,
        side_stations: 0,
        splays_per_station: 60,
        ..Default::default()
    }
    .generate()
    .unwrap()
}

/// Imports shots into a new trip "syn"; returns what the checks say on it.
fn log_of(db: &std::path::Path, shots: &[ImportedShot]) -> Vec<Finding> {
    let mut store = Store::open(db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "syn".into(),
            ..Default::default()
        })
        .unwrap();
    store.import_shots(trip, "x310", shots).unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip)).unwrap();
    check(&Hedgehogs::from_snapshot(&snap), &CheckOptions::default()).findings
}

fn imported(cave: &SyntheticCave) -> Vec<ImportedShot> {
    synthetic_support::imported_shots(cave)
}

/// What a node says (buttons carry it as their label, text as its value).
fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let n = node.accesskit_node();
    n.label().or_else(|| n.value()).unwrap_or_default()
}

/// Scrolls the shot table (its rows are virtualised) until a row whose
/// text contains `text` is drawn once the scrolling has settled.
fn scroll_to(h: &mut Harness<'_, LiveApp>, text: &str) {
    for _ in 0..60 {
        if h.query_all_by_label_contains(text).next().is_some() {
            return;
        }
        h.get_all_by_label_contains("Delete shot")
            .last()
            .expect("a shot table")
            .scroll_down();
        for _ in 0..15 {
            h.step();
        }
    }
    panic!("no row with {text:?} in the shot table");
}

fn harness(app: LiveApp) -> Harness<'static, LiveApp> {
    Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app)
}

/// Steps the UI until `done` holds (the model works on its own threads).
fn step_until(h: &mut Harness<'_, LiveApp>, what: &str, done: impl Fn(&LiveApp) -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !done(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; last message {:?}",
            h.state().message
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.step();
}

fn checked(app: &LiveApp) -> bool {
    app.scene
        .check
        .as_ref()
        .is_some_and(|c| c.last_shot.0 as usize >= app.scene.shot_count)
}

#[test]
fn bad_survey_shows_the_isolated_alarm_at_the_crawl_station_and_the_good_one_no_alarm() {
    let bad = cave(Quality::Bad);
    let short = bad.short_station.clone().unwrap();
    let db = temp_db("bad");
    let expected = log_of(&db, &imported(&bad));
    let at_short: Vec<&Finding> = expected.iter().filter(|f| f.stations[0] == short).collect();
    assert!(
        at_short.iter().any(|f| f.kind == FindingKind::Isolated),
        "the checks find {short} isolated: {expected:?}"
    );
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.selected = Some(short.clone());
    h.step();
    h.step();
    for f in &at_short {
        let node = h.get_by_label_contains(&f.message);
        let label = node.accesskit_node().label().unwrap_or_default();
        let word = match f.kind {
            FindingKind::Isolated | FindingKind::Split | FindingKind::Untied => "ALARM",
            FindingKind::Reach | FindingKind::Hole => "guidance",
            FindingKind::Outlier
            | FindingKind::Sparse
            | FindingKind::Pmls
            | FindingKind::Magnetic => "note",
        };
        assert!(label.starts_with(word), "{label}");
        if let Some(aim) = f.aim {
            // The direction in words and as the device reads it.
            assert!(
                label.contains(&format!(
                    "(device {:03.0}°",
                    aim.azimuth_deg.rem_euclid(360.0)
                )),
                "{label}"
            );
        }
    }
    // The hint for the short station: back toward a neighbour it is cut
    // off from (the isolated alarm's aim).
    let reach = at_short.iter().find(|f| f.kind == FindingKind::Isolated);
    if let Some(r) = reach {
        let want = format!("Aim here next from {short}");
        let hint = text_of(&h.get_by_label_contains(&want));
        let aim = r.aim.unwrap();
        assert!(
            hint.contains(&format!("{:03.0}°", aim.azimuth_deg)),
            "{hint}"
        );
    }
    // The station whose hemisphere was left unsampled shows its hole.
    let up = bad.unsampled_up_station.clone().unwrap();
    h.state_mut().state.selected = Some(up.clone());
    h.step();
    h.step();
    let hole = expected
        .iter()
        .find(|f| f.kind == FindingKind::Hole && f.stations[0] == up)
        .expect("a hole at the unsampled station");
    let text = text_of(&h.get_by_label_contains(&hole.message));
    assert!(
        text.contains("° up (device") || text.contains("straight up"),
        "the hole is above: {text}"
    );

    // The good survey of the same cave: no alarm anywhere.
    let good = cave(Quality::Good);
    let db = temp_db("good");
    let findings = log_of(&db, &imported(&good));
    assert!(!findings.iter().any(|f| f.kind.is_alarm()));
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.all_findings = true;
    h.step();
    h.step();
    h.get_by_label("No alarms");
    assert!(h.query_by_label_contains("ALARM").is_none());
    // The big status line of a station in the middle: its overlaps, OK.
    h.state_mut().state.selected = Some("A2".into());
    h.step();
    h.step();
    let status = text_of(&h.get_by_label_contains("station A2 · "));
    assert!(
        status.contains(" splays · overlaps A1") && status.ends_with(" · OK"),
        "{status}"
    );
}

/// Four stations 4 m apart eastward, each with a 3 m hedgehog but `B`,
/// whose splays are under a metre: B's turtle meets no neighbour's.
fn passage_with_short_b() -> Vec<ImportedShot> {
    let mut shots = Vec::new();
    let names = ["A", "B", "C", "D"];
    for w in names.windows(2) {
        for _ in 0..3 {
            shots.push(ImportedShot {
                from: w[0].into(),
                to: Some(w[1].into()),
                distance_m: 4.0,
                azimuth_deg: 90.0,
                inclination_deg: 0.0,
                raw: Vec::new(),
                comment: String::new(),
                ..Default::default()
            });
        }
    }
    for n in names {
        let r = if n == "B" { 0.8 } else { 3.0 };
        for d in hedgehog::geometry::turtle::sphere_directions(60) {
            let h = (d.x * d.x + d.y * d.y).sqrt();
            shots.push(ImportedShot {
                from: n.into(),
                to: None,
                distance_m: r,
                azimuth_deg: d.x.atan2(d.y).to_degrees().rem_euclid(360.0),
                inclination_deg: d.z.atan2(h).to_degrees(),
                raw: Vec::new(),
                comment: String::new(),
                ..Default::default()
            });
        }
    }
    shots
}

#[test]
fn isolated_turtle_is_an_alarm_at_its_station() {
    let db = temp_db("isolated");
    let expected = log_of(&db, &passage_with_short_b());
    let alarm = expected
        .iter()
        .find(|f| f.kind == FindingKind::Isolated && f.stations[0] == "B")
        .unwrap_or_else(|| panic!("the checks call B isolated: {expected:?}"));
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.selected = Some("B".into());
    h.step();
    h.step();
    let node = h.get_by_label_contains(&alarm.message);
    assert!(
        node.accesskit_node()
            .label()
            .unwrap_or_default()
            .starts_with("ALARM · isolated")
    );
    assert!(h.query_by_label("No alarms").is_none());
    let status = text_of(&h.get_by_label_contains("station B · "));
    assert!(status.contains(" splays · ALARM isolated"), "{status}");
    // D is far from B: none of B's alarms are shown there (A and C are
    // B's neighbours, D is not).
    h.state_mut().state.selected = Some("D".into());
    h.step();
    h.step();
    assert!(h.query_by_label_contains(&alarm.message).is_none());
    // Clicking the alarm at C (B's neighbour) frames it and selects B.
    h.state_mut().state.selected = Some("C".into());
    h.step();
    h.step();
    // The big status line over the view: C is in a cave split in pieces,
    // B (isolated, 4 m west) the nearest station across the gap.
    let status = text_of(&h.get_by_label_contains("station C · "));
    assert!(status.contains(" splays · ALARM split: piece "), "{status}");
    assert!(status.ends_with("; 4.0 m to B, aim 270° +0°"), "{status}");
    let before = h.state().state.camera;
    h.get_by_label_contains(&alarm.message).click_accesskit();
    h.step();
    h.step();
    assert_eq!(h.state().state.selected.as_deref(), Some("B"));
    assert_ne!(
        h.state().state.camera,
        before,
        "the view moved to the alarm"
    );
}

#[test]
fn deleting_a_shot_marks_it_and_rebuilds_the_turtle() {
    let good = cave(Quality::Good);
    let db = temp_db("delete");
    log_of(&db, &imported(&good));
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the scene", |a| {
        a.scene.station("A1").is_some_and(|s| s.turtle)
    });
    h.state_mut().state.selected = Some("A1".into());
    h.step();
    let (shot, before) = {
        let app = h.state();
        // The longest splay is a vertex of the turtle: deleting it changes it.
        let shot = app.scene.shots["A1"]
            .iter()
            .filter(|s| matches!(s.kind, hedgehog::live::scene::ShotRole::Splay))
            .max_by(|a, b| a.distance_m.total_cmp(&b.distance_m))
            .unwrap()
            .id;
        (shot, app.scene.station("A1").unwrap().clone())
    };
    let generation = h.state().scene.geometry.generation;
    let label = format!("Delete shot {}", shot.0);
    scroll_to(&mut h, &label);
    h.get_by_label(&label).click_accesskit();
    step_until(&mut h, "the deletion", |a| {
        a.scene.shots["A1"]
            .iter()
            .any(|s| s.id == shot && s.deleted)
    });
    let after = h.state().scene.station("A1").unwrap().clone();
    assert_eq!(after.splays, before.splays - 1);
    assert!(h.state().scene.geometry.generation > generation);
    assert!(
        (after.volume_m3 - before.volume_m3).abs() > 1e-9,
        "turtle rebuilt: {} m³ → {} m³",
        before.volume_m3,
        after.volume_m3
    );
    h.get_by_label(&format!("Undelete shot {}", shot.0));
    // The row says so.
    assert!(h.query_by_label_contains("· deleted").is_some());
    // It is the store's reversible edit: the log has the shot, marked.
    let store = Store::open_read_only(&db).unwrap();
    let row = store
        .all_shots()
        .unwrap()
        .into_iter()
        .find(|r| r.id == shot)
        .unwrap();
    assert!(row.deleted);
    drop(store);
    // Undelete brings the turtle back as it was.
    h.get_by_label(&format!("Undelete shot {}", shot.0))
        .click_accesskit();
    step_until(&mut h, "the undelete", |a| {
        a.scene.shots["A1"]
            .iter()
            .any(|s| s.id == shot && !s.deleted)
    });
    let restored = h.state().scene.station("A1").unwrap().clone();
    assert_eq!(restored.splays, before.splays);
    assert!((restored.volume_m3 - before.volume_m3).abs() < 1e-9);
}

/// The live view logging the synthetic good cave from a simulated X310 in
/// this process, as `hedgehog live --sim` runs it, into trip `trip`.
fn logging_app(db: &std::path::Path, trip: &str) -> LiveApp {
    logging_app_playing(db, trip, "synthetic-good", 30.0)
}

/// A window logging from an in-process simulator playing `scenario`.
fn logging_app_playing(db: &std::path::Path, trip: &str, scenario: &str, speed: f64) -> LiveApp {
    logging_app_with(
        db,
        trip,
        Some(hedgehog::session::SimDevice {
            scenario: scenario.into(),
            speed,
            order: distox_sim::setup::Order::Table,
        }),
        Vec::new(),
    )
}

/// A window logging from `sim` (in-process) or the devices at `addresses`.
fn logging_app_with(
    db: &std::path::Path,
    trip: &str,
    sim: Option<hedgehog::session::SimDevice>,
    addresses: Vec<hedgehog::transport::Address>,
) -> LiveApp {
    use hedgehog::session::{LogSession, SessionOptions};
    let (tx, rx) = std::sync::mpsc::channel();
    let session = LogSession::start(
        &SessionOptions {
            addresses,
            sim,
            db: db.to_path_buf(),
            trip: trip.into(),
            model: distox_protocol::DeviceModel::X310,
            legs: Default::default(),
            station_prefix: String::new(),
        },
        move |name, s| {
            let _ = tx.send((name.to_string(), s));
        },
    )
    .unwrap();
    let mut config = LiveConfig::new(db.to_path_buf());
    config.trip = Some(trip.into());
    config.devices = session
        .devices()
        .map(|d| hedgehog::live::DeviceLink {
            name: d.name.clone(),
            model: d.model,
            commands: session.commands(&d.name).unwrap(),
        })
        .collect();
    config.status = Some(rx);
    config.session = Some(session);
    LiveApp::new(config)
}

/// Plays the first `rows` rows of a real TopoDroid survey on a simulated
/// X310 in another process, on a pty, with `extra` arguments; the pty and
/// the guard that stops it, and the rows.
fn sim_process(
    dir: &std::path::Path,
    rows: usize,
    extra: &[&str],
) -> (String, ChildGuard, Vec<String>) {
    use std::io::BufRead;
    let text = std::fs::read_to_string(testdata("topodroid-csv/plomplom.csv")).unwrap();
    let head: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    let shots: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .take(rows)
        .collect();
    let survey = dir.join(format!("plomplom-{rows}.csv"));
    std::fs::write(&survey, [head, shots.clone()].concat().join("\n") + "\n").unwrap();
    let mut sim = std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["sim", "--pty", "--order", "table", "--interval", "0.02"])
        .args(extra)
        .arg("--survey")
        .arg(&survey)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut pty = String::new();
    std::io::BufReader::new(sim.stdout.take().unwrap())
        .read_line(&mut pty)
        .unwrap();
    (
        pty.trim().to_string(),
        ChildGuard(sim),
        shots.iter().map(|s| s.to_string()).collect(),
    )
}

/// Kills a child process when dropped.
struct ChildGuard(std::process::Child);
impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn scan_started_and_stopped_in_the_device_panel_flags_the_shots_between() {
    let db = temp_db("scan");
    let mut h = harness(logging_app(&db, "scan trip"));
    step_until(&mut h, "a connected device with shots", |a| {
        a.devices.iter().any(|d| d.connected) && a.scene.shot_count > 5
    });
    h.get_by_label_contains(": connected");
    // The device says who it is: firmware and serial number (the
    // simulator's is 2017).
    step_until(&mut h, "the serial number", |a| {
        a.devices
            .iter()
            .any(|d| d.serial.is_some() && d.firmware.is_some())
    });
    h.get_by_label_contains("serial 2017");
    h.get_by_label("Start scan").click_accesskit();
    step_until(&mut h, "the scan run", |a| a.scene.scan.is_some());
    let run = h.state().scene.scan.unwrap().0;
    assert!(
        h.query_all_by_label_contains(&format!("Scan run {run} open"))
            .next()
            .is_some()
    );
    let first = h.state().scene.shot_count;
    step_until(&mut h, "shots in the scan", |a| {
        a.scene.shot_count >= first + 8
    });
    h.get_by_label("Stop scan").click_accesskit();
    step_until(&mut h, "the scan to close", |a| a.scene.scan.is_none());
    // The shots in between carry the run, the ones before do not; none
    // of the scan's shots is a leg.
    let flagged_shown = {
        let app = h.state();
        app.scene
            .shots
            .values()
            .flatten()
            .any(|s| s.scan_run == Some(run))
    };
    assert!(flagged_shown, "the table knows the scan's shots");
    let store = Store::open_read_only(&db).unwrap();
    let rows = store.all_shots().unwrap();
    let flagged: Vec<_> = rows.iter().filter(|r| r.scan_run == Some(run)).collect();
    assert!(flagged.len() >= 8, "{} shots flagged", flagged.len());
    assert!(rows[..5].iter().all(|r| r.scan_run.is_none()));
    assert!(
        flagged.iter().all(|r| r.to_station.is_none()),
        "no legs in a scan"
    );
    let last_flagged = flagged.last().unwrap().id;
    drop(store);
    // Later shots are not in the run.
    step_until(&mut h, "shots after the scan", |a| {
        a.scene
            .shots
            .values()
            .flatten()
            .any(|s| s.id > last_flagged && s.scan_run.is_none())
    });
    // The flagged rows say "scan N" in the focus station's table. The
    // device stops first: while it logs, new rows push the scan's rows
    // down the table faster than a loaded machine scrolls it.
    h.state_mut().shutdown();
    h.state_mut().state.selected = h.state().scene.shots.iter().find_map(|(st, rows)| {
        rows.iter()
            .any(|s| s.scan_run == Some(run))
            .then(|| st.clone())
    });
    h.step();
    h.step();
    scroll_to(&mut h, &format!("· scan {run}"));
}

#[test]
fn export_menu_writes_the_trip_in_the_chosen_format() {
    let good = cave(Quality::Good);
    let db = temp_db("export");
    log_of(&db, &imported(&good));
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the trip", |a| a.scene.trip.is_some());
    h.get_by_label("Export").click();
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("This trip").hover();
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("survex").click();
    step_until(&mut h, "the export's answer", |a| {
        a.message
            .as_ref()
            .is_some_and(|(_, m)| m.starts_with("exported") || m.starts_with("export failed"))
    });
    let (ok, msg) = h.state().message.clone().unwrap();
    assert!(ok, "{msg}");
    let out = hedgehog::live::export_target(
        &hedgehog::live::export_dir(&db),
        "syn",
        hedgehog::export::Format::Survex,
    );
    assert!(msg.contains(&out.display().to_string()), "{msg}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("*begin") && text.contains("*flags splay"),
        "{text}"
    );
    assert!(
        msg.contains(&format!("{} shots", good.shots.len())),
        "{msg}"
    );
}

#[test]
fn trip_details_are_edited_from_the_station_bar() {
    let good = cave(Quality::Good);
    let db = temp_db("trip-details");
    log_of(&db, &imported(&good));
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the trip", |a| a.scene.trip.is_some());
    h.get_by_label("Trip details…").click();
    h.step();
    h.step();
    assert_eq!(h.state().fields.trip_name, "syn");
    {
        let app = h.state_mut();
        app.fields.trip_name = "Syn day".into();
        app.fields.trip_team = "Ann, Bob".into();
        app.fields.trip_declination_deg = 4.5;
    }
    h.step();
    h.get_by_label("Apply trip details").click();
    step_until(&mut h, "the new details", |a| {
        a.scene
            .trip
            .as_ref()
            .is_some_and(|t| t.details.name == "Syn day" && t.details.declination_deg == 4.5)
    });
    let store = Store::open_read_only(&db).unwrap();
    let t = store.trip_by_name("Syn day").unwrap().unwrap();
    assert_eq!(t.details.team, "Ann, Bob");
    assert!(store.trip_by_name("syn").unwrap().is_none());
}

#[test]
fn a_new_shot_shows_within_two_frames_of_reaching_the_view() {
    let good = cave(Quality::Good);
    let db = temp_db("two-frames");
    log_of(&db, &imported(&good));
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the scene", |a| {
        a.scene.shot_count == good.shots.len()
    });
    // A splay arrives while the window sits idle (no input, no frames):
    // the worker notices it on its own and hands the view a new scene.
    let mut store = Store::open(&db).unwrap();
    let trip = store.trip_by_name("syn").unwrap().unwrap().id;
    let shot = ImportedShot {
        from: "A2".into(),
        to: None,
        distance_m: 3.21,
        azimuth_deg: 123.0,
        inclination_deg: 4.0,
        raw: Vec::new(),
        comment: String::new(),
        ..Default::default()
    };
    let want = good.shots.len() + 1;
    let t0 = Instant::now();
    store.import_shots(trip, "x310", &[shot]).unwrap();
    drop(store);
    // The worker notices it on its own and leaves the scene that shows it
    // waiting for the window's next frame.
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let waiting = h.state().model().peek();
        if waiting.as_ref().is_some_and(|s| s.shot_count == want) {
            break;
        }
        assert!(
            Instant::now() < end,
            "no scene with the new shot reached the view in 60 s: the scene waiting is {:?} \
             (generation, shots), the window shows generation {} with {} shots; the worker: {:?}",
            waiting.map(|s| (s.generation, s.shot_count)),
            h.state().scene.generation,
            h.state().scene.shot_count,
            h.state().model().progress()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let reached = t0.elapsed();
    let mut frames = 0;
    while h.state().scene.shot_count < want {
        frames += 1;
        assert!(
            frames <= 2,
            "the new shot was not shown within two frames of its scene reaching the view: \
             the window shows generation {} with {} shots",
            h.state().scene.generation,
            h.state().scene.shot_count
        );
        h.step();
    }
    eprintln!(
        "new shot shown after {frames} frame(s); its scene was ready {reached:?} after it was stored"
    );
    assert_eq!(h.state().scene.shot_count, want);
    // A new splay is taken into the model in place: the model was read
    // whole once, when the window opened, and never again.
    assert_eq!(
        h.state().scene.model_rebuilds,
        0,
        "a new splay made the worker read the cave again"
    );
}

/// Guards the click lost "one run in three" on *Stop scan*: egui numbers a
/// widget by how many widgets were drawn before it, so a device line that
/// arrives between the frame a click (or a tap's press) is aimed from and
/// the frame it lands in moved every button below it. Here the lines are
/// made to arrive in exactly that frame; the click must still reach the
/// button it was aimed at, and only that one.
#[test]
fn clicks_land_on_their_button_while_device_lines_come_and_go() {
    use hedgehog::daemon::Status;
    let db = temp_db("ids");
    {
        let mut store = Store::open(&db).unwrap();
        let trip = store
            .create_trip(&NewTrip {
                name: "ids".into(),
                ..Default::default()
            })
            .unwrap();
        store
            .import_shots(trip, "x310", &passage_with_short_b())
            .unwrap();
        store.start_scan(trip, None).unwrap();
    }
    let (commands, _device) = std::sync::mpsc::channel();
    let (status, status_rx) = std::sync::mpsc::channel();
    let mut config = LiveConfig::new(db.clone());
    config.devices = vec![hedgehog::live::DeviceLink {
        name: "sim0".into(),
        model: distox_protocol::DeviceModel::X310,
        commands,
    }];
    config.status = Some(status_rx);
    let mut h = harness(LiveApp::new(config));
    status
        .send((
            "sim0".to_string(),
            Status::Connected {
                address: "sim0".into(),
            },
        ))
        .unwrap();
    step_until(&mut h, "the open scan run", |a| {
        a.scene.scan.is_some() && a.devices[0].connected
    });
    // More lines for the device panel, all landing in the click's frame.
    let more_lines = |first_shot: i64| {
        status
            .send((
                "sim0".to_string(),
                Status::Device {
                    firmware: "2.5".into(),
                    status: None,
                },
            ))
            .unwrap();
        for i in 0..2 {
            status
                .send((
                    "sim0".to_string(),
                    Status::ScanProposed {
                        first_shot: first_shot + i,
                    },
                ))
                .unwrap();
        }
    };
    h.get_by_label("Stop scan").click_accesskit();
    more_lines(1);
    h.step();
    assert!(
        h.state().devices[0].messages.len() >= 2,
        "the lines arrived in the click's frame"
    );
    step_until(&mut h, "the scan to close", |a| a.scene.scan.is_none());
    let (ok, msg) = h.state().message.clone().unwrap();
    assert!(ok && msg.contains("closed"), "{msg}");

    // A shot row below the panel: the click deletes the shot it was aimed
    // at, not the one whose row took its place in the count.
    h.state_mut().state.selected = Some("C".into());
    h.step();
    h.step();
    let rows: Vec<_> = h.state().scene.shots["C"].iter().map(|s| s.id).collect();
    let target = rows[rows.len() / 2];
    let label = format!("Delete shot {}", target.0);
    scroll_to(&mut h, &label);
    h.get_by_label(&label).click_accesskit();
    more_lines(10);
    h.step();
    step_until(&mut h, "the deletion", |a| {
        a.scene.shots["C"]
            .iter()
            .any(|s| s.id == target && s.deleted)
    });
    let deleted: Vec<_> = Store::open_read_only(&db)
        .unwrap()
        .all_shots()
        .unwrap()
        .into_iter()
        .filter(|r| r.deleted)
        .map(|r| r.id)
        .collect();
    assert_eq!(deleted, vec![target], "only the shot clicked is deleted");
}

/// The good synthetic cave in two trips: day 1 shoots A0–A2, day 2 goes on
/// from A2 (legs A2→A3 on, and the splays of A3 on).
fn two_days(db: &std::path::Path) -> (hedgehog::store::TripId, hedgehog::store::TripId) {
    let good = cave(Quality::Good);
    let day1_stations = ["A0", "A1", "A2"];
    let (day1, day2): (Vec<ImportedShot>, Vec<ImportedShot>) =
        imported(&good).into_iter().partition(|s| {
            day1_stations.contains(&s.from.as_str())
                && s.to.as_deref().is_none_or(|t| day1_stations.contains(&t))
        });
    assert!(!day1.is_empty() && !day2.is_empty());
    let mut store = Store::open(db).unwrap();
    let mut trip = |name: &str, declination_deg: f64, shots: &[ImportedShot]| {
        let t = store
            .create_trip(&NewTrip {
                name: name.into(),
                declination_deg,
                ..Default::default()
            })
            .unwrap();
        store.import_shots(t, "x310", shots).unwrap();
        t
    };
    (trip("day 1", 0.0, &day1), trip("day 2", 0.0, &day2))
}

#[test]
fn a_later_trip_is_shown_in_the_whole_cave_checked_with_its_neighbours_and_stands_at_an_earlier_station()
 {
    let db = temp_db("two-days");
    let (_day1, day2) = two_days(&db);
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the check of day 2", |a| {
        checked(a)
            && a.scene
                .trip
                .as_ref()
                .is_some_and(|t| t.details.name == "day 2")
    });
    let expected = {
        let mut store = Store::open_read_only(&db).unwrap();
        hedgehog::cave::snapshot(&mut store, None)
            .unwrap()
            .coordinates
            .positions
    };
    {
        let scene = &h.state().scene;
        // Every station of the cave, placed as the whole network places it;
        // the trip's own ones marked.
        for name in ["A0", "A1", "A2", "A3", "A4", "A5"] {
            let s = scene
                .station(name)
                .unwrap_or_else(|| panic!("{name} in the scene"));
            let want = expected[name];
            let got = s.position.expect("placed");
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-9,
                    "{name}: {got:?} vs {want:?}"
                );
            }
            assert_eq!(s.in_trip, !matches!(name, "A0" | "A1"), "{name}");
        }
        // Day 2's check takes in day 1's turtle at A1 beside A2, and finds
        // nothing wrong where the two days meet.
        let check = scene.check.as_ref().unwrap();
        assert!(check.scope.contains("A1"), "scope {:?}", check.scope);
        assert!(check.scope.contains("A2") && check.scope.contains("A5"));
        assert!(
            !check.report.findings.iter().any(|f| f.kind.is_alarm()),
            "{:?}",
            check.report.findings
        );
        // The cave is bigger than the trip: the trip is what gets framed.
        let (tb, b) = (
            scene.geometry.trip_bounds.unwrap(),
            scene.geometry.bounds.unwrap(),
        );
        assert!(tb.0[0] > b.0[0] || tb.0[1] > b.0[1] || tb.1[0] < b.1[0] || tb.1[1] < b.1[1]);
    }
    // Stand at a station of day 1: the menu offers it, and it is the same
    // station (no new one made).
    h.get_by_label("Stand at…").click();
    h.step();
    h.step();
    // Its row says how far it is from day 2's station shot from last
    // (one piece of the network: a distance is known).
    h.get_by_label_contains("Stand at A0 · ").click();
    step_until(&mut h, "A0 current", |a| {
        a.scene.current_station.as_deref() == Some("A0")
    });
    let store = Store::open_read_only(&db).unwrap();
    let names = store.cave_station_names().unwrap();
    assert_eq!(names.len(), 6, "{names:?}");
    let a0 = names.iter().find(|(_, n)| n == "A0").unwrap().0;
    drop(store);
    let mut store = Store::open(&db).unwrap();
    assert_eq!(store.current_station(day2).unwrap(), Some(a0));
}

/// Another program makes every new shot fail to store, for good (a
/// trigger that aborts: a failure no retry mends, as a full disk or a
/// removed stick): the live view says so in a red banner over the 3D view,
/// and the shots stored before are kept.
#[test]
fn a_station_log_that_fails_for_good_shows_the_not_logging_banner() {
    let db = temp_db("fails");
    let mut h = harness(logging_app(&db, "doomed"));
    step_until(&mut h, "shots coming in", |a| a.scene.shot_count >= 5);
    assert!(h.query_by_label_contains("not logging").is_none());
    let other = rusqlite::Connection::open(&db).unwrap();
    other
        .execute_batch(
            "CREATE TRIGGER refuse BEFORE INSERT ON shots
             BEGIN SELECT RAISE(ABORT, 'refused by another program'); END;",
        )
        .unwrap();
    step_until(&mut h, "the device to stop", |a| {
        a.devices.iter().any(|d| d.stopped.is_some())
    });
    let banner = text_of(&h.get_by_label_contains("not logging:"));
    assert!(banner.contains("refused by another program"), "{banner}");
    assert!(
        banner.contains("the device keeps its last shots"),
        "{banner}"
    );
    assert!(
        !h.state().devices.iter().any(|d| d.connected),
        "not shown as connected"
    );
    let kept = other
        .query_row("SELECT count(*) FROM shots", [], |r| r.get::<_, i64>(0))
        .unwrap();
    assert!(kept >= 5, "the shots stored before are kept: {kept}");
}

/// A window that does not draw (minimised, or busy) is handed one scene,
/// the newest, however many times the log changed meanwhile; and the model
/// catches up with everything once the window takes it.
#[test]
fn a_window_that_does_not_draw_gets_the_newest_scene_not_a_queue_of_them() {
    use hedgehog::live::worker::{ModelOptions, Update, spawn};
    let db = temp_db("coalesce");
    let shots = imported(&cave(Quality::Good));
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "t".into(),
            ..Default::default()
        })
        .unwrap();
    store.import_shots(trip, "x310", &shots[..10]).unwrap();
    let model = spawn(ModelOptions::new(db.clone()), std::sync::Arc::new(|| {}));
    let scenes = |updates: Vec<Update>| -> Vec<std::sync::Arc<hedgehog::live::scene::Scene>> {
        updates
            .into_iter()
            .filter_map(|u| match u {
                Update::Scene(s) => Some(s),
                _ => None,
            })
            .collect()
    };
    let end = Instant::now() + Duration::from_secs(60);
    while !scenes(model.poll()).iter().any(|s| s.shot_count == 10) {
        assert!(Instant::now() < end, "the first scene");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Twenty changes to the log, one by one, while the window looks away;
    // each is noticed by the worker before the next is made.
    let before = model.progress();
    for k in 0..20 {
        let seen = model.progress().noticed;
        store
            .import_shots(trip, "x310", &shots[10 + k..11 + k])
            .unwrap();
        while model.progress().noticed == seen {
            assert!(
                Instant::now() < end,
                "the worker never noticed change {k}; it stands at {:?}",
                model.progress()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let after = model.progress();
    assert!(
        after.made - before.made <= 1,
        "while the window took no scene the worker made {} scenes for 20 changes \
         (it stood at {before:?}, now {after:?}): the changes were not coalesced",
        after.made - before.made
    );
    let got = scenes(model.poll());
    assert_eq!(got.len(), 1, "one scene, not a queue");
    // Taken: the model now builds the log as it is.
    while !scenes(model.poll()).iter().any(|s| s.shot_count == 30) {
        assert!(Instant::now() < end, "the model caught up");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A scan no one opened (ferenc's splays alone, at scan cadence) is shown
/// as recognised in the device panel while it lasts, and its one control
/// makes the last resting run a leg after all.
#[test]
fn a_recognised_scan_is_shown_and_its_last_rest_made_a_leg_by_the_caver() {
    let main = testdata("pmls-ferenc/main.csv");
    let db = temp_db("recognised");
    let sim = hedgehog::session::SimDevice {
        scenario: main.to_str().unwrap().into(),
        speed: 300.0,
        order: distox_sim::setup::Order::Splays,
    };
    let mut h = harness(logging_app_with(&db, "scan trip", Some(sim), Vec::new()));
    step_until(&mut h, "the scan recognised", |a| {
        a.devices.iter().any(|d| d.recognised_scan.is_some())
    });
    h.get_by_label_contains("Scan recognised since shot");
    // Past the first resting spot (splays 1906 to 1908 agree like a
    // triple shot) and the shots that decide it: no leg so far.
    step_until(
        &mut h,
        "shots past the first rest, in a recognised scan",
        |a| a.scene.shot_count > 1960 && a.devices.iter().any(|d| d.recognised_scan.is_some()),
    );
    let legs = |db: &std::path::Path| {
        Store::open_read_only(db)
            .and_then(|s| s.all_shots())
            .map(|r| {
                r.into_iter()
                    .filter(|s| s.to_station.is_some())
                    .collect::<Vec<_>>()
            })
            .unwrap_or_default()
    };
    assert!(legs(&db).is_empty(), "no leg made of the scan");
    h.get_by_label("Not a scan: its last rest is a leg")
        .click_accesskit();
    step_until(&mut h, "the rest made a leg", |_| legs(&db).len() >= 3);
    let made = legs(&db);
    let r = hedgehog::survey::legs::LegRules::default();
    let (a, b) = (&made[0], &made[2]);
    assert!(
        (a.distance_m - b.distance_m).abs() <= r.distance_m && b.id.0 - a.id.0 == 2,
        "three consecutive agreeing shots: {made:?}"
    );
    h.state_mut().shutdown();
}

/// The window sizes the live view is laid out for: a 10" tablet in
/// landscape and in portrait, and a laptop.
const SIZES: [(f32, f32); 3] = [(1280.0, 800.0), (800.0, 1280.0), (1920.0, 1080.0)];

/// At most this many pairs of station labels may overlap one another (the
/// ones always drawn, crowded together, may touch).
const LABEL_OVERLAPS: usize = 2;

/// A harness the size of a screen of `w` × `h` pixels, in the points the
/// window has there at its UI scale (the window's default, 1.25, unless
/// the app was given another).
fn sized(app: LiveApp, (w, h): (f32, f32)) -> Harness<'static, LiveApp> {
    let zoom = app.state.zoom;
    Harness::builder()
        .with_size(egui::vec2(w / zoom, h / zoom))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app)
}

/// Where each widget labelled `label` is (egui points), one rect per
/// widget.
fn rects_of(h: &Harness<'_, LiveApp>, label: &str) -> Vec<egui::Rect> {
    let mut out: Vec<egui::Rect> = Vec::new();
    for n in h.query_all_by_label(label) {
        let r = n.rect();
        if !out.contains(&r) {
            out.push(r);
        }
    }
    assert!(!out.is_empty(), "no widget labelled {label:?}");
    out
}

/// Every rect inside the window, and no two of them overlapping.
fn assert_clear(what: &str, window: egui::Rect, controls: &[(String, egui::Rect)]) {
    for (label, r) in controls {
        assert!(
            window.expand(0.5).contains_rect(*r),
            "{what}: {label:?} at {r:?} is not inside the window {window:?}"
        );
    }
    for (k, (a, ra)) in controls.iter().enumerate() {
        for (b, rb) in &controls[k + 1..] {
            assert!(
                !ra.shrink(0.5).intersects(rb.shrink(0.5)),
                "{what}: {a:?} at {ra:?} overlaps {b:?} at {rb:?}"
            );
        }
    }
}

/// At each size, on the bad survey with its isolated station in view:
/// every control of the station bar, the view's buttons, the big status
/// line and the first alarm are inside the window and clear of each other;
/// in portrait the panels are under the view and one tap swaps the
/// warnings and the shot table; the shot table shows a whole reading in
/// the visible width.
#[test]
fn the_window_is_laid_out_for_a_tablet_in_landscape_and_portrait_and_a_laptop() {
    let bad = cave(Quality::Bad);
    let short = bad.short_station.clone().unwrap();
    let db = temp_db("layout");
    let expected = log_of(&db, &imported(&bad));
    let alarm = expected
        .iter()
        .find(|f| f.kind == FindingKind::Isolated && f.stations[0] == short)
        .expect("the crawl station is isolated")
        .clone();
    // The surveyor stands at the first station and looks at the crawl.
    {
        let mut store = Store::open(&db).unwrap();
        let trip = store.trip_by_name("syn").unwrap().unwrap().id;
        let first = bad.shots[0].from.clone();
        assert_ne!(first, short);
        let at = store.station_or_new(trip, &first).unwrap();
        store
            .edit(&hedgehog::store::edit::Edit::SetCurrentStation {
                trip,
                station: Some(at),
            })
            .unwrap();
    }
    // The three sizes at the window's own scale, and the laptop with
    // View → Larger text twice (everything scaled, not only the text).
    let cases = SIZES
        .map(|s| (s, None))
        .into_iter()
        .chain([((1920.0, 1080.0), Some(1.75))]);
    for (size, zoom) in cases {
        let what = format!("{}×{} at scale {zoom:?}", size.0, size.1);
        let mut app = LiveApp::new(LiveConfig::new(db.clone()));
        if let Some(z) = zoom {
            app.state.zoom = z;
        }
        let mut h = sized(app, size);
        step_until(&mut h, "the check", checked);
        assert!((h.ctx.pixels_per_point() - h.state().state.zoom).abs() < 1e-3);
        h.state_mut().state.selected = Some(short.clone());
        for _ in 0..4 {
            h.step();
        }
        let window = h.ctx.content_rect();
        let portrait = size.1 > size.0;
        let current = h
            .state()
            .scene
            .current_station
            .clone()
            .expect("a current station");
        assert_ne!(current, short, "the station in view is not the current one");
        let mut labels: Vec<String> = [
            "Trip details…",
            "Trip",
            "Next station",
            "New station",
            "Name next leg",
            "Stand at…",
            "Fit trip",
            "Plan",
            "Profile",
            "Look from the station",
        ]
        .map(String::from)
        .to_vec();
        labels.push(format!("At station {current}"));
        labels.push(format!("Stand at {short}"));
        // Rename and Join are behind the station's menu.
        labels.push(format!("Station {short}…"));
        let mut controls: Vec<(String, egui::Rect)> = labels
            .iter()
            .flat_map(|l| rects_of(&h, l).into_iter().map(move |r| (l.clone(), r)))
            .collect();
        // The big status line over the view says the alarm.
        let status_text = format!("station {short} · ");
        let status = h.get_by_label_contains(&status_text);
        assert!(
            text_of(&status).contains("ALARM isolated"),
            "{what}: {}",
            text_of(&status)
        );
        controls.push(("status line".into(), status.rect()));
        // The first finding listed is the alarm, fully in the window above
        // the bottom line.
        let first = h.get_by_label_contains(&alarm.message);
        assert!(text_of(&first).starts_with("ALARM · isolated"), "{what}");
        let first_rect = first.rect();
        let bottom = h.get_by_label_contains("stations (").rect();
        assert!(
            first_rect.max.y <= bottom.min.y + 0.5,
            "{what}: the first alarm {first_rect:?} is under the bottom line {bottom:?}"
        );
        controls.push(("first alarm".into(), first_rect));
        assert_clear(&what, window, &controls);
        let fit = rects_of(&h, "Fit trip")[0];
        if portrait {
            assert!(
                fit.max.y < first_rect.min.y,
                "{what}: the panels are under the view"
            );
        } else {
            assert!(
                fit.max.x < first_rect.min.x,
                "{what}: the panels are beside the view"
            );
        }
        // The shot table: one tap away in portrait, under the warnings in
        // landscape.
        if portrait {
            h.get_by_label("Shots").click();
            h.step();
            h.step();
            assert!(
                h.query_by_label_contains(&alarm.message).is_none(),
                "{what}: the shots took the warnings' place"
            );
        }
        let shot = h.state().scene.shots[&short][0].clone();
        let line = hedgehog::live::panels::shot_line(&shot);
        let row = h.get_by_label(&line).rect();
        let font = hedgehog::live::panels::shot_font(&h.ctx.global_style());
        let needed = h
            .ctx
            .fonts_mut(|f| f.layout_no_wrap(line.clone(), font, egui::Color32::WHITE))
            .size()
            .x;
        assert!(
            row.width() + 1.0 >= needed,
            "{what}: the reading {line:?} is cut ({} of {needed} points shown)",
            row.width()
        );
        let delete = h.get_by_label(&format!("Delete shot {}", shot.id.0)).rect();
        // Across: in landscape the table is under the warnings, scrolled to.
        let across = egui::Rect::from_x_y_ranges(window.x_range(), -1e6..=1e6);
        assert_clear(
            &format!("{what}, shot row"),
            across,
            &[("reading".into(), row), ("delete".into(), delete)],
        );
        if portrait {
            h.get_by_label("Warnings").click();
            h.step();
            h.step();
            h.get_by_label_contains(&alarm.message);
        }
    }
}

/// Ferenc's 53 stations at each size: the current station and its
/// neighbours labelled, and at most a few labels overlapping one another.
#[test]
fn ferencs_station_labels_declutter_at_every_size() {
    let main = testdata("pmls-ferenc/main.csv");
    let db = temp_db("ferenc-labels");
    {
        let mut store = Store::open(&db).unwrap();
        hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    }
    for size in SIZES {
        let what = format!("{}×{}", size.0, size.1);
        let mut h = sized(LiveApp::new(LiveConfig::new(db.clone())), size);
        step_until(&mut h, "the check", checked);
        // A station mid-cave in view, where the labels crowd.
        h.state_mut().state.selected = Some("1.9".into());
        for _ in 0..4 {
            h.step();
        }
        let app = h.state();
        let rects: Vec<egui::Rect> = app.labels.iter().map(|(_, r)| *r).collect();
        let overlaps = hedgehog::live::labels::overlapping_pairs(&rects);
        assert!(
            overlaps <= LABEL_OVERLAPS,
            "{what}: {overlaps} pairs of labels overlap: {:?}",
            app.labels
        );
        let named: Vec<&str> = app.labels.iter().map(|(n, _)| n.as_str()).collect();
        assert!(named.len() >= 10, "{what}: only {named:?} labelled");
        for must in
            std::iter::once("1.9").chain(app.scene.neighbours["1.9"].iter().map(String::as_str))
        {
            assert!(
                named.contains(&must),
                "{what}: {must} is not labelled: {named:?}"
            );
        }
        if let Some(c) = &app.scene.current_station {
            assert!(
                named.contains(&c.as_str()),
                "{what}: the current station {c}"
            );
        }
    }
}

/// The station bar names the station the next leg reaches (the store's
/// reversible edit the logging daemon reads), numbers it again, and *Undo*
/// takes a naming back.
#[test]
fn the_next_legs_station_is_named_from_the_station_bar() {
    let good = cave(Quality::Good);
    let db = temp_db("name-next");
    log_of(&db, &imported(&good));
    let trip = Store::open_read_only(&db)
        .unwrap()
        .trip_by_name("syn")
        .unwrap()
        .unwrap()
        .id;
    let stored = |db: &std::path::Path| Store::open(db).unwrap().next_station(trip).unwrap();
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the trip", |a| a.scene.trip.is_some());
    assert_eq!(h.state().scene.named_next, None);
    assert!(h.query_by_label("Number it").is_none());
    {
        let f = &mut h.state_mut().fields;
        f.next_station = "Z9".into();
        f.next_edited = true;
    }
    h.step();
    h.get_by_label("Name next leg").click();
    step_until(&mut h, "the name", |a| {
        a.scene.named_next.as_deref() == Some("Z9")
    });
    assert_eq!(stored(&db).as_deref(), Some("Z9"));
    // The field shows the name, the bar offers to number it instead.
    assert_eq!(h.state().fields.next_station, "Z9");
    h.get_by_label("Number it").click();
    step_until(&mut h, "numbered", |a| a.scene.named_next.is_none());
    assert_eq!(stored(&db), None);
    // Undo (in the shot table of a station) takes the numbering back: the
    // name is there again.
    h.state_mut().state.selected = Some("A1".into());
    h.step();
    h.step();
    h.get_by_label("Undo").click();
    step_until(&mut h, "the undo", |a| {
        a.scene.named_next.as_deref() == Some("Z9")
    });
    assert_eq!(stored(&db).as_deref(), Some("Z9"));
}

/// A box as (min, max): whether two share a point.
fn boxes_meet(a: ([f64; 3], [f64; 3]), b: ([f64; 3], [f64; 3])) -> bool {
    (0..3).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
}

/// The two-trip survey, then a side passage imported with no station of
/// it and in two pieces of its own (tests/data): the live model draws each
/// untied piece beside the cave, never on top of it, says so, and checks
/// it alone.
#[test]
fn an_untied_trip_is_drawn_beside_the_cave_and_checked_alone() {
    use hedgehog::live::worker::{ModelOptions, Update, spawn};
    let db = temp_db("untied");
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut store = Store::open(&db).unwrap();
    for main in [
        "v2-two-trip-survey/main.csv",
        "untied-side-passage/main.csv",
    ] {
        hedgehog::import::import(&mut store, SurveyFormat::Pmls, &data.join(main), None).unwrap();
    }
    drop(store);
    let cave: Vec<&str> = vec!["0", "1", "2", "3", "4", "5"];
    let side: Vec<&str> = vec!["S0", "S1", "S2", "T0", "T1"];
    let mut opts = ModelOptions::new(db.clone());
    opts.trip = Some("side passage".into());
    let model = spawn(opts, std::sync::Arc::new(|| {}));
    let end = Instant::now() + Duration::from_secs(60);
    let scene = loop {
        assert!(Instant::now() < end, "a checked scene");
        let got = model.poll().into_iter().find_map(|u| match u {
            Update::Scene(s) if s.check.is_some() => Some(s),
            _ => None,
        });
        if let Some(s) = got {
            break s;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // The pieces: the cave's where it is, then S0–S2 and T0–T1, untied.
    let p = &scene.pieces;
    assert_eq!(p.len(), 3, "{p:?}");
    assert!(p[0].tied && !p[1].tied && !p[2].tied, "{p:?}");
    assert_eq!((p[1].root.as_str(), p[2].root.as_str()), ("S0", "T0"));
    assert_eq!(p[0].offset, [0.0; 3]);
    let bounds: Vec<_> = p.iter().map(|q| q.bounds.expect("drawn")).collect();
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        assert!(
            !boxes_meet(bounds[a], bounds[b]),
            "piece {a} and piece {b} drawn apart: {bounds:?}"
        );
    }
    assert!(
        p[1].label().contains("untied from S0")
            && p[1].label().contains("position in the cave unknown"),
        "{}",
        p[1].label()
    );
    // Every station drawn inside its own piece's box, and marked.
    let expected = {
        let mut store = Store::open_read_only(&db).unwrap();
        hedgehog::cave::snapshot(&mut store, None)
            .unwrap()
            .coordinates
    };
    for name in cave.iter().chain(&side) {
        let s = scene.station(name).unwrap_or_else(|| panic!("{name}"));
        let at = s.position.expect("placed");
        let k = expected.pieces.of(name);
        let inside = (0..3).all(|i| bounds[k].0[i] <= at[i] && at[i] <= bounds[k].1[i]);
        assert!(inside, "{name} at {at:?}, its piece {k} at {:?}", bounds[k]);
        assert_eq!(s.untied, side.contains(name), "{name}");
        // Moved whole: as drawn, the piece's offset from its own frame.
        let own = expected.positions[*name];
        for i in 0..3 {
            assert!((at[i] - (own[i] + p[k].offset[i])).abs() < 1e-9, "{name}");
        }
    }
    // Stored coordinates unchanged: S0 and T0 each at 0, 0, 0 of their frame.
    assert_eq!(expected.positions["S0"], [0.0; 3]);
    assert_eq!(expected.positions["T0"], [0.0; 3]);
    // The drawing data holds the untied pieces where they are drawn.
    let (lo, hi) = scene.geometry.bounds.unwrap();
    assert!(hi[0] >= bounds[2].1[0] - 1e-3 && lo[0] <= bounds[0].0[0] + 1e-3);
    // Checked alone: the untied alarms, and no cave station in its check.
    let check = scene.check.as_ref().unwrap();
    let untied: Vec<&Finding> = check
        .report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Untied)
        .collect();
    assert_eq!(untied.len(), 2, "{:?}", check.report.findings);
    assert!(
        check.scope.iter().all(|s| side.contains(&s.as_str())),
        "{:?}",
        check.scope
    );
    for f in &check.report.findings {
        assert!(
            f.stations.iter().all(|s| !cave.contains(&s.as_str())),
            "{f:?}"
        );
    }
}

/// The untied alarm in the warnings panel, at the piece's stations, with
/// how to tie it.
#[test]
fn the_untied_alarm_is_shown_in_the_warnings_panel() {
    let db = temp_db("untied-panel");
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut store = Store::open(&db).unwrap();
    for main in [
        "v2-two-trip-survey/main.csv",
        "untied-side-passage/main.csv",
    ] {
        hedgehog::import::import(&mut store, SurveyFormat::Pmls, &data.join(main), None).unwrap();
    }
    drop(store);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.selected = Some("S1".into());
    h.step();
    h.step();
    let node = h.get_by_label_contains("are not tied to the cave");
    let label = node.accesskit_node().label().unwrap_or_default();
    assert!(label.starts_with("ALARM · untied"), "{label}");
    assert!(
        label.contains("stations S0, S1, S2") && label.contains("Stand at…"),
        "{label}"
    );
}

/// A square loop 0-1-2-3-0 of 10 m legs whose last leg misses by 0.16 m
/// east, one shot a leg: Hedgehog spreads the 0.16 m over the four legs,
/// 0.04 m each, while PMLS reading the legs as measured places 1, 2 and 3
/// straight from 0 and moves nothing when 3-0 closes the loop: 1 is
/// 0.04 m, 2 0.08 m and 3 0.12 m from Hedgehog's place.
#[test]
fn the_live_view_notes_where_pmls_would_place_a_station_of_a_measured_export() {
    let db = temp_db("pmls-note");
    let miss = 0.16f64;
    let south = (miss.hypot(10.0), (miss.atan2(-10.0)).to_degrees(), 0.0);
    let mut shots = Vec::new();
    for (from, to, (d, az, inc)) in [
        ("0", "1", (10.0, 90.0, 0.0)),
        ("1", "2", (10.0, 0.0, 0.0)),
        ("2", "3", (10.0, 270.0, 0.0)),
        ("3", "0", south),
    ] {
        shots.push(ImportedShot {
            from: from.into(),
            to: Some(to.into()),
            distance_m: d,
            azimuth_deg: az,
            inclination_deg: inc,
            ..Default::default()
        });
        for k in 0..4 {
            shots.push(ImportedShot {
                from: to.into(),
                distance_m: 2.0,
                azimuth_deg: 90.0 * k as f64,
                ..Default::default()
            });
        }
    }
    log_of(&db, &shots);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.all_findings = true;
    h.step();
    h.step();
    for (station, off) in [("3", "0.12"), ("2", "0.08"), ("1", "0.04")] {
        let words = format!("PMLS will place {station} {off} m from here");
        let node = h.get_by_label_contains(&words);
        let label = node.accesskit_node().label().unwrap_or_default();
        assert!(label.starts_with("note"), "{label}");
    }
    let notes: Vec<&Finding> = h
        .state()
        .scene
        .check
        .as_ref()
        .unwrap()
        .report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Pmls)
        .collect();
    assert_eq!(notes.len(), 3, "0 is where PMLS starts: {notes:?}");
}

#[test]
fn a_shot_read_beside_steel_is_a_note_at_its_station() {
    // Every shot with the same |M| and dip, but one splay of the third
    // station: 4 % stronger, as beside a steel ladder.
    let mut shots = imported(&cave(Quality::Good));
    for s in &mut shots {
        s.abs_g = Some(16384.0);
        s.abs_m = Some(14500.0);
        s.dip_deg = Some(-62.0);
    }
    let (k, s) = shots
        .iter_mut()
        .enumerate()
        .filter(|(_, s)| s.to.is_none())
        .nth(150)
        .unwrap();
    s.abs_m = Some(14500.0 * 1.04);
    let (station, shot) = (s.from.clone(), k + 1);
    let db = temp_db("magnetic");
    log_of(&db, &shots);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the check", checked);
    h.state_mut().state.selected = Some(station.clone());
    h.step();
    h.step();
    let text = format!("shot {shot} at station {station} read a magnetic field unlike");
    let node = h.get_by_label_contains(&text);
    let label = node.accesskit_node().label().unwrap_or_default();
    assert!(label.starts_with("note · magnetic"), "{label}");
    assert!(label.contains("|M| 4.0% stronger"), "{label}");
    // One note: no other shot is named.
    assert_eq!(
        h.query_all_by_label_contains("read a magnetic field unlike")
            .count(),
        1
    );
}

#[test]
fn the_device_panel_guides_a_calibration_through_its_56_readings_to_its_delta() {
    // The simulator holds the 56 real readings of testdata/calibration/
    // set1.csv and sends them only once calibration mode is on.
    let db = temp_db("calibration");
    let mut h = harness(logging_app_playing(
        &db,
        "cal trip",
        "calibration-session",
        100.0,
    ));
    step_until(&mut h, "a connected device", |a| {
        a.devices.iter().any(|d| d.connected)
    });
    h.get_by_label("Calibrate…").click_accesskit();
    step_until(&mut h, "the calibration lines", |a| {
        a.devices.iter().any(|d| d.calibration.is_some())
    });
    // The next direction and roll, and the groups so far.
    let next = text_of(&h.get_by_label_contains("Next: reading"));
    assert!(next.contains(" of 56: group "), "{next}");
    assert!(next.contains(" — aim "), "{next}");
    step_until(&mut h, "56 readings", |a| {
        a.devices.iter().any(|d| {
            d.calibration
                .as_ref()
                .is_some_and(|(g, _)| g.readings().len() >= 56)
        })
    });
    h.step();
    // PocketTopo's delta on these readings (testdata/SOURCES.md), and
    // calibration mode switched off by the panel.
    let line = text_of(&h.get_by_label_contains("delta 0.6033 in 43 rounds"));
    assert!(line.contains("usable calibration"), "{line}");
    h.get_by_label_contains("groups done: 14 of 14");
    h.get_by_label_contains("north-west (315°), 35° down");
    step_until(&mut h, "calibration mode off", |a| {
        a.devices
            .iter()
            .any(|d| d.calibration.as_ref().is_some_and(|(_, on)| !on))
    });
    h.get_by_label("Calibrate again…");
    // The daemon stored every packet before its ack: 56 G and 56 M rows.
    let stored: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row("SELECT count(*) FROM calibration_readings", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(stored, 112);
    h.state_mut().shutdown();
}

#[test]
fn recover_shots_in_the_device_panel_adds_the_ones_taken_in_silent_mode() {
    // A simulated X310 in another process plays 30 rows of a real survey,
    // rows 11–20 with silent mode on: it keeps them and never sends them.
    let db = temp_db("recover");
    let (pty, _sim, rows) = sim_process(
        db.parent().unwrap(),
        30,
        &["--start-on-connect", "--silent", "11-20"],
    );
    let address = hedgehog::transport::Address::Serial(pty);
    let mut h = harness(logging_app_with(&db, "recover trip", None, vec![address]));
    // The 20 shots sent are logged (the last of them is shot 30: every
    // shot is taken by then).
    step_until(&mut h, "the 20 shots sent", |a| a.scene.shot_count >= 20);
    h.get_by_label("Recover shots from the device")
        .click_accesskit();
    step_until(&mut h, "the recovery", |a| {
        a.devices
            .iter()
            .any(|d| d.messages.iter().any(|m| m.contains("device memory:")))
    });
    let said: Vec<String> = h.state().devices[0].messages.iter().cloned().collect();
    assert!(
        said.iter().any(|m| m.contains(
            "device memory: 30 shots, 20 already in the log, 10 recovered into the trip"
        )),
        "{said:?}"
    );
    h.state_mut().shutdown();
    // The ten are rows 11–20 of the file, placed at no station.
    let store = Store::open_read_only(&db).unwrap();
    let all = store.all_shots().unwrap();
    assert_eq!(all.len(), 30);
    let recovered: Vec<_> = all.iter().filter(|r| r.device.is_none()).collect();
    assert_eq!(recovered.len(), 10);
    for (r, line) in recovered.iter().zip(&rows[10..20]) {
        let f: Vec<f64> = line
            .split(',')
            .skip(2)
            .take(3)
            .map(|x| x.parse().unwrap())
            .collect();
        assert!((r.distance_m - f[0]).abs() < 0.0011, "{r:?} {line}");
        assert!(r.from_station.is_none());
        assert!(r.comment.starts_with("recovered from the device's memory"));
    }
}

#[test]
fn at_connection_the_live_view_says_the_device_keeps_shots_the_log_lacks() {
    // Ten shots taken with silent mode on before any logger connects.
    let db = temp_db("memory-check");
    let (pty, _sim, _) = sim_process(db.parent().unwrap(), 10, &["--silent", "1-10"]);
    // Until the device has taken all ten (its memory says so).
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(["memory", "--device", &pty])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&out.stdout).contains(": 10 shots in its memory") {
            break;
        }
        assert!(Instant::now() < end, "the device never held 10 shots");
    }
    let address = hedgehog::transport::Address::Serial(pty);
    let mut h = harness(logging_app_with(&db, "check trip", None, vec![address]));
    step_until(&mut h, "the memory check", |a| {
        a.devices
            .iter()
            .any(|d| d.messages.iter().any(|m| m.contains("device memory")))
    });
    let said: Vec<String> = h.state().devices[0].messages.iter().cloned().collect();
    assert!(
        said.iter()
            .any(|m| m.contains("device memory holds 10 shots this log lacks (of 10")),
        "{said:?}"
    );
    // Nothing was added by the check.
    assert_eq!(
        Store::open_read_only(&db)
            .unwrap()
            .all_shots()
            .unwrap()
            .len(),
        0
    );
    h.state_mut().shutdown();
}
