//! The guided calibration in the device panel: *Calibrate…* switches a
//! DistoX into calibration mode; then the next direction and roll to
//! shoot, the groups done and the coverage of directions so far
//! (`crate::calibration::guide`), and, once the 56 readings are in (the
//! daemon has stored each before its ack), calibration mode off and the
//! session's delta and verdict. Writing the coefficients stays with
//! `hedgehog calibrate write`, which reads the same session from the log.

use egui::{Color32, RichText, Ui};

use crate::calibration::guide::{SESSION, directions};
use crate::daemon::DeviceCommand;
use crate::live::device::DeviceState;

/// The calibration lines of device `d` (the `k`-th); commands for it go to
/// `commands`.
pub fn calibration_ui(
    ui: &mut Ui,
    k: usize,
    d: &DeviceState,
    read_only: bool,
    commands: &mut Vec<(usize, DeviceCommand)>,
) {
    if !matches!(
        d.model,
        distox_protocol::DeviceModel::A3
            | distox_protocol::DeviceModel::X310
            | distox_protocol::DeviceModel::XBle
    ) {
        return;
    }
    let can = d.connected && !read_only;
    match &d.calibration {
        None => {
            if ui
                .add_enabled(can, egui::Button::new("Calibrate…"))
                .on_hover_text("Calibration mode on: 56 readings, 14 directions at four rolls")
                .clicked()
            {
                commands.push((k, DeviceCommand::CalibrationOn));
            }
        }
        Some((guide, on)) => {
            ui.label(
                RichText::new(format!(
                    "Calibration: {} of {SESSION} readings{}",
                    guide.readings().len().min(SESSION),
                    if *on { ", calibration mode on" } else { "" }
                ))
                .strong()
                .color(Color32::from_rgb(240, 200, 120)),
            );
            if let Some(step) = guide.next() {
                ui.label(RichText::new(format!("Next: {}", step.words())).strong());
            }
            let done = guide.groups_done();
            let shot: Vec<String> = directions()[..done.min(14)]
                .iter()
                .map(|d| d.words())
                .collect();
            ui.label(format!(
                "groups done: {done} of 14 · directions covered: {:.0}% of the sphere",
                guide.coverage()
            ));
            if !shot.is_empty() {
                ui.label(RichText::new(format!("shot: {}", shot.join("; "))).small());
            }
            if guide.unpaired > 0 {
                ui.label(format!(
                    "{} packets came out of G/M pairs and were left out",
                    guide.unpaired
                ));
            }
            match guide.result() {
                Some(Ok(c)) => {
                    ui.label(
                        RichText::new(format!(
                            "{} — delta {:.4} in {} rounds; write it with hedgehog calibrate write",
                            c.summary(),
                            c.solution.delta,
                            c.solution.iterations
                        ))
                        .color(match c.verdict {
                            distox_calibration::Verdict::Poor => Color32::from_rgb(255, 110, 100),
                            _ => Color32::from_rgb(110, 220, 140),
                        }),
                    );
                    // The session is complete: no more readings wanted.
                    if *on && can {
                        commands.push((k, DeviceCommand::CalibrationOff));
                    }
                }
                Some(Err(e)) => {
                    ui.label(
                        RichText::new(format!("no calibration: {e}"))
                            .color(Color32::from_rgb(255, 110, 100)),
                    );
                }
                None => {}
            }
            ui.horizontal_wrapped(|ui| {
                if *on {
                    if ui
                        .add_enabled(can, egui::Button::new("Stop calibration"))
                        .clicked()
                    {
                        commands.push((k, DeviceCommand::CalibrationOff));
                    }
                } else if ui
                    .add_enabled(can, egui::Button::new("Calibrate again…"))
                    .clicked()
                {
                    commands.push((k, DeviceCommand::CalibrationOn));
                }
            });
        }
    }
}
