//! The live view's panels, each a function ending in `_ui`: the warnings
//! of the field checks, the shot table of a station, the station bar, the
//! device panel (with the guided calibration), the menu and the view buttons, *Reconstruct*'s menu and
//! box; and the dark theme with large touch targets.
//!
//! A panel gets [`Panels`]: the scene to read, the window's own state
//! (camera, selection, typed text) to change, and a list to push
//! [`Action`]s on; the app carries the actions out after the frame. No
//! panel touches the station log, the device or the app itself.

use egui::{Color32, Ui};

use super::commands::LiveCommand;
use super::device::DeviceState;
use super::model::reconstruct::ReconstructStatus;
use super::scene::Scene;
use super::state::LiveState;
use crate::daemon::DeviceCommand;

mod bars;
mod calibration;
mod device;
mod find;
mod reconstruct;
mod shots;
mod station_bar;
mod warnings;
mod words;

pub use bars::{
    Gap, menu_bar_ui, not_logging_ui, split_gap, station_status, status_line_ui, undo_keys,
    view_buttons_ui, view_status_ui,
};
pub use device::device_panel_ui;
pub use find::finder_of;
pub use reconstruct::{reconstruct_menu_ui, reconstruction_ui};
pub use shots::{shot_font, shot_line, shot_row_width, shot_table_ui};
pub use station_bar::{station_bar_ui, trip_details_ui};
pub use warnings::{aim_next, arrows, shown_findings, warnings_ui};
pub use words::{aim_words, compass, severity};

/// Text typed into the panels.
#[derive(Debug, Default, Clone)]
pub struct Fields {
    /// The next station's name.
    pub next_station: String,
    /// The surveyor typed it (else it follows the model's suggestion).
    pub next_edited: bool,
    /// A new name for the focus station.
    pub rename: String,
    /// The station the focus station is to be joined into.
    pub join: String,
    /// The name typed in *Stand at…*.
    pub stand_at: String,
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

/// What to frame in the 3D view (the app knows the view's shape).
#[derive(Debug, Clone, PartialEq)]
pub enum ZoomTo {
    /// The trip in view: its stations and their splay ends (the whole
    /// cave while the trip has none).
    Trip,
    /// Every station of the cave and its splay ends.
    Cave,
    /// A box (lowest and highest east, north, up).
    Box([f64; 3], [f64; 3]),
}

/// What a panel asks for, carried out by the app after the frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// A command for the model worker (an edit, a trip, an export).
    Model(LiveCommand),
    /// A command for a device of the window's daemon.
    Device {
        /// Its index in [`Panels::devices`].
        device: usize,
        /// The command.
        command: DeviceCommand,
    },
    /// Frame something in the 3D view.
    Frame(ZoomTo),
    /// Stop the running reconstruction.
    CancelReconstruction,
    /// Hide what came of this reconstruction (by its job number).
    DismissReconstruction(u64),
}

/// What the panels of one frame work with.
pub struct Panels<'a> {
    /// The scene, read-only.
    pub scene: &'a Scene,
    /// The window's remembered state (camera, selection, choices).
    pub state: &'a mut LiveState,
    /// Text typed into the panels.
    pub fields: &'a mut Fields,
    /// The devices of the window's daemon.
    pub devices: &'a [DeviceState],
    /// The log is only watched: no edits.
    pub read_only: bool,
    /// Where the panels push what they ask for.
    pub actions: &'a mut Vec<Action>,
    /// Where the window's reconstruction stands.
    pub reconstruction: &'a ReconstructStatus,
    /// The newest reconstruction whose result the surveyor dismissed.
    pub dismissed: u64,
}

impl Panels<'_> {
    /// Asks the model for `c`.
    pub fn send(&mut self, c: LiveCommand) {
        self.actions.push(Action::Model(c));
    }

    /// The station the panels are about: the selected one, else the
    /// current one.
    pub fn focus(&self) -> Option<String> {
        self.state.focus(self.scene)
    }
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
pub(crate) fn labelled(r: egui::Response, label: String) -> egui::Response {
    r.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, r.enabled(), &label));
    r
}

/// Lays out `groups` left to right, each whole on one line (its text never
/// wrapped, a label never parted from its field), starting a new line
/// where the next group would not fit. A group's width is the one it took
/// in the previous frame (remembered under `id`); a group seen for the
/// first time goes on the current line, and the frame is drawn again once
/// the widths are known.
pub(crate) fn flow_ui<G: Copy>(
    ui: &mut Ui,
    id: &str,
    groups: &[G],
    mut draw: impl FnMut(&mut Ui, G),
) {
    let id = egui::Id::unique(("hedgehog-flow", id));
    let known: Vec<f32> = ui.data(|d| d.get_temp(id)).unwrap_or_default();
    let gap = ui.spacing().item_spacing.x;
    let room = ui.available_width();
    let mut lines: Vec<Vec<usize>> = vec![Vec::new()];
    let mut x = 0.0;
    for k in 0..groups.len() {
        let w = known.get(k).copied().unwrap_or(0.0);
        if let Some(line) = lines.last()
            && !line.is_empty()
            && x + w > room
        {
            lines.push(Vec::new());
            x = 0.0;
        }
        if let Some(line) = lines.last_mut() {
            line.push(k);
        }
        if w > 0.0 {
            x += w + gap;
        }
    }
    let mut widths = vec![0.0; groups.len()];
    ui.vertical(|ui| {
        for line in &lines {
            ui.horizontal(|ui| {
                for &k in line {
                    let r = ui.horizontal(|ui| {
                        ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
                        draw(ui, groups[k]);
                    });
                    // An empty group takes no room and no gap.
                    widths[k] = if r.response.rect.width() > 0.5 {
                        r.response.rect.width()
                    } else {
                        0.0
                    };
                }
            });
        }
    });
    if widths.len() != known.len() || widths.iter().zip(&known).any(|(a, b)| (a - b).abs() > 0.5) {
        ui.data_mut(|d| d.insert_temp(id, widths));
        ui.ctx()
            .request_discard("the station bar's groups changed width");
    }
}
