//! The window's bars: the menu (export, view scale), the not-logging
//! banner, the buttons over the 3D view and the status line at the bottom.

use egui::{Color32, RichText, Ui};

use super::{Panels, keyed};
use crate::live::commands::Command;
use crate::live::scene::Scene;

/// The menu: export, view scale; and where the log is (`db_line`).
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
                            p.send(Command::Export { format: f, day });
                            ui.close();
                        }
                    }
                });
            }
        });
        ui.menu_button("View", |ui| {
            if ui.button("Larger text").clicked() {
                p.state.zoom = (p.state.zoom + 0.25).min(3.0);
            }
            if ui.button("Smaller text").clicked() {
                p.state.zoom = (p.state.zoom - 0.25).max(0.75);
            }
        });
        ui.label(RichText::new(db_line).small());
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
        let trip_bounds = p.scene.geometry.trip_bounds.or(bounds);
        if keyed(ui, "fit trip", |ui| {
            ui.button("Fit trip")
                .on_hover_text("Frame the trip in view")
        })
        .clicked()
            && let Some((lo, hi)) = trip_bounds
        {
            p.state.camera.fit(lo, hi);
            p.state.framed = false;
        }
        if p.scene.stations.iter().any(|s| !s.in_trip)
            && keyed(ui, "fit cave", |ui| {
                ui.button("Fit cave")
                    .on_hover_text("Frame every trip of the cave")
            })
            .clicked()
            && let Some((lo, hi)) = bounds
        {
            p.state.camera.fit(lo, hi);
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
        ui.label(
            RichText::new(format!(
                "{} stations ({} in the cave) · {} shots",
                p.scene.stations.iter().filter(|s| s.in_trip).count(),
                p.scene.stations.len(),
                p.scene.shot_count
            ))
            .small(),
        );
    });
}

/// The bottom line: the newest message from the model (done or failed),
/// or what is wrong with the log.
pub fn status_line_ui(scene: &Scene, message: Option<&(bool, String)>, ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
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
