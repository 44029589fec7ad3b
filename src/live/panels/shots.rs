//! The shot table of the focus station, newest first: each shot's reading
//! and marks, and its edits (delete, undelete, move, leg, splay) as
//! commands; *Undo*.

use egui::{Color32, RichText, Ui};

use super::{Panels, keyed, labelled};
use crate::live::commands::Command;
use crate::live::scene::{ShotKind, ShotView};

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

/// The shot table of the focus station, newest first.
pub fn shot_table_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let Some(focus) = p.focus() else {
        ui.label("No station yet");
        return;
    };
    let rows: Vec<ShotView> = p.scene.shots.get(&focus).cloned().unwrap_or_default();
    let editable = !p.read_only;
    ui.horizontal_wrapped(|ui| {
        ui.heading(format!("Station {focus}: {} shots", rows.len()));
        if p.state.selected.is_some() && ui.button("Follow current").clicked() {
            p.state.selected = None;
        }
    });
    ui.horizontal(|ui| {
        let l = ui.label("Move or leg to");
        ui.add(
            egui::TextEdit::singleline(&mut p.fields.target)
                .id(egui::Id::unique("hedgehog-field-target"))
                .desired_width(90.0),
        )
        .labelled_by(l.id);
        if ui
            .add_enabled(editable && p.scene.undoable > 0, egui::Button::new("Undo"))
            .clicked()
        {
            p.send(Command::Undo);
        }
    });
    let target = p.fields.target.trim().to_string();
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
        p.send(c);
    }
}
