//! `hedgehog sim`: a simulated device (`distox_sim::setup`) on a
//! pseudo-terminal or a TCP address; its first line on standard output says
//! where to connect. What its surveyor says at the station follows as
//! `surveyor: …` lines, and with `--say-into LOG` is applied to that log.

use std::io::{self, Write};
use std::process::ExitCode;

use crate::cli::{SimArgs, SyntheticQuality};

/// Runs the simulator until its scenario ends.
pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    use distox_sim::setup::{Listen, Order, Scenario, SimOptions, build};
    anyhow::ensure!(
        args.interval.is_finite() && (0.001..=3600.0).contains(&args.interval),
        "--interval {}: give the time between shots, from 0.001 to 3600 seconds",
        args.interval
    );
    let faults = args
        .faults
        .as_deref()
        .map(|f| distox_sim::duplex::Faults::parse(f, args.seed))
        .transpose()
        .map_err(|e| anyhow::anyhow!("--faults: {e}"))?;
    let calibration = match args.calibration.as_deref() {
        None => None,
        Some("bundled") => Some(Scenario::from_name(
            distox_sim::setup::CALIBRATION_SESSION,
            args.seed,
        )),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| anyhow::anyhow!("--calibration {p}: {e}"))?;
            let readings = distox_sim::setup::calibration_readings(&text).ok_or_else(|| {
                anyhow::anyhow!(
                    "--calibration {p}: not a readings file (gx,gy,gz,mx,my,mz raw int16 a line)"
                )
            })?;
            Some(Scenario::Calibration(readings))
        }
    };
    let calibration = calibration.map(|c| match c {
        Scenario::Calibration(mut readings) => {
            distox_sim::setup::near_steel(&mut readings, &args.magnet);
            Scenario::Calibration(readings)
        }
        other => other,
    });
    let scenario = match (args.survey, args.recording, args.synthetic) {
        _ if calibration.is_some() => calibration.unwrap_or(Scenario::Idle),
        _ if args.before_trip => Scenario::Shots(distox_sim::surveyor::before_trip()),
        (Some(p), _, _) => Scenario::Survey(p).in_order(args.order.unwrap_or(Order::Table)),
        (_, Some(p), _) => Scenario::Recording(p),
        (_, _, Some(q)) => Scenario::Synthetic(distox_sim::synthetic::CaveSpec {
            seed: args.seed,
            stations: args.stations,
            splays_per_station: args.splays,
            quality: match q {
                SyntheticQuality::Good => distox_sim::synthetic::Quality::Good,
                SyntheticQuality::Bad => distox_sim::synthetic::Quality::Bad,
            },
            ..Default::default()
        })
        .in_order(args.order.unwrap_or(Order::Walk)),
        _ => Scenario::Idle,
    };
    let opts = SimOptions {
        model: hedgehog::sim_device::sim_model(args.model)?,
        firmware: args
            .firmware
            .map(|f| distox_sim::Firmware::with_patch(f.major, f.minor, f.patch)),
        scenario,
        interval: std::time::Duration::from_secs_f64(args.interval),
        speed: args.speed,
        faults,
        listen: match args.listen {
            Some(a) => Listen::Tcp(a),
            None => Listen::Pty,
        },
    };
    let _ = args.pty;
    let calibrating = matches!(opts.scenario, Scenario::Calibration(_));
    let mut runner = build(&opts)?;
    if !calibrating && !runner.near_steel(&args.magnet) {
        anyhow::bail!("--magnet: the simulated BRIC and SAPs model no magnetic field");
    }
    let silent: Vec<usize> = args.silent.iter().flat_map(|r| r.clone()).collect();
    if !runner.silent_shots(&silent) {
        anyhow::bail!("--silent: the simulated BRIC and SAPs have no silent mode");
    }
    if let Some(n) = args.clear_memory_after
        && !runner.clear_memory_after(n)
    {
        anyhow::bail!("--clear-memory-after: only the simulated BRIC numbers its shots by index");
    }
    if args.bad_calibration && !runner.miscalibrate() {
        anyhow::bail!(
            "--bad-calibration: the simulated BRIC and SAPs have no calibration coefficients"
        );
    }
    let mut out = io::stdout().lock();
    writeln!(out, "{}", runner.describe())?;
    out.flush()?;
    drop(out);
    // The simulated surveyor's words at the station: printed, and with
    // `--say-into` applied to that log as the station bar's edits (the
    // logger reads them before the next shot: each is said once the
    // device has no shot in flight).
    if !runner.station_actions().is_empty() {
        let into = args.say_into.clone();
        let trip = args.trip.clone();
        runner.hear_stations(Box::new(move |a| {
            // Whoever reads the first line may close the pipe after it:
            // the simulator plays on.
            let mut out = io::stdout().lock();
            let _ = writeln!(out, "surveyor: {a}").and_then(|()| out.flush());
            drop(out);
            if let Some(db) = &into {
                let r = hedgehog::store::Store::open(db).and_then(|mut s| {
                    let trip = trip.clone().unwrap_or_else(super::todays_trip);
                    hedgehog::sim_device::say(&mut s, &trip, &a.say)
                });
                if let Err(e) = r {
                    eprintln!("hedgehog sim: {} ({a}): {e}", db.display());
                }
            }
        }));
    }
    if args.start_on_connect {
        runner.wait_for_host()?;
    }
    let (taken, unsent) = runner.run()?;
    eprintln!("hedgehog sim: {taken} shots taken, {unsent} packets unacknowledged");
    Ok(ExitCode::SUCCESS)
}
