//! The warnings panel: which findings are shown (near the focus station or
//! every one, alarms first, newest first), the one *aim here next* hint,
//! the arrows the 3D view draws for them, and a tap on a finding framing
//! it.

use egui::{Color32, RichText, Ui};

use super::words::{aim_words, direction, severity};
use super::{Action, Panels, ZoomTo, keyed};
use crate::geometry::checks::{Aim, Finding, FindingKind};
use crate::live::scene::Scene;
use crate::live::state::LiveState;
use crate::live::view3d::Arrow;

/// The findings the warnings panel shows, alarms then guidance then notes,
/// each newest first.
pub fn shown_findings<'a>(scene: &'a Scene, state: &LiveState) -> Vec<&'a Finding> {
    let mut f: Vec<&Finding> = match (state.all_findings, state.focus(scene)) {
        (false, Some(focus)) => scene.findings_near(&focus),
        _ => scene
            .check
            .as_ref()
            .map(|c| c.report.findings.iter().collect())
            .unwrap_or_default(),
    };
    let rank = |k: FindingKind| match severity(k).0 {
        "ALARM" => 0,
        "guidance" => 1,
        _ => 2,
    };
    let newest = |f: &Finding| {
        f.stations
            .iter()
            .filter_map(|s| scene.station(s))
            .map(|s| s.last_shot)
            .max()
            .unwrap_or(0)
    };
    // Keys computed once per finding: a big trip has thousands.
    f.sort_by_cached_key(|x| (rank(x.kind), std::cmp::Reverse(newest(x))));
    f
}

/// The one hint for the focus station: the unreached neighbour furthest
/// short, else the largest hole (or the isolated turtle's aim first).
pub fn aim_next<'a>(scene: &'a Scene, station: &str) -> Option<&'a Finding> {
    let c = scene.check.as_ref()?;
    let at = |k: FindingKind| {
        c.report
            .findings
            .iter()
            .filter(move |f| f.kind == k && f.stations.first().is_some_and(|s| s == station))
            .filter(|f| f.aim.is_some())
    };
    at(FindingKind::Isolated)
        .next()
        .or_else(|| {
            at(FindingKind::Reach).max_by(|a, b| {
                a.shortfall_m
                    .unwrap_or(0.0)
                    .total_cmp(&b.shortfall_m.unwrap_or(0.0))
            })
        })
        .or_else(|| at(FindingKind::Hole).next())
}

/// Arrows for the findings shown, from their first station.
pub fn arrows(scene: &Scene, state: &LiveState) -> Vec<Arrow> {
    let mut out = Vec::new();
    let next = state.focus(scene).and_then(|f| aim_next(scene, &f));
    for f in shown_findings(scene, state).into_iter().take(40) {
        let (Some(aim), Some(st)) = (f.aim, f.stations.first().and_then(|s| scene.station(s)))
        else {
            continue;
        };
        let Some(from) = st.position else { continue };
        let is_next = next.is_some_and(|n| std::ptr::eq(n, f));
        out.push(Arrow {
            from,
            dir: direction(&aim),
            length_m: f.shortfall_m.unwrap_or(2.0).clamp(1.5, 8.0),
            color: if is_next {
                Color32::from_rgb(255, 255, 120)
            } else {
                severity(f.kind).1
            },
        });
    }
    out
}

/// Frames a finding: its stations (and the aim's tip) fill the view.
fn frame_finding(p: &mut Panels<'_>, f: &Finding) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |q: [f64; 3]| {
        for k in 0..3 {
            lo[k] = lo[k].min(q[k] - 1.0);
            hi[k] = hi[k].max(q[k] + 1.0);
        }
    };
    for s in &f.stations {
        if let Some(at) = p.scene.station(s).and_then(|s| s.position) {
            add(at);
        }
    }
    if let (Some(aim), Some(at)) = (
        f.aim,
        f.stations
            .first()
            .and_then(|s| p.scene.station(s))
            .and_then(|s| s.position),
    ) {
        let d = direction(&aim);
        add([at[0] + 3.0 * d[0], at[1] + 3.0 * d[1], at[2] + 3.0 * d[2]]);
    }
    if lo[0].is_finite() {
        p.actions.push(Action::Frame(ZoomTo::Box(lo, hi)));
    }
    if let Some(s) = f.stations.first() {
        p.state.selected = Some(s.clone());
    }
}

/// The warnings panel: the hint, then the findings near the focus station.
pub fn warnings_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let decl = p
        .scene
        .trip
        .as_ref()
        .map_or(0.0, |t| t.details.declination_deg);
    let Some(check) = p.scene.check.clone() else {
        ui.label("Checking the turtles…");
        return;
    };
    let focus = p.focus();
    ui.horizontal_wrapped(|ui| {
        ui.checkbox(&mut p.state.all_findings, "All stations");
        ui.label(
            RichText::new(format!(
                "{} turtles, {} piece(s); checked to shot {} in {:.1} s",
                check.report.turtles,
                check.report.overlap_components,
                check.last_shot.0,
                check.took.as_secs_f64()
            ))
            .small(),
        );
    });
    if let Some(focus) = &focus {
        match aim_next(p.scene, focus) {
            Some(f) => {
                let aim = f.aim.unwrap_or(Aim {
                    azimuth_deg: 0.0,
                    inclination_deg: 0.0,
                });
                ui.label(
                    RichText::new(format!(
                        "Aim here next from {focus}: {}",
                        aim_words(&aim, decl)
                    ))
                    .strong()
                    .color(Color32::from_rgb(255, 255, 140)),
                );
            }
            None => {
                ui.label(format!("Station {focus}: nothing to aim at"));
            }
        }
    }
    let shown: Vec<Finding> = shown_findings(p.scene, p.state)
        .into_iter()
        .cloned()
        .collect();
    let alarms = shown
        .iter()
        .filter(|f| severity(f.kind).0 == "ALARM")
        .count();
    if alarms == 0 {
        ui.label(RichText::new("No alarms").color(Color32::from_rgb(110, 220, 140)));
    }
    if shown.is_empty() {
        ui.label("No findings here");
    }
    let mut seen: std::collections::HashMap<(FindingKind, &[String], &str), usize> =
        Default::default();
    for f in shown.iter().take(60) {
        // Keyed by what the finding says (and how many alike came before),
        // not by its place in a list that changes with every check.
        let alike = seen
            .entry((f.kind, f.stations.as_slice(), f.message.as_str()))
            .or_default();
        *alike += 1;
        let key = ("finding", f.kind, &f.stations, &f.message, *alike);
        let (word, color) = severity(f.kind);
        let mut text = format!("{word} · {}: {}", f.kind, f.message);
        if let Some(aim) = &f.aim {
            text.push_str(&format!(" — {}", aim_words(aim, decl)));
        }
        let r = keyed(ui, key, |ui| {
            ui.add(
                egui::Button::new(RichText::new(text).color(color))
                    .wrap()
                    .frame(true),
            )
        });
        if r.clicked() {
            frame_finding(p, f);
        }
    }
    if shown.len() > 60 {
        ui.label(format!("… and {} more", shown.len() - 60));
    }
}
