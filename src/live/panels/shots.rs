//! The shot table of the focus station, newest first: each shot's reading
//! and marks, and its edits (delete, undelete, move, leg, splay) as
//! commands (*Undo* is the status bar's, for every edit).

use egui::{Color32, RichText, Ui};

use super::{Panels, keyed, labelled};
use crate::live::commands::LiveCommand;
use crate::live::scene::{ShotRole, ShotView};

fn shot_marks(s: &ShotView) -> String {
    let mut m = match &s.kind {
        ShotRole::Splay => "splay".to_string(),
        ShotRole::Leg(to) => format!("leg → {to}"),
        ShotRole::LegFrom(from) => format!("leg ← {from}"),
        ShotRole::Zero => "zero".to_string(),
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

/// The shot table's font: monospace, a little smaller than the panels'.
pub fn shot_font(style: &egui::Style) -> egui::FontId {
    egui::FontId::monospace(egui::TextStyle::Monospace.resolve(style).size * 0.93)
}

/// How wide a panel must be for a shot row to show its reading whole:
/// the reading (a splay's, with a five-digit shot number), the row's
/// buttons, and the panel's margins and indent.
pub fn shot_row_width(ui: &Ui) -> f32 {
    let font = shot_font(ui.style());
    let digit = ui.fonts_mut(|f| f.glyph_width(&font, '0'));
    let reading = digit * "99999 999.99 359.9 +90.0 splay".chars().count() as f32;
    let buttons = 2.0 * ui.spacing().interact_size.x + 30.0;
    reading + buttons + 4.0 * ui.spacing().item_spacing.x + 48.0
}

/// A shot's row as read: number, distance (m), azimuth and inclination
/// (degrees) in a compact fixed width, then its marks.
pub fn shot_line(s: &ShotView) -> String {
    format!(
        "{:>5} {:>6.2} {:>5.1} {:>+5.1} {}",
        s.id.0,
        s.distance_m,
        s.azimuth_deg,
        s.inclination_deg,
        shot_marks(s)
    )
}

/// A row's buttons, right to left: the menu of edits needing a station
/// (move, leg) or making a splay, then delete or undelete.
fn shot_row_ui(
    ui: &mut Ui,
    s: &ShotView,
    editable: bool,
    target: &str,
    commands: &mut Vec<LiveCommand>,
) {
    let id = s.id;
    let has_target = !target.is_empty();
    let r = ui.add_enabled(editable, egui::Button::new("…"));
    let menu = labelled(r, format!("More edits of shot {}", id.0));
    egui::Popup::menu(&menu).show(|ui| {
        let to = if has_target { target } else { "…" };
        let r = ui.add_enabled(has_target, egui::Button::new(format!("Move to {to}")));
        if labelled(r, format!("Move shot {}", id.0)).clicked() {
            commands.push(LiveCommand::MoveShots {
                shots: vec![id],
                station: target.to_string(),
            });
        }
        match s.kind {
            ShotRole::Splay => {
                let r = ui.add_enabled(has_target, egui::Button::new(format!("Leg to {to}")));
                if labelled(r, format!("Mark shot {} as a leg", id.0)).clicked() {
                    commands.push(LiveCommand::MarkLeg {
                        shot: id,
                        to: target.to_string(),
                    });
                }
            }
            ShotRole::Leg(_) | ShotRole::LegFrom(_) => {
                let r = ui.button("Make it a splay");
                if labelled(r, format!("Mark shot {} as a splay", id.0)).clicked() {
                    commands.push(LiveCommand::MarkSplay(id));
                }
            }
            ShotRole::Zero => {}
        }
        if !has_target {
            ui.label(RichText::new("type a station in “Move or leg to”").small());
        }
    });
    if s.deleted {
        let r = ui.add_enabled(editable, egui::Button::new("Undel"));
        if labelled(r, format!("Undelete shot {}", id.0))
            .on_hover_text("Undelete this shot")
            .clicked()
        {
            commands.push(LiveCommand::UndeleteShot(id));
        }
    } else {
        let r = ui.add_enabled(editable, egui::Button::new("Del"));
        if labelled(r, format!("Delete shot {}", id.0))
            .on_hover_text("Delete this shot (undoable)")
            .clicked()
        {
            commands.push(LiveCommand::DeleteShot(id));
        }
    }
}

/// The shot table of the focus station, newest first.
pub fn shot_table_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let Some(focus) = p.focus() else {
        ui.label("No station yet");
        return;
    };
    let rows: Vec<ShotView> = p
        .scene
        .shots
        .get(&focus)
        .map(|r| r.to_vec())
        .unwrap_or_default();
    let editable = !p.read_only;
    ui.horizontal_wrapped(|ui| {
        ui.heading(format!("Station {focus}: {} shots", rows.len()));
        if p.state.selected.is_some() && ui.button("Follow current").clicked() {
            p.state.selected = None;
        }
    });
    ui.horizontal(|ui| {
        let l = ui.label("Move or leg to");
        let (r, _) =
            super::find::station_field_ui(ui, p.scene, "target", &mut p.fields.target, 90.0);
        r.labelled_by(l.id);
    });
    let target = p.fields.target.trim().to_string();
    let row_h = ui.spacing().interact_size.y + 4.0;
    let mut commands = Vec::new();
    let mono = shot_font(ui.style());
    ui.label(
        RichText::new(format!(
            "{:>5} {:>6} {:>5} {:>5} marks",
            "shot", "m", "azi°", "inc°"
        ))
        .font(mono.clone())
        .weak(),
    );
    // Each row in the visible width: the reading and its marks, then the
    // row's buttons at its end (delete, and a menu of the rest); a reading
    // too long for a narrow panel is cut with "…" and shown whole on hover.
    egui::ScrollArea::vertical()
        .id_salt("shots")
        .max_height(420.0)
        .auto_shrink([false, true])
        .show_rows(ui, row_h, rows.len(), |ui, range| {
            for s in &rows[range] {
                // Rows move down as shots arrive; each keeps its ids.
                keyed(ui, ("shot row", s.id.0), |ui| {
                    ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                        shot_row_ui(ui, s, editable, &target, &mut commands);
                        let mut text = RichText::new(shot_line(s)).font(mono.clone());
                        if s.deleted {
                            text = text.strikethrough().color(Color32::from_gray(120));
                        } else if s.suspect {
                            text = text.color(Color32::from_rgb(250, 170, 80));
                        }
                        ui.with_layout(egui::Layout::left_to_right(egui::Align::Center), |ui| {
                            ui.add(egui::Label::new(text).truncate());
                        });
                    })
                });
            }
        });
    for c in commands {
        p.send(c);
    }
}
