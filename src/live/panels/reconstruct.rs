//! *Reconstruct*: its menu (how fine, and which scope: the trip in view,
//! its day, the whole cave) and its box over the 3D view: while it runs a
//! progress bar with the stage under way, each stage's time and memory as
//! it ends, and *Cancel*; then what came of it (the model's triangles and
//! the stations inside it, or why there is none) and which of the turtles
//! and the model the view shows. The box floats over the view's top left
//! corner, so the view keeps its shape (and its framing) as the box grows.
//! Reads the status the app copied from the model; pushes actions.

use egui::{Color32, RichText, Ui};

use super::{Action, Panels, keyed};
use crate::live::commands::LiveCommand;
use crate::live::model::reconstruct::ReconstructState;
use crate::live::state::{Detail, Shown};
use crate::reconstruction::{Scope, StageTime};

/// The *Reconstruct* menu of the menu bar.
pub fn reconstruct_menu_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    // The detail's radio buttons leave the menu open; a scope closes it.
    let config = egui::containers::menu::MenuConfig::new()
        .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
    egui::containers::menu::MenuButton::new("Reconstruct")
        .config(config)
        .ui(ui, |ui| {
            ui.label(RichText::new("The walls as PMLS models them, from the turtles").small());
            for d in Detail::ALL {
                ui.radio_value(&mut p.state.detail, d, d.words());
            }
            ui.separator();
            let running = p.reconstruction.running();
            let trip = p.scene.trip.as_ref().map(|t| t.details.clone());
            let scopes = [
                (
                    "This trip",
                    trip.as_ref().map(|t| Scope::Trip(Some(t.name.clone()))),
                ),
                (
                    "This day",
                    trip.as_ref()
                        .filter(|t| !t.date.is_empty())
                        .map(|t| Scope::Day(t.date.clone())),
                ),
                ("Whole cave", Some(Scope::All)),
            ];
            for (words, scope) in scopes {
                let why = if running {
                    "a reconstruction is running"
                } else {
                    "no trip yet"
                };
                let b = ui
                    .add_enabled(!running && scope.is_some(), egui::Button::new(words))
                    .on_disabled_hover_text(why);
                if b.clicked()
                    && let Some(scope) = scope
                {
                    p.send(LiveCommand::Reconstruct {
                        scope,
                        voxels: p.state.detail.voxels(),
                    });
                    ui.close();
                }
            }
        });
}

/// One line of stages done.
fn stages_ui(ui: &mut Ui, stages: &[StageTime]) {
    for s in stages {
        ui.label(RichText::new(s.to_string()).small().monospace());
    }
}

/// The reconstruction's box over the 3D view, whose rectangle is `view`
/// (nothing before the first; once dismissed, only the *Show* toggle
/// while there is a model).
pub fn reconstruction_ui(p: &mut Panels<'_>, ui: &Ui, view: egui::Rect) {
    let status = p.reconstruction;
    let dismissed = status.job == 0 || p.dismissed >= status.job && !status.running();
    if dismissed && p.scene.reconstructed.is_none() {
        return;
    }
    let width = (view.width() - 16.0).clamp(120.0, 460.0);
    egui::Area::new(egui::Id::unique("hedgehog reconstruction box"))
        .fixed_pos(view.min + egui::vec2(8.0, 8.0))
        .order(egui::Order::Middle)
        .show(ui.ctx(), |ui| {
            ui.set_max_width(width);
            if dismissed {
                egui::Frame::new()
                    .fill(Color32::from_rgba_unmultiplied(26, 30, 40, 220))
                    .inner_margin(4.0)
                    .corner_radius(4.0)
                    .show(ui, |ui| shown_ui(p, ui));
            } else {
                status_box_ui(p, ui);
            }
        });
}

/// What the reconstruction came to, or where it stands.
fn status_box_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let status = p.reconstruction;
    egui::Frame::new()
        .fill(Color32::from_rgb(26, 30, 40))
        .inner_margin(8.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            let head = format!("Reconstructing {} at {:?} m", status.label, status.voxels);
            match &status.state {
                ReconstructState::Idle => {}
                ReconstructState::Preparing => {
                    ui.label(RichText::new(head).strong());
                    ui.horizontal(|ui| {
                        cancel_ui(p, ui);
                        ui.add(egui::ProgressBar::new(0.0).text("reading the cave, checking…"));
                    });
                }
                ReconstructState::Running(t) => {
                    ui.label(RichText::new(head).strong());
                    ui.horizontal(|ui| {
                        cancel_ui(p, ui);
                        ui.add(egui::ProgressBar::new(t.fraction()).text(format!(
                            "{} · {:.0} %",
                            t.now(),
                            t.fraction() * 100.0
                        )));
                    });
                    egui::CollapsingHeader::new(format!("Stages done ({})", t.done.len()))
                        .id_salt(("reconstruct stages", status.job))
                        .default_open(true)
                        .show(ui, |ui| stages_ui(ui, &t.done));
                }
                ReconstructState::Done { summary, stages } => {
                    ui.label(
                        RichText::new(format!("Reconstructed {summary}"))
                            .strong()
                            .color(Color32::from_rgb(130, 220, 150)),
                    );
                    egui::CollapsingHeader::new(format!("Stages ({})", stages.len()))
                        .id_salt(("reconstruct stages done", status.job))
                        .show(ui, |ui| stages_ui(ui, stages));
                    ui.horizontal(|ui| {
                        shown_ui(p, ui);
                        dismiss_ui(p, ui);
                    });
                }
                ReconstructState::Stopped { stage, stages } => {
                    ui.label(
                        RichText::new(format!(
                            "Reconstruction of {} stopped during {stage}: no model",
                            status.label
                        ))
                        .strong()
                        .color(Color32::from_rgb(250, 200, 80)),
                    );
                    stages_ui(ui, stages);
                    dismiss_ui(p, ui);
                }
                ReconstructState::Failed(why) => {
                    ui.label(
                        RichText::new(format!("Cannot reconstruct: {why}"))
                            .strong()
                            .color(Color32::from_rgb(255, 120, 110)),
                    );
                    dismiss_ui(p, ui);
                }
            }
            if !status.notes.is_empty() {
                egui::CollapsingHeader::new(format!("Left out ({})", status.notes.len()))
                    .id_salt(("reconstruct notes", status.job))
                    .show(ui, |ui| {
                        for n in &status.notes {
                            ui.label(RichText::new(n).small());
                        }
                    });
            }
        });
}

fn cancel_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    if keyed(ui, "reconstruct cancel", |ui| {
        ui.button("Cancel")
            .on_hover_text("Stop the reconstruction (at its next step)")
    })
    .clicked()
    {
        p.actions.push(Action::CancelReconstruction);
    }
}

fn dismiss_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    if keyed(ui, "reconstruct dismiss", |ui| ui.button("Dismiss")).clicked() {
        p.actions
            .push(Action::DismissReconstruction(p.reconstruction.job));
    }
}

/// Which of the turtles and the model the view shows (once there is a
/// model).
fn shown_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    if p.scene.reconstructed.is_none() {
        return;
    }
    ui.horizontal(|ui| {
        ui.label("Show:");
        for (s, words) in [
            (Shown::Turtles, "Turtles"),
            (Shown::Model, "Model"),
            (Shown::Both, "Both"),
        ] {
            let on = p.state.shown == s;
            if keyed(ui, ("shown", s), |ui| {
                ui.add(egui::Button::selectable(on, words))
            })
            .clicked()
            {
                p.state.shown = s;
            }
        }
    });
}
