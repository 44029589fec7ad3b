//! `hedgehog log`: a logging session (`hedgehog::session`) on the
//! devices named and an optional simulator, one status line per event on
//! standard output, until Ctrl-C.

use std::io::{self, Write};
use std::process::ExitCode;

use anyhow::Context;

use super::{addresses, prepare_log, todays_trip};
use crate::cli::{LogArgs, SplaysAt};

/// Logs until Ctrl-C; exit code 2 when a device failed.
pub fn run(args: LogArgs) -> anyhow::Result<ExitCode> {
    use hedgehog::daemon::Status;
    use hedgehog::session::{LogSession, SessionOptions, SimDevice};
    use std::sync::atomic::Ordering;
    let addresses = addresses(&args.devices.device, &args.devices.tcp, &args.devices.ble)?;
    let trip = args.trip.clone().unwrap_or_else(todays_trip);
    let many = addresses.len() + usize::from(args.sim.is_some()) > 1;
    let opts = SessionOptions {
        addresses,
        sim: args
            .sim
            .as_ref()
            .map(|scenario| SimDevice::new(scenario, args.speed, args.order)),
        db: args.db.clone(),
        trip: trip.clone(),
        model: args.model,
        legs: hedgehog::survey::legs::LegRules {
            shots: args.leg_shots as usize,
            splays: match args.splays_at {
                SplaysAt::To => hedgehog::survey::legs::SplayPolicy::AtTo,
                SplaysAt::From => hedgehog::survey::legs::SplayPolicy::AtFrom,
            },
            ..Default::default()
        },
        station_prefix: args.station_prefix.clone(),
    };
    prepare_log(&args.db, &trip, args.start.as_deref())?;
    let quiet = args.quiet;
    let session = LogSession::start(&opts, move |name, s| {
        if quiet && matches!(s, Status::Shot { .. }) {
            return;
        }
        if many {
            let _ = writeln!(io::stdout(), "[{name}] {s}");
        } else {
            let _ = writeln!(io::stdout(), "{s}");
        }
    })?;
    if let (Some(name), Some(path)) = (&args.sim, session.sim_path()) {
        eprintln!("simulated {} playing {name} on {path}", args.model);
    }
    {
        let stop = session.stop_flag();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    eprintln!(
        "logging into {} (trip {trip:?}); Ctrl-C to stop",
        args.db.display()
    );
    let outcome = session.join();
    let failed = !outcome.failures.is_empty() || outcome.panicked;
    for (name, e) in outcome.failures {
        eprintln!("hedgehog log: {name}: {:#}", anyhow::Error::from(e));
    }
    eprintln!(
        "hedgehog log: {} shots stored; station log closed",
        outcome.shots
    );
    Ok(if !failed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
