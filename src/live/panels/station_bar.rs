//! The station bar: the trip, the current station, the next station's
//! name and *New station*, *Stand at…* (a typed name, the nearest stations
//! first), and the menu of the station in view (*Rename*, *Join into*);
//! and the trip details editor under it. Every station name is typed with
//! completion (`super::find`).

use egui::{RichText, Ui};

use super::find::{stand_at_list_ui, station_field_ui};
use super::{Panels, flow_ui, keyed, labelled};
use crate::live::commands::LiveCommand;

/// The station bar's groups, each kept whole on one line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Group {
    /// The trip chooser.
    Trip,
    /// The current station.
    Here,
    /// The next station's name and *New station*.
    Next,
    /// *Name next leg* (and *Number it* while one is named).
    NameNext,
    /// *Stand at…* and *Stand at* the station in view.
    StandAt,
    /// The menu of the station in view: *Rename*, *Join into*.
    Station,
}

/// The station bar: trip, current station, next and new station, stand
/// at, the station in view's menu. Its groups flow onto as many lines as the window's width
/// needs, each group whole (a label never parts from its field).
pub fn station_bar_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    use Group::*;
    // Said once, before the groups: the field follows the model's
    // suggestion until the surveyor types.
    if !p.fields.next_edited {
        p.fields.next_station = p.scene.next_station.clone();
    }
    flow_ui(
        ui,
        "station bar",
        &[Trip, Here, Next, NameNext, StandAt, Station],
        |ui, g| group_ui(p, ui, g),
    );
}

fn group_ui(p: &mut Panels<'_>, ui: &mut Ui, g: Group) {
    let editable = !p.read_only;
    let current = p.scene.current_station.clone();
    match g {
        Group::Trip => match p.scene.trip.clone() {
            Some(t) => {
                let mut chosen = None;
                egui::ComboBox::from_label("Trip")
                    .selected_text(&t.details.name)
                    .show_ui(ui, |ui| {
                        for name in &p.scene.trips {
                            if ui.selectable_label(*name == t.details.name, name).clicked() {
                                chosen = Some(name.clone());
                            }
                        }
                    });
                if let Some(name) = chosen {
                    p.send(LiveCommand::SelectTrip(name));
                }
            }
            None => {
                ui.label("No trip yet");
            }
        },
        Group::Here => {
            ui.label(
                RichText::new(format!("At station {}", current.as_deref().unwrap_or("—")))
                    .strong()
                    .size(ui.style().text_styles[&egui::TextStyle::Heading].size),
            );
        }
        Group::Next => {
            let l = ui.label("Next station");
            let (r, taken) = station_field_ui(
                ui,
                p.scene,
                "next station",
                &mut p.fields.next_station,
                70.0,
            );
            let r = r.labelled_by(l.id);
            if r.changed() || taken {
                p.fields.next_edited = !p.fields.next_station.trim().is_empty();
            }
            let next = p.fields.next_station.trim().to_string();
            if keyed(ui, "new station", |ui| {
                ui.add_enabled(
                    editable && !next.is_empty(),
                    egui::Button::new("New station"),
                )
                .on_hover_text("Make the next station current: new shots start there")
            })
            .clicked()
            {
                p.send(LiveCommand::SetCurrentStation(next));
                p.fields.next_edited = false;
                p.state.selected = None;
            }
        }
        Group::NameNext => {
            // The name the next leg's new station gets: the daemon reads it
            // from the log (a reversible edit, undone by *Undo*).
            let next = p.fields.next_station.trim().to_string();
            let named = p.scene.named_next.clone();
            let trip = p.scene.trip.is_some();
            if keyed(ui, "name next", |ui| {
                ui.add_enabled(
                    editable && trip && !next.is_empty() && named.as_deref() != Some(next.as_str()),
                    egui::Button::new("Name next leg"),
                )
                .on_hover_text("The next leg shot from here reaches the station of this name")
            })
            .clicked()
            {
                p.send(LiveCommand::SetNextStation(Some(next)));
                p.fields.next_edited = false;
            }
            if let Some(n) = &named
                && keyed(ui, "number next", |ui| {
                    ui.add_enabled(editable, egui::Button::new("Number it"))
                        .on_hover_text(format!(
                            "The next leg reaches {n} (named); number its station instead"
                        ))
                })
                .clicked()
            {
                p.send(LiveCommand::SetNextStation(None));
                p.fields.next_edited = false;
            }
        }
        Group::StandAt => {
            // Any station of the cave: the trip's own first, then those of
            // earlier trips (day 2 starts where day 1 stopped).
            if editable {
                keyed(ui, "stand at menu", |ui| {
                    ui.menu_button("Stand at…", |ui| {
                        stand_at_menu_ui(p, ui, current.as_deref())
                    })
                });
            }
            if let Some(focus) = p.focus()
                && Some(&focus) != current.as_ref()
                && keyed(ui, ("stand at", &focus), |ui| {
                    ui.add_enabled(editable, egui::Button::new(format!("Stand at {focus}")))
                })
                .clicked()
            {
                p.send(LiveCommand::SetCurrentStation(focus.clone()));
                p.state.selected = None;
            }
        }
        Group::Station => {
            let Some(focus) = p.focus() else { return };
            if editable {
                // Beside *Stand at* the station (shown while it is not the
                // current one) the menu needs no name of its own: "…".
                let named = Some(&focus) == p.scene.current_station.as_ref();
                let text = if named {
                    format!("{focus} …")
                } else {
                    "…".to_string()
                };
                let r = keyed(ui, ("station menu", &focus), |ui| {
                    ui.menu_button(text, |ui| station_menu_ui(p, ui, &focus))
                        .response
                });
                labelled(r, format!("Station {focus}…"))
                    .on_hover_text(format!("Rename {focus}, or join it into another station"));
            }
        }
    }
}

/// The *Stand at…* menu: a name typed with completion, the stations
/// nearest the caver first (with their distance), then the trip's, then
/// the rest of the cave; a name the cave lacks offered as new.
fn stand_at_menu_ui(p: &mut Panels<'_>, ui: &mut Ui, current: Option<&str>) {
    let chosen = stand_at_list_ui(ui, p.scene, &mut p.fields.stand_at, current);
    if let Some(name) = chosen {
        p.send(LiveCommand::SetCurrentStation(name));
        p.state.selected = None;
        p.fields.stand_at.clear();
        ui.close();
    }
}

/// The menu of the station in view: rename it, or join it into another
/// station of the cave (two names for one point); both names typed with
/// completion.
fn station_menu_ui(p: &mut Panels<'_>, ui: &mut Ui, focus: &str) {
    ui.set_min_width(280.0);
    let l = ui.label(format!("Rename {focus} to"));
    ui.horizontal(|ui| {
        let (r, _) = station_field_ui(ui, p.scene, "rename", &mut p.fields.rename, 120.0);
        r.labelled_by(l.id);
        let name = p.fields.rename.trim().to_string();
        let taken = p.scene.station(&name).is_some();
        let b = keyed(ui, ("rename", focus), |ui| {
            ui.add_enabled(!name.is_empty() && !taken, egui::Button::new("Rename"))
        });
        if b.clicked() {
            p.send(LiveCommand::RenameStation {
                station: focus.to_string(),
                name: name.clone(),
            });
            if p.state.selected.as_deref() == Some(focus) {
                p.state.selected = Some(name);
            }
            p.fields.rename.clear();
            ui.close();
        }
    });
    let name = p.fields.rename.trim();
    if !name.is_empty() && p.scene.station(name).is_some() {
        ui.label(
            RichText::new(format!(
                "{name} is a station of the cave: join into it instead"
            ))
            .small(),
        );
    }
    ui.separator();
    let l = ui.label(format!("Join {focus} into"));
    ui.horizontal(|ui| {
        let (r, _) = station_field_ui(ui, p.scene, "join", &mut p.fields.join, 120.0);
        r.labelled_by(l.id);
        let into = p.fields.join.trim().to_string();
        let known = into != focus && p.scene.station(&into).is_some();
        let b = keyed(ui, ("join", focus), |ui| {
            ui.add_enabled(known, egui::Button::new("Join"))
                .on_hover_text("Two names for one point: every shot of this station goes to that one (undoable)")
        });
        if b.clicked() {
            p.send(LiveCommand::JoinStations {
                station: focus.to_string(),
                into: into.clone(),
            });
            if p.state.selected.as_deref() == Some(focus) {
                p.state.selected = Some(into);
            }
            p.fields.join.clear();
            ui.close();
        }
    });
}

/// The trip details editor (under the station bar while open).
pub fn trip_details_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    if !p.fields.trip_editing || p.read_only || p.scene.trip.is_none() {
        return;
    }
    ui.horizontal_wrapped(|ui| {
        let l = ui.label("Trip name");
        ui.add(
            egui::TextEdit::singleline(&mut p.fields.trip_name)
                .id(egui::Id::unique("hedgehog-field-trip name"))
                .desired_width(140.0),
        )
        .labelled_by(l.id);
        let l = ui.label("Team");
        ui.add(
            egui::TextEdit::singleline(&mut p.fields.trip_team)
                .id(egui::Id::unique("hedgehog-field-trip team"))
                .desired_width(200.0),
        )
        .labelled_by(l.id);
        let l = ui.label("Declination");
        ui.add(
            egui::DragValue::new(&mut p.fields.trip_declination_deg)
                .range(-180.0..=180.0)
                .speed(0.05)
                .suffix("° E"),
        )
        .labelled_by(l.id);
        let name = p.fields.trip_name.trim().to_string();
        if ui
            .add_enabled(!name.is_empty(), egui::Button::new("Apply trip details"))
            .clicked()
        {
            p.send(LiveCommand::SetTripDetails {
                name,
                team: p.fields.trip_team.trim().to_string(),
                declination_deg: p.fields.trip_declination_deg,
            });
            p.fields.trip_editing = false;
        }
        if ui.button("Cancel").clicked() {
            p.fields.trip_editing = false;
        }
    });
}
