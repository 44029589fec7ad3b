//! The command line's shape: every subcommand, its options and their
//! choices, as clap reads them. What each command does is in
//! `commands::<name>`; nothing here runs anything.

use distox_protocol::DeviceModel;

#[derive(clap::Parser)]
#[command(
    name = "hedgehog",
    version,
    about = "Field logger for cave surveyors using a DistoX"
)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Commands,
}

#[derive(clap::Subcommand)]
pub enum Commands {
    /// Decode packets given as hex on standard input, one per line, into JSON lines.
    Decode(DecodeArgs),
    /// Run a simulated DistoX; prints where to connect as its first line.
    Sim(SimArgs),
    /// Log shots from one or more devices into the station log.
    Log(LogArgs),
    /// Import an existing survey into the station log.
    Import(ImportArgs),
    /// Open or close a scan run (while one is open, every shot is a splay), or
    /// mark shots already taken as one (`mark --from ID [--to ID]`).
    Scan(ScanArgs),
    /// Set the current station (new shots are its splays, the next leg starts there), or name the next.
    Station(StationArgs),
    /// Check whether a trip's turtles make one cave: isolated turtles, splits, sparse stations.
    Check(CheckArgs),
    /// List serial ports and the BLE devices seen within a few seconds.
    Devices(DevicesArgs),
    /// The live view: a window that logs a device (or a simulator) and shows the
    /// turtles growing, the check findings, the shots; or watches a log (--watch).
    Live(LiveArgs),
    /// Print station coordinates (east, north, up in metres) as CSV.
    Stations(StationsArgs),
    /// Export trips: PMLS input, hedgehogs, turtles, point clouds, or a Survex, Therion,
    /// Compass, TopoDroid or PocketTopo survey file.
    Export(ExportArgs),
    /// Reconstruct the cave's walls as PMLS does (the voxelised union of the extended
    /// turtles, deformed onto the splays) and write the model as PLY, OBJ or STL.
    Reconstruct(ReconstructArgs),
    /// Calibrate a DistoX: collect a session, compute its coefficients (PocketTopo's
    /// algorithm), write them and read them back.
    #[command(alias = "calib")]
    Calibrate(crate::commands::calibrate::CalibrateArgs),
    /// Read a DistoX's data store back (the shots it keeps, taken with or without a host)
    /// and write them as CSV or add those the station log lacks to a trip.
    Memory(crate::commands::memory::MemoryArgs),
}

/// The devices to log from, by how they are reached.
#[derive(clap::Args)]
pub struct DeviceArgs {
    /// A serial device: /dev/rfcommN, a simulator's /dev/pts/N, COMn. Repeat for two devices.
    #[arg(long, value_name = "PATH")]
    pub device: Vec<String>,
    /// A simulator's TCP listener, e.g. 127.0.0.1:7777. Repeatable.
    #[arg(long, value_name = "ADDR")]
    pub tcp: Vec<String>,
    /// A BLE device by name (DistoXBLE-…, SAP6_…, BRIC4_…). Repeatable.
    #[arg(long, value_name = "NAME")]
    pub ble: Vec<String>,
}

#[derive(clap::Args)]
pub struct LogArgs {
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// The station log (a SQLite file; created if new).
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip shots go into (created if new; default: today's date).
    #[arg(long)]
    pub trip: Option<String>,
    /// The station the trip starts at: a station of an earlier trip (the
    /// survey goes on from there) or a new one. Without it, a new trip of a
    /// cave that has stations starts at a new station of its own.
    #[arg(long, value_name = "STATION")]
    pub start: Option<String>,
    /// Device model: a3, x310, xble.
    #[arg(long, default_value = "x310")]
    pub model: DeviceModel,
    /// Log from a simulated device started in this process on a pseudo-terminal:
    /// a bundled recording (ferenc, synthetic-scan, calibration), a .dxlog file, a
    /// survey main.csv or TopoDroid CSV, or synthetic-good / synthetic-bad.
    #[arg(long, value_name = "SCENARIO", num_args = 0..=1, default_missing_value = "ferenc")]
    pub sim: Option<String>,
    /// Speed-up factor for --sim.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// For a --sim survey or synthetic cave: table (its rows as they are), walk (as a team
    /// walks it: each leg as three presses, then the scan of the station it reaches, at
    /// scan cadence), splays (its splays alone, as one scan station), or surveyed (the
    /// table's order with each leg row as three presses and the surveyor's timing: a
    /// TopoDroid or PocketTopo export as it was shot). Default: walk for a synthetic cave,
    /// table for anything else.
    #[arg(long)]
    pub order: Option<hedgehog::sim_device::Order>,
    /// Shots that make a leg (2 to 4).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=4))]
    pub leg_shots: u8,
    /// Where splays after a leg A→B belong: `from` (A: the surveyor shoots the leg
    /// first, then the hedgehog) or `to` (B: hedgehog first, then the leg onward).
    #[arg(long, default_value = "from")]
    pub splays_at: SplaysAt,
    /// Prefix of automatic station names: `--station-prefix A` names new stations A1, A2, ….
    #[arg(long, default_value = "")]
    pub station_prefix: String,
    /// Print nothing per shot.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct LiveArgs {
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// A simulated device in this process: a bundled recording (synthetic-scan, the
    /// default: a scan survey of three stations; ferenc; calibration), a .dxlog file, a
    /// survey main.csv, or synthetic-good / synthetic-bad.
    #[arg(long, value_name = "SCENARIO", num_args = 0..=1, default_missing_value = "synthetic-scan")]
    pub sim: Option<String>,
    /// Speed-up factor for --sim (default: 240 for the bundled ferenc recording, which
    /// then plays its four hours in a minute; 30 for other scenarios).
    #[arg(long)]
    pub speed: Option<f64>,
    /// The station log (default: live.sqlite in the user's data directory).
    #[arg(long, value_name = "FILE", conflicts_with = "watch")]
    pub db: Option<std::path::PathBuf>,
    /// Watch a station log another `hedgehog log` writes, read-only (no device, no edits).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["device", "tcp", "ble", "sim"])]
    pub watch: Option<std::path::PathBuf>,
    /// The trip (default: today's date when logging, the newest when watching).
    #[arg(long)]
    pub trip: Option<String>,
    /// Device model: a3, x310, xble.
    #[arg(long, default_value = "x310")]
    pub model: DeviceModel,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("scenario").args(["survey", "recording", "synthetic"])))]
#[command(group(clap::ArgGroup::new("endpoint").args(["pty", "listen"])))]
pub struct SimArgs {
    /// Serve on a new pseudo-terminal (the default).
    #[arg(long)]
    pub pty: bool,
    /// Serve on a TCP address instead, e.g. 127.0.0.1:7777.
    #[arg(long, value_name = "ADDR")]
    pub listen: Option<String>,
    /// Device model: a3, x310, xble, bric, sap5, sap6.
    #[arg(long, default_value = "x310")]
    pub model: DeviceModel,
    /// Firmware version, e.g. 2.5 (default: the newest for the model).
    #[arg(long)]
    pub firmware: Option<distox_protocol::Firmware>,
    /// Play a survey: a PMLS main.csv (7-field or TopoDroid shots layout), a TopoDroid CSV or PocketTopo text export, or a Polygon .cave.
    #[arg(long, value_name = "FILE")]
    pub survey: Option<std::path::PathBuf>,
    /// With --survey or --synthetic: table (its rows as they are, one every --interval),
    /// walk (as a team walks it: each leg as three presses, then the scan of the station it
    /// reaches, at scan cadence), splays (its splays alone, as one scan station), or
    /// surveyed (the table's order with each leg row as three presses and the surveyor's
    /// timing: a TopoDroid or PocketTopo export as it was shot). Default: walk for a
    /// synthetic cave, table for a survey.
    #[arg(long)]
    pub order: Option<hedgehog::sim_device::Order>,
    /// Play a .dxlog recording.
    #[arg(long, value_name = "FILE")]
    pub recording: Option<std::path::PathBuf>,
    /// Play a calibration session live: nothing until the host switches calibration mode
    /// on, then these readings (gx,gy,gz,mx,my,mz a line; default, or `bundled`: 56 real ones), one
    /// every --interval; the coefficient memory takes writes.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "bundled")]
    pub calibration: Option<String>,
    /// These shots (1-based, comma-separated, in the order the device takes them; with
    /// --calibration, these readings) are taken beside a piece of steel, which disturbs the
    /// magnetic field the device reads: their azimuth turns, and an X310's |M| and dip
    /// change (a DistoX or calibration check should flag them).
    #[arg(long, value_name = "N,N,…", value_delimiter = ',')]
    pub magnet: Vec<usize>,
    /// Play the check a caver makes before the trip: a mark shot at four rolls a quarter
    /// turn apart, then a leg to a second mark shot forward and back (what `hedgehog
    /// calibrate before-trip` takes).
    #[arg(long, conflicts_with_all = ["survey", "recording", "synthetic", "calibration"])]
    pub before_trip: bool,
    /// Start with a calibration that does not belong to the device's sensors (as one lost,
    /// or computed for another board): each shot reads off by an amount that depends on its
    /// direction and roll. Without it the simulated device is calibrated.
    #[arg(long)]
    pub bad_calibration: bool,
    /// These shots (1-based, in the order taken: N, N-M, comma-separated) are taken with
    /// silent mode on at the device: stored in its memory, never sent (`hedgehog memory`
    /// reads them back).
    #[arg(long, value_name = "N-M,…", value_delimiter = ',', value_parser = shot_range)]
    pub silent: Vec<std::ops::RangeInclusive<usize>>,
    /// A BRIC: the surveyor clears its memory at the device after shot N, so the next shot
    /// is numbered 1 again.
    #[arg(long, value_name = "N")]
    pub clear_memory_after: Option<usize>,
    /// Play a synthetic cave: good (neighbouring turtles overlap) or bad (a crawl station
    /// cut off from its neighbours, a hemisphere left unsampled).
    #[arg(long, value_name = "good|bad")]
    pub synthetic: Option<SyntheticQuality>,
    /// Main-line stations of the synthetic cave.
    #[arg(long, default_value_t = 8)]
    pub stations: usize,
    /// Splays per station of the synthetic cave.
    #[arg(long, default_value_t = 150)]
    pub splays: usize,
    /// Seconds between shots at speed 1.
    #[arg(long, default_value_t = 1.5)]
    pub interval: f64,
    /// Speed-up factor.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// The surveyor starts once a logger has connected (as a caver who connects before
    /// shooting): no shot is taken, and none waits in the device, before that.
    #[arg(long)]
    pub start_on_connect: bool,
    /// Faults: all, or kind[=rate],... (ack-loss, byte-drop, corrupt, split, delay, link-drop, power-cycle).
    #[arg(long)]
    pub faults: Option<String>,
    /// Seed for the faults and the synthetic cave.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Apply what the simulated surveyor says at the station (*Stand at…*, the next
    /// station's name; printed as `surveyor: …` lines) to this station log, as the live
    /// view's station bar would, for a `hedgehog log` on the same file.
    #[arg(long, value_name = "LOG")]
    pub say_into: Option<std::path::PathBuf>,
    /// With --say-into: the trip the logger logs into (default: today's, as `hedgehog log`).
    #[arg(long)]
    pub trip: Option<String>,
}

/// What `hedgehog import` reads.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImportFormat {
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
pub enum ScanAction {
    /// Open a scan run.
    Start,
    /// Close it.
    Stop,
    /// Mark shots already taken as one.
    Mark,
}

/// Whose splays the shots after a leg are.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplaysAt {
    /// The station the leg starts from.
    From,
    /// The station it reaches.
    To,
}

/// How well the synthetic cave's turtles meet.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SyntheticQuality {
    // No doc comments: `--synthetic`'s help says what each is.
    Good,
    Bad,
}

/// `hedgehog decode`.
#[derive(clap::Args)]
pub struct DecodeArgs {
    /// Device model the packets came from: a3, x310, xble, sap5, sap6.
    #[arg(long, default_value = "x310")]
    pub model: DeviceModel,
}

/// `hedgehog import`.
#[derive(clap::Args)]
pub struct ImportArgs {
    /// The station log (created if new).
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// pmls (main.csv, 7 to 17 and more fields a line), topodroid-csv,
    /// pockettopo-txt, polygon (a .cave centreline).
    #[arg(long)]
    pub format: ImportFormat,
    /// Name for the trip (single-trip files; default: the file's own name).
    #[arg(long)]
    pub trip: Option<String>,
    /// The file to import.
    pub path: std::path::PathBuf,
}

/// `hedgehog scan`.
#[derive(clap::Args)]
pub struct ScanArgs {
    /// start, stop or mark.
    pub action: ScanAction,
    /// mark: the first shot of the scan (its id, as the daemon names it).
    #[arg(long, value_name = "ID")]
    pub from: Option<i64>,
    /// mark: the last shot (default: the run stays open for the shots to come).
    #[arg(long, value_name = "ID")]
    pub to: Option<i64>,
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip (default: the newest).
    #[arg(long)]
    pub trip: Option<String>,
    /// Have the daemon trigger a shot every SECS seconds (X310 firmware 2.3+, DistoX-BLE).
    #[arg(long, value_name = "SECS")]
    pub drive: Option<f64>,
}

/// `hedgehog station`.
#[derive(clap::Args)]
pub struct StationArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip (default: the newest).
    #[arg(long)]
    pub trip: Option<String>,
    /// The station the caver stands at: a station of the cave (a name it
    /// does not have is an error naming the nearest ones, unless --new).
    #[arg(long, value_name = "NAME", required_unless_present_any = ["join", "next", "fix", "unfix"])]
    pub current: Option<String>,
    /// Name the station the next leg reaches, before shooting it (a
    /// station of the cave closes a loop there); "" numbers it again.
    #[arg(long, value_name = "NAME", conflicts_with = "join")]
    pub next: Option<String>,
    /// Join this station into the one named by --into: two names for one
    /// point (a reversible edit; the shots keep their readings).
    #[arg(
        long,
        value_name = "NAME",
        requires = "into",
        conflicts_with = "current"
    )]
    pub join: Option<String>,
    /// The station --join joins into.
    #[arg(long, value_name = "NAME", requires = "join")]
    pub into: Option<String>,
    /// Fix a station of the cave at known coordinates, metres east, north
    /// and up (a grid's, or a local frame's): its piece of the survey is
    /// placed by it (a reversible edit; replaces the station's fix).
    #[arg(
        long,
        num_args = 4,
        value_names = ["NAME", "EAST", "NORTH", "UP"],
        allow_negative_numbers = true,
        conflicts_with_all = ["current", "next", "join", "unfix"]
    )]
    pub fix: Option<Vec<String>>,
    /// Remove a station's fix (a reversible edit).
    #[arg(
        long,
        value_name = "NAME",
        conflicts_with_all = ["current", "next", "join"]
    )]
    pub unfix: Option<String>,
    /// The name of --current (or --next) is a new station, not a
    /// mistyped one of the cave.
    #[arg(long, conflicts_with_all = ["join", "fix", "unfix"])]
    pub new: bool,
}

/// `hedgehog check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip, checked with every station of the cave whose turtle can
    /// meet its turtles (default: the newest trip).
    #[arg(long, conflicts_with = "all")]
    pub trip: Option<String>,
    /// The whole cave, every trip.
    #[arg(long)]
    pub all: bool,
    /// One JSON object per finding, then a summary object.
    #[arg(long)]
    pub json: bool,
    /// Stations with at least this many splays get a turtle.
    #[arg(long, default_value_t = 20)]
    pub min_splays: usize,
    /// Directions sampled per turtle when estimating overlaps.
    #[arg(long, default_value_t = 256)]
    pub samples: usize,
    /// A shot whose |M| is further than this many percent from its device's other shots
    /// in the trip gets a `magnetic` note (X310 family).
    #[arg(long, value_name = "PCT", default_value_t = 1.0)]
    pub magnetic_pct: f64,
    /// A shot whose dip is further than this many degrees from its device's other shots
    /// in the trip gets a `magnetic` note.
    #[arg(long, value_name = "DEG", default_value_t = 2.0)]
    pub dip_deg: f64,
}

/// `hedgehog devices`.
#[derive(clap::Args)]
pub struct DevicesArgs {
    /// Seconds to scan for BLE devices.
    #[arg(long, default_value_t = 4.0)]
    pub scan: f64,
}

/// `hedgehog stations`.
#[derive(clap::Args)]
pub struct StationsArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip (default: every trip).
    #[arg(long)]
    pub trip: Option<String>,
}

/// `hedgehog export`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("which").args(["trip", "day", "all"])))]
pub struct ExportArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip (default: the newest).
    #[arg(long)]
    pub trip: Option<String>,
    /// Every trip of that day.
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub day: Option<String>,
    /// Every trip.
    #[arg(long)]
    pub all: bool,
    /// pmls, hedgehogs-json, hedgehogs-off, turtles-ply, turtles-obj, turtles-stl,
    /// points-ply, points-xyz, points-las, survex, therion, compass, topodroid-csv,
    /// pockettopo-txt.
    #[arg(long, value_name = "FMT")]
    pub format: hedgehog::export::Format,
    /// The file to write (a folder for pmls and turtles-*). Never the station log.
    #[arg(long, value_name = "PATH")]
    pub out: std::path::PathBuf,
    /// Replace a file (or a folder's files) that is there already.
    #[arg(long)]
    pub force: bool,
    /// pmls only: how the legs are written. adjusted (the default): each leg PMLS
    /// places a station from is the vector between its stations as Hedgehog places
    /// them, loops closed, so PMLS places every station where `hedgehog stations`
    /// does; measured: every leg shot as read, and PMLS places the stations from the
    /// first legs it reads, closing no loop.
    #[arg(long, value_name = "adjusted|measured")]
    pub legs: Option<hedgehog::export::PmlsLegs>,
}

/// `hedgehog reconstruct`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("which").args(["trip", "day", "all"])))]
pub struct ReconstructArgs {
    /// The station log.
    #[arg(long, value_name = "FILE")]
    pub db: std::path::PathBuf,
    /// The trip, with every station of the cave whose turtle can meet its turtles
    /// (default: the newest trip).
    #[arg(long)]
    pub trip: Option<String>,
    /// Every trip of that day, with the stations around them.
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub day: Option<String>,
    /// The whole cave.
    #[arg(long)]
    pub all: bool,
    /// Voxel sizes in metres, coarse to fine, one pass each (the coarse passes find
    /// the outliers; the last one is deformed).
    #[arg(
        long,
        value_name = "M,M",
        value_delimiter = ',',
        default_value = "0.04,0.03"
    )]
    pub voxel: Vec<f64>,
    /// The model file: .ply, .obj or .stl. Never the station log.
    #[arg(long, value_name = "MODEL")]
    pub out: std::path::PathBuf,
    /// Replace a file that is there already.
    #[arg(long)]
    pub force: bool,
    /// Stations with at least this many splays get a turtle.
    #[arg(long, default_value_t = 20)]
    pub min_splays: usize,
    /// The most memory a pass may be estimated to need, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 4096)]
    pub memory_limit: u64,
}

/// `N` or `N-M` (1-based, inclusive).
fn shot_range(s: &str) -> Result<std::ops::RangeInclusive<usize>, String> {
    let bad = || format!("{s:?}: give a shot number N or a range N-M (from 1)");
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (a, b),
        None => (s, s),
    };
    let (a, b): (usize, usize) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if a == 0 || b < a {
        return Err(bad());
    }
    Ok(a..=b)
}
