//! The live view's app: holds the newest [`Scene`], the persisted
//! [`LiveState`], the device's status, and lays out the panels around the
//! 3D view: beside it in landscape, under it in portrait (one tab shown,
//! one tap to change it). It draws, then carries out what the panels asked
//! for (commands to the model worker or a device, framings of the view);
//! everything slow happens in the model worker or the daemon threads.
//!
//! [`LiveApp::ui`] runs without eframe (egui_kittest drives it in tests);
//! [`LiveApp::from_eframe`] adds the GL renderer and persistence.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use egui::Ui;

use super::commands::LiveCommand;
use super::device::DeviceState;
use super::model::reconstruct::ReconstructStatus;
use super::panels::{self, Action, Panels, ZoomTo};
use super::scene::Scene;
use super::state::Below;
use super::state::LiveState;
use super::view3d::{self, Renderer};
use super::worker::{self, ModelHandle, ModelOptions, Update};
use crate::daemon::{DeviceCommand, Status};
use crate::session::LogSession;

/// The device the window's own daemon logs, and how to reach it.
pub struct DeviceLink {
    /// Its address, as the status lines name it.
    pub name: String,
    /// Its family (decides the framing and the commands it takes).
    pub model: DeviceModel,
    /// Commands to it.
    pub commands: Sender<DeviceCommand>,
}

/// How to start the live view.
pub struct LiveConfig {
    /// The station log.
    pub db: PathBuf,
    /// The trip (default: the newest).
    pub trip: Option<String>,
    /// Watching a log another process writes: no edits, no device.
    pub read_only: bool,
    /// The devices of the session running in this process.
    pub devices: Vec<DeviceLink>,
    /// Status lines from the session: (device, status).
    pub status: Option<Receiver<(String, Status)>>,
    /// The session itself, stopped when the window closes.
    pub session: Option<LogSession>,
    /// The context to wake when something arrives (set by the app when it
    /// first runs; the status callback may hold a clone).
    pub wake: Arc<OnceLock<egui::Context>>,
    /// Where `--db` came from, said in the window ("default" or "--db").
    pub db_note: String,
}

impl LiveConfig {
    /// A view of a log with no device (tests, `--watch`).
    pub fn new(db: PathBuf) -> Self {
        LiveConfig {
            db,
            trip: None,
            read_only: false,
            devices: Vec::new(),
            status: None,
            session: None,
            wake: Arc::new(OnceLock::new()),
            db_note: String::new(),
        }
    }
}

/// The live view.
pub struct LiveApp {
    /// What is remembered between runs.
    pub state: LiveState,
    /// The newest scene.
    pub scene: Arc<Scene>,
    /// The devices of the window's daemon.
    pub devices: Vec<DeviceState>,
    /// Commands to each device (by index in `devices`).
    device_commands: Vec<Sender<DeviceCommand>>,
    /// What the panels asked for this frame.
    actions: Vec<Action>,
    /// The newest message from the model (done or failed).
    pub message: Option<(bool, String)>,
    /// Text fields of the panels.
    pub fields: panels::Fields,
    model: ModelHandle,
    status: Option<Receiver<(String, Status)>>,
    session: Option<LogSession>,
    wake: Arc<OnceLock<egui::Context>>,
    renderer: Option<Arc<Mutex<Renderer>>>,
    styled: bool,
    title: String,
    flash: Option<(i64, Instant)>,
    read_only: bool,
    db_note: String,
    fitted: Option<([f64; 3], [f64; 3])>,
    /// The station labels the 3D view drew in the last frame, with where
    /// (egui points): what the layout tests look at.
    pub labels: Vec<(String, egui::Rect)>,
    /// The size of the 3D view when it last framed the trip by itself.
    fitted_view: Option<egui::Vec2>,
    /// Where the window's reconstruction stands, as of this frame.
    pub reconstruction: ReconstructStatus,
    /// The newest reconstruction whose result was dismissed.
    dismissed: u64,
    /// The reconstructed model the scenes hold (its job), to show it
    /// when a new one comes.
    seen_model: u64,
    /// The triangles of the reconstructed model the 3D view drew in the
    /// last frame (0: none): what the tests look at.
    pub model_drawn: usize,
}

impl LiveApp {
    /// The model worker's end the window reads from (tests and
    /// benchmarks look at what it has done, see [`ModelHandle::progress`]).
    pub fn model(&self) -> &ModelHandle {
        &self.model
    }

    /// Starts the model worker on the log; no renderer, no persistence.
    pub fn new(config: LiveConfig) -> LiveApp {
        let wake_cell = config.wake.clone();
        let wake: worker::Wake = Arc::new(move || {
            if let Some(c) = wake_cell.get() {
                c.request_repaint();
            }
        });
        let mut opts = ModelOptions::new(config.db.clone());
        opts.trip = config.trip.clone();
        opts.read_only = config.read_only;
        // The window's edits go through its session's store thread, the
        // one write path of the process.
        opts.writer = config.session.as_ref().map(LogSession::writer);
        let model = worker::spawn(opts, wake);
        let (devices, device_commands) = config
            .devices
            .into_iter()
            .map(|d| (DeviceState::new(d.name, d.model), d.commands))
            .unzip();
        LiveApp {
            state: LiveState::default(),
            scene: Arc::new(Scene {
                db: config.db.clone(),
                error: Some("reading the station log…".into()),
                read_only: config.read_only,
                ..Default::default()
            }),
            devices,
            device_commands,
            actions: Vec::new(),
            message: None,
            fields: panels::Fields::default(),
            model,
            status: config.status,
            session: config.session,
            wake: config.wake,
            renderer: None,
            styled: false,
            title: String::new(),
            flash: None,
            read_only: config.read_only,
            db_note: config.db_note,
            fitted: None,
            labels: Vec::new(),
            fitted_view: None,
            reconstruction: ReconstructStatus::default(),
            dismissed: 0,
            seen_model: 0,
            model_drawn: 0,
        }
    }

    /// Inside eframe: restores the state, sets up the GL renderer.
    pub fn from_eframe(cc: &eframe::CreationContext<'_>, config: LiveConfig) -> LiveApp {
        let _ = config.wake.set(cc.egui_ctx.clone());
        let mut app = LiveApp::new(config);
        if let Some(storage) = cc.storage
            && let Some(state) = eframe::get_value::<LiveState>(storage, eframe::APP_KEY)
        {
            app.state = state;
        }
        if let Some(gl) = &cc.gl {
            match Renderer::new(gl) {
                Ok(r) => app.renderer = Some(Arc::new(Mutex::new(r))),
                Err(e) => app.message = Some((false, e.to_string())),
            }
        }
        app
    }

    /// Whether the log is only watched.
    pub fn read_only(&self) -> bool {
        self.read_only
    }

    /// Sends a command to the model.
    pub fn send(&self, c: LiveCommand) {
        self.model.send(c);
    }

    /// The station the panels are about: the selected one, else the
    /// current one.
    pub fn focus(&self) -> Option<String> {
        self.state.focus(&self.scene)
    }

    /// The window title: trip and station count.
    /// The window's title: the trip, its stations, and once checked its
    /// alarms, so a glance at the taskbar says whether the survey holds.
    pub fn window_title(&self) -> String {
        let Some(t) = &self.scene.trip else {
            return "Hedgehog — no trip yet".into();
        };
        let mut title = format!(
            "Hedgehog — trip {} — {} stations",
            t.details.name,
            self.scene.stations.len()
        );
        if let Some(check) = &self.scene.check {
            let alarms: Vec<String> = check
                .report
                .findings
                .iter()
                .filter(|f| f.kind.is_alarm())
                .map(|f| match f.stations.first() {
                    Some(s) => format!("{} {s}", f.kind),
                    None => f.kind.to_string(),
                })
                .collect();
            match alarms.len() {
                0 => title.push_str(" — no alarms"),
                1 => title.push_str(&format!(" — 1 alarm: {}", alarms[0])),
                n => title.push_str(&format!(" — {n} alarms: {}", alarms.join(", "))),
            }
        }
        title
    }

    /// Where the log is, as the window says it.
    pub fn db_line(&self) -> String {
        let mut s = format!("Station log: {}", self.scene.db.display());
        if !self.db_note.is_empty() {
            s.push_str(&format!(" ({})", self.db_note));
        }
        if self.read_only {
            s.push_str(" — watching read-only");
        }
        s
    }

    /// Takes in what the worker and the daemon sent.
    fn receive(&mut self, ctx: &egui::Context) {
        for u in self.model.poll() {
            match u {
                Update::Scene(s) => self.scene = s,
                Update::Done(m) => self.message = Some((true, m)),
                Update::Failed(m) => self.message = Some((false, m)),
            }
        }
        self.reconstruction = self.model.reconstruction();
        // A new model is shown beside the turtles (the toggle is the
        // surveyor's after that).
        if let Some(m) = &self.scene.reconstructed
            && m.job != self.seen_model
        {
            self.seen_model = m.job;
            self.state.shown = super::state::Shown::Both;
        }
        if let Some(rx) = &self.status {
            let now = Instant::now();
            for (name, s) in rx.try_iter() {
                let Some(k) = self.devices.iter().position(|d| d.name == name) else {
                    continue;
                };
                // At every connection the device's memory is compared with
                // the log: shots it kept that never came are said.
                if matches!(s, crate::daemon::Status::Connected { .. })
                    && distox_protocol::memory::Layout::of(self.devices[k].model).is_some()
                    && let Some(tx) = self.device_commands.get(k)
                {
                    let _ = tx.send(DeviceCommand::CheckMemory);
                }
                self.devices[k].take(s, now);
            }
        }
        if let Some((id, _, _)) = self.scene.latest_shot
            && self.flash.map(|f| f.0) != Some(id.0)
        {
            self.flash = Some((id.0, Instant::now()));
        }
        // Frame the trip as it grows, until the surveyor takes the camera.
        if !self.state.framed
            && let Some((lo, hi)) = self
                .scene
                .geometry
                .trip_bounds
                .or(self.scene.geometry.bounds)
            && self.fitted != Some((lo, hi))
        {
            self.actions.push(Action::Frame(ZoomTo::Trip));
            self.fitted = Some((lo, hi));
        }
        let title = self.window_title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
    }

    /// How bright the newest shot's flash is now.
    fn flash(&self, ctx: &egui::Context) -> f32 {
        let Some((_, t)) = self.flash else { return 0.0 };
        let f = 1.0 - t.elapsed().as_secs_f32() / 1.5;
        if f > 0.0 {
            ctx.request_repaint_after(Duration::from_millis(30));
        }
        f.max(0.0)
    }

    /// One frame of the whole window.
    pub fn ui(&mut self, ui: &mut Ui) {
        let ctx = ui.ctx().clone();
        let _ = self.wake.set(ctx.clone());
        if !self.styled {
            panels::apply_theme(&ctx);
            self.styled = true;
        }
        if (ctx.zoom_factor() - self.state.zoom).abs() > 1e-3 {
            ctx.set_zoom_factor(self.state.zoom);
        }
        self.receive(&ctx);
        // The worker wakes us for scenes; device status needs a look now
        // and then, and the "seconds ago" counters tick.
        ctx.request_repaint_after(Duration::from_millis(250));

        // The panels read this scene and push what they ask for; it is
        // carried out once they are drawn.
        let scene = self.scene.clone();
        let read_only = self.read_only;
        let db_line = self.db_line();
        macro_rules! panels {
            () => {
                &mut Panels {
                    scene: &scene,
                    state: &mut self.state,
                    fields: &mut self.fields,
                    devices: &self.devices,
                    read_only,
                    actions: &mut self.actions,
                    reconstruction: &self.reconstruction,
                    dismissed: self.dismissed,
                }
            };
        }
        panels::undo_keys(panels!(), &ctx);
        egui::Panel::top("menu").show(ui, |ui| panels::menu_bar_ui(panels!(), ui, &db_line));
        egui::Panel::top("station_bar").show(ui, |ui| {
            panels::station_bar_ui(panels!(), ui);
            panels::trip_details_ui(panels!(), ui);
        });
        egui::Panel::bottom("status_line").show(ui, |ui| {
            panels::status_line_ui(panels!(), self.message.as_ref(), ui)
        });
        // Portrait (a tablet held upright): the 3D view on top, one panel
        // under it, chosen by one tap. Landscape: the panels beside it.
        let room = ui.available_rect_before_wrap();
        if room.height() > room.width() {
            egui::Panel::bottom("below")
                .resizable(true)
                .default_size(room.height() * 0.48)
                .size_range(200.0..=(room.height() * 0.75).max(201.0))
                .show(ui, |ui| {
                    ui.horizontal(|ui| {
                        for (tab, label) in [
                            (Below::Warnings, "Warnings"),
                            (Below::Shots, "Shots"),
                            (Below::Device, "Device"),
                        ] {
                            let r = keyed_tab(ui, tab, label, self.state.below == tab);
                            if r.clicked() {
                                self.state.below = tab;
                            }
                        }
                    });
                    ui.separator();
                    egui::ScrollArea::vertical()
                        .id_salt("below_scroll")
                        .auto_shrink([false, false])
                        .show(ui, |ui| match self.state.below {
                            Below::Warnings => panels::warnings_ui(panels!(), ui),
                            Below::Shots => panels::shot_table_ui(panels!(), ui),
                            Below::Device => panels::device_panel_ui(panels!(), ui),
                        });
                });
        } else {
            // Never narrower than a shot row needs (whatever the scale).
            let max = (room.width() * 0.6).max(281.0);
            let min = panels::shot_row_width(ui).clamp(280.0, max);
            egui::Panel::right("side")
                .resizable(true)
                .default_size((room.width() * 0.42).clamp(min, max))
                .size_range(min..=max)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical()
                        .id_salt("side_scroll")
                        .auto_shrink([false, false])
                        .show(ui, |ui| {
                            egui::CollapsingHeader::new("Warnings")
                                .default_open(true)
                                .show(ui, |ui| panels::warnings_ui(panels!(), ui));
                            egui::CollapsingHeader::new("Shots")
                                .default_open(true)
                                .show(ui, |ui| panels::shot_table_ui(panels!(), ui));
                            egui::CollapsingHeader::new("Device")
                                .default_open(true)
                                .show(ui, |ui| panels::device_panel_ui(panels!(), ui));
                        });
                });
        }
        egui::CentralPanel::default().show(ui, |ui| {
            panels::not_logging_ui(panels!(), ui);
            panels::view_status_ui(panels!(), ui);
            panels::view_buttons_ui(panels!(), ui);
            // Framing needs the view's shape: done here, before it draws.
            let view = ui.available_rect_before_wrap();
            let aspect = view.width() / view.height().max(1.0);
            // A view that changed shape (the window resized, turned) frames
            // the trip again, until the surveyor takes the camera.
            if !self.state.framed
                && self
                    .fitted_view
                    .is_some_and(|v| (v - view.size()).length() > 1.0)
            {
                self.actions.push(Action::Frame(ZoomTo::Trip));
            }
            if !self.state.framed {
                self.fitted_view = Some(view.size());
            }
            for f in self.take_framing() {
                self.frame(&f, aspect);
            }
            let flash = self.flash(&ctx);
            let arrows = panels::arrows(&scene, &self.state);
            let focus = self.state.focus(&scene);
            let out = view3d::view3d_ui(
                ui,
                &mut self.state.camera,
                &scene,
                &view3d::ViewInput {
                    current: scene.current_station.as_deref(),
                    selected: focus.as_deref(),
                    flash,
                    arrows: &arrows,
                    // No model (yet, or after a restart): the turtles.
                    shown: if scene.reconstructed.is_some() {
                        self.state.shown
                    } else {
                        super::state::Shown::Turtles
                    },
                },
                self.renderer.as_ref(),
            );
            if out.moved {
                self.state.framed = true;
            }
            if let Some(s) = out.clicked_station {
                self.state.selected = Some(s);
            }
            self.labels = out.labels;
            self.model_drawn = out.model_triangles;
            // Over the view, which keeps its shape as the box grows.
            panels::reconstruction_ui(panels!(), ui, view);
        });
        self.act();
    }

    /// Takes the framings the panels asked for out of this frame's actions.
    fn take_framing(&mut self) -> Vec<ZoomTo> {
        let mut frames = Vec::new();
        self.actions.retain(|a| match a {
            Action::Frame(f) => {
                frames.push(f.clone());
                false
            }
            _ => true,
        });
        frames
    }

    /// Frames the trip, the cave or a box in a view of this aspect ratio.
    fn frame(&mut self, f: &ZoomTo, aspect: f32) {
        let scene = self.scene.clone();
        let g = &scene.geometry;
        let trip_only = *f == ZoomTo::Trip && scene.stations.iter().any(|s| s.in_trip);
        let keep = |i: usize| !trip_only || scene.stations.get(i).is_some_and(|s| s.in_trip);
        match f {
            ZoomTo::Box(lo, hi) => self.state.camera.fit(*lo, *hi, aspect),
            ZoomTo::Trip | ZoomTo::Cave => {
                let stations = scene
                    .stations
                    .iter()
                    .enumerate()
                    .filter(move |(i, _)| keep(*i))
                    .filter_map(|(_, s)| s.position);
                let splays = g
                    .parts
                    .iter()
                    .filter(move |(i, _)| keep(*i))
                    .flat_map(|(_, p)| p.splay_points.chunks_exact(3))
                    .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]);
                self.state.camera.fit_points(stations.chain(splays), aspect);
            }
        }
    }

    /// Carries out what the panels asked for: commands to the model and
    /// to the devices (never waiting on either).
    fn act(&mut self) {
        for a in std::mem::take(&mut self.actions) {
            match a {
                Action::Model(c) => self.model.send(c),
                // Taken before the view drew (it needs the view's shape).
                Action::Frame(_) => {}
                Action::CancelReconstruction => self.model.cancel_reconstruction(),
                Action::DismissReconstruction(job) => self.dismissed = job,
                Action::Device { device, command } => {
                    if let (Some(d), Some(tx)) = (
                        self.devices.get_mut(device),
                        self.device_commands.get(device),
                    ) {
                        let _ = tx.send(command);
                        d.sent(command);
                    }
                }
            }
        }
    }

    /// Stops the session (the daemon finishes the packet in hand).
    pub fn shutdown(&mut self) {
        if let Some(s) = self.session.take() {
            s.stop_flag()
                .store(true, std::sync::atomic::Ordering::Relaxed);
            let _ = s.join();
        }
    }
}

impl eframe::App for LiveApp {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        LiveApp::ui(self, ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.state);
    }

    fn on_exit(&mut self, gl: Option<&eframe::glow::Context>) {
        if let (Some(gl), Some(r)) = (gl, &self.renderer)
            && let Ok(r) = r.lock()
        {
            r.destroy(gl);
        }
        self.shutdown();
    }
}

impl Drop for LiveApp {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// A tab of the panel under the 3D view (portrait), keyed by what it
/// shows so a tap lands on it whatever else the frame drew.
fn keyed_tab(ui: &mut Ui, tab: Below, label: &str, on: bool) -> egui::Response {
    panels::keyed(ui, ("below tab", tab), |ui| {
        ui.add(egui::Button::selectable(
            on,
            egui::RichText::new(label).strong(),
        ))
    })
}
