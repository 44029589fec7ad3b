//! The `hedgehog` command line: wires the subcommands to the library.

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use distox_protocol::DeviceModel;

#[derive(Parser)]
#[command(
    name = "hedgehog",
    version,
    about = "Field logger for cave surveyors using a DistoX"
)]
struct Cli {
    #[command(subcommand)]
    command: Commands,
}

#[derive(Subcommand)]
enum Commands {
    /// Decode packets given as hex on standard input, one per line, into JSON lines.
    Decode {
        /// Device model the packets came from: a3, x310, xble, sap5, sap6.
        #[arg(long, default_value = "x310")]
        model: DeviceModel,
    },
    /// Run a simulated DistoX; prints where to connect as its first line.
    Sim(SimArgs),
    /// Log shots from one or more devices into the station log.
    Log(LogArgs),
    /// Import an existing survey into the station log.
    Import {
        /// The station log (created if new).
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// pmls (main.csv, 7 to 17 and more fields a line), topodroid-csv,
        /// pockettopo-txt, polygon (a .cave centreline).
        #[arg(long)]
        format: ImportFormat,
        /// Name for the trip (single-trip files; default: the file's own name).
        #[arg(long)]
        trip: Option<String>,
        /// The file to import.
        path: std::path::PathBuf,
    },
    /// Open or close a scan run (while one is open, every shot is a splay), or
    /// mark shots already taken as one (`mark --from ID [--to ID]`).
    Scan {
        /// start, stop or mark.
        action: ScanAction,
        /// mark: the first shot of the scan (its id, as the daemon names it).
        #[arg(long, value_name = "ID")]
        from: Option<i64>,
        /// mark: the last shot (default: the run stays open for the shots to come).
        #[arg(long, value_name = "ID")]
        to: Option<i64>,
        /// The station log.
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// The trip (default: the newest).
        #[arg(long)]
        trip: Option<String>,
        /// Have the daemon trigger a shot every SECS seconds (X310 firmware 2.3+, DistoX-BLE).
        #[arg(long, value_name = "SECS")]
        drive: Option<f64>,
    },
    /// Set the current station (new shots are its splays, the next leg starts there), or name the next.
    Station {
        /// The station log.
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// The trip (default: the newest).
        #[arg(long)]
        trip: Option<String>,
        /// The station (created if new).
        #[arg(long, value_name = "NAME", required_unless_present_any = ["join", "next"])]
        current: Option<String>,
        /// Name the station the next leg reaches, before shooting it (a
        /// station of the cave closes a loop there); "" numbers it again.
        #[arg(long, value_name = "NAME", conflicts_with = "join")]
        next: Option<String>,
        /// Join this station into the one named by --into: two names for one
        /// point (a reversible edit; the shots keep their readings).
        #[arg(
            long,
            value_name = "NAME",
            requires = "into",
            conflicts_with = "current"
        )]
        join: Option<String>,
        /// The station --join joins into.
        #[arg(long, value_name = "NAME", requires = "join")]
        into: Option<String>,
    },
    /// Check whether a trip's turtles make one cave: isolated turtles, splits, sparse stations.
    Check {
        /// The station log.
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// The trip, checked with every station of the cave whose turtle can
        /// meet its turtles (default: the newest trip).
        #[arg(long, conflicts_with = "all")]
        trip: Option<String>,
        /// The whole cave, every trip.
        #[arg(long)]
        all: bool,
        /// One JSON object per finding, then a summary object.
        #[arg(long)]
        json: bool,
        /// Stations with at least this many splays get a turtle.
        #[arg(long, default_value_t = 20)]
        min_splays: usize,
        /// Directions sampled per turtle when estimating overlaps.
        #[arg(long, default_value_t = 256)]
        samples: usize,
    },
    /// List serial ports and the BLE devices seen within a few seconds.
    Devices {
        /// Seconds to scan for BLE devices.
        #[arg(long, default_value_t = 4.0)]
        scan: f64,
    },
    /// The live view: a window that logs a device (or a simulator) and shows the
    /// turtles growing, the check findings, the shots; or watches a log (--watch).
    Live(LiveArgs),
    /// Print station coordinates (east, north, up in metres) as CSV.
    Stations {
        /// The station log.
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// The trip (default: every trip).
        #[arg(long)]
        trip: Option<String>,
    },
    /// Export trips: PMLS input, hedgehogs, turtles, point clouds, or a Survex, Therion,
    /// Compass, TopoDroid or PocketTopo survey file.
    #[command(group(clap::ArgGroup::new("which").args(["trip", "day", "all"])))]
    Export {
        /// The station log.
        #[arg(long, value_name = "FILE")]
        db: std::path::PathBuf,
        /// The trip (default: the newest).
        #[arg(long)]
        trip: Option<String>,
        /// Every trip of that day.
        #[arg(long, value_name = "YYYY-MM-DD")]
        day: Option<String>,
        /// Every trip.
        #[arg(long)]
        all: bool,
        /// pmls, hedgehogs-json, hedgehogs-off, turtles-ply, turtles-obj, turtles-stl,
        /// points-ply, points-xyz, points-las, survex, therion, compass, topodroid-csv,
        /// pockettopo-txt.
        #[arg(long, value_name = "FMT")]
        format: String,
        /// The file to write (a folder for pmls and turtles-*). Never the station log.
        #[arg(long, value_name = "PATH")]
        out: std::path::PathBuf,
        /// Replace a file (or a folder's files) that is there already.
        #[arg(long)]
        force: bool,
    },
}

/// The devices to log from, by how they are reached.
#[derive(clap::Args)]
struct DeviceArgs {
    /// A serial device: /dev/rfcommN, a simulator's /dev/pts/N, COMn. Repeat for two devices.
    #[arg(long, value_name = "PATH")]
    device: Vec<String>,
    /// A simulator's TCP listener, e.g. 127.0.0.1:7777. Repeatable.
    #[arg(long, value_name = "ADDR")]
    tcp: Vec<String>,
    /// A BLE device by name (DistoXBLE-…, SAP6_…, BRIC4_…). Repeatable.
    #[arg(long, value_name = "NAME")]
    ble: Vec<String>,
}

#[derive(clap::Args)]
struct LogArgs {
    #[command(flatten)]
    devices: DeviceArgs,
    /// The station log (a SQLite file; created if new).
    #[arg(long, value_name = "FILE")]
    db: std::path::PathBuf,
    /// The trip shots go into (created if new; default: today's date).
    #[arg(long)]
    trip: Option<String>,
    /// The station the trip starts at: a station of an earlier trip (the
    /// survey goes on from there) or a new one. Without it, a new trip of a
    /// cave that has stations starts at a new station of its own.
    #[arg(long, value_name = "STATION")]
    start: Option<String>,
    /// Device model: a3, x310, xble.
    #[arg(long, default_value = "x310")]
    model: DeviceModel,
    /// Log from a simulated device started in this process on a pseudo-terminal:
    /// a bundled recording (ferenc, synthetic-scan, calibration), a .dxlog file, a
    /// survey main.csv or TopoDroid CSV, or synthetic-good / synthetic-bad.
    #[arg(long, value_name = "SCENARIO", num_args = 0..=1, default_missing_value = "ferenc")]
    sim: Option<String>,
    /// Speed-up factor for --sim.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// For a --sim survey: table (its rows as they are), walk (as a team walks it: each
    /// leg as three presses, then the scan of the station it reaches, at scan cadence),
    /// or splays (its splays alone, as one scan station).
    #[arg(long, default_value = "table")]
    order: distox_sim::setup::Order,
    /// Shots that make a leg (2 to 4).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=4))]
    leg_shots: u8,
    /// Where splays after a leg A→B belong: `from` (A: the surveyor shoots the leg
    /// first, then the hedgehog) or `to` (B: hedgehog first, then the leg onward).
    #[arg(long, default_value = "from")]
    splays_at: SplaysAt,
    /// Prefix of automatic station names: `--station-prefix A` names new stations A1, A2, ….
    #[arg(long, default_value = "")]
    station_prefix: String,
    /// Print nothing per shot.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct LiveArgs {
    #[command(flatten)]
    devices: DeviceArgs,
    /// A simulated device in this process: a bundled recording (synthetic-scan, the
    /// default: a scan survey of three stations; ferenc; calibration), a .dxlog file, a
    /// survey main.csv, or synthetic-good / synthetic-bad.
    #[arg(long, value_name = "SCENARIO", num_args = 0..=1, default_missing_value = "synthetic-scan")]
    sim: Option<String>,
    /// Speed-up factor for --sim (default: 240 for the bundled ferenc recording, which
    /// then plays its four hours in a minute; 30 for other scenarios).
    #[arg(long)]
    speed: Option<f64>,
    /// The station log (default: live.sqlite in the user's data directory).
    #[arg(long, value_name = "FILE", conflicts_with = "watch")]
    db: Option<std::path::PathBuf>,
    /// Watch a station log another `hedgehog log` writes, read-only (no device, no edits).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["device", "tcp", "ble", "sim"])]
    watch: Option<std::path::PathBuf>,
    /// The trip (default: today's date when logging, the newest when watching).
    #[arg(long)]
    trip: Option<String>,
    /// Device model: a3, x310, xble.
    #[arg(long, default_value = "x310")]
    model: DeviceModel,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("scenario").args(["survey", "recording", "synthetic"])))]
#[command(group(clap::ArgGroup::new("endpoint").args(["pty", "listen"])))]
struct SimArgs {
    /// Serve on a new pseudo-terminal (the default).
    #[arg(long)]
    pty: bool,
    /// Serve on a TCP address instead, e.g. 127.0.0.1:7777.
    #[arg(long, value_name = "ADDR")]
    listen: Option<String>,
    /// Device model: a3, x310, xble, bric.
    #[arg(long, default_value = "x310")]
    model: DeviceModel,
    /// Firmware version, e.g. 2.5 (default: the newest for the model).
    #[arg(long)]
    firmware: Option<distox_protocol::Firmware>,
    /// Play a survey: a PMLS main.csv (7-field or TopoDroid shots layout), a TopoDroid CSV or PocketTopo text export, or a Polygon .cave.
    #[arg(long, value_name = "FILE")]
    survey: Option<std::path::PathBuf>,
    /// With --survey: table (its rows as they are, one every --interval), walk (as a team
    /// walks it: each leg as three presses, then the scan of the station it reaches, at
    /// scan cadence), or splays (its splays alone, as one scan station).
    #[arg(long, default_value = "table")]
    order: distox_sim::setup::Order,
    /// Play a .dxlog recording.
    #[arg(long, value_name = "FILE")]
    recording: Option<std::path::PathBuf>,
    /// Play a synthetic cave: good (neighbouring turtles overlap) or bad (a crawl station
    /// cut off from its neighbours, a hemisphere left unsampled).
    #[arg(long, value_name = "good|bad")]
    synthetic: Option<SyntheticQuality>,
    /// Main-line stations of the synthetic cave.
    #[arg(long, default_value_t = 8)]
    stations: usize,
    /// Splays per station of the synthetic cave.
    #[arg(long, default_value_t = 150)]
    splays: usize,
    /// Seconds between shots at speed 1.
    #[arg(long, default_value_t = 1.5)]
    interval: f64,
    /// Speed-up factor.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Faults: all, or kind[=rate],... (ack-loss, byte-drop, corrupt, split, delay, link-drop, power-cycle).
    #[arg(long)]
    faults: Option<String>,
    /// Seed for the faults and the synthetic cave.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// What `hedgehog import` reads.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ImportFormat {
    /// A PMLS main.csv and its trip files.
    Pmls,
    /// A TopoDroid CSV export.
    TopodroidCsv,
    /// A PocketTopo text export.
    PockettopoTxt,
    /// A Polygon .cave centreline.
    Polygon,
}

/// What `hedgehog scan` does.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ScanAction {
    /// Open a scan run.
    Start,
    /// Close it.
    Stop,
    /// Mark shots already taken as one.
    Mark,
}

/// Whose splays the shots after a leg are.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SplaysAt {
    /// The station the leg starts from.
    From,
    /// The station it reaches.
    To,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SyntheticQuality {
    Good,
    Bad,
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e)
            if e.downcast_ref::<io::Error>()
                .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe) =>
        {
            // The reader went away (`| head`): not an error.
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("hedgehog: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Commands::Decode { model } => {
            let stdin = io::stdin().lock();
            let stdout = BufWriter::new(io::stdout().lock());
            let summary =
                hedgehog::decode::run(model, stdin, stdout).context("decoding standard input")?;
            if summary.failed > 0 {
                eprintln!(
                    "hedgehog decode: {} of {} packet lines failed",
                    summary.failed,
                    summary.failed + summary.decoded
                );
                return Ok(ExitCode::from(1));
            }
            Ok(ExitCode::SUCCESS)
        }
        Commands::Sim(args) => sim(args),
        Commands::Log(args) => log(args),
        Commands::Live(args) => live(args),
        Commands::Stations { db, trip } => stations(&db, trip.as_deref()),
        Commands::Devices { scan } => devices(scan),
        Commands::Check {
            db,
            trip,
            all,
            json,
            min_splays,
            samples,
        } => {
            use hedgehog::geometry::checks::CheckOptions;
            use hedgehog::geometry::field::Field;
            let mut store = hedgehog::store::Store::open_read_only(&db)
                .with_context(|| format!("opening the station log {}", db.display()))?;
            // The whole cave is placed and built; the check looks at the
            // trip's stations and the cave's turtles around them.
            let (t, snap) = if all {
                (
                    None,
                    hedgehog::survey::snapshot::Snapshot::load_cave(&mut store)?,
                )
            } else {
                let t = pick_trip(&store, &db, trip.as_deref())?;
                let snap = hedgehog::survey::snapshot::Snapshot::load(&mut store, t.id)?;
                (Some(t), snap)
            };
            let cave = hedgehog::geometry::hedgehog::Hedgehogs::from_snapshot(&snap);
            let scope =
                hedgehog::geometry::scope::trip_scope(&cave, &snap.trip_stations, min_splays);
            let hh = cave.scoped(&scope);
            // Stations of other trips in scope: in it but not the trip's own.
            let around: Vec<&String> = scope
                .iter()
                .filter(|s| !snap.trip_stations.contains(*s))
                .collect();
            let trip_label = t.as_ref().map_or("the whole cave".to_string(), |t| {
                format!("trip {:?}", t.details.name)
            });
            let field = Field::new(
                hh,
                CheckOptions {
                    min_splays,
                    samples,
                    ..Default::default()
                },
            );
            let report = field.report();
            let extended = field.extended();
            let mut out = io::stdout().lock();
            let mut counts: std::collections::BTreeMap<&str, usize> =
                hedgehog::geometry::checks::FindingKind::ALL
                    .into_iter()
                    .map(|k| (k.name(), 0))
                    .collect();
            for f in &report.findings {
                *counts.entry(f.kind.name()).or_default() += 1;
                if json {
                    writeln!(out, "{}", serde_json::to_string(f)?)?;
                } else {
                    writeln!(out, "{:<9} {}", f.kind, f.message)?;
                }
            }
            if json {
                let summary = serde_json::json!({
                    "kind": "summary",
                    "trip": t.as_ref().map(|t| t.details.name.clone()),
                    "stations": scope,
                    "stations_of_other_trips": around,
                    "turtles": report.turtles,
                    "overlap_components": report.overlap_components,
                    "counts": counts,
                    "extended_points": extended.added(),
                });
                writeln!(out, "{summary}")?;
            } else {
                if !around.is_empty() {
                    writeln!(
                        out,
                        "with {} station(s) of other trips whose turtles can meet {trip_label}'s: {}",
                        around.len(),
                        around
                            .iter()
                            .map(|s| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )?;
                }
                writeln!(
                    out,
                    "{trip_label}: {} turtles, {} overlap component(s), {} finding(s), {} splay ends seen from other stations (extended hedgehogs)",
                    report.turtles,
                    report.overlap_components,
                    report.findings.len(),
                    extended.added()
                )?;
            }
            let alarm = report.findings.iter().any(|f| f.kind.is_alarm());
            Ok(if alarm {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            })
        }
        Commands::Station {
            db,
            trip,
            current,
            next,
            join,
            into,
        } => {
            let mut store = open_log(&db)?;
            if let (Some(join), Some(into)) = (join, into) {
                let find = |name: &str| -> anyhow::Result<hedgehog::store::StationId> {
                    store.find_station(name)?.ok_or_else(|| {
                        anyhow::anyhow!("{}: no station named {name:?} in the cave", db.display())
                    })
                };
                let (station, into_id) = (find(&join)?, find(&into)?);
                let edit = store.edit(&hedgehog::store::edit::Edit::JoinStations {
                    station,
                    into: into_id,
                })?;
                println!(
                    "station {join} joined into {into} (edit {}; undo separates them)",
                    edit.0
                );
                return Ok(ExitCode::SUCCESS);
            }
            let t = pick_trip(&store, &db, trip.as_deref())?;
            // Say whether a name continues a station of the cave or starts
            // a new one, so a typo does not go unseen.
            let say = |store: &mut hedgehog::store::Store, name: &str| -> anyhow::Result<String> {
                let known = store.cave_station_names()?.len();
                Ok(match store.find_station(name)? {
                    Some(id) => {
                        let trips = store.trips()?;
                        let names: Vec<String> = store
                            .station_trips(id)?
                            .into_iter()
                            .filter(|tid| *tid != t.id)
                            .filter_map(|tid| trips.iter().find(|x| x.id == tid))
                            .map(|x| format!("{:?}", x.details.name))
                            .collect();
                        if names.is_empty() {
                            "a station of this trip".to_string()
                        } else {
                            format!("the station surveyed in trip {}", names.join(", "))
                        }
                    }
                    None if known > 0 => format!(
                        "a new station; the cave has {known} others (hedgehog stations --db {} lists them)",
                        db.display()
                    ),
                    None => "a new station".to_string(),
                })
            };
            if let Some(next) = next {
                let name = Some(next.trim().to_string()).filter(|n| !n.is_empty());
                let edit = store.edit(&hedgehog::store::edit::Edit::SetNextStation {
                    trip: t.id,
                    name: name.clone(),
                })?;
                match name {
                    Some(n) => {
                        let what = match say(&mut store, &n)? {
                            w if w.starts_with("a new station") => w,
                            w => format!("{w}: the leg closes a loop there"),
                        };
                        println!(
                            "next station of trip {:?} will be {n}: {what} (edit {})",
                            t.details.name, edit.0
                        );
                    }
                    None => println!(
                        "next station of trip {:?} will be numbered (edit {})",
                        t.details.name, edit.0
                    ),
                }
            }
            let Some(current) = current else {
                return Ok(ExitCode::SUCCESS);
            };
            let what = say(&mut store, &current)?;
            let st = store.station(t.id, &current)?;
            let edit = store.edit(&hedgehog::store::edit::Edit::SetCurrentStation {
                trip: t.id,
                station: Some(st),
            })?;
            println!(
                "current station of trip {:?} is now {current}: {what} (edit {})",
                t.details.name, edit.0
            );
            Ok(ExitCode::SUCCESS)
        }
        Commands::Scan {
            action,
            from,
            to,
            db,
            trip,
            drive,
        } => {
            let mut store = open_log(&db)?;
            let t = pick_trip(&store, &db, trip.as_deref())?;
            if action == ScanAction::Mark {
                let from = from.ok_or_else(|| {
                    anyhow::anyhow!("scan mark: say where the scan began: --from ID")
                })?;
                let (run, edit) = store.mark_scan(
                    t.id,
                    hedgehog::store::ShotRowId(from),
                    to.map(hedgehog::store::ShotRowId),
                )?;
                println!(
                    "shots from {from}{} are scan run {run} (edit {}; undo restores any legs)",
                    to.map_or(" on".to_string(), |t| format!(" to {t}")),
                    edit.0
                );
            } else if action == ScanAction::Start {
                let ms = match drive {
                    Some(secs) if secs.is_finite() && (0.3..=60.0).contains(&secs) => {
                        Some((secs * 1000.0) as u32)
                    }
                    Some(secs) => {
                        anyhow::bail!("--drive {secs}: give an interval from 0.3 to 60 seconds")
                    }
                    None => None,
                };
                let id = store.start_scan(t.id, ms)?;
                println!("scan run {id} open in trip {:?}", t.details.name);
            } else {
                match store.stop_scan(t.id)? {
                    Some(id) => println!("scan run {id} closed"),
                    None => println!("no scan run was open in trip {:?}", t.details.name),
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Commands::Export {
            db,
            trip,
            day,
            all,
            format,
            out,
            force,
        } => {
            use hedgehog::export::{Format, Selection, export};
            let format: Format = format.parse()?;
            let selection = match (trip, day, all) {
                (Some(t), _, _) => Selection::Trip(t),
                (_, Some(d), _) => Selection::Day(d),
                (_, _, true) => Selection::All,
                _ => {
                    let store = hedgehog::store::Store::open_read_only(&db)
                        .with_context(|| format!("opening the station log {}", db.display()))?;
                    Selection::Trip(pick_trip(&store, &db, None)?.details.name)
                }
            };
            let s = export(&db, &selection, format, &out, force)?;
            for f in &s.files {
                println!("wrote {}", f.display());
            }
            for f in &s.replaced {
                println!("replaced {} (--force)", f.display());
            }
            println!(
                "{format}: {} trip(s), {} station(s), {} shot(s) of which {} splay(s)",
                s.trips, s.stations, s.shots, s.splays
            );
            Ok(ExitCode::SUCCESS)
        }
        Commands::Import {
            db,
            format,
            trip,
            path,
        } => {
            use hedgehog::import::{Format, read, store_survey};
            let format = match format {
                ImportFormat::Pmls => Format::Pmls,
                ImportFormat::TopodroidCsv => Format::TopodroidCsv,
                ImportFormat::Polygon => Format::Polygon,
                ImportFormat::PockettopoTxt => Format::PockettopoTxt,
            };
            // The file first: a bad one neither makes nor touches the log.
            let survey = read(format, &path)?;
            let mut store = open_log(&db)?;
            let summary = store_survey(&mut store, format, &path, &survey, trip.as_deref())?;
            for (name, _, n) in summary.trips {
                println!("imported trip {name:?}: {n} shots");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The trip named on the command line, or the newest.
fn pick_trip(
    store: &hedgehog::store::Store,
    db: &std::path::Path,
    name: Option<&str>,
) -> anyhow::Result<hedgehog::store::Trip> {
    match name {
        Some(name) => store
            .trip_by_name(name)?
            .ok_or_else(|| anyhow::anyhow!("{}: no trip named {name:?}", db.display())),
        None => store
            .trips()?
            .pop()
            .ok_or_else(|| anyhow::anyhow!("{}: no trips yet", db.display())),
    }
}

fn devices(scan: f64) -> anyhow::Result<ExitCode> {
    let mut out = io::stdout().lock();
    match serialport::available_ports() {
        Ok(ports) if ports.is_empty() => writeln!(out, "serial: no ports found")?,
        Ok(ports) => {
            for p in ports {
                let looks = if p.port_name.contains("rfcomm") {
                    "a Bluetooth serial link (DistoX A3 or X310)"
                } else {
                    "a serial port"
                };
                writeln!(out, "serial  {:<24} {looks}", p.port_name)?;
            }
        }
        Err(e) => writeln!(out, "serial: cannot list ports: {e}")?,
    }
    out.flush()?;
    anyhow::ensure!(
        scan.is_finite() && (0.1..=600.0).contains(&scan),
        "--scan {scan}: give how long to look for BLE devices, from 0.1 to 600 seconds"
    );
    let secs = scan;
    match hedgehog::transport::ble::scan(std::time::Duration::from_secs_f64(secs)) {
        Ok(found) if found.is_empty() => writeln!(out, "ble: no devices seen in {secs} s")?,
        Ok(found) => {
            for f in found {
                let model = f
                    .model
                    .map_or("not a survey device".to_string(), |m| m.to_string());
                writeln!(out, "ble     {:<24} {:<18} {model}", f.name, f.address)?;
            }
        }
        Err(e) => writeln!(out, "ble: {:#}", anyhow::Error::from(e))?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Opens the station log for writing, saying on stderr what a migration
/// of an older file did.
fn open_log(db: &std::path::Path) -> anyhow::Result<hedgehog::store::Store> {
    let store = hedgehog::store::Store::open(db)
        .with_context(|| format!("opening the station log {}", db.display()))?;
    for n in store.migration_notes() {
        eprintln!(
            "hedgehog: {}: upgraded to schema version {}: {}",
            db.display(),
            n.version,
            n.text
        );
    }
    Ok(store)
}

fn stations(db: &std::path::Path, trip: Option<&str>) -> anyhow::Result<ExitCode> {
    let mut store = hedgehog::store::Store::open_read_only(db)
        .with_context(|| format!("opening the station log {}", db.display()))?;
    let trips = match trip {
        Some(name) => vec![
            store
                .trip_by_name(name)?
                .ok_or_else(|| anyhow::anyhow!("{}: no trip named {name:?}", db.display()))?,
        ],
        None => store.trips()?,
    };
    // One network over every trip: a station is placed once, listed under
    // the first trip (of those asked for) that uses it.
    let snap = hedgehog::survey::snapshot::Snapshot::load_cave(&mut store)?;
    let mut out = io::stdout().lock();
    writeln!(out, "trip,station,east_m,north_m,up_m")?;
    let mut listed = std::collections::BTreeSet::new();
    for t in &trips {
        for (_, name) in store.station_names(t.id)? {
            let Some(p) = snap.coordinates.positions.get(&name) else {
                continue;
            };
            if listed.insert(name.clone()) {
                writeln!(
                    out,
                    "{},{},{:.4},{:.4},{:.4}",
                    t.details.name, name, p[0], p[1], p[2]
                )?;
            }
        }
    }
    if snap.coordinates.loops > 0 {
        eprintln!(
            "{} loop(s), worst leg misclosure {:.3} m",
            snap.coordinates.loops,
            snap.coordinates.worst_misclosure_m()
        );
    }
    if !snap.coordinates.disconnected.is_empty() {
        eprintln!(
            "not connected to the origin {} (placed as if their first station were there): {}",
            snap.origin,
            snap.coordinates.disconnected.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The devices named by `--device`, `--tcp`, `--ble` (the simulator is added by the session).
fn addresses(
    device: &[String],
    tcp: &[String],
    ble: &[String],
) -> anyhow::Result<Vec<hedgehog::transport::Address>> {
    use hedgehog::transport::Address;
    let mut addresses: Vec<Address> = device.iter().cloned().map(Address::Serial).collect();
    addresses.extend(tcp.iter().cloned().map(Address::Tcp));
    for name in ble {
        match distox_protocol::ble::model_from_name(name) {
            Some(_) => addresses.push(Address::Ble(name.clone())),
            None => anyhow::bail!(
                "--ble {name}: the name matches no DistoX-BLE, SAP5, SAP6/DiscoX or BRIC pattern (run `hedgehog devices` to see what is around)"
            ),
        }
    }
    Ok(addresses)
}

/// Before logging: opens the log once (an older one is upgraded here, and
/// what that did is said), and starts the trip at `start` when asked.
fn prepare_log(db: &std::path::Path, trip: &str, start: Option<&str>) -> anyhow::Result<()> {
    if !db.exists() && start.is_none() {
        return Ok(());
    }
    let mut store = open_log(db)?;
    if let Some(start) = start {
        let known = store.find_station(start)?.is_some();
        let t = store.trip_for_logging(trip)?;
        let st = store.station(t, start)?;
        store.edit(&hedgehog::store::edit::Edit::SetCurrentStation {
            trip: t,
            station: Some(st),
        })?;
        eprintln!(
            "trip {trip:?} starts at {}station {start}",
            if known { "the cave's " } else { "new " }
        );
    }
    Ok(())
}

fn log(args: LogArgs) -> anyhow::Result<ExitCode> {
    use hedgehog::daemon::Status;
    use hedgehog::daemon::session::{LogSession, SessionOptions, SimDevice};
    use std::sync::atomic::Ordering;
    let addresses = addresses(&args.devices.device, &args.devices.tcp, &args.devices.ble)?;
    let trip = args
        .trip
        .clone()
        .unwrap_or_else(|| format!("trip {}", &hedgehog::store::now_utc()[..10]));
    let many = addresses.len() + usize::from(args.sim.is_some()) > 1;
    let opts = SessionOptions {
        addresses,
        sim: args.sim.as_ref().map(|scenario| SimDevice {
            scenario: scenario.clone(),
            speed: args.speed,
            order: args.order,
        }),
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

fn live(args: LiveArgs) -> anyhow::Result<ExitCode> {
    use hedgehog::daemon::session::{LogSession, SessionOptions, SimDevice};
    use hedgehog::live::{DeviceLink, LiveConfig};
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
        let trip = args
            .trip
            .clone()
            .unwrap_or_else(|| format!("trip {}", &hedgehog::store::now_utc()[..10]));
        config.trip = Some(trip.clone());
        let opts = SessionOptions {
            addresses,
            sim: args.sim.as_ref().map(|scenario| SimDevice {
                scenario: scenario.clone(),
                speed: args
                    .speed
                    .unwrap_or(if scenario == "ferenc" { 240.0 } else { 30.0 }),
                order: distox_sim::setup::Order::Table,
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
    {
        // Ctrl-C or SIGTERM closes the window as its close button does: the
        // daemon finishes the packet in hand and the log is closed.
        let wake = config.wake.clone();
        ctrlc::set_handler(move || match wake.get() {
            Some(c) => {
                c.send_viewport_cmd(egui::ViewportCommand::Close);
                c.request_repaint();
            }
            None => std::process::exit(130),
        })
        .context("installing the Ctrl-C handler")?;
    }
    hedgehog::live::run(config)?;
    Ok(ExitCode::SUCCESS)
}

fn sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    use distox_sim::setup::{Listen, Scenario, SimOptions, build};
    use std::io::Write;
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
    let scenario = match (args.survey, args.recording, args.synthetic) {
        (Some(p), _, _) => Scenario::Survey(p).in_order(args.order),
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
        }),
        _ => Scenario::Idle,
    };
    let opts = SimOptions {
        model: args.model,
        firmware: args.firmware,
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
    let mut runner = build(&opts)?;
    let mut out = io::stdout().lock();
    writeln!(out, "{}", runner.describe())?;
    out.flush()?;
    drop(out);
    let (taken, unsent) = runner.run()?;
    eprintln!("hedgehog sim: {taken} shots taken, {unsent} packets unacknowledged");
    Ok(ExitCode::SUCCESS)
}
