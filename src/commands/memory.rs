//! `hedgehog memory`: reads a DistoX's data store back — the shots it keeps
//! whether or not a host took them (silent mode, another app, a dead
//! laptop) — and writes them as CSV or folds them into a trip of the
//! station log without doubling what the log has.
//!
//! The store is read whole (`distox_protocol::memory`: the A3's blocks, the
//! X310 family's segments, oldest first), with a progress bar on a terminal
//! (a line every tenth otherwise); `--last N` keeps the newest N.
//! With `--db`, the dump is kept in the log (`memory_dumps`, also when the
//! device stops answering part way: nothing read is lost), and its shots
//! are folded into the trip (`hedgehog::recovery`: the ones the log lacks
//! added as recovered shots, placed at no station). Run again, it adds
//! nothing.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use distox_protocol::memory::{Layout, Stored, StoredKind, decode};

use super::device_choice::{DeviceChoice, open_device};

/// `hedgehog memory`.
#[derive(clap::Args)]
pub struct MemoryArgs {
    #[command(flatten)]
    pub device: DeviceChoice,
    /// Keep only the newest N shots of the dump (the whole store is read all the same).
    #[arg(long, value_name = "N", conflicts_with = "all")]
    pub last: Option<usize>,
    /// Every shot the store holds (the default).
    #[arg(long)]
    pub all: bool,
    /// Fold the shots into this station log (created if new): those it lacks are added.
    #[arg(long, value_name = "FILE")]
    pub db: Option<PathBuf>,
    /// The trip recovered shots go to (default: today's, as `hedgehog log`).
    #[arg(long, requires = "db")]
    pub trip: Option<String>,
    /// Write the shots (and calibration readings) as CSV to this file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
}

/// Bytes asked for in one memory read.
const CHUNK: u16 = 256;

/// Runs `hedgehog memory`.
pub fn run(a: MemoryArgs) -> anyhow::Result<ExitCode> {
    let model = a.device.model;
    if model == distox_protocol::DeviceModel::Bric {
        return bric(&a);
    }
    let layout = Layout::of(model).with_context(|| {
        format!(
            "a {model} keeps no data store this command reads (DistoX A3, X310 and DistoX-BLE do)"
        )
    })?;
    let mut opened = open_device(&a.device)?;
    let name = opened.link.name().to_string();
    let mut store = a.db.as_deref().map(super::open_log).transpose()?;
    let device = match store.as_mut() {
        Some(s) => Some(s.device_or_new(model, &name)?),
        None => None,
    };
    // Read the whole store, a chunk at a time.
    let total = layout.len();
    let mut bytes = Vec::with_capacity(total);
    let mut told = 0;
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    while bytes.len() < total {
        let at = bytes.len();
        let len = CHUNK.min((total - at) as u16);
        let read = opened.link.read_memory(at as u16, len).and_then(|data| {
            if data.is_empty() {
                Err(hedgehog::calibration::CalibrationLinkError::Timeout {
                    device: name.clone(),
                    what: format!("a memory read at {at:#06x} that gave no bytes"),
                    waited: std::time::Duration::ZERO,
                })
            } else {
                Ok(data)
            }
        });
        match read {
            Ok(data) => bytes.extend_from_slice(&data[..(len as usize).min(data.len())]),
            Err(e) => {
                let kept = match (store.as_mut(), device) {
                    (Some(s), Some(d)) => {
                        s.store_memory_dump(d, &hedgehog::store::now_utc(), &bytes, false)?;
                        "; what was read is kept in the log's memory_dumps"
                    }
                    _ => "",
                };
                return Err(anyhow::anyhow!(e)).with_context(|| {
                    format!(
                        "{name}: the data store read stopped at {at:#06x} ({at} of {total} bytes read{kept})"
                    )
                });
            }
        }
        if terminal {
            // A bar on a terminal, drawn over itself.
            let done = bytes.len() * 30 / total;
            eprint!(
                "\r\x1b[2K{name}: [{}{}] {} of {total} bytes",
                "#".repeat(done),
                ".".repeat(30 - done),
                bytes.len()
            );
        } else if bytes.len() * 10 / total > told {
            told = bytes.len() * 10 / total;
            eprintln!("{name}: read {} of {total} bytes", bytes.len());
        }
    }
    if terminal {
        eprintln!();
    }
    if let (Some(s), Some(d)) = (store.as_mut(), device) {
        s.store_memory_dump(d, &hedgehog::store::now_utc(), &bytes, true)?;
    }
    let entries = decode(layout, &bytes).with_context(|| format!("{name}: the data store"))?;
    let mut shots: Vec<&Stored> = entries
        .iter()
        .filter(|e| matches!(e.kind, StoredKind::Shot { .. }))
        .collect();
    if let Some(n) = a.last {
        shots.drain(..shots.len().saturating_sub(n));
    }
    if let Some(path) = &a.csv {
        write_csv(path, model, &entries, &shots)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let mut out = std::io::stdout().lock();
    match store.as_mut() {
        Some(s) => {
            let trip = a.trip.clone().unwrap_or_else(super::todays_trip);
            let f = hedgehog::recovery::fold(
                s,
                model,
                hedgehog::recovery::TripTarget::Named(&trip),
                &shots,
            )?;
            writeln!(
                out,
                "{name}: {} shots in its memory: {} already in the log, {} added to trip {trip:?} as recovered shots (placed at no station)",
                f.in_memory, f.known, f.added
            )?;
        }
        None => writeln!(out, "{name}: {} shots in its memory", shots.len())?,
    }
    Ok(ExitCode::SUCCESS)
}

/// How long a BRIC may stay silent before everything it kept has come.
const BRIC_QUIET: std::time::Duration = std::time::Duration::from_secs(3);

/// A BRIC: asked for every shot it keeps through Last Time, the shots it
/// sends folded into the trip by what they are (time stamp and readings).
fn bric(a: &MemoryArgs) -> anyhow::Result<ExitCode> {
    let mut opened = open_device(&a.device)?;
    let name = opened.link.name().to_string();
    let shots = opened
        .link
        .bric_everything(BRIC_QUIET, |n| {
            if n % 100 == 0 {
                eprintln!("{name}: {n} shots so far");
            }
        })
        .with_context(|| format!("{name}: asking for every shot it keeps"))?;
    let mut raws: Vec<hedgehog::store::BricShotRaw<'_>> = shots
        .iter()
        .filter_map(|s| match &s.reading {
            distox_protocol::shot::Reading::Bric(b) => Some(hedgehog::store::BricShotRaw {
                raw: &s.raw,
                shot: *b,
            }),
            _ => None,
        })
        .collect();
    if let Some(n) = a.last {
        raws.drain(..raws.len().saturating_sub(n));
    }
    if let Some(path) = &a.csv {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?,
        );
        writeln!(f, "index,time,distance_m,azimuth_deg,inclination_deg,raw")?;
        for r in &raws {
            let t = r.shot.time;
            writeln!(
                f,
                "{},{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:02},{:.3},{:.2},{:.2},{}",
                r.shot
                    .metadata
                    .map_or(String::new(), |m| m.index.to_string()),
                t.year,
                t.month,
                t.day,
                t.hour,
                t.minute,
                t.second,
                t.centisecond,
                r.shot.distance_m,
                r.shot.azimuth_deg,
                r.shot.inclination_deg,
                hex(r.raw)
            )?;
        }
        f.flush()?;
    }
    let mut out = std::io::stdout().lock();
    match &a.db {
        Some(db) => {
            let mut store = super::open_log(db)?;
            let trip = a.trip.clone().unwrap_or_else(super::todays_trip);
            let f = hedgehog::recovery::fold_bric(
                &mut store,
                hedgehog::recovery::TripTarget::Named(&trip),
                &raws,
            )?;
            writeln!(
                out,
                "{name}: {} shots in its memory: {} already in the log, {} added to trip {trip:?} as recovered shots (placed at no station)",
                f.in_memory, f.known, f.added
            )?;
        }
        None => writeln!(out, "{name}: {} shots in its memory", raws.len())?,
    }
    Ok(ExitCode::SUCCESS)
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn write_csv(
    path: &std::path::Path,
    model: distox_protocol::DeviceModel,
    entries: &[Stored],
    shots: &[&Stored],
) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "slot,kind,hot,distance_m,azimuth_deg,inclination_deg,roll_deg,raw,vector_raw"
    )?;
    let wanted: std::collections::BTreeSet<usize> = shots.iter().map(|s| s.slot).collect();
    for e in entries {
        match &e.kind {
            StoredKind::Shot {
                measurement,
                vector,
            } if wanted.contains(&e.slot) => {
                let r = hedgehog::recovery::recovered(model, e.slot, *measurement, *vector);
                writeln!(
                    f,
                    "{},shot,{},{:.3},{:.2},{:.2},{},{},{}",
                    e.slot,
                    e.hot,
                    r.distance_m,
                    r.azimuth_deg,
                    r.inclination_deg,
                    r.roll_deg.map_or(String::new(), |x| format!("{x:.1}")),
                    hex(measurement),
                    vector.map_or(String::new(), |v| hex(&v))
                )?;
            }
            StoredKind::Calibration { g, m } => {
                writeln!(
                    f,
                    "{},calibration,{},,,,,{},{}",
                    e.slot,
                    e.hot,
                    hex(g),
                    hex(m)
                )?;
            }
            _ => {}
        }
    }
    f.flush()?;
    Ok(())
}
