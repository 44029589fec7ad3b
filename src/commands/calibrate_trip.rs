//! `hedgehog calibrate before-trip`: the check a careful caver makes at the
//! entrance. The caver shoots a mark four times, rolling the device a
//! quarter turn between shots, then a leg to a second mark forward and,
//! from there, back. Each shot is stored as it comes — in the station
//! log's check sessions (`calibration_checks`), never as a survey leg or
//! splay — before its ack, and the six are judged by
//! `distox_calibration::before_trip`: the roll spread and the
//! forward/back disagreement against stated tolerances, in words a caver
//! acts on. Exit code 1 when the calibration does not hold.
//!
//! `--session N` judges a stored session again without a device.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use distox_calibration::before_trip::{self, CheckReading, SHOTS, Tolerances};
use hedgehog::calibration::TakenPacket;
use hedgehog::store::CheckShot;
use serde_json::json;

use super::device_choice::{DeviceChoice, open_device};

/// `hedgehog calibrate before-trip`.
#[derive(clap::Args)]
pub struct BeforeTripArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    /// The station log (created if new).
    #[arg(long, value_name = "FILE")]
    pub db: PathBuf,
    /// Judge this stored check session again instead of taking one (no device needed).
    #[arg(long, value_name = "N")]
    pub session: Option<i64>,
    /// The most a shot of the mark may lie from the four's mean direction, degrees.
    #[arg(long, value_name = "DEG", default_value_t = Tolerances::default().roll_deg)]
    pub roll_tolerance: f64,
    /// The most the back shot may lie from the forward one reversed, degrees.
    #[arg(long, value_name = "DEG", default_value_t = Tolerances::default().back_deg)]
    pub back_tolerance: f64,
    /// Seconds to wait for each shot before giving up.
    #[arg(long, default_value_t = 300.0)]
    pub patience: f64,
    /// One JSON object: the figures, the tolerances, the verdict and its words.
    #[arg(long)]
    pub json: bool,
}

/// What the caver is asked to shoot, step by step.
const STEPS: [&str; SHOTS] = [
    "the mark (at least 5 m away), device held as usual",
    "the mark again, the device rolled a quarter turn",
    "the mark again, rolled another quarter turn",
    "the mark again, rolled another quarter turn",
    "a leg forward to a second mark",
    "from the second mark, the leg back to where you stood",
];

/// Runs `hedgehog calibrate before-trip`.
pub fn run(a: BeforeTripArgs) -> anyhow::Result<ExitCode> {
    for (flag, v) in [
        ("--roll-tolerance", a.roll_tolerance),
        ("--back-tolerance", a.back_tolerance),
    ] {
        anyhow::ensure!(
            v.is_finite() && v > 0.0,
            "{flag} {v}: give a positive angle in degrees"
        );
    }
    anyhow::ensure!(
        a.patience.is_finite() && (0.1..=3600.0).contains(&a.patience),
        "--patience {}: give seconds, from 0.1 to 3600",
        a.patience
    );
    let tolerances = Tolerances {
        roll_deg: a.roll_tolerance,
        back_deg: a.back_tolerance,
    };
    let (shots, session, device) = match a.session {
        Some(n) => {
            let store = super::open_log_read_only(&a.db)?;
            let shots = store.check_shots(Some(n))?;
            anyhow::ensure!(
                !shots.is_empty(),
                "{}: no check session {n}",
                a.db.display()
            );
            (shots, n, None)
        }
        None => {
            let (shots, session, name) = take(&a)?;
            (shots, session, Some(name))
        }
    };
    let readings: Vec<CheckReading> = shots
        .iter()
        .map(|s| CheckReading {
            distance_m: s.distance_m,
            azimuth_deg: s.azimuth_deg,
            inclination_deg: s.inclination_deg,
            roll_deg: s.roll_deg,
        })
        .collect();
    let r = before_trip::judge(&readings, tolerances)
        .with_context(|| format!("{}: check session {session}", a.db.display()))?;
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = json!({
            "session": session,
            "device": device,
            "passed": r.passed(),
            "roll_spread_degrees": r.roll_spread_deg,
            "roll_worst_shot": r.roll_worst,
            "roll_span_degrees": r.roll_span_deg,
            "back_degrees": r.back_deg,
            "back_azimuth_degrees": r.back_azimuth_deg,
            "back_inclination_degrees": r.back_inclination_deg,
            "distances_m": [r.distances_m.0, r.distances_m.1],
            "tolerances": {"roll_degrees": tolerances.roll_deg, "back_degrees": tolerances.back_deg},
            "words": r.words(),
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(out, "check session {session}:")?;
        for w in r.words() {
            writeln!(out, "  {w}")?;
        }
    }
    Ok(if r.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Takes a check session from the device: the six shots, each stored
/// before its ack. Returns them as stored, the session and the device's
/// name.
fn take(a: &BeforeTripArgs) -> anyhow::Result<(Vec<CheckShot>, i64, String)> {
    let mut store = super::open_log(&a.db)?;
    let mut opened = open_device(&a.device)?;
    let name = opened.link.name().to_string();
    let device = store.device_or_new(opened.link.model(), &name)?;
    // A device left in calibration mode sends G/M readings, not shots.
    if opened
        .link
        .set_calibration_mode(false)
        .context("leaving calibration mode")?
    {
        eprintln!("{name}: it was in calibration mode; switched it off");
    }
    let session = store.new_check_session()?;
    eprintln!("{name}: check before the trip, session {session}. Shoot, in this order:");
    for (k, s) in STEPS.iter().enumerate() {
        eprintln!("  {}. {s}", k + 1);
    }
    let mut rows: BTreeMap<usize, i64> = BTreeMap::new();
    let now = hedgehog::store::now_utc;
    opened
        .link
        .take_shots(
            SHOTS,
            Duration::from_secs_f64(a.patience),
            |p, dedupe| match p {
                TakenPacket::Shot { step, shot } => {
                    let id = store.store_check_shot(
                        device,
                        session,
                        step as u32,
                        shot,
                        &now(),
                        dedupe,
                    )?;
                    rows.insert(step, id);
                    Ok(())
                }
                TakenPacket::Vector {
                    step,
                    vector,
                    roll_deg,
                } => match rows.get(&step) {
                    Some(&id) => store.store_check_vector(device, id, vector, roll_deg, dedupe),
                    None => Ok(()),
                },
            },
            |n| {
                if let Some(next) = STEPS.get(n) {
                    eprintln!("shot {n} stored; next: {next}");
                }
            },
        )
        .context("taking the check's shots")?;
    Ok((store.check_shots(Some(session))?, session, name))
}
