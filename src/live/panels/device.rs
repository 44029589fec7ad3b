//! The device panel: each device's connection, firmware, rate, laser,
//! shot, the recognised scan's control and the guided calibration
//! (`calibration`; as device commands), and the scan run (as model
//! commands).

use egui::{Color32, RichText, Ui};

use super::{Action, Panels, keyed, labelled};
use crate::daemon::DeviceCommand;
use crate::live::commands::LiveCommand;

/// The device panel: connection, rate, laser, shot, scan.
pub fn device_panel_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let now = std::time::Instant::now();
    if p.devices.is_empty() {
        ui.label(if p.read_only {
            "Watching a log another logger writes: its device is with that logger."
        } else {
            "No device in this window."
        });
    }
    let mut commands = Vec::new();
    let read_only = p.read_only;
    for (k, d) in p.devices.iter().enumerate() {
        keyed(ui, ("device", &d.name), |ui| {
            ui.label(
                RichText::new(format!(
                    "{} on {}: {}",
                    d.model,
                    d.name,
                    d.connection_word()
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
                    // The shots the device kept that the log lacks (silent
                    // mode, another app): added to the trip at no station.
                    let has_store = distox_protocol::memory::Layout::of(d.model).is_some();
                    if has_store
                        && ui
                            .add_enabled(
                                d.connected && !read_only,
                                egui::Button::new("Recover shots from the device"),
                            )
                            .on_hover_text(
                                "Read the device's memory back and add the shots this log lacks to the trip, placed at no station",
                            )
                            .clicked()
                    {
                        commands.push((k, DeviceCommand::RecoverShots));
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
            keyed(ui, ("calibration", &d.name), |ui| {
                super::calibration::calibration_ui(ui, k, d, read_only, &mut commands);
            });
            for m in &d.messages {
                ui.label(RichText::new(m).small());
            }
        });
    }
    p.actions.extend(
        commands
            .into_iter()
            .map(|(device, command)| Action::Device { device, command }),
    );
    ui.separator();
    // The device lines above come and go as shots arrive; the scan
    // buttons keep their ids all the same (see `keyed`).
    keyed(ui, "scan", |ui| scan_ui(p, ui));
}

/// Start/stop a scan run, optionally driven.
fn scan_ui(p: &mut Panels<'_>, ui: &mut Ui) {
    let editable = !p.read_only && p.scene.trip.is_some();
    match p.scene.scan {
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
                p.send(LiveCommand::StopScan);
            }
        }
        None => {
            ui.horizontal_wrapped(|ui| {
                if ui
                    .add_enabled(editable, egui::Button::new("Start scan"))
                    .clicked()
                {
                    let drive_ms = p
                        .state
                        .drive_scan
                        .then(|| (p.state.drive_interval_s.clamp(0.3, 60.0) * 1000.0) as u32);
                    p.send(LiveCommand::StartScan { drive_ms });
                }
                ui.checkbox(&mut p.state.drive_scan, "Drive: a shot every")
                    .on_hover_text("X310 firmware 2.3 or later, DistoX-BLE");
                let r = ui.add(
                    egui::DragValue::new(&mut p.state.drive_interval_s)
                        .range(0.3..=60.0)
                        .speed(0.1)
                        .suffix(" s"),
                );
                labelled(r, "Seconds between driven shots".into());
            });
        }
    }
}
