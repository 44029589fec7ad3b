//! `hedgehog live`: the live view's window, with its own logging session
//! when a device or a simulator is named, or watching a log read-only.

use std::process::ExitCode;

use anyhow::Context;

use super::{addresses, prepare_log, todays_trip};
use crate::cli::LiveArgs;

/// Opens the window; returns when it is closed.
pub fn run(args: LiveArgs) -> anyhow::Result<ExitCode> {
    use hedgehog::live::{DeviceLink, LiveConfig};
    use hedgehog::session::{LogSession, SessionOptions, SimDevice};
    hedgehog::live::check_display()?;
    if let Some(watch) = args.watch {
        anyhow::ensure!(
            watch.exists(),
            "--watch {}: no such station log (start `hedgehog log --db {}` first, or use --db to log here)",
            watch.display(),
            watch.display()
        );
        let mut config = LiveConfig::new(watch);
        config.trip = args.trip;
        config.read_only = true;
        config.db_note = "--watch".into();
        close_on_signal(&config)?;
        hedgehog::live::run(config)?;
        return Ok(ExitCode::SUCCESS);
    }
    let (db, note) = match args.db {
        Some(db) => (db, "--db"),
        None => (hedgehog::live::default_db(), "default; --db FILE to change"),
    };
    let addresses = addresses(&args.devices.device, &args.devices.tcp, &args.devices.ble)?;
    let has_device = !addresses.is_empty() || args.sim.is_some();
    let mut config = LiveConfig::new(db.clone());
    config.db_note = note.into();
    if has_device {
        let trip = args.trip.clone().unwrap_or_else(todays_trip);
        config.trip = Some(trip.clone());
        let opts = SessionOptions {
            addresses,
            sim: args.sim.as_ref().map(|scenario| {
                let speed = if scenario == "ferenc" { 240.0 } else { 30.0 };
                SimDevice::new(scenario, args.speed.unwrap_or(speed), None)
            }),
            db: db.clone(),
            trip,
            model: args.model,
            legs: Default::default(),
            station_prefix: String::new(),
        };
        prepare_log(&db, &opts.trip, None)?;
        let (tx, rx) = std::sync::mpsc::channel();
        let wake = config.wake.clone();
        let session = LogSession::start(&opts, move |name, s| {
            let _ = tx.send((name.to_string(), s));
            if let Some(c) = wake.get() {
                c.request_repaint();
            }
        })?;
        if let (Some(name), Some(path)) = (&args.sim, session.sim_path()) {
            eprintln!("simulated {} playing {name} on {path}", args.model);
        }
        config.devices = session
            .devices()
            .filter_map(|d| {
                Some(DeviceLink {
                    name: d.name.clone(),
                    model: d.model,
                    commands: session.commands(&d.name)?,
                })
            })
            .collect();
        config.status = Some(rx);
        config.session = Some(session);
    } else {
        config.trip = args.trip;
    }
    eprintln!("hedgehog live: station log {}", db.display());
    close_on_signal(&config)?;
    hedgehog::live::run(config)?;
    Ok(ExitCode::SUCCESS)
}

/// Ctrl-C or SIGTERM closes the window as its close button does: the
/// daemon (if any) finishes the packet in hand and the log is closed.
fn close_on_signal(config: &hedgehog::live::LiveConfig) -> anyhow::Result<()> {
    let wake = config.wake.clone();
    ctrlc::set_handler(move || match wake.get() {
        Some(c) => {
            c.send_viewport_cmd(egui::ViewportCommand::Close);
            c.request_repaint();
        }
        None => std::process::exit(130),
    })
    .context("installing the Ctrl-C handler")
}
