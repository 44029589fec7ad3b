//! The window's bars: the menu (export, view scale), the not-logging
//! banner, the buttons over the 3D view, the big status line over it (at a
//! station of a split, the nearest station across the gap: [`split_gap`];
//! a tap frames the two), and the line at the bottom with the trip's last
//! edit, *Undo*, *Redo* and the history of its edits (and their keys,
//! [`undo_keys`]).

use egui::{Color32, RichText, Ui};

use super::words::severity;
use super::{Action, Panels, ZoomTo, keyed};
use crate::geometry::checks::{Aim, Finding, FindingKind};
use crate::live::commands::LiveCommand;
use crate::live::scene::{Scene, TurtleStatus};

/// The menu: export, reconstruct, view scale; and where the log is
/// (`db_line`).
pub fn menu_bar_ui(p: &mut Panels<'_>, ui: &mut Ui, db_line: &str) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("Export", |ui| {
            let folder = crate::live::export_dir(&p.scene.db);
            ui.label(RichText::new(format!("into {}", folder.display())).small());
            let enabled = p.scene.trip.is_some();
            for (scope, day) in [("trip", false), ("day", true)] {
                ui.menu_button(format!("This {scope}"), |ui| {
                    for f in crate::export::Format::ALL {
                        let b = ui
                            .add_enabled(enabled, egui::Button::new(f.name()))
                            .on_disabled_hover_text("no trip yet");
                        if b.clicked() {
                            p.send(LiveCommand::Export { format: f, day });
                            ui.close();
                        }
                    }
                });
            }
        });
        super::reconstruct_menu_ui(p, ui);
        ui.menu_button("View", |ui| {
            if ui.button("Larger text").clicked() {
                p.state.zoom = (p.state.zoom + 0.25).min(3.0);
            }
            if ui.button("Smaller text").clicked() {
                p.state.zoom = (p.state.zoom - 0.25).max(0.75);
            }
        });
        if let Some(t) = p.scene.trip.as_ref() {
            let d = &t.details;
            if !p.read_only
                && !p.fields.trip_editing
                && keyed(ui, "trip details", |ui| {
                    ui.button("Trip details…")
                        .on_hover_text("Name, team and declination (a reversible edit)")
                })
                .clicked()
            {
                p.fields.trip_editing = true;
                p.fields.trip_name = d.name.clone();
                p.fields.trip_team = d.team.clone();
                p.fields.trip_declination_deg = d.declination_deg;
            }
            let mut said: Vec<String> = Vec::new();
            if !d.date.is_empty() {
                said.push(d.date.clone());
            }
            if !d.team.is_empty() {
                said.push(format!("team {}", d.team));
            }
            said.push(format!("declination {:+.1}°", d.declination_deg));
            ui.label(said.join(" · "));
        }
        ui.add(egui::Label::new(RichText::new(db_line).small()).truncate());
    });
}

/// The red banner over the 3D view while a device is not logging for good
/// (the station log failed): the caver must not believe the shots go in.
pub fn not_logging_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    for d in p.devices {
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
pub fn view_buttons_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
        let bounds = p.scene.geometry.bounds;
        if keyed(ui, "fit trip", |ui| {
            ui.button("Fit trip")
                .on_hover_text("Frame the trip in view")
        })
        .clicked()
        {
            p.actions.push(Action::Frame(ZoomTo::Trip));
            p.state.framed = false;
        }
        if p.scene.stations.iter().any(|s| !s.in_trip)
            && keyed(ui, "fit cave", |ui| {
                ui.button("Fit cave")
                    .on_hover_text("Frame every trip of the cave")
            })
            .clicked()
        {
            p.actions.push(Action::Frame(ZoomTo::Cave));
            p.state.framed = true;
        }
        if keyed(ui, "plan", |ui| ui.button("Plan")).clicked() {
            p.state.camera.top();
        }
        if keyed(ui, "profile", |ui| ui.button("Profile")).clicked() {
            p.state.camera.side(bounds);
        }
        let at = p
            .focus()
            .and_then(|f| p.scene.station(&f))
            .and_then(|s| s.position);
        if keyed(ui, "look from", |ui| {
            ui.add_enabled(at.is_some(), egui::Button::new("Look from the station"))
        })
        .clicked()
            && let Some(at) = at
        {
            p.state.camera.look_from(at);
        }
    });
}

/// What the status line over the 3D view says about a station, and its
/// colour: "station 6 · 142 splays · ALARM isolated", "station 4 · 310
/// splays · overlaps 3 and 5 · OK".
pub fn station_status(scene: &Scene, station: &str) -> (String, Color32) {
    let Some(s) = scene.station(station) else {
        return (format!("station {station}"), Color32::from_gray(220));
    };
    let mut text = format!("station {} · {} splays", s.name, s.splays);
    let amber = Color32::from_rgb(250, 200, 80);
    let check = match (&scene.check, s.status) {
        (_, TurtleStatus::Bare) => return (text + " · no turtle yet", amber),
        (_, TurtleStatus::OutOfScope) => {
            return (
                text + " · not in this trip's check",
                Color32::from_gray(170),
            );
        }
        (None, _) | (_, TurtleStatus::Unchecked) => {
            return (text + " · checking…", Color32::from_rgb(140, 180, 240));
        }
        (Some(c), _) => c,
    };
    let mut alarms: Vec<String> = Vec::new();
    let decl = scene
        .trip
        .as_ref()
        .map_or(0.0, |t| t.details.declination_deg);
    for f in &check.report.findings {
        let here = if f.kind == FindingKind::Split {
            f.stations.iter().any(|n| n == station)
        } else {
            f.stations.first().is_some_and(|n| n == station)
        };
        let word = match (f.kind, split_gap(scene, f, station)) {
            (FindingKind::Split, Some(g)) => format!("split: {}", g.words(decl)),
            _ => f.kind.to_string(),
        };
        if here && f.kind.is_alarm() && !alarms.contains(&word) {
            alarms.push(word);
        }
    }
    if !alarms.is_empty() {
        text.push_str(&format!(" · ALARM {}", alarms.join(", ")));
        return (text, severity(FindingKind::Isolated).1);
    }
    let mut with: Vec<&str> = check
        .report
        .overlaps
        .iter()
        .filter_map(|(a, b, _)| {
            if a == station {
                Some(b.as_str())
            } else if b == station {
                Some(a.as_str())
            } else {
                None
            }
        })
        .collect();
    with.sort_unstable();
    with.dedup();
    text.push_str(" · ");
    text.push_str(&match with.as_slice() {
        [] => "overlaps none".to_string(),
        [one] => format!("overlaps {one}"),
        [rest @ .., last] if rest.len() < 4 => format!("overlaps {} and {last}", rest.join(", ")),
        [first @ .., _] => format!(
            "overlaps {} and {} more",
            first[..3].join(", "),
            with.len() - 3
        ),
    });
    if s.status == TurtleStatus::Sparse {
        text.push_str(" · too few splays");
        return (text, amber);
    }
    text.push_str(" · OK");
    (text, Color32::from_rgb(110, 220, 140))
}

/// Where a station of a split stands: which piece of the turtles it is
/// in, and the nearest station of another piece, how far and where to aim
/// at it.
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    /// Its piece (from 0), of the finding's pieces.
    pub piece: usize,
    /// How many pieces the turtles fall into.
    pub pieces: usize,
    /// How many stations its piece has.
    pub size: usize,
    /// Its piece's first station.
    pub first: String,
    /// The nearest station of another piece.
    pub across: String,
    /// How far that is, metres.
    pub distance_m: f64,
    /// Where to aim at it from the station (grid azimuth).
    pub aim: Aim,
}

impl Gap {
    /// "piece 1 of 2 (3 stations from A0); 22.0 m to B0, aim 090° +0°",
    /// the aim as the device reads it (`declination_deg` taken off).
    pub fn words(&self, declination_deg: f64) -> String {
        format!(
            "piece {} of {} ({} station{} from {}); {:.1} m to {}, aim {:03.0}° {:+.0}°",
            self.piece + 1,
            self.pieces,
            self.size,
            if self.size == 1 { "" } else { "s" },
            self.first,
            self.distance_m,
            self.across,
            (self.aim.azimuth_deg - declination_deg).rem_euclid(360.0),
            self.aim.inclination_deg
        )
    }
}

/// The gap a split finding `f` leaves at `station` (none: not a split of
/// it, or no placed station of another piece). The finding's pieces are of
/// one piece of the leg network, so their positions relate.
pub fn split_gap(scene: &Scene, f: &Finding, station: &str) -> Option<Gap> {
    if f.kind != FindingKind::Split {
        return None;
    }
    let piece = f
        .pieces
        .iter()
        .position(|p| p.iter().any(|s| s == station))?;
    let at = scene.station(station)?.position?;
    let (distance_m, across, to) = f
        .pieces
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != piece)
        .flat_map(|(_, p)| p.iter())
        .filter_map(|s| {
            let q = scene.station(s)?.position?;
            let d = (0..3).map(|k| (q[k] - at[k]).powi(2)).sum::<f64>().sqrt();
            Some((d, s, q))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(b.1)))?;
    let own = &f.pieces[piece];
    Some(Gap {
        piece,
        pieces: f.pieces.len(),
        size: own.len(),
        first: own.first()?.clone(),
        across: across.clone(),
        distance_m,
        aim: Aim::along(glam::DVec3::from_array(to) - glam::DVec3::from_array(at)),
    })
}

/// The two stations across the gap at `station`, if it is in a split: what
/// a tap on the status line frames.
fn gap_box(scene: &Scene, station: &str) -> Option<([f64; 3], [f64; 3])> {
    let check = scene.check.as_ref()?;
    let gap = check
        .report
        .findings
        .iter()
        .find_map(|f| split_gap(scene, f, station))?;
    let a = scene.station(station)?.position?;
    let b = scene.station(&gap.across)?.position?;
    let lo = [0, 1, 2].map(|k| a[k].min(b[k]) - 2.0);
    let hi = [0, 1, 2].map(|k| a[k].max(b[k]) + 2.0);
    Some((lo, hi))
}

/// The status line at the top of the 3D view, big: the station in view,
/// its splays, and its alarms or its overlaps. At a station of a split it
/// names the station across the gap; a tap frames the two.
pub fn view_status_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let focus = p.focus();
    let (text, color) = match &focus {
        Some(f) => station_status(p.scene, f),
        None => ("no station yet".to_string(), Color32::from_gray(200)),
    };
    let size = ui.style().text_styles[&egui::TextStyle::Heading].size * 1.2;
    let gap = focus.as_deref().and_then(|f| gap_box(p.scene, f));
    let label = egui::Label::new(RichText::new(text).size(size).strong().color(color)).truncate();
    let r = keyed(ui, "view status", |ui| {
        ui.add(if gap.is_some() {
            label.sense(egui::Sense::click())
        } else {
            label
        })
    });
    if let Some((lo, hi)) = gap {
        let r = r.on_hover_text("Frame the two stations across the gap");
        if r.clicked() {
            p.actions.push(Action::Frame(ZoomTo::Box(lo, hi)));
            p.state.framed = true;
        }
    }
}

/// The last edit of the trip, whoever made it, with *Undo*, *Redo* and the
/// trip's history of edits (newest first).
fn edits_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let h = p.scene.edits.clone();
    if let Some(last) = h.last() {
        ui.label(
            RichText::new(format!(
                "· last edit: {}{}",
                last.words,
                if last.undone { " (undone)" } else { "" }
            ))
            .small(),
        );
    }
    if p.read_only || p.scene.trip.is_none() {
        return;
    }
    let undo = h.undo.and_then(|id| h.row(id));
    let r = keyed(ui, "undo", |ui| {
        ui.add_enabled(undo.is_some(), egui::Button::new("Undo"))
            .on_hover_text(match undo {
                Some(u) => format!("Undo {} (Ctrl+Z)", u.words),
                None => "Nothing to undo".into(),
            })
    });
    if r.clicked()
        && let Some(u) = undo
    {
        p.send(LiveCommand::Undo(u.id));
    }
    let redo = h.redo.and_then(|id| h.row(id));
    if let Some(r) = redo {
        let b = keyed(ui, "redo", |ui| {
            ui.button("Redo")
                .on_hover_text(format!("Redo {} (Ctrl+Shift+Z)", r.words))
        });
        if b.clicked() {
            p.send(LiveCommand::Redo(r.id));
        }
    }
    if !h.rows.is_empty() {
        keyed(ui, "edit history", |ui| {
            ui.menu_button("History…", |ui| {
                ui.label(
                    RichText::new("The trip's edits, newest first")
                        .small()
                        .strong(),
                );
                egui::ScrollArea::vertical()
                    .id_salt("edit history")
                    .max_height(360.0)
                    .show(ui, |ui| {
                        for r in &h.rows {
                            let time = r.at.get(11..19).unwrap_or(&r.at);
                            let mut text = RichText::new(format!(
                                "{time} · edit {} · {}{}",
                                r.id.0,
                                r.words,
                                if r.undone { " (undone)" } else { "" }
                            ));
                            if r.undone {
                                text = text.weak();
                            }
                            ui.label(text);
                        }
                    });
            })
        });
    }
}

/// Ctrl+Z undoes the trip's newest edit, Ctrl+Shift+Z takes back the
/// newest undo (while no text field has the keyboard: there Ctrl+Z is the
/// field's own).
pub fn undo_keys(p: &mut Panels<'_>, ctx: &egui::Context) {
    if p.read_only || ctx.egui_wants_keyboard_input() {
        return;
    }
    use egui::{Key, KeyboardShortcut, Modifiers};
    let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
    if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
        if let Some(id) = p.scene.edits.redo {
            p.send(LiveCommand::Redo(id));
        }
    } else if ctx.input_mut(|i| i.consume_shortcut(&undo))
        && let Some(id) = p.scene.edits.undo
    {
        p.send(LiveCommand::Undo(id));
    }
}

/// The bottom line: the trip's size, the devices' state, the newest
/// message from the model (done or failed), or what is wrong with the log.
pub fn status_line_ui(p: &mut Panels<'_>, message: Option<&(bool, String)>, ui: &mut Ui) {
    let scene = p.scene;
    ui.horizontal_wrapped(|ui| {
        ui.label(
            RichText::new(format!(
                "{} stations ({} in the cave) · {} shots",
                scene.stations.iter().filter(|s| s.in_trip).count(),
                scene.stations.len(),
                scene.shot_count
            ))
            .small(),
        );
        for d in p.devices {
            ui.label(
                RichText::new(format!("· {} {} {}", d.model, d.name, d.connection_word())).small(),
            );
        }
        edits_ui(p, ui);
        if let Some(e) = &scene.error {
            ui.label(RichText::new(e).color(Color32::from_rgb(250, 200, 80)));
        }
        if let Some((ok, m)) = message {
            ui.label(RichText::new(m).color(if *ok {
                Color32::from_gray(220)
            } else {
                Color32::from_rgb(255, 110, 100)
            }));
        }
    });
}
