//! *Reconstruct* in the live view, driven through egui_kittest with the
//! real model worker on a small synthetic cave (10 stations of 150 splays)
//! and on ferenc:
//! the window keeps drawing frames while the reconstruction runs on its own
//! thread and shows its progress as it goes; the finished model's
//! triangles reach the 3D view (beside or instead of the turtles, a
//! toggle); *Cancel* stops a running one with no model; a voxel too fine
//! for the memory limit, and a trip with no usable station, are said at
//! once, before any stage runs.

mod export_support;

use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use export_support::{ferenc_db, pieces_db, synthetic_db, temp};
use hedgehog::live::commands::LiveCommand;
use hedgehog::live::model::reconstruct::{ReconstructState, ReconstructStatus};
use hedgehog::live::state::{Detail, Shown};
use hedgehog::live::{LiveApp, LiveConfig};
use hedgehog::reconstruction::Scope;

fn harness(app: LiveApp) -> Harness<'static, LiveApp> {
    Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app)
}

/// Steps frames until `done`, failing after `secs` with what the window
/// last showed of the reconstruction.
fn step_until(
    h: &mut Harness<'_, LiveApp>,
    what: &str,
    secs: u64,
    done: impl Fn(&LiveApp) -> bool,
) {
    let end = Instant::now() + Duration::from_secs(secs);
    while !done(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; last seen: {}; message {:?}",
            said(&h.state().reconstruction),
            h.state().message
        );
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.step();
}

/// The status in words, for failure messages.
fn said(s: &ReconstructStatus) -> String {
    let state = match &s.state {
        ReconstructState::Running(t) => format!("running, {}", t.now()),
        other => format!("{other:?}"),
    };
    format!(
        "job {} of {}: {state}, {} reports",
        s.job, s.label, s.reports
    )
}

fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let n = node.accesskit_node();
    n.label().or_else(|| n.value()).unwrap_or_default()
}

fn synthetic_window(name: &str) -> Harness<'static, LiveApp> {
    let dir = temp(&format!("live-reconstruct-{name}"));
    let (db, _) = synthetic_db(&dir);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the trip", 60, |a| {
        a.scene.trip.is_some() && a.scene.stations.len() >= 8
    });
    h
}

#[test]
fn the_window_keeps_drawing_while_it_reconstructs_and_shows_the_model() {
    let mut h = synthetic_window("model");
    // The menu: how fine (its radio buttons leave it open), then the scope.
    h.get_by_label("Reconstruct").click();
    for _ in 0..3 {
        h.step();
    }
    assert_eq!(h.state().state.detail, Detail::Quick, "the default");
    h.get_by_label("PMLS (4 cm, then 3 cm)").click();
    for _ in 0..3 {
        h.step();
    }
    assert_eq!(h.state().state.detail, Detail::Pmls);
    h.get_by_label("Quick look (20 cm voxels)").click();
    for _ in 0..3 {
        h.step();
    }
    assert_eq!(h.state().state.detail, Detail::Quick);
    h.get_by_label("This trip").click();
    // Frames while it runs: each one quick, and the progress they show
    // moving on from one to the next.
    let end = Instant::now() + Duration::from_secs(120);
    let mut frames = 0;
    let mut slowest = Duration::ZERO;
    let mut reports_seen = Vec::new();
    loop {
        let t0 = Instant::now();
        h.step();
        let took = t0.elapsed();
        let s = &h.state().reconstruction;
        if s.running() {
            frames += 1;
            slowest = slowest.max(took);
            if reports_seen.last() != Some(&s.reports) {
                reports_seen.push(s.reports);
            }
        } else if s.job == 1 {
            break;
        }
        assert!(
            Instant::now() < end,
            "not finished in 120 s; last seen: {}",
            said(s)
        );
    }
    let status = h.state().reconstruction.clone();
    assert_eq!(status.voxels, [0.2], "the quick look's voxel");
    let ReconstructState::Done { summary, stages } = &status.state else {
        panic!("not done: {}", said(&status));
    };
    assert!(frames >= 3, "{frames} frames while it ran");
    assert!(
        slowest < Duration::from_secs(1),
        "a frame took {slowest:?} while it ran"
    );
    assert!(
        reports_seen.len() >= 2,
        "the progress shown did not move: reports {reports_seen:?} over {frames} frames"
    );
    // Every stage timed: one pass at 20 cm.
    let names: Vec<String> = stages.iter().map(|s| s.stage.to_string()).collect();
    for want in [
        "voxelising (pass 1)",
        "meshing (pass 1)",
        "deforming (pass 1, solve 1)",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} in {names:?}");
    }
    assert!(summary.contains("10 of 10 stations inside"), "{summary}");
    // The model reaches the scene, and the 3D view draws its triangles
    // beside the turtles.
    step_until(&mut h, "the model in the scene", 30, |a| {
        a.scene.reconstructed.is_some()
    });
    h.step();
    let triangles = h.state().scene.reconstructed.as_ref().unwrap().triangles;
    assert!(triangles > 1000, "{triangles} triangles");
    assert!(
        summary.contains(&format!("{triangles} triangles")),
        "{summary}"
    );
    assert_eq!(h.state().state.shown, Shown::Both);
    assert_eq!(h.state().model_drawn, triangles);
    let box_text = text_of(&h.get_by_label_contains("Reconstructed model of trip"));
    assert!(box_text.contains("10 of 10 stations inside"), "{box_text}");
    // Instead of the turtles, then the turtles alone.
    h.get_by_label("Model").click();
    h.step();
    h.step();
    assert_eq!(h.state().state.shown, Shown::Model);
    assert_eq!(h.state().model_drawn, triangles);
    h.get_by_label("Turtles").click();
    h.step();
    h.step();
    assert_eq!(h.state().state.shown, Shown::Turtles);
    assert_eq!(h.state().model_drawn, 0, "the model hidden");
}

#[test]
fn cancel_stops_a_running_reconstruction_and_leaves_no_model() {
    // ferenc at 12 cm then 10 cm: tens of seconds, long enough to be
    // caught running.
    let dir = temp("live-reconstruct-cancel");
    let db = ferenc_db(&dir);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the trip", 60, |a| {
        a.scene.trip.is_some() && a.scene.stations.len() >= 38
    });
    h.state().send(LiveCommand::Reconstruct {
        scope: Scope::Trip(Some("ferenc".into())),
        voxels: vec![0.12, 0.1],
    });
    step_until(&mut h, "the reconstruction under way", 120, |a| {
        let s = &a.reconstruction;
        assert!(
            s.job == 0 || s.running(),
            "it ended before Cancel: {}",
            said(s)
        );
        matches!(s.state, ReconstructState::Running(_)) && s.reports > 0
    });
    let t0 = Instant::now();
    h.get_by_label("Cancel").click();
    step_until(&mut h, "the stop", 60, |a| !a.reconstruction.running());
    let took = t0.elapsed();
    let status = h.state().reconstruction.clone();
    let ReconstructState::Stopped { stage, .. } = &status.state else {
        panic!("not stopped: {}", said(&status));
    };
    assert!(
        took < Duration::from_secs(30),
        "stopped {took:?} after Cancel, during {stage}"
    );
    let said_stop = text_of(&h.get_by_label_contains("stopped during"));
    assert!(said_stop.contains("no model"), "{said_stop}");
    // No model, and the next one may start.
    for _ in 0..5 {
        h.step();
    }
    assert!(h.state().scene.reconstructed.is_none());
    assert_eq!(h.state().model_drawn, 0);
    h.state().send(LiveCommand::Reconstruct {
        scope: Scope::Trip(Some("ferenc".into())),
        voxels: vec![0.3],
    });
    step_until(&mut h, "the next one's model", 120, |a| {
        a.scene.reconstructed.as_ref().is_some_and(|m| m.job == 2)
    });
}

#[test]
fn too_fine_a_voxel_and_no_usable_station_are_said_before_any_stage() {
    let mut h = synthetic_window("refused");
    h.state().send(LiveCommand::Reconstruct {
        scope: Scope::Trip(Some("synthetic".into())),
        voxels: vec![0.001],
    });
    step_until(&mut h, "the refusal", 60, |a| {
        a.reconstruction.job == 1 && !a.reconstruction.running()
    });
    let status = h.state().reconstruction.clone();
    let ReconstructState::Failed(why) = &status.state else {
        panic!("not refused: {}", said(&status));
    };
    assert!(
        why.contains("voxel size 0.001 m would need about") && why.contains("use a larger voxel"),
        "{why}"
    );
    assert_eq!(status.reports, 0, "no stage started");
    let box_text = text_of(&h.get_by_label_contains("Cannot reconstruct"));
    assert!(box_text.contains("would need about"), "{box_text}");

    // A trip whose stations have a splay or two.
    let dir = temp("live-reconstruct-sparse");
    let db = pieces_db(&dir);
    let mut h = harness(LiveApp::new(LiveConfig::new(db)));
    step_until(&mut h, "the trip", 60, |a| a.scene.trip.is_some());
    h.get_by_label("Reconstruct").click();
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("This trip").click();
    step_until(&mut h, "the refusal", 60, |a| {
        a.reconstruction.job == 1 && !a.reconstruction.running()
    });
    let status = h.state().reconstruction.clone();
    let ReconstructState::Failed(why) = &status.state else {
        panic!("not refused: {}", said(&status));
    };
    assert!(
        why.contains("nothing to reconstruct") || why.contains("no station with splays"),
        "{why}"
    );
    assert_eq!(status.reports, 0, "no stage started");
    assert!(h.state().scene.reconstructed.is_none());
}
