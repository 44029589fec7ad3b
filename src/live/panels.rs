//! The live view's panels, each a function ending in `_ui`: the warnings
//! of the field checks, the shot table of a station, the station bar, the
//! device panel, the menu and the view buttons; and the dark theme with
//! large touch targets. Panels read the app's scene and send commands; none
//! of them touches the station log itself.

use egui::{Color32, RichText, Ui};

use super::app::LiveApp;
use super::model::{Command, Scene, ShotKind, ShotView, StationView};
use super::view3d::Arrow;
use crate::daemon::DeviceCommand;
use crate::geometry::checks::{Aim, Finding, FindingKind};

/// Text typed into the panels.
#[derive(Debug, Default, Clone)]
pub struct Fields {
    /// The next station's name.
    pub next_station: String,
    /// The surveyor typed it (else it follows the model's suggestion).
    pub next_edited: bool,
    /// A new name for the focus station.
    pub rename: String,
    /// Station that "move" and "leg" in the shot table go to.
    pub target: String,
    /// The trip details editor is open, with these values.
    pub trip_editing: bool,
    /// The trip's name being typed.
    pub trip_name: String,
    /// Its team.
    pub trip_team: String,
    /// Its declination, degrees east.
    pub trip_declination_deg: f64,
}

/// High-contrast dark theme, large touch targets.
pub fn apply_theme(ctx: &egui::Context) {
    ctx.all_styles_mut(|style| {
        let mut v = egui::Visuals::dark();
        v.override_text_color = Some(Color32::from_gray(240));
        v.panel_fill = Color32::from_rgb(16, 18, 22);
        v.window_fill = Color32::from_rgb(20, 22, 28);
        v.extreme_bg_color = Color32::from_rgb(4, 5, 8);
        v.widgets.inactive.weak_bg_fill = Color32::from_rgb(45, 50, 62);
        v.widgets.inactive.bg_fill = Color32::from_rgb(45, 50, 62);
        v.widgets.hovered.weak_bg_fill = Color32::from_rgb(70, 78, 96);
        v.selection.bg_fill = Color32::from_rgb(40, 90, 160);
        style.visuals = v;
        style.spacing.interact_size = egui::vec2(44.0, 34.0);
        style.spacing.button_padding = egui::vec2(10.0, 6.0);
        style.spacing.item_spacing = egui::vec2(8.0, 6.0);
        for (text, size) in [
            (egui::TextStyle::Body, 16.0),
            (egui::TextStyle::Button, 16.0),
            (egui::TextStyle::Heading, 20.0),
            (egui::TextStyle::Monospace, 15.0),
            (egui::TextStyle::Small, 13.0),
        ] {
            if let Some(f) = style.text_styles.get_mut(&text) {
                f.size = size;
            }
        }
    });
}

/// A compass word for an azimuth.
pub fn compass(azimuth_deg: f64) -> &'static str {
    const P: [&str; 16] = [
        "north",
        "north-north-east",
        "north-east",
        "east-north-east",
        "east",
        "east-south-east",
        "south-east",
        "south-south-east",
        "south",
        "south-south-west",
        "south-west",
        "west-south-west",
        "west",
        "west-north-west",
        "north-west",
        "north-north-west",
    ];
    P[((azimuth_deg.rem_euclid(360.0) / 22.5).round() as usize) % 16]
}

/// Where to aim, in words: "aim north-east, 20° up (read 043° on the
/// device)".
pub fn aim_words(aim: &Aim, declination_deg: f64) -> String {
    let tilt = if aim.inclination_deg.abs() < 8.0 {
        "level".to_string()
    } else if aim.inclination_deg > 80.0 {
        "straight up".to_string()
    } else if aim.inclination_deg < -80.0 {
        "straight down".to_string()
    } else if aim.inclination_deg > 0.0 {
        format!("{:.0}° up", aim.inclination_deg)
    } else {
        format!("{:.0}° down", -aim.inclination_deg)
    };
    format!(
        "aim {}, {tilt} (device {:03.0}° {:+.0}°)",
        compass(aim.azimuth_deg),
        (aim.azimuth_deg - declination_deg).rem_euclid(360.0),
        aim.inclination_deg
    )
}

/// Alarm, guidance or note.
pub fn severity(kind: FindingKind) -> (&'static str, Color32) {
    if kind.is_alarm() {
        ("ALARM", Color32::from_rgb(255, 90, 80))
    } else if kind.is_guidance() {
        ("guidance", Color32::from_rgb(250, 200, 80))
    } else {
        ("note", Color32::from_rgb(170, 180, 200))
    }
}

fn direction(aim: &Aim) -> [f64; 3] {
    let (a, i) = (
        aim.azimuth_deg.to_radians(),
        aim.inclination_deg.to_radians(),
    );
    [a.sin() * i.cos(), a.cos() * i.cos(), i.sin()]
}

/// The findings the warnings panel shows, alarms then guidance then notes,
/// each newest first.
pub fn shown_findings(app: &LiveApp) -> Vec<&Finding> {
    let scene = &app.scene;
    let mut f: Vec<&Finding> = match (app.state.all_findings, app.focus()) {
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
pub fn arrows(app: &LiveApp) -> Vec<Arrow> {
    let scene = &app.scene;
    let mut out = Vec::new();
    let next = app.focus().and_then(|f| aim_next(scene, &f));
    for f in shown_findings(app).into_iter().take(40) {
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
fn frame_finding(app: &mut LiveApp, f: &Finding) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |p: [f64; 3]| {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k] - 1.0);
            hi[k] = hi[k].max(p[k] + 1.0);
        }
    };
    for s in &f.stations {
        if let Some(p) = app.scene.station(s).and_then(|s| s.position) {
            add(p);
        }
    }
    if let (Some(aim), Some(p)) = (
        f.aim,
        f.stations
            .first()
            .and_then(|s| app.scene.station(s))
            .and_then(|s| s.position),
    ) {
        let d = direction(&aim);
        add([p[0] + 3.0 * d[0], p[1] + 3.0 * d[1], p[2] + 3.0 * d[2]]);
    }
    if lo[0].is_finite() {
        app.state.camera.fit(lo, hi);
    }
    if let Some(s) = f.stations.first() {
        app.state.selected = Some(s.clone());
    }
}

/// The warnings panel: the hint, then the findings near the focus station.
pub fn warnings_ui(app: &mut LiveApp, ui: &mut Ui) {
    let decl = app
        .scene
        .trip
        .as_ref()
        .map_or(0.0, |t| t.details.declination_deg);
    let Some(check) = app.scene.check.clone() else {
        ui.label("Checking the turtles…");
        return;
    };
    let focus = app.focus();
    ui.horizontal_wrapped(|ui| {
        ui.checkbox(&mut app.state.all_findings, "All stations");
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
        match aim_next(&app.scene, focus) {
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
    let shown: Vec<Finding> = shown_findings(app).into_iter().cloned().collect();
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
            frame_finding(app, f);
        }
    }
    if shown.len() > 60 {
        ui.label(format!("… and {} more", shown.len() - 60));
    }
}

fn shot_marks(s: &ShotView) -> String {
    let mut m = match &s.kind {
        ShotKind::Splay => "splay".to_string(),
        ShotKind::Leg(to) => format!("leg → {to}"),
        ShotKind::LegFrom(from) => format!("leg ← {from}"),
        ShotKind::Zero => "zero".to_string(),
    };
    if s.backsight {
        m.push_str(" back");
    }
    if let Some(r) = s.scan_run {
        m.push_str(&format!(" · scan {r}"));
    }
    if s.suspect {
        m.push_str(" · SUSPECT");
    }
    if s.deleted {
        m.push_str(" · deleted");
    }
    m
}

/// Draws `add` in a child `Ui` whose widget ids come from `key` alone.
///
/// egui numbers a widget by how many widgets its parent drew before it,
/// and `push_id` still mixes that count into the child's ids. In the side
/// panel that count moves whenever a device line, a finding or a shot row
/// comes or goes, and a click aimed at a widget whose id moved between two
/// frames is dropped (a tap is a press in one frame and a release in a
/// later one; a test's accessibility click lands one frame after the tree
/// it was aimed from) or, worse, lands on the widget that took the old id.
/// Every control a caver may tap while shots stream in is drawn in one of
/// these, keyed by what it acts on.
pub(crate) fn keyed<R>(
    ui: &mut Ui,
    key: impl std::hash::Hash + std::fmt::Debug,
    add: impl FnOnce(&mut Ui) -> R,
) -> R {
    ui.scope_builder(
        egui::UiBuilder::new().scope_id(egui::Id::unique(("hedgehog-keyed", key))),
        add,
    )
    .inner
}

/// Gives a widget a label screen readers (and egui_kittest) can find.
fn labelled(r: egui::Response, label: String) -> egui::Response {
    r.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, r.enabled(), &label));
    r
}

/// The shot table of the focus station, newest first.
pub fn shot_table_ui(app: &mut LiveApp, ui: &mut Ui) {
    let Some(focus) = app.focus() else {
        ui.label("No station yet");
        return;
    };
    let rows: Vec<ShotView> = app.scene.shots.get(&focus).cloned().unwrap_or_default();
    let editable = !app.read_only();
    ui.horizontal_wrapped(|ui| {
        ui.heading(format!("Station {focus}: {} shots", rows.len()));
        if app.state.selected.is_some() && ui.button("Follow current").clicked() {
            app.state.selected = None;
        }
    });
    ui.horizontal(|ui| {
        let l = ui.label("Move or leg to");
        ui.add(
            egui::TextEdit::singleline(&mut app.fields.target)
                .id(egui::Id::unique("hedgehog-field-target"))
                .desired_width(90.0),
        )
        .labelled_by(l.id);
        if ui
            .add_enabled(
                editable && app.scene.undoable > 0,
                egui::Button::new("Undo"),
            )
            .clicked()
        {
            app.send(Command::Undo);
        }
    });
    let target = app.fields.target.trim().to_string();
    let row_h = ui.spacing().interact_size.y + 4.0;
    let mut commands = Vec::new();
    // Both ways: a row with its buttons can be wider than the side panel,
    // and must scroll inside it rather than push the panel over the view.
    egui::ScrollArea::both()
        .id_salt("shots")
        .max_height(420.0)
        .auto_shrink([false, true])
        .show_rows(ui, row_h, rows.len(), |ui, range| {
            for s in &rows[range] {
                // Rows move down as shots arrive; each keeps its ids.
                keyed(ui, ("shot row", s.id.0), |ui| {
                    ui.horizontal(|ui| {
                        let mut text = RichText::new(format!(
                            "{:>5} {:>7.2} m {:>6.1}° {:>+6.1}°  {}",
                            s.id.0,
                            s.distance_m,
                            s.azimuth_deg,
                            s.inclination_deg,
                            shot_marks(s)
                        ))
                        .monospace();
                        if s.deleted {
                            text = text.strikethrough().color(Color32::from_gray(120));
                        } else if s.suspect {
                            text = text.color(Color32::from_rgb(250, 170, 80));
                        }
                        // The buttons first, so they stay in reach on a narrow
                        // screen; the reading after them scrolls if it must.
                        let id = s.id;
                        if s.deleted {
                            let r = ui.add_enabled(editable, egui::Button::new("Undelete"));
                            if labelled(r, format!("Undelete shot {}", id.0)).clicked() {
                                commands.push(Command::UndeleteShot(id));
                            }
                        } else {
                            let r = ui.add_enabled(editable, egui::Button::new("Delete"));
                            if labelled(r, format!("Delete shot {}", id.0)).clicked() {
                                commands.push(Command::DeleteShot(id));
                            }
                        }
                        let has_target = !target.is_empty();
                        let r = ui.add_enabled(editable && has_target, egui::Button::new("Move"));
                        if labelled(r, format!("Move shot {}", id.0)).clicked() {
                            commands.push(Command::MoveShots {
                                shots: vec![id],
                                station: target.clone(),
                            });
                        }
                        match s.kind {
                            ShotKind::Splay => {
                                let r = ui
                                    .add_enabled(editable && has_target, egui::Button::new("Leg"));
                                if labelled(r, format!("Mark shot {} as a leg", id.0)).clicked() {
                                    commands.push(Command::MarkLeg {
                                        shot: id,
                                        to: target.clone(),
                                    });
                                }
                            }
                            ShotKind::Leg(_) | ShotKind::LegFrom(_) => {
                                let r = ui.add_enabled(editable, egui::Button::new("Splay"));
                                if labelled(r, format!("Mark shot {} as a splay", id.0)).clicked() {
                                    commands.push(Command::MarkSplay(id));
                                }
                            }
                            ShotKind::Zero => {}
                        }
                        ui.label(text);
                    })
                });
            }
        });
    for c in commands {
        app.send(c);
    }
}

/// The station bar: trip, current station, next and new station, rename.
pub fn station_bar_ui(app: &mut LiveApp, ui: &mut Ui) {
    let editable = !app.read_only();
    ui.horizontal_wrapped(|ui| {
        let trip = app.scene.trip.clone();
        match &trip {
            Some(t) => {
                let mut chosen = None;
                egui::ComboBox::from_label("Trip")
                    .selected_text(&t.details.name)
                    .show_ui(ui, |ui| {
                        for name in &app.scene.trips {
                            if ui.selectable_label(*name == t.details.name, name).clicked() {
                                chosen = Some(name.clone());
                            }
                        }
                    });
                if let Some(name) = chosen {
                    app.send(Command::SelectTrip(name));
                }
                let d = &t.details;
                ui.label(format!(
                    "{}{}· declination {:+.1}°",
                    if d.date.is_empty() {
                        String::new()
                    } else {
                        format!("{} ", d.date)
                    },
                    if d.team.is_empty() {
                        String::new()
                    } else {
                        format!("team {} ", d.team)
                    },
                    d.declination_deg
                ));
                if editable
                    && !app.fields.trip_editing
                    && keyed(ui, "trip details", |ui| {
                        ui.button("Trip details…")
                            .on_hover_text("Name, team and declination (a reversible edit)")
                    })
                    .clicked()
                {
                    app.fields.trip_editing = true;
                    app.fields.trip_name = d.name.clone();
                    app.fields.trip_team = d.team.clone();
                    app.fields.trip_declination_deg = d.declination_deg;
                }
            }
            None => {
                ui.label("No trip yet");
            }
        }
        ui.separator();
        let current = app.scene.current_station.clone();
        ui.label(
            RichText::new(format!("At station {}", current.as_deref().unwrap_or("—")))
                .strong()
                .size(18.0),
        );
        // The field follows the model's suggestion until the surveyor types.
        if !app.fields.next_edited {
            app.fields.next_station = app.scene.next_station.clone();
        }
        let l = ui.label("Next station");
        let r = ui
            .add(
                egui::TextEdit::singleline(&mut app.fields.next_station)
                    .id(egui::Id::unique("hedgehog-field-next station"))
                    .desired_width(70.0),
            )
            .labelled_by(l.id);
        if r.changed() {
            app.fields.next_edited = !app.fields.next_station.trim().is_empty();
        }
        let next = app.fields.next_station.trim().to_string();
        // The buttons before this one come and go; each keeps its id.
        if keyed(ui, "new station", |ui| {
            ui.add_enabled(
                editable && !next.is_empty(),
                egui::Button::new("New station"),
            )
            .on_hover_text("Make the next station current: new shots start there")
        })
        .clicked()
        {
            app.send(Command::SetCurrentStation(next));
            app.fields.next_edited = false;
            app.state.selected = None;
        }
        // Any station of the cave: the trip's own first, then those of
        // earlier trips (day 2 starts where day 1 stopped).
        if editable {
            keyed(ui, "stand at menu", |ui| {
                ui.menu_button("Stand at…", |ui| {
                    stand_at_menu_ui(app, ui, current.as_deref())
                })
            });
        }
        if let Some(focus) = app.focus() {
            if Some(&focus) != current.as_ref()
                && keyed(ui, ("stand at", &focus), |ui| {
                    ui.add_enabled(editable, egui::Button::new(format!("Stand at {focus}")))
                })
                .clicked()
            {
                app.send(Command::SetCurrentStation(focus.clone()));
                app.state.selected = None;
            }
            let l = ui.label(format!("Rename {focus} to"));
            ui.add(
                egui::TextEdit::singleline(&mut app.fields.rename)
                    .id(egui::Id::unique("hedgehog-field-rename"))
                    .desired_width(70.0),
            )
            .labelled_by(l.id);
            let name = app.fields.rename.trim().to_string();
            if keyed(ui, ("rename", &focus), |ui| {
                ui.add_enabled(editable && !name.is_empty(), egui::Button::new("Rename"))
            })
            .clicked()
            {
                app.send(Command::RenameStation {
                    station: focus.clone(),
                    name: name.clone(),
                });
                if app.state.selected.as_ref() == Some(&focus) {
                    app.state.selected = Some(name);
                }
                app.fields.rename.clear();
            }
        }
    });
}

/// The *Stand at…* menu: every station of the cave, the trip's own first.
fn stand_at_menu_ui(app: &mut LiveApp, ui: &mut Ui, current: Option<&str>) {
    let (own, earlier): (Vec<&StationView>, Vec<&StationView>) =
        app.scene.stations.iter().partition(|s| s.in_trip);
    let mut chosen = None;
    egui::ScrollArea::vertical()
        .max_height(360.0)
        .show(ui, |ui| {
            for (title, list) in [("This trip", &own), ("Earlier trips", &earlier)] {
                if list.is_empty() {
                    continue;
                }
                ui.label(RichText::new(title).small().strong());
                for s in list.iter() {
                    let here = Some(s.name.as_str()) == current;
                    let text = format!(
                        "{}{} · {} splays",
                        s.name,
                        if here { " (here)" } else { "" },
                        s.splays
                    );
                    let r = keyed(ui, ("stand at item", &s.name), |ui| {
                        ui.add_enabled(!here, egui::Button::new(text))
                    });
                    if labelled(r, format!("Stand at {}", s.name)).clicked() {
                        chosen = Some(s.name.clone());
                    }
                }
            }
        });
    if let Some(name) = chosen {
        app.send(Command::SetCurrentStation(name));
        app.state.selected = None;
        ui.close();
    }
}

/// The trip details editor (under the station bar while open).
pub fn trip_details_ui(app: &mut LiveApp, ui: &mut Ui) {
    if !app.fields.trip_editing || app.read_only() || app.scene.trip.is_none() {
        return;
    }
    ui.horizontal_wrapped(|ui| {
        let l = ui.label("Trip name");
        ui.add(
            egui::TextEdit::singleline(&mut app.fields.trip_name)
                .id(egui::Id::unique("hedgehog-field-trip name"))
                .desired_width(140.0),
        )
        .labelled_by(l.id);
        let l = ui.label("Team");
        ui.add(
            egui::TextEdit::singleline(&mut app.fields.trip_team)
                .id(egui::Id::unique("hedgehog-field-trip team"))
                .desired_width(200.0),
        )
        .labelled_by(l.id);
        let l = ui.label("Declination");
        ui.add(
            egui::DragValue::new(&mut app.fields.trip_declination_deg)
                .range(-180.0..=180.0)
                .speed(0.05)
                .suffix("° E"),
        )
        .labelled_by(l.id);
        let name = app.fields.trip_name.trim().to_string();
        if ui
            .add_enabled(!name.is_empty(), egui::Button::new("Apply trip details"))
            .clicked()
        {
            app.send(Command::SetTripDetails {
                name,
                team: app.fields.trip_team.trim().to_string(),
                declination_deg: app.fields.trip_declination_deg,
            });
            app.fields.trip_editing = false;
        }
        if ui.button("Cancel").clicked() {
            app.fields.trip_editing = false;
        }
    });
}

/// The device panel: connection, rate, laser, shot, scan.
pub fn device_panel_ui(app: &mut LiveApp, ui: &mut Ui) {
    let now = std::time::Instant::now();
    if app.devices.is_empty() {
        ui.label(if app.read_only() {
            "Watching a log another logger writes: its device is with that logger."
        } else {
            "No device in this window."
        });
    }
    let mut commands = Vec::new();
    let read_only = app.read_only();
    for (k, (d, _)) in app.devices.iter().enumerate() {
        keyed(ui, ("device", &d.name), |ui| {
            ui.label(
                RichText::new(format!(
                    "{} on {}: {}",
                    d.model,
                    d.name,
                    if d.connected {
                        "connected"
                    } else if d.reconnecting.is_some() {
                        "reconnecting"
                    } else {
                        "connecting"
                    }
                ))
                .strong()
                .color(if d.connected {
                    Color32::from_rgb(110, 220, 140)
                } else {
                    Color32::from_rgb(250, 200, 80)
                }),
            );
            if let Some(r) = &d.reconnecting {
                ui.label(r);
            }
            if let Some(f) = &d.firmware {
                ui.label(format!(
                    "firmware {f}{}{}",
                    d.serial.map_or(String::new(), |n| format!(", serial {n}")),
                    d.status_word
                        .as_ref()
                        .map_or(String::new(), |s| format!(", {s}"))
                ));
            }
            let last = d.arrivals.back().map_or("no shot yet".to_string(), |t| {
                format!(
                    "last shot {:.0} s ago",
                    now.duration_since(*t).as_secs_f64()
                )
            });
            ui.label(format!(
                "{} shots · {last} · {} shots/min",
                d.shots,
                d.shots_per_minute(now)
            ));
            // The lines above come and go (reconnecting, firmware).
            keyed(ui, ("device commands", &d.name), |ui| {
                ui.horizontal_wrapped(|ui| {
                    for (label, c) in [
                        ("Laser on", DeviceCommand::LaserOn),
                        ("Laser off", DeviceCommand::LaserOff),
                        ("Take a shot", DeviceCommand::TakeShot),
                    ] {
                        if ui
                            .add_enabled(d.connected, egui::Button::new(label))
                            .clicked()
                        {
                            commands.push((k, c));
                        }
                    }
                })
            });
            // A scan no one opened, recognised from the stream, while it
            // lasts: its resting spots make no legs, unless the surveyor
            // says otherwise.
            keyed(ui, ("recognised scan", &d.name), |ui| {
                if let Some(first) = d.recognised_scan {
                    ui.label(
                        RichText::new(format!(
                            "Scan recognised since shot {first}: where the device rests, no leg is made"
                        ))
                        .color(Color32::from_rgb(140, 190, 250)),
                    );
                    if ui
                        .add_enabled(
                            !read_only,
                            egui::Button::new("Not a scan: its last rest is a leg"),
                        )
                        .on_hover_text(
                            "This is a leg after all / this run was not a scan: the last resting run becomes a leg, and agreeing shots make legs until this sweep ends",
                        )
                        .clicked()
                    {
                        commands.push((k, DeviceCommand::NotAScan));
                    }
                }
            });
            for m in &d.messages {
                ui.label(RichText::new(m).small());
            }
        });
    }
    for (k, c) in commands {
        if let Some((d, tx)) = app.devices.get_mut(k) {
            let _ = tx.send(c);
            match c {
                DeviceCommand::LaserOn => d.laser = Some(true),
                DeviceCommand::LaserOff => d.laser = Some(false),
                DeviceCommand::TakeShot => {}
                DeviceCommand::NotAScan => d.recognised_scan = None,
            }
        }
    }
    ui.separator();
    // The device lines above come and go as shots arrive; the scan
    // buttons keep their ids all the same (see `keyed`).
    keyed(ui, "scan", |ui| scan_ui(app, ui));
}

/// Start/stop a scan run, optionally driven.
fn scan_ui(app: &mut LiveApp, ui: &mut Ui) {
    let editable = !app.read_only() && app.scene.trip.is_some();
    match app.scene.scan {
        Some((run, drive)) => {
            ui.label(
                RichText::new(format!(
                    "Scan run {run} open{}: every shot is a splay",
                    drive.map_or(String::new(), |ms| format!(
                        ", a shot every {:.1} s",
                        ms as f64 / 1000.0
                    ))
                ))
                .strong()
                .color(Color32::from_rgb(120, 200, 255)),
            );
            if ui
                .add_enabled(editable, egui::Button::new("Stop scan"))
                .clicked()
            {
                app.send(Command::StopScan);
            }
        }
        None => {
            ui.horizontal_wrapped(|ui| {
                if ui
                    .add_enabled(editable, egui::Button::new("Start scan"))
                    .clicked()
                {
                    let drive_ms = app
                        .state
                        .drive_scan
                        .then(|| (app.state.drive_interval_s.clamp(0.3, 60.0) * 1000.0) as u32);
                    app.send(Command::StartScan { drive_ms });
                }
                ui.checkbox(&mut app.state.drive_scan, "Drive: a shot every")
                    .on_hover_text("X310 firmware 2.3 or later, DistoX-BLE");
                let r = ui.add(
                    egui::DragValue::new(&mut app.state.drive_interval_s)
                        .range(0.3..=60.0)
                        .speed(0.1)
                        .suffix(" s"),
                );
                labelled(r, "Seconds between driven shots".into());
            });
        }
    }
}

/// The menu: export, view scale.
pub fn menu_bar_ui(app: &mut LiveApp, ui: &mut Ui) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("Export", |ui| {
            let folder = super::model::export_dir(&app.scene.db);
            ui.label(RichText::new(format!("into {}", folder.display())).small());
            let enabled = app.scene.trip.is_some();
            for (scope, day) in [("trip", false), ("day", true)] {
                ui.menu_button(format!("This {scope}"), |ui| {
                    for f in crate::export::Format::ALL {
                        let b = ui
                            .add_enabled(enabled, egui::Button::new(f.name()))
                            .on_disabled_hover_text("no trip yet");
                        if b.clicked() {
                            app.send(Command::Export { format: f, day });
                            ui.close();
                        }
                    }
                });
            }
        });
        ui.menu_button("View", |ui| {
            if ui.button("Larger text").clicked() {
                app.state.zoom = (app.state.zoom + 0.25).min(3.0);
            }
            if ui.button("Smaller text").clicked() {
                app.state.zoom = (app.state.zoom - 0.25).max(0.75);
            }
        });
        ui.label(RichText::new(app.db_line()).small());
    });
}

/// The red banner over the 3D view while a device is not logging for good
/// (the station log failed): the caver must not believe the shots go in.
pub fn not_logging_ui(app: &mut LiveApp, ui: &mut Ui) {
    for (d, _) in &app.devices {
        let Some(why) = &d.stopped else { continue };
        egui::Frame::new()
            .fill(Color32::from_rgb(150, 20, 20))
            .inner_margin(8.0)
            .show(ui, |ui| {
                ui.set_width(ui.available_width());
                ui.label(
                    RichText::new(format!("{}: {why}", d.name))
                        .strong()
                        .size(18.0)
                        .color(Color32::WHITE),
                );
            });
    }
}

/// Buttons over the 3D view: fit the trip or the cave, plan, profile,
/// from the station. *Fit cave* shows only when the cave is more than the
/// trip, so every button is keyed (its id does not move with it).
pub fn view_buttons_ui(app: &mut LiveApp, ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
        let bounds = app.scene.geometry.bounds;
        let trip_bounds = app.scene.geometry.trip_bounds.or(bounds);
        if keyed(ui, "fit trip", |ui| {
            ui.button("Fit trip")
                .on_hover_text("Frame the trip in view")
        })
        .clicked()
            && let Some((lo, hi)) = trip_bounds
        {
            app.state.camera.fit(lo, hi);
            app.state.framed = false;
        }
        if app.scene.stations.iter().any(|s| !s.in_trip)
            && keyed(ui, "fit cave", |ui| {
                ui.button("Fit cave")
                    .on_hover_text("Frame every trip of the cave")
            })
            .clicked()
            && let Some((lo, hi)) = bounds
        {
            app.state.camera.fit(lo, hi);
            app.state.framed = true;
        }
        if keyed(ui, "plan", |ui| ui.button("Plan")).clicked() {
            app.state.camera.top();
        }
        if keyed(ui, "profile", |ui| ui.button("Profile")).clicked() {
            app.state.camera.side(bounds);
        }
        let at = app
            .focus()
            .and_then(|f| app.scene.station(&f))
            .and_then(|s| s.position);
        if keyed(ui, "look from", |ui| {
            ui.add_enabled(at.is_some(), egui::Button::new("Look from the station"))
        })
        .clicked()
            && let Some(p) = at
        {
            app.state.camera.look_from(p);
        }
        ui.label(
            RichText::new(format!(
                "{} stations ({} in the cave) · {} shots",
                app.scene.stations.iter().filter(|s| s.in_trip).count(),
                app.scene.stations.len(),
                app.scene.shot_count
            ))
            .small(),
        );
    });
}

/// The bottom line: the newest message, or what is wrong.
pub fn status_line_ui(app: &mut LiveApp, ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
        if let Some(e) = &app.scene.error {
            ui.label(RichText::new(e).color(Color32::from_rgb(250, 200, 80)));
        }
        if let Some((ok, m)) = &app.message {
            ui.label(RichText::new(m).color(if *ok {
                Color32::from_gray(220)
            } else {
                Color32::from_rgb(255, 110, 100)
            }));
        }
    });
}
