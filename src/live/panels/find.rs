//! Finding a station by typing its name, in the window: the scene's
//! stations as a [`Finder`] (kept for the scene it was made of), a station
//! field whose completion offers the finder's candidates as the caver
//! types (*Name next leg*, *Move or leg to*, *Join into*, *Rename*), and
//! the list *Stand at…* shows under its own field. The ranking itself is
//! `crate::survey::find`'s; this module only draws it.

use std::collections::BTreeMap;
use std::sync::Arc;

use egui::widgets::text_edit::{CompletionPopup, Suggestion};
use egui::{RichText, Ui};

use super::{keyed, labelled};
use crate::live::scene::Scene;
use crate::survey::find::{Candidate, Finder, Group, Place};

/// How many candidates a station field's completion offers.
const OFFERED: usize = 12;

/// How many rows *Stand at…* lists.
pub(super) const LISTED: usize = 40;

/// The scene's stations as a finder measuring from the trip's current
/// station (else its station shot from last); made once per scene (kept in egui's memory by generation).
pub(crate) fn finder(ui: &Ui, scene: &Scene) -> Arc<Finder> {
    let id = egui::Id::unique("hedgehog-station-finder");
    if let Some((generation, f)) = ui.data(|d| d.get_temp::<(u64, Arc<Finder>)>(id))
        && generation == scene.generation
    {
        return f;
    }
    let f = Arc::new(finder_of(scene));
    ui.data_mut(|d| d.insert_temp(id, (scene.generation, f.clone())));
    f
}

/// The finder of a scene (its pieces say which stations' positions
/// relate: a position as drawn is its piece's own, moved whole).
pub fn finder_of(scene: &Scene) -> Finder {
    let piece: BTreeMap<&str, usize> = scene
        .pieces
        .iter()
        .enumerate()
        .flat_map(|(i, p)| p.stations.iter().map(move |s| (s.as_str(), i)))
        .collect();
    let places = scene
        .stations
        .iter()
        .map(|s| Place {
            name: s.name.clone(),
            position: s.position,
            // A station in no piece (no shot yet) has no position either.
            piece: piece.get(s.name.as_str()).copied().unwrap_or(usize::MAX),
            in_trip: s.in_trip,
        })
        .collect();
    Finder::new(places, from(scene))
}

/// Where the caver is, to measure from: the trip's current station, else
/// its station shot from last (where its last leg ended).
fn from(scene: &Scene) -> Option<&str> {
    scene.current_station.as_deref().or_else(|| {
        scene
            .stations
            .iter()
            .filter(|s| s.in_trip && s.position.is_some() && s.last_shot > 0)
            .max_by_key(|s| s.last_shot)
            .map(|s| s.name.as_str())
    })
}

/// A candidate as a list row says it, with "(here)" at the caver's own
/// station.
pub(super) fn row_words(c: &Candidate, current: Option<&str>) -> String {
    let mut w = c.words();
    if Some(c.name.as_str()) == current {
        w.push_str(" (here)");
    }
    w
}

/// A text field for a station's name whose completion offers the
/// stations the finder ranks for what is typed (and a name no station
/// has, as new); returns the field's response and whether a candidate was
/// taken this frame (the field then holds its name).
pub(super) fn station_field_ui(
    ui: &mut Ui,
    scene: &Scene,
    key: &str,
    text: &mut String,
    width: f32,
) -> (egui::Response, bool) {
    let id = egui::Id::unique(format!("hedgehog-field-{key}"));
    let finder = finder(ui, scene);
    let current = scene.current_station.clone();
    let out = CompletionPopup::new(id)
        // A station name is one word, spaces and all.
        .word_boundary(|_| false)
        .max_height(300.0)
        .show(
            ui,
            egui::TextEdit::singleline(text).desired_width(width),
            |q| {
                if q.text.trim().is_empty() {
                    return Vec::new();
                }
                finder
                    .candidates(q.text, OFFERED)
                    .into_iter()
                    .map(|c| {
                        Suggestion::new(c.name.clone()).content(row_words(&c, current.as_deref()))
                    })
                    .collect()
            },
        );
    (out.text_edit.response.response, out.accepted.is_some())
}

/// *Stand at…*'s list: a field to type in, then the candidates, nearest
/// first; returns the station chosen (a new one too).
pub(super) fn stand_at_list_ui(
    ui: &mut Ui,
    scene: &Scene,
    typed: &mut String,
    current: Option<&str>,
) -> Option<String> {
    let finder = finder(ui, scene);
    let l = ui.label("Find station");
    let r = ui
        .add(
            egui::TextEdit::singleline(typed)
                .id(egui::Id::unique("hedgehog-field-stand at"))
                .hint_text("type a name")
                .desired_width(220.0),
        )
        .labelled_by(l.id);
    if !r.has_focus() && typed.is_empty() {
        r.request_focus();
    }
    let list = finder.candidates(typed, LISTED);
    let mut chosen = None;
    if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
        chosen = list.first().map(|c| c.name.clone());
    }
    let more = finder.len().saturating_sub(LISTED);
    egui::ScrollArea::vertical()
        .id_salt("stand at list")
        .max_height(360.0)
        .show(ui, |ui| {
            let mut group = None;
            for c in &list {
                if group != Some(c.group) {
                    group = Some(c.group);
                    let title = match c.group {
                        Group::Near => "Nearest",
                        Group::Trip => "This trip",
                        Group::Cave => "Earlier trips",
                        Group::New => "New",
                    };
                    ui.label(RichText::new(title).small().strong());
                }
                let here = Some(c.name.as_str()) == current;
                let text = row_words(c, current);
                let r = keyed(ui, ("stand at item", &c.name, c.group), |ui| {
                    ui.add_enabled(!here, egui::Button::new(text))
                });
                // Said whole to screen readers (and tests): "Stand at Pf7 ·
                // 3.2 m".
                let label = format!("Stand at {}", row_words(c, current));
                if labelled(r, label).clicked() {
                    chosen = Some(c.name.clone());
                }
            }
            if typed.trim().is_empty() && more > 0 {
                ui.label(
                    RichText::new(format!("… {more} more: type a name to find one"))
                        .small()
                        .weak(),
                );
            }
        });
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::scene::{PieceView, StationView, TurtleStatus};
    use crate::store::StationId;

    fn station(name: &str, x: f64, in_trip: bool, last_shot: i64) -> StationView {
        StationView {
            name: name.into(),
            id: StationId(last_shot),
            position: Some([x, 0.0, 0.0]),
            untied: false,
            splays: 0,
            turtle: false,
            wall: false,
            volume_m3: 0.0,
            status: TurtleStatus::Bare,
            last_shot,
            in_trip,
        }
    }

    #[test]
    fn without_a_current_station_the_trip_s_last_station_is_where_distances_start() {
        let stations = vec![
            station("A", 0.0, false, 1),
            station("B", 10.0, true, 5),
            station("C", 20.0, true, 9),
            station("D", 23.0, false, 2),
        ];
        let pieces = vec![PieceView {
            root: "A".into(),
            stations: ["A", "B", "C", "D"].map(String::from).to_vec(),
            tied: true,
            trips: Vec::new(),
            offset: [0.0; 3],
            bounds: None,
        }];
        let mut scene = Scene {
            stations,
            pieces,
            ..Default::default()
        };
        let c = finder_of(&scene).candidates("", 10);
        // From C, shot from last: D 3 m, B 10 m, A 20 m.
        assert_eq!(c[0].name, "D");
        assert_eq!(c[0].distance_m, Some(3.0));
        assert_eq!(c[1].distance_m, Some(10.0));
        // Standing at A, distances are from A.
        scene.current_station = Some("A".into());
        let c = finder_of(&scene).candidates("", 10);
        assert_eq!((c[0].name.as_str(), c[0].distance_m), ("B", Some(10.0)));
    }
}
