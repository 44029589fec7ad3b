//! `hedgehog calibrate`: collect a calibration session from a device into
//! the station log, compute its coefficients (PocketTopo's algorithm, the
//! `distox-calibration` crate), write them to the device and read them
//! back, check a device's current coefficients on a fresh session, and
//! list the sessions a log holds; the check before a trip is
//! `calibrate_trip`'s.
//!
//! Each subcommand is one short conversation with the device
//! (`hedgehog::calibration::CalibrationLink`) or none; none of them logs
//! survey shots.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use distox_calibration::{Calibration, Reading, Variant, Verdict};
use distox_protocol::DeviceModel;
use distox_protocol::coefficients::{CoefficientBlock, Coefficients, SensorCoefficients};
use hedgehog::calibration::sessions;

pub use super::device_choice::DeviceChoice;
use super::device_choice::open_device;
use serde_json::{Value, json};

/// `hedgehog calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    pub command: CalibrateCommand,
}

/// What to do.
#[derive(clap::Subcommand)]
pub enum CalibrateCommand {
    /// Switch the device into calibration mode, store its G/M readings in the station log
    /// as a calibration session, and switch it back.
    Collect(CollectArgs),
    /// Compute the coefficients of a calibration session (or a readings file) and say how
    /// good they are.
    Compute(ComputeArgs),
    /// Compute, then write the coefficients to the device four bytes at a time, checking
    /// each reply, and read the whole block back.
    Write(WriteArgs),
    /// Read the device's coefficient block.
    Read(ReadArgs),
    /// Judge the device's current coefficients on a fresh session without writing: its
    /// delta on those readings and a verdict (exit code 1 when poor).
    Check(CheckArgs),
    /// List the calibration sessions of a station log.
    Sessions(SessionsArgs),
    /// The check before a trip: a mark shot at four rolls, a leg forward and back, stored
    /// as a check session (never as survey shots) and judged: does the calibration still
    /// hold? (exit code 1 when not).
    BeforeTrip(super::calibrate_trip::BeforeTripArgs),
}

/// Where the readings come from.
#[derive(clap::Args)]
pub struct SourceArgs {
    /// A station log holding calibration sessions.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "csv",
        required_unless_present = "csv"
    )]
    pub db: Option<PathBuf>,
    /// The session number (`hedgehog calibrate sessions`); default: the newest.
    #[arg(long, requires = "db")]
    pub session: Option<usize>,
    /// A readings file: gx,gy,gz,mx,my,mz raw a line, `#` comments, groups of four in order.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Also the non-linear G coefficients (firmware 2.3 and later).
    #[arg(long)]
    pub nonlinear: bool,
}

#[derive(clap::Args)]
pub struct CollectArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    /// The station log (created if new).
    #[arg(long, value_name = "FILE")]
    pub db: PathBuf,
    /// Readings to take (the standard session: 56, in 14 groups of four).
    #[arg(long, default_value_t = 56)]
    pub count: usize,
    /// Seconds to wait for each reading before giving up.
    #[arg(long, default_value_t = 120.0)]
    pub patience: f64,
}

#[derive(clap::Args)]
pub struct ComputeArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// One JSON object: delta, iterations, coefficients, per-shot errors, groups, coverage.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct WriteArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    #[command(flatten)]
    pub source: SourceArgs,
    /// Refuse a calibration whose delta is above this.
    #[arg(long, default_value_t = distox_calibration::report::POOR_DELTA)]
    pub max_delta: f64,
    /// Write even a calibration that is poor (a delta above --max-delta, a group that
    /// disagrees, too little coverage).
    #[arg(long)]
    pub force: bool,
}

#[derive(clap::Args)]
pub struct ReadArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    /// One JSON object: the block's bytes and the coefficients.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    #[command(flatten)]
    pub source: SourceArgs,
    /// One JSON object: delta, verdict, per-shot errors.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct SessionsArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: PathBuf,
}

/// Runs `hedgehog calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        CalibrateCommand::Collect(a) => collect(a),
        CalibrateCommand::Compute(a) => compute(a),
        CalibrateCommand::Write(a) => write(a),
        CalibrateCommand::Read(a) => read(a),
        CalibrateCommand::Check(a) => check(a),
        CalibrateCommand::Sessions(a) => list(a),
        CalibrateCommand::BeforeTrip(a) => super::calibrate_trip::run(a),
    }
}

fn collect(a: CollectArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        a.count >= distox_calibration::MIN_READINGS
            && a.count.is_multiple_of(distox_calibration::GROUP_SIZE),
        "--count {}: take at least {} readings, in groups of {}",
        a.count,
        distox_calibration::MIN_READINGS,
        distox_calibration::GROUP_SIZE
    );
    anyhow::ensure!(
        a.patience.is_finite() && (0.1..=3600.0).contains(&a.patience),
        "--patience {}: give seconds, from 0.1 to 3600",
        a.patience
    );
    let mut store = super::open_log(&a.db)?;
    let mut opened = open_device(&a.device)?;
    let name = opened.link.name().to_string();
    let device = store.device_or_new(opened.link.model(), &name)?;
    let was = opened
        .link
        .set_calibration_mode(true)
        .context("entering calibration mode")?;
    eprintln!(
        "{name}: calibration mode on{}; take {} shots: 14 directions, four rolls each",
        if was { " (it was already)" } else { "" },
        a.count
    );
    let taken = opened.link.collect(
        a.count,
        Duration::from_secs_f64(a.patience),
        |packets, raw, dedupe| {
            store.store_calibration(
                device,
                packets,
                raw,
                &hedgehog::store::now_utc(),
                dedupe,
                &[],
            )
        },
        |n| {
            if n.is_multiple_of(distox_calibration::GROUP_SIZE) {
                eprintln!("{n} of {} readings stored", a.count);
            }
        },
    );
    // Calibration mode off again whatever happened, then report.
    let off = opened.link.set_calibration_mode(false);
    let taken = taken.context("collecting the calibration readings")?;
    off.context("leaving calibration mode")?;
    let all = sessions(&store)?;
    let session = all
        .iter()
        .rev()
        .find(|s| s.device == Some(device.0))
        .context("the readings just stored are not in the log")?;
    if session.readings.len() > taken.len() {
        eprintln!(
            "hedgehog: this device's readings from less than {} minutes before count in the same session ({} readings); compute with --session {} knowing that",
            (hedgehog::calibration::sessions::SESSION_GAP_SECONDS / 60.0) as u32,
            session.readings.len(),
            session.number
        );
    }
    println!(
        "session {}: {} readings stored from {name} ({} in this session); calibration mode off",
        session.number,
        taken.len(),
        session.readings.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// The readings named by `--db`/`--session` or `--csv`, with a label.
fn readings(s: &SourceArgs) -> anyhow::Result<(Vec<Reading>, String)> {
    if let Some(path) = &s.csv {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let r =
            distox_calibration::csv::read(&text).with_context(|| format!("{}", path.display()))?;
        return Ok((r, path.display().to_string()));
    }
    let db = s.db.as_deref().unwrap_or(Path::new(""));
    let store = super::open_log_read_only(db)?;
    let all = sessions(&store)?;
    let session = match s.session {
        Some(n) => all.iter().find(|x| x.number == n).with_context(|| {
            format!(
                "{}: no calibration session {n} (it has {})",
                db.display(),
                all.len()
            )
        })?,
        None => all
            .last()
            .with_context(|| format!("{}: no calibration readings", db.display()))?,
    };
    if session.unpaired > 0 {
        eprintln!(
            "hedgehog: session {}: {} packets without their G or M partner left out",
            session.number, session.unpaired
        );
    }
    Ok((
        session.readings.clone(),
        format!("{} session {}", db.display(), session.number),
    ))
}

fn calibrate(s: &SourceArgs) -> anyhow::Result<(Calibration, String)> {
    let (r, label) = readings(s)?;
    let variant = if s.nonlinear {
        Variant::NonLinear
    } else {
        Variant::Linear
    };
    let c = distox_calibration::compute(&r, variant).with_context(|| label.clone())?;
    Ok((c, label))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn sensor_json(s: &SensorCoefficients) -> Value {
    json!({ "b": s.b, "a": s.a })
}

fn coefficients_json(c: &Coefficients) -> Value {
    json!({ "g": sensor_json(&c.g), "m": sensor_json(&c.m), "nonlinear": c.nonlinear })
}

fn compute(a: ComputeArgs) -> anyhow::Result<ExitCode> {
    let (c, label) = calibrate(&a.source)?;
    let s = &c.solution;
    let block = CoefficientBlock::encode(&s.coefficients);
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = json!({
            "source": label,
            "readings": c.shots.len(),
            "variant": if a.source.nonlinear { "nonlinear" } else { "linear" },
            "delta": s.delta,
            "iterations": s.iterations,
            "converged": s.converged,
            "dip_degrees": c.dip_degrees,
            "g_coverage_percent": c.g_coverage,
            "m_coverage_percent": c.m_coverage,
            "verdict": verdict_word(c.verdict),
            "summary": c.summary(),
            "reasons": c.reasons,
            "coefficients": coefficients_json(&s.coefficients),
            "block": hex(block.as_bytes()),
            "shots": c.shots.iter().map(|e| json!({
                "shot": e.index + 1,
                "error_degrees": e.degrees,
                "fit_error_degrees": e.fit_degrees,
                "g_length": e.g_length,
                "m_length": e.m_length,
            })).collect::<Vec<_>>(),
            "groups": c.groups.iter().map(|g| json!({
                "first_shot": g.first + 1,
                "spread_degrees": g.degrees,
                "worst_shot": g.worst + 1,
            })).collect::<Vec<_>>(),
        });
        writeln!(out, "{v}")?;
        return Ok(ExitCode::SUCCESS);
    }
    writeln!(
        out,
        "{label}: {} readings, {} calibration",
        c.shots.len(),
        if a.source.nonlinear {
            "non-linear"
        } else {
            "linear"
        }
    )?;
    writeln!(
        out,
        "delta {:.4} after {} rounds{} (PocketTopo's measure: good at most {}, poor above {})",
        s.delta,
        s.iterations,
        if s.converged { "" } else { ", not settled" },
        distox_calibration::report::GOOD_DELTA,
        distox_calibration::report::POOR_DELTA
    )?;
    writeln!(
        out,
        "dip {:.1}°; directions covered: G {:.0}%, M {:.0}%",
        c.dip_degrees, c.g_coverage, c.m_coverage
    )?;
    let mut worst: Vec<_> = c.shots.iter().collect();
    worst.sort_by(|x, y| y.degrees.total_cmp(&x.degrees));
    let words: Vec<String> = worst
        .iter()
        .take(5)
        .map(|e| format!("shot {} {:.2}°", e.index + 1, e.degrees))
        .collect();
    writeln!(out, "worst shots: {}", words.join(", "))?;
    let groups: Vec<String> = c
        .groups
        .iter()
        .map(|g| format!("{}–{} {:.2}°", g.first + 1, g.first + 4, g.degrees))
        .collect();
    writeln!(out, "group spreads: {}", groups.join(", "))?;
    writeln!(out, "block at 0x8010: {}", hex(block.as_bytes()))?;
    writeln!(out, "{}", c.summary())?;
    Ok(ExitCode::SUCCESS)
}

fn verdict_word(v: Verdict) -> &'static str {
    match v {
        Verdict::Good => "good",
        Verdict::Usable => "usable",
        Verdict::Poor => "poor",
    }
}

fn write(a: WriteArgs) -> anyhow::Result<ExitCode> {
    let (c, label) = calibrate(&a.source)?;
    let delta = c.solution.delta;
    eprintln!("{label}: {}", c.summary());
    if !a.force && delta > a.max_delta {
        bail!(
            "not written: delta {delta:.3} is above {}; recalibrate, or write it anyway with --force",
            a.max_delta
        );
    }
    if !a.force && !c.flaws.is_empty() {
        bail!(
            "not written: {}; recalibrate, or write it anyway with --force",
            c.flaws.join("; ")
        );
    }
    let block = CoefficientBlock::encode(&c.solution.coefficients);
    let mut opened = open_device(&a.device)?;
    let link = &mut opened.link;
    let holds = distox_protocol::ops::coefficient_len(link.model(), link.firmware());
    if block.as_bytes().len() > holds {
        bail!(
            "{}: this {} (firmware {}) holds only the linear coefficients; compute without --nonlinear",
            link.name(),
            link.model(),
            link.firmware()
                .map(|f| f.to_string())
                .unwrap_or("unknown".into())
        );
    }
    let back = link.write_coefficients(&block)?;
    let how = if link.model() == DeviceModel::XBle {
        "in 3E block writes cut to the link's MTU".to_string()
    } else {
        format!("in {} four-byte writes", back.as_bytes().len().div_ceil(4))
    };
    println!(
        "{}: wrote {} bytes at 0x8010 {how}, each checked against its reply; read back {} bytes: the same",
        link.name(),
        block.as_bytes().len(),
        back.as_bytes().len()
    );
    println!("block: {}", hex(back.as_bytes()));
    Ok(ExitCode::SUCCESS)
}

fn read(a: ReadArgs) -> anyhow::Result<ExitCode> {
    let mut opened = open_device(&a.device)?;
    let block = opened.link.read_coefficients()?;
    let c = block.coefficients();
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = json!({
            "device": opened.link.name(),
            "firmware": opened.link.firmware().map(|f| f.to_string()),
            "block": hex(block.as_bytes()),
            "coefficients": coefficients_json(&c),
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(
            out,
            "{}: {} bytes at 0x8010: {}",
            opened.link.name(),
            block.as_bytes().len(),
            hex(block.as_bytes())
        )?;
        for (name, s) in [("G", &c.g), ("M", &c.m)] {
            writeln!(out, "{name} offset {:?}, matrix {:?}", s.b, s.a)?;
        }
        if let Some(n) = c.nonlinear {
            writeln!(out, "non-linear {n:?}")?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn check(a: CheckArgs) -> anyhow::Result<ExitCode> {
    let (r, label) = readings(&a.source)?;
    let mut opened = open_device(&a.device)?;
    let block = opened.link.read_coefficients()?;
    let c = distox_calibration::check(&r, &block.coefficients()).with_context(|| label.clone())?;
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = json!({
            "device": opened.link.name(),
            "source": label,
            "block": hex(block.as_bytes()),
            "delta": c.solution.delta,
            "dip_degrees": c.dip_degrees,
            "verdict": verdict_word(c.verdict),
            "summary": c.summary(),
            "reasons": c.reasons,
            "shots": c.shots.iter().map(|e| json!({
                "shot": e.index + 1,
                "error_degrees": e.degrees,
            })).collect::<Vec<_>>(),
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(
            out,
            "{}: its coefficients on {label} ({} readings): delta {:.4}, dip {:.1}°",
            opened.link.name(),
            r.len(),
            c.solution.delta,
            c.dip_degrees
        )?;
        writeln!(out, "{}", c.summary())?;
    }
    Ok(if c.verdict == Verdict::Poor {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn list(a: SessionsArgs) -> anyhow::Result<ExitCode> {
    let store = super::open_log_read_only(&a.db)?;
    let mut out = std::io::stdout().lock();
    let all = sessions(&store)?;
    if all.is_empty() {
        writeln!(out, "{}: no calibration readings", a.db.display())?;
    }
    for s in all {
        writeln!(
            out,
            "session {}: {} readings, {} to {}{}",
            s.number,
            s.readings.len(),
            s.first_at,
            s.last_at,
            if s.unpaired > 0 {
                format!(", {} unpaired packets", s.unpaired)
            } else {
                String::new()
            }
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
